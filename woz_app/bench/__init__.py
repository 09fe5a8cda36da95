"""Benchmarks behind ``woz-app bench`` (DESIGN §10): measurements, not tests."""

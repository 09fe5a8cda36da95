"""Subcommands of ``woz-app``: one module each, with ``add_arguments`` and ``run``."""

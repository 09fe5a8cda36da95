"""Random numeric parameters: ``uniform(a, b)`` and ``normal(mu, sigma)``.

Any numeric parameter documented as *Number* accepts a plain float or a :class:`Random`
distribution.  A motion holding a distribution draws a value from its own seeded generator
when it is built, when :meth:`~woz_app.motion.node.Node.bind_rng` seeds the tree and at every
:meth:`~woz_app.motion.node.Node.restart` (so a ``Loop`` re-draws it each cycle).  The XML
language spells them ``uniform(2, 6)`` and ``normal(0.3, 0.05)``; :func:`parse_number` reads
that syntax.
"""

from __future__ import annotations

import math
import re
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from woz_app.motion.errors import MotionError

__all__ = ["Normal", "Number", "Random", "Uniform", "normal", "parse_number", "uniform"]


class Random(ABC):
    """A distribution a numeric parameter is drawn from."""

    @abstractmethod
    def draw(self, rng: np.random.Generator) -> float:
        """Draw one value."""

    @property
    @abstractmethod
    def mean(self) -> float:
        """The distribution's mean (used for static checks and defaults)."""


@dataclass(frozen=True)
class Uniform(Random):
    """Uniform on ``[low, high]``; ``low <= high``."""

    low: float
    high: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.low) and math.isfinite(self.high)) or self.low > self.high:
            raise MotionError(f"uniform({self.low}, {self.high}): need finite low <= high")

    def draw(self, rng: np.random.Generator) -> float:
        """Draw one value."""
        return float(rng.uniform(self.low, self.high))

    @property
    def mean(self) -> float:
        """Midpoint of the interval."""
        return 0.5 * (self.low + self.high)

    def __str__(self) -> str:
        return f"uniform({self.low:g}, {self.high:g})"


@dataclass(frozen=True)
class Normal(Random):
    """Normal with mean ``mu`` and standard deviation ``sigma >= 0``."""

    mu: float
    sigma: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.mu) and math.isfinite(self.sigma)) or self.sigma < 0:
            raise MotionError(f"normal({self.mu}, {self.sigma}): need finite mu and sigma >= 0")

    def draw(self, rng: np.random.Generator) -> float:
        """Draw one value."""
        return float(rng.normal(self.mu, self.sigma))

    @property
    def mean(self) -> float:
        """The mean ``mu``."""
        return self.mu

    def __str__(self) -> str:
        return f"normal({self.mu:g}, {self.sigma:g})"


Number = float | Random
"""A numeric parameter: a literal or a distribution re-drawn at each restart."""


def uniform(low: float, high: float) -> Uniform:
    """Return the uniform distribution on ``[low, high]``."""
    return Uniform(float(low), float(high))


def normal(mu: float, sigma: float) -> Normal:
    """Return the normal distribution ``N(mu, sigma²)``."""
    return Normal(float(mu), float(sigma))


_CALL = re.compile(r"^\s*(uniform|normal)\s*\(\s*([^,()]+?)\s*,\s*([^,()]+?)\s*\)\s*$")


def parse_number(text: str) -> float | Random:
    """Parse ``"1.5"``, ``"uniform(a, b)"`` or ``"normal(mu, sigma)"``.

    Raises :class:`~woz_app.motion.errors.MotionError` (a ``ValueError``) on anything else,
    including NaN and infinities.
    """
    m = _CALL.match(text)
    try:
        if m:
            a, b = float(m.group(2)), float(m.group(3))
            return uniform(a, b) if m.group(1) == "uniform" else normal(a, b)
        value = float(text)
    except ValueError:
        raise MotionError(
            f"expected a number, uniform(a, b) or normal(mu, sigma), got {text!r}"
        ) from None
    if not math.isfinite(value):
        raise MotionError(f"expected a finite number, got {text!r}")
    return value

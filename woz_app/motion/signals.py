"""Signals: scalar or vector functions of time used as motion parameters.

A :class:`Signal` shares the motion interface (``duration``, ``sample(t)``, ``signal(t)``,
restart and seeding) but returns a float or a ``(k,)`` array instead of a pose.  Parameters
documented as *SignalLike* (a ``Blend`` weight, ``MultiBlend`` weights, ``TimeWarp``'s ``h``,
PCA weights) take a number or a signal; :func:`as_signal` turns numbers into :class:`Const`.

Constructor keywords (XML attributes map onto them)
---------------------------------------------------
``Const(value)``
    ``value``: float, ``(k,)`` array-like or a :class:`~woz_app.motion.params.Random`
    (re-drawn at each restart).  Duration inf.  Random access.
``Curve(times, values, interpolation="linear")``
    ``times``: ``(n,)`` seconds, non-negative, strictly increasing; ``values``: ``(n,)`` or
    ``(n, k)``; ``interpolation``: ``linear`` | ``cubic`` | ``step`` (an
    :class:`~woz_app.motion.clip.Interpolation` or its name).  Duration = the last time;
    holds the first/last value outside.  Random access.
``Input(name, default=0.0)``
    A live input by name.  :meth:`Input.feed` ``(t, value)`` adds a timestamped sample;
    ``sample(t)`` returns the newest sample with time ``<= t`` (sample-and-hold), or
    ``default`` before the first one.  Duration inf.  Stateful (fed live), so not random
    access; a bounded history (``history`` samples, default 64) keeps memory constant.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from bisect import bisect_right
from collections import deque

import numpy as np
import numpy.typing as npt

from woz_app.motion.clip import Interpolation, Track
from woz_app.motion.errors import MotionError
from woz_app.motion.interp import segment_coefficients
from woz_app.motion.node import Node
from woz_app.motion.params import Random
from woz_app.motion.pose import FloatArray

__all__ = ["Const", "Curve", "Input", "Signal", "SignalLike", "SignalValue", "as_signal"]

SignalValue = float | FloatArray
"""What a signal returns: a float, or a ``(k,)`` float array for vector signals."""


class Signal(Node, ABC):
    """Abstract base of signals (see the module docstring)."""

    name: str | None = None

    @property
    @abstractmethod
    def duration(self) -> float:
        """Length in seconds (``math.inf`` when unbounded)."""

    @abstractmethod
    def sample(self, t: float) -> SignalValue:
        """Return the value at local time ``t`` seconds (held outside the duration)."""

    def __call__(self, t: float) -> SignalValue:
        """Shorthand for :meth:`sample`."""
        return self.sample(t)

    def value(self, t: float) -> float:
        """Return the value at ``t`` as a float (the first component of a vector signal)."""
        v = self.sample(t)
        if isinstance(v, float):
            return v
        return float(np.asarray(v).reshape(-1)[0])

    @property
    def constant(self) -> float | None:
        """The value if this signal is a scalar constant that never changes, else ``None``."""
        return None

    def __repr__(self) -> str:
        label = f" {self.name!r}" if self.name else ""
        return f"<{type(self).__name__}{label} duration={self.duration:g}>"


SignalLike = float | Signal
"""A parameter given as a number or as a signal."""


def as_signal(value: SignalLike | Random) -> Signal:
    """Return ``value`` as a signal (numbers and distributions become :class:`Const`)."""
    if isinstance(value, Signal):
        return value
    return Const(value)


class Const(Signal):
    """A constant (see the module docstring).

    Parameters
    ----------
    value
        A float, a ``(k,)`` array-like, or a distribution re-drawn at each restart.
    name
        Optional name.
    """

    def __init__(
        self, value: float | Random | npt.ArrayLike = 0.0, *, name: str | None = None
    ) -> None:
        self.name = name
        self._vector: FloatArray | None = None
        self.value_: float = 0.0
        if isinstance(value, Random):
            self.value_ = self._number("value_", value)
        elif np.ndim(value) == 0:
            self.value_ = float(value)  # type: ignore[arg-type]
        else:
            vec = np.asarray(value, dtype=np.float64).reshape(-1)
            vec.setflags(write=False)
            self._vector = vec

    @property
    def duration(self) -> float:
        """Unbounded."""
        return math.inf

    def sample(self, t: float) -> SignalValue:
        """Return the constant."""
        del t
        return self.value_ if self._vector is None else self._vector

    @property
    def constant(self) -> float | None:
        """The value when scalar and not random."""
        if self._vector is None and not self._random:
            return self.value_
        return None


class Curve(Signal):
    """A keyed curve (see the module docstring).

    Parameters
    ----------
    times
        ``(n,)`` seconds, non-negative, strictly increasing, ``n >= 1``.
    values
        ``(n,)`` scalars or ``(n, k)`` vectors.
    interpolation
        ``linear`` (default), ``cubic`` or ``step``.
    name
        Optional name.
    """

    def __init__(
        self,
        times: npt.ArrayLike,
        values: npt.ArrayLike,
        interpolation: Interpolation | str = Interpolation.LINEAR,
        *,
        name: str | None = None,
    ) -> None:
        self.name = name
        interp = (
            interpolation
            if isinstance(interpolation, Interpolation)
            else Interpolation.parse(str(interpolation))
        )
        vals = np.asarray(values, dtype=np.float64)
        self._scalar = vals.ndim <= 1
        try:
            track = Track(np.asarray(times, dtype=np.float64), vals, interp)
        except ValueError as exc:
            raise MotionError(f"Curve: {exc}") from exc
        self.track = track
        self.interpolation = interp
        inv_h, coeffs = segment_coefficients(track.times, track.values, interp)
        self._starts: list[float] = track.times.tolist()
        self._inv_h: list[float] = inv_h.tolist()
        self._coeffs = coeffs
        self._c1: list[tuple[float, float, float, float]] = [
            (float(c[0, 0]), float(c[0, 1]), float(c[0, 2]), float(c[0, 3])) for c in coeffs
        ]
        self._lo: float = self._starts[0]
        self._hi: float = self._starts[-1]

    @property
    def duration(self) -> float:
        """The last key time."""
        return self._hi

    def sample(self, t: float) -> SignalValue:
        """Return the interpolated value (the first/last value outside the keys)."""
        tc = self._lo if t < self._lo else (self._hi if t > self._hi else t)
        i = bisect_right(self._starts, tc) - 1
        s = (tc - self._starts[i]) * self._inv_h[i]
        if self._scalar:
            c0, c1, c2, c3 = self._c1[i]
            return c0 + s * (c1 + s * (c2 + s * c3))
        c = self._coeffs[i]
        out: FloatArray = c[:, 0] + s * (c[:, 1] + s * (c[:, 2] + s * c[:, 3]))
        return out


class Input(Signal):
    """A live input fed with timestamped samples (see the module docstring).

    Parameters
    ----------
    name
        The input's name (``$name`` in the behaviour language).
    default
        Value before the first sample: a float or a ``(k,)`` array-like.
    history
        How many recent samples are kept for out-of-order reads (bounded memory).
    """

    stateful = True

    def __init__(
        self, name: str, default: float | npt.ArrayLike = 0.0, *, history: int = 64
    ) -> None:
        if history < 1:
            raise MotionError("Input: history must be at least 1")
        self.name = name
        self.default: SignalValue = (
            float(default)  # type: ignore[arg-type]
            if np.ndim(default) == 0
            else np.asarray(default, dtype=np.float64).reshape(-1)
        )
        self._times: deque[float] = deque(maxlen=history)
        self._values: deque[SignalValue] = deque(maxlen=history)

    @property
    def duration(self) -> float:
        """Unbounded."""
        return math.inf

    def feed(self, t: float, value: float | npt.ArrayLike) -> None:
        """Add the sample ``value`` taken at time ``t`` (seconds, the behaviour's own time).

        Samples normally arrive in time order; an older one is inserted in place.
        """
        v: SignalValue = (
            float(value)  # type: ignore[arg-type]
            if np.ndim(value) == 0
            else np.array(value, dtype=np.float64).reshape(-1)
        )
        if not self._times or t >= self._times[-1]:
            self._times.append(float(t))
            self._values.append(v)
            return
        times = list(self._times)
        values = list(self._values)
        i = bisect_right(times, t)
        times.insert(i, float(t))
        values.insert(i, v)
        self._times = deque(times[-self._times.maxlen :], maxlen=self._times.maxlen)  # type: ignore[operator]
        self._values = deque(values[-self._values.maxlen :], maxlen=self._values.maxlen)  # type: ignore[operator]

    @property
    def last(self) -> SignalValue:
        """The newest value fed (``default`` if none)."""
        return self._values[-1] if self._values else self.default

    def sample(self, t: float) -> SignalValue:
        """Return the newest sample at or before ``t``; ``default`` before the first one."""
        times = self._times
        if not times:
            return self.default
        if t >= times[-1]:
            return self._values[-1]
        for i in range(len(times) - 2, -1, -1):
            if times[i] <= t:
                return self._values[i]
        return self.default

    def clear(self) -> None:
        """Forget every sample (reads ``default`` again)."""
        self._times.clear()
        self._values.clear()

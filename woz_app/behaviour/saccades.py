"""Eyes Alive saccade statistics in seconds: magnitudes, directions, durations, fixations.

Lee, Badler & Badler's *Eyes Alive* (2002) model, as SmartBody's ``me_ct_saccade.cpp``
implements it (``reference/peers.md`` §3.1), with its frame counts turned into seconds.
Pure functions of a :class:`numpy.random.Generator`; :mod:`woz_app.behaviour.gaze` builds the
gaze behaviour on them.

Magnitude
    ``A = -6.9 · ln(P / 15.7)`` degrees with ``P`` uniform in ``(0, 15]`` (so ``A`` ≥ 0.31°,
    median ``6.9 · ln(15.7 / 7.5)`` = 5.10°), **clamped** to the mode's limit — 10° while
    listening, 12° while speaking — times SmartBody's eye-shape factor of the direction
    (×0.5 straight up or down, ×0.75 on the diagonals, :data:`CAP_FACTORS`).  Clamping puts
    the draws above the limit (24.5 % of them at 10°) on the limit, as SmartBody does.
Direction
    One of 8 bins, 0° = towards the character's own right, counter-clockwise as the character
    sees it (90° up, 180° left, 270° down), with the published percentages
    :data:`DIRECTION_PERCENT` (15.54, 6.46, 17.69, 7.44, 16.80, 7.89, 20.38, 7.79; the same
    while speaking and listening).
Duration
    ``D = 25 ms + 2.4 ms/deg · A`` (10° → 49 ms): :func:`saccade_duration_s`.
Fixations (inter-saccade intervals)
    Eyes Alive gives Gaussians in **frames of its 30 fps video** as *mean / variance*; here
    ``mean_s = mean / 30`` and ``sd_s = sqrt(variance) / 30`` (SmartBody's ``gaussianRandom``
    takes the square root of the "variant" as the standard deviation; it then multiplies both
    numbers by the *simulation* time step, so its intervals change with the frame rate — the
    quirk avoided here).  :data:`FIXATIONS`:

    ============  =================  ==================
    mode          mutual gaze         gaze away
    ============  =================  ==================
    listening     237.5 / 47.1 fr →   13.0 / 7.1 fr →
                  7.917 s ± 0.229 s   0.433 s ± 0.089 s
    speaking      93.9 / 94.9 fr →    27.8 / 24.0 fr →
                  3.130 s ± 0.325 s   0.927 s ± 0.163 s
    ============  =================  ==================

    Draws are truncated symmetrically about the mean (to ± 3 sd, and never below
    :data:`MIN_FIXATION_S`), so the mean stays exact.
Mutual-gaze share
    SmartBody draws "mutual" for each saccade with probability 41 % (speaking) / 75 %
    (listening); because mutual fixations last much longer than gaze-away ones, the share of
    *time* in mutual gaze then comes out at 70 % / 98 %.  Here the parameter is the share of
    time, and :func:`mutual_probability` solves for the per-saccade probability that gives it
    (renewal–reward: share = p·μ_mutual / (p·μ_mutual + (1 − p)·μ_away)).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum
from typing import Final

import numpy as np

__all__ = [
    "CAP_FACTORS",
    "DIRECTION_BINS_DEG",
    "DIRECTION_PERCENT",
    "EYES_ALIVE_FPS",
    "FIXATIONS",
    "MAGNITUDE_CAP_DEG",
    "MIN_FIXATION_S",
    "Fixation",
    "FixationStats",
    "Mode",
    "draw_direction",
    "draw_fixation_s",
    "draw_magnitude",
    "magnitude_cdf",
    "min_jerk",
    "mutual_probability",
    "saccade_duration_s",
    "unclamped_magnitude",
]


class Mode(StrEnum):
    """Who talks: the statistics of the character listening or speaking."""

    LISTENING = "listening"
    SPEAKING = "speaking"


class Fixation(StrEnum):
    """The kind of a fixation: mutual gaze (at the partner) or gaze away."""

    MUTUAL = "mutual"
    AWAY = "away"


EYES_ALIVE_FPS: Final = 30.0
"""Frame rate of the Eyes Alive data, to turn its frame counts into seconds."""

DIRECTION_BINS_DEG: Final = (0.0, 45.0, 90.0, 135.0, 180.0, 225.0, 270.0, 315.0)
"""Saccade directions: 0 = the character's right, 90 = up, 180 = left, 270 = down."""

DIRECTION_PERCENT: Final = (15.54, 6.46, 17.69, 7.44, 16.80, 7.89, 20.38, 7.79)
"""Eyes Alive's share of saccades per direction bin, percent (sums to 99.99; normalised)."""

CAP_FACTORS: Final = (1.0, 0.75, 0.5, 0.75, 1.0, 0.75, 0.5, 0.75)
"""SmartBody's eye-shape factor on the magnitude limit per direction bin."""

MAGNITUDE_CAP_DEG: Final = {Mode.LISTENING: 10.0, Mode.SPEAKING: 12.0}
"""The magnitude limit per mode, degrees (before :data:`CAP_FACTORS`)."""

MIN_FIXATION_S: Final = 0.1
"""No fixation is drawn shorter than this (seconds)."""

_P_MAX: Final = 15.0
_P_SCALE: Final = 15.7
_A_SCALE: Final = 6.9
_D0_S: Final = 0.025
_SLOPE_S_PER_DEG: Final = 0.0024
_TRUNCATE_SD: Final = 3.0
_MAX_TRIES: Final = 64

_total = sum(DIRECTION_PERCENT)
_CUMULATIVE: Final = tuple(
    sum(DIRECTION_PERCENT[: i + 1]) / _total for i in range(len(DIRECTION_PERCENT))
)


@dataclass(frozen=True, slots=True)
class FixationStats:
    """A Gaussian fixation duration, in seconds.

    Attributes
    ----------
    mean_s
        Mean duration (s), > 0.
    sd_s
        Standard deviation (s), ≥ 0.
    """

    mean_s: float
    sd_s: float

    @classmethod
    def from_frames(
        cls, mean_frames: float, variance_frames: float, fps: float = EYES_ALIVE_FPS
    ) -> FixationStats:
        """Convert Eyes Alive's mean and variance in frames at ``fps`` into seconds."""
        return cls(mean_frames / fps, math.sqrt(variance_frames) / fps)


FIXATIONS: Final = {
    (Mode.LISTENING, Fixation.MUTUAL): FixationStats.from_frames(237.5, 47.1),
    (Mode.LISTENING, Fixation.AWAY): FixationStats.from_frames(13.0, 7.1),
    (Mode.SPEAKING, Fixation.MUTUAL): FixationStats.from_frames(93.9, 94.9),
    (Mode.SPEAKING, Fixation.AWAY): FixationStats.from_frames(27.8, 24.0),
}
"""Fixation durations by (mode, kind), converted at 30 fps (see the module docstring)."""


def draw_direction(rng: np.random.Generator) -> float:
    """Return a saccade direction in degrees, one of :data:`DIRECTION_BINS_DEG`."""
    u = float(rng.random())
    for angle, bound in zip(DIRECTION_BINS_DEG, _CUMULATIVE, strict=True):
        if u < bound:
            return angle
    return DIRECTION_BINS_DEG[-1]


def unclamped_magnitude(rng: np.random.Generator) -> float:
    """Return ``-6.9 ln(P / 15.7)`` degrees with ``P`` uniform in ``(0, 15]`` (no limit)."""
    p = _P_MAX * (1.0 - float(rng.random()))  # (0, 15]: never log(0)
    return -_A_SCALE * math.log(p / _P_SCALE)


def _cap(cap_deg: float, direction_deg: float) -> float:
    k = round((direction_deg % 360.0) / 45.0) % 8
    return cap_deg * CAP_FACTORS[k]


def draw_magnitude(rng: np.random.Generator, cap_deg: float, direction_deg: float) -> float:
    """Return an Eyes Alive magnitude in degrees, clamped to the limit of ``direction_deg``.

    The limit is ``cap_deg`` (10 listening, 12 speaking: :data:`MAGNITUDE_CAP_DEG`) times
    the direction bin's :data:`CAP_FACTORS` entry (the nearest bin's, for a direction between
    bins).
    """
    return min(unclamped_magnitude(rng), _cap(cap_deg, direction_deg))


def magnitude_cdf(amplitude_deg: float, cap_deg: float) -> float:
    """Return ``P(A <= amplitude_deg)`` for :func:`draw_magnitude` clamped at ``cap_deg``.

    ``cap_deg`` is the limit after the direction factor; the clamp puts a point mass there,
    so the result is 1 from ``cap_deg`` on.
    """
    if amplitude_deg >= cap_deg:
        return 1.0
    p = _P_SCALE * math.exp(-amplitude_deg / _A_SCALE)  # A <= a  <=>  P >= p
    return min(1.0, max(0.0, (_P_MAX - p) / _P_MAX))


def saccade_duration_s(amplitude_deg: float) -> float:
    """Return ``D = 0.025 s + 0.0024 s/deg · A`` for a saccade of ``amplitude_deg`` (≥ 0)."""
    return _D0_S + _SLOPE_S_PER_DEG * max(0.0, amplitude_deg)


def draw_fixation_s(rng: np.random.Generator, stats: FixationStats) -> float:
    """Return a fixation duration (s) from ``stats``, truncated symmetrically about the mean.

    The draw lies within ``mean ± min(3 sd, mean - MIN_FIXATION_S)``, so its expectation is
    exactly ``stats.mean_s``; after 64 rejected tries the mean itself is returned.
    """
    mean, sd = stats.mean_s, stats.sd_s
    half = min(_TRUNCATE_SD * sd, mean - MIN_FIXATION_S)
    if sd <= 0.0 or half <= 0.0:
        return max(mean, MIN_FIXATION_S)
    for _ in range(_MAX_TRIES):
        x = mean + sd * float(rng.standard_normal())
        if abs(x - mean) <= half:
            return x
    return mean


def mutual_probability(share: float, mutual_mean_s: float, away_mean_s: float) -> float:
    """Return the per-saccade probability of mutual gaze that gives ``share`` of the time.

    With mutual fixations of mean ``mutual_mean_s`` and gaze-away ones of ``away_mean_s``,
    choosing mutual with probability ``p`` at every saccade spends
    ``p·μm / (p·μm + (1 − p)·μa)`` of the time in mutual gaze; this solves that for ``p``:
    ``p = s·μa / (s·μa + (1 − s)·μm)``.  ``share`` is clamped to [0, 1]; 0 and 1 give 0 and 1.
    """
    s = 0.0 if not share > 0.0 else (1.0 if share > 1.0 else float(share))
    num = s * away_mean_s
    den = num + (1.0 - s) * mutual_mean_s
    return 1.0 if den <= 0.0 else num / den


def min_jerk(ratio: float) -> float:
    """Return the minimum-jerk progress ``10r³ − 15r⁴ + 6r⁵`` of ``ratio`` clamped to [0, 1].

    Its peak velocity, 1.875 × the mean, puts a 10° saccade of 49 ms at about 380 °/s, on the
    human main sequence (peers.md §7(c): peak ≈ 500 °/s).  SmartBody's quarter-circle ease
    starts at infinite velocity instead.
    """
    r = 0.0 if not ratio > 0.0 else (1.0 if ratio > 1.0 else ratio)
    return r * r * r * (10.0 + r * (-15.0 + 6.0 * r))

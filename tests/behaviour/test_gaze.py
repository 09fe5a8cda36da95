"""Gaze: mutual gaze and aversion with Eyes Alive saccades (pure tests, fixed seeds).

Angles in degrees, LookAt's conventions (yaw positive towards the character's left, +X; pitch
positive down).  The character stands at the origin facing +Z with its eyes at (0, 1.6, 0)
unless a test moves it; "the gaze" is the eyes' look direction composed from the pose's
head-chain and eye rotations.  Statistics come from 10 simulated minutes at 90 Hz with fixed
seeds, so every number here is reproducible.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats

from woz_app.behaviour.automatic import DecisionLog, ParameterError
from woz_app.behaviour.gaze import (
    AWAY_MIN_DEG,
    MICRO_SCALE,
    Gaze,
    GazeTarget,
    xml_tags,
)
from woz_app.behaviour.saccades import (
    CAP_FACTORS,
    DIRECTION_BINS_DEG,
    DIRECTION_PERCENT,
    FIXATIONS,
    MAGNITUDE_CAP_DEG,
    MIN_FIXATION_S,
    Fixation,
    FixationStats,
    Mode,
    draw_direction,
    draw_fixation_s,
    draw_magnitude,
    magnitude_cdf,
    min_jerk,
    mutual_probability,
    saccade_duration_s,
)
from woz_app.motion import BehaviourError, Input, Pose, parse_behaviour, quat

EYE = np.array([0.0, 1.6, 0.0])
PARTICIPANT = (0.3, 1.65, 1.2)  # about 14° to the character's left, a little above its eyes
RATE = 90.0
MINUTES_10 = 600.0


def forward(q: np.ndarray) -> np.ndarray:
    """Where rotations ``q`` ((n, 4) or (4,), x y z w) turn +Z."""
    x, y, z, w = np.moveaxis(np.asarray(q, dtype=np.float64), -1, 0)
    return np.stack([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)], -1)


def pose_gaze(pose: Pose, heading_deg: float = 0.0) -> np.ndarray:
    """The eyes' look direction in scene space, composed from the pose's rotations."""
    q = quat.mul(quat.mul(pose.rotation("neck"), pose.rotation("head")), pose.rotation("leftEye"))
    x, y, z = forward(q)
    h = math.radians(heading_deg)
    return np.array([math.cos(h) * x + math.sin(h) * z, y, -math.sin(h) * x + math.cos(h) * z])


def angle_deg(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angle(s) between unit vector(s) ``a`` and vector ``b``."""
    b = np.asarray(b, dtype=np.float64)
    b = b / np.linalg.norm(b)
    return np.degrees(np.arccos(np.clip(np.asarray(a) @ b, -1.0, 1.0)))


def make(
    position: Sequence[float] | None = PARTICIPANT,
    *,
    seed: int = 1,
    log: DecisionLog | None = None,
    **kw: object,
) -> tuple[Gaze, Input, DecisionLog]:
    """A gaze on a fed input ``p`` (holding ``position`` from t = 0), seeded."""
    decisions = log if log is not None else DecisionLog(100_000)
    p = Input("p")
    if position is not None:
        p.feed(0.0, position)
    g = Gaze(p, decisions=decisions, **kw)  # type: ignore[arg-type]
    g.seed(seed)
    return g, p, decisions


@dataclass
class Run:
    """What a simulated run measured."""

    gaze: Gaze
    share: float
    decisions: list[tuple[float, str, float, float]]
    max_abs: dict[str, float]
    max_head_speed: float


def simulate(speaking: bool, seconds: float = MINUTES_10, seed: int = 1) -> Run:
    g, _, log = make(speaking=1.0 if speaking else 0.0, seed=seed)
    n = int(seconds * RATE)
    rots = np.empty((n, 3, 4))
    angles = np.empty((n, 6))
    for i in range(n):
        pose = g.sample(i / RATE)
        rots[i] = pose.rotations[[pose.layout.joint_index[j] for j in ("neck", "head", "leftEye")]]
        angles[i] = g.look.angles
    gaze = forward(quat.mul(quat.mul(rots[:, 0], rots[:, 1]), rots[:, 2]))
    off = angle_deg(gaze, np.asarray(PARTICIPANT) - EYE)
    head_speed = np.hypot(*np.diff(angles[:, 2:4], axis=0).T) * RATE
    names = ("gaze_yaw", "gaze_pitch", "head_yaw", "head_pitch", "eye_yaw", "eye_pitch")
    decisions = [
        (d.t, str(d.fields["target"]), float(d.fields["amplitude_deg"]),  # type: ignore[arg-type]
         float(d.fields["direction_deg"]))  # type: ignore[arg-type]
        for d in log.drain()
    ]  # fmt: skip
    return Run(
        g,
        float(np.mean(off < 5.0)),
        decisions,
        {k: float(np.max(np.abs(angles[:, i]))) for i, k in enumerate(names)},
        float(np.max(head_speed)),
    )


@pytest.fixture(scope="module")
def runs() -> dict[Mode, Run]:
    """10 simulated minutes at 90 Hz listening and 10 speaking (seed 1)."""
    return {Mode.LISTENING: simulate(False), Mode.SPEAKING: simulate(True)}


# ---------------------------------------------------------------------- the statistics
@pytest.mark.parametrize(
    ("amplitude", "duration"),
    [(0.0, 0.025), (5.0, 0.037), (10.0, 0.049), (12.0, 0.0538), (20.0, 0.073), (-1.0, 0.025)],
)
def test_saccade_duration_is_25ms_plus_2_4ms_per_degree(amplitude: float, duration: float) -> None:
    assert saccade_duration_s(amplitude) == pytest.approx(duration)


@pytest.mark.parametrize(
    ("mode", "kind", "mean_s", "sd_s"),
    [
        # Eyes Alive mean / variance in frames at 30 fps → mean/30 s, sqrt(variance)/30 s
        (Mode.LISTENING, Fixation.MUTUAL, 237.5 / 30, math.sqrt(47.1) / 30),  # 7.917 ± 0.229
        (Mode.LISTENING, Fixation.AWAY, 13.0 / 30, math.sqrt(7.1) / 30),  # 0.433 ± 0.089
        (Mode.SPEAKING, Fixation.MUTUAL, 93.9 / 30, math.sqrt(94.9) / 30),  # 3.130 ± 0.325
        (Mode.SPEAKING, Fixation.AWAY, 27.8 / 30, math.sqrt(24.0) / 30),  # 0.927 ± 0.163
    ],
)
def test_fixation_gaussians_in_seconds(
    mode: Mode, kind: Fixation, mean_s: float, sd_s: float
) -> None:
    assert FIXATIONS[(mode, kind)] == FixationStats(pytest.approx(mean_s), pytest.approx(sd_s))


@pytest.mark.parametrize("cap", [10.0, 12.0])
def test_magnitude_follows_eyes_alive_law(cap: float) -> None:
    rng = np.random.default_rng(7)
    a = np.array([draw_magnitude(rng, cap, 0.0) for _ in range(20_000)])
    # A = -6.9 ln(P / 15.7), P ~ U(0, 15]: median at P = 7.5 (below either cap)
    assert np.median(a) == pytest.approx(6.9 * math.log(15.7 / 7.5), abs=0.12)  # 5.10°
    assert a.min() >= -6.9 * math.log(15.0 / 15.7) - 1e-12  # 0.31°
    assert a.max() == cap
    # clamped, not redrawn: everything above the cap sits on it (24.5 % at 10°, 18.4 % at 12°)
    assert np.mean(a == cap) == pytest.approx(15.7 * math.exp(-cap / 6.9) / 15.0, abs=0.01)
    below = np.sort(a[a < cap])
    # Kolmogorov–Smirnov distance to the closed-form CDF below the cap
    ks = max(abs(magnitude_cdf(x, cap) - (i + 1) / a.size) for i, x in enumerate(below))
    assert ks < 0.015


@pytest.mark.parametrize(
    ("direction", "cap"),
    [
        (0.0, 10.0),
        (45.0, 7.5),
        (90.0, 5.0),
        (135.0, 7.5),
        (180.0, 10.0),
        (270.0, 5.0),
        (315.0, 7.5),
    ],
)
def test_magnitude_cap_shrinks_up_down_and_diagonally(direction: float, cap: float) -> None:
    rng = np.random.default_rng(3)
    assert max(draw_magnitude(rng, 10.0, direction) for _ in range(500)) == cap


def test_direction_bins_have_the_published_shares() -> None:
    rng = np.random.default_rng(11)
    draws = [draw_direction(rng) for _ in range(40_000)]
    counts = np.array([draws.count(b) for b in DIRECTION_BINS_DEG])
    assert counts.sum() == len(draws)
    expected = np.array(DIRECTION_PERCENT) / sum(DIRECTION_PERCENT) * len(draws)
    assert stats.chisquare(counts, expected).pvalue > 0.001
    assert np.allclose(counts / len(draws) * 100, DIRECTION_PERCENT, atol=0.6)


@pytest.mark.parametrize("key", list(FIXATIONS))
def test_fixation_draws_keep_the_mean_and_stay_within_three_sd(key: tuple[Mode, Fixation]) -> None:
    spec = FIXATIONS[key]
    rng = np.random.default_rng(5)
    x = np.array([draw_fixation_s(rng, spec) for _ in range(4000)])
    assert x.mean() == pytest.approx(spec.mean_s, abs=4 * spec.sd_s / math.sqrt(x.size))
    assert x.std() == pytest.approx(spec.sd_s, rel=0.1)
    assert np.all(np.abs(x - spec.mean_s) <= 3 * spec.sd_s + 1e-12)
    assert x.min() >= MIN_FIXATION_S


@pytest.mark.parametrize(
    ("spec", "expected"),
    [(FixationStats(0.5, 0.0), 0.5), (FixationStats(0.05, 0.02), MIN_FIXATION_S)],
)
def test_fixation_draws_degenerate(spec: FixationStats, expected: float) -> None:
    assert draw_fixation_s(np.random.default_rng(0), spec) == expected


@pytest.mark.parametrize(
    ("share", "mode", "p"),
    [
        (0.75, Mode.LISTENING, 0.1410),  # solved from the time share: p << 0.75
        (0.41, Mode.SPEAKING, 0.1707),
        (0.0, Mode.LISTENING, 0.0),
        (1.0, Mode.SPEAKING, 1.0),
        (-1.0, Mode.SPEAKING, 0.0),
        (2.0, Mode.SPEAKING, 1.0),
    ],
)
def test_mutual_probability_gives_the_time_share(share: float, mode: Mode, p: float) -> None:
    m, a = FIXATIONS[(mode, Fixation.MUTUAL)].mean_s, FIXATIONS[(mode, Fixation.AWAY)].mean_s
    got = mutual_probability(share, m, a)
    assert got == pytest.approx(p, abs=1e-4)
    if 0.0 <= share <= 1.0:
        assert got * m / (got * m + (1 - got) * a) == pytest.approx(share)


def test_smartbody_reading_of_the_percentages_gives_other_time_shares() -> None:
    # SmartBody uses 41 % / 75 % per saccade; mutual fixations are long, so the time share is
    # 70 % / 98 % — which is why the parameter here is the share of time
    for mode, p, share in ((Mode.SPEAKING, 0.41, 0.70), (Mode.LISTENING, 0.75, 0.98)):
        m, a = FIXATIONS[(mode, Fixation.MUTUAL)].mean_s, FIXATIONS[(mode, Fixation.AWAY)].mean_s
        assert p * m / (p * m + (1 - p) * a) == pytest.approx(share, abs=0.01)


def test_min_jerk_profile() -> None:
    r = np.linspace(-0.5, 1.5, 201)
    y = np.array([min_jerk(x) for x in r])
    assert (min_jerk(0.0), min_jerk(0.5), min_jerk(1.0)) == (0.0, 0.5, 1.0)
    assert y[0] == 0.0 and y[-1] == 1.0 and np.all(np.diff(y) >= 0)
    assert min_jerk(math.nan) == 0.0


# ---------------------------------------------------------------------- mutual-gaze share
def test_mutual_share_listening_above_speaking(runs: dict[Mode, Run]) -> None:
    listening, speaking = runs[Mode.LISTENING].share, runs[Mode.SPEAKING].share
    # measured: time the eyes look within 5° of the participant's head (seed 1: 0.755, 0.404)
    assert listening == pytest.approx(0.75, abs=0.06)
    assert speaking == pytest.approx(0.41, abs=0.06)
    assert listening > speaking + 0.2


@pytest.mark.parametrize("mode", [Mode.LISTENING, Mode.SPEAKING])
def test_span_lengths_follow_from_fixations_and_share(runs: dict[Mode, Run], mode: Mode) -> None:
    run = runs[mode]
    share = 0.75 if mode is Mode.LISTENING else 0.41
    m, a = FIXATIONS[(mode, Fixation.MUTUAL)].mean_s, FIXATIONS[(mode, Fixation.AWAY)].mean_s
    p = mutual_probability(share, m, a)
    times = [d[0] for d in run.decisions] + [MINUTES_10]
    spans: dict[str, list[float]] = {"participant": [], "away": []}
    for (t, target, _, _), end in zip(run.decisions, times[1:], strict=True):
        spans[target].append(end - t)
    # runs of one kind: geometric counts of fixations (listening 9.2 s / 3.1 s, speaking
    # 3.8 s / 5.4 s)
    assert np.mean(spans["participant"]) == pytest.approx(m / (1 - p), rel=0.3)
    assert np.mean(spans["away"]) == pytest.approx(a / p, rel=0.3)


def test_share_follows_a_live_parameter() -> None:
    g, _, _ = make(speaking=1.0, seed=2)
    want = np.asarray(PARTICIPANT) - EYE
    rate, half = 30.0, 300.0
    shares = []
    for k, share in enumerate((0.8, 0.2)):  # 5 minutes each, speaking
        g.set_parameter("mutual_share_speaking", share, t=k * half)
        hits = []
        for t in np.arange(k * half, (k + 1) * half, 1 / rate):
            g.sample(float(t))
            hits.append(angle_deg(np.asarray(g.look_direction), want) < 5.0)
        shares.append(float(np.mean(hits)))
    assert shares[0] == pytest.approx(0.8, abs=0.1)
    assert shares[1] == pytest.approx(0.2, abs=0.1)


# ---------------------------------------------------------------------- saccades
@pytest.mark.parametrize("mode", [Mode.LISTENING, Mode.SPEAKING])
def test_executed_saccades_follow_the_formulas(runs: dict[Mode, Run], mode: Mode) -> None:
    saccades = list(runs[mode].gaze.saccades)
    cap = MAGNITUDE_CAP_DEG[mode]
    assert len(saccades) > 300
    moving = [s for s in saccades if s.duration_s > 0.0]
    assert len(moving) == len(saccades) - 1  # only the first fixation snaps
    for s in moving:
        assert s.duration_s == pytest.approx(0.025 + 0.0024 * s.amplitude_deg, abs=1e-12)
    for s in saccades:
        k = DIRECTION_BINS_DEG.index(s.direction_deg)
        assert 0.31 < s.magnitude_deg <= cap * CAP_FACTORS[k]
        if s.fixation is Fixation.MUTUAL:
            assert s.offset_deg == pytest.approx(MICRO_SCALE * s.magnitude_deg)
        else:
            assert s.offset_deg == pytest.approx(AWAY_MIN_DEG + s.magnitude_deg)
    counts = np.array([sum(s.direction_deg == b for s in saccades) for b in DIRECTION_BINS_DEG])
    expected = np.array(DIRECTION_PERCENT) / sum(DIRECTION_PERCENT) * len(saccades)
    assert stats.chisquare(counts, expected).pvalue > 0.001
    # the executed moves are saccade-sized: 25 ms (two equal capped draws) .. 111 ms
    durations = np.array([s.duration_s for s in moving])
    assert 0.025 <= durations.min()
    assert durations.max() <= saccade_duration_s(2 * (AWAY_MIN_DEG + cap))  # across, 111 ms


def test_saccade_path_completes_in_d() -> None:
    g, _, _ = make(values={"mutual_share_listening": 0.0})  # gaze away: saccades of 6°+
    rate = 1000.0
    times = np.arange(0.0, 12.0, 1 / rate)  # the first (mutual) fixation lasts 7.9 s
    dirs = []
    for t in times:
        g.sample(float(t))
        dirs.append(g.look_direction)
    path = np.array(dirs)
    checked = 0
    for s in list(g.saccades)[1:]:
        if s.t + 0.2 > times[-1]:
            break
        if s.amplitude_deg < 1.0:  # two equal capped draws in one bin: no move
            continue
        i0 = int(np.searchsorted(times, s.t))  # first sample at or after the start
        final = path[int(np.searchsorted(times, s.t + s.duration_s + 0.02))]
        assert angle_deg(path[i0 - 1], final) == pytest.approx(s.amplitude_deg, abs=0.1)
        # on the way at 80 % of D (min-jerk: 5.8 % to go), arrived when D is over
        at = (s.t + 0.8 * s.duration_s, s.t + s.duration_s + 0.002)
        early, late = (path[int(np.searchsorted(times, x))] for x in at)
        assert angle_deg(early, final) > 0.04 * s.amplitude_deg
        assert angle_deg(late, final) < 0.01
        checked += 1
    assert checked >= 4


# ---------------------------------------------------------------------- decisions
@pytest.mark.parametrize("mode", [Mode.LISTENING, Mode.SPEAKING])
def test_decisions_mark_each_switch(runs: dict[Mode, Run], mode: Mode) -> None:
    decisions = runs[mode].decisions
    assert decisions[0] == (0.0, "participant", 0.0, 0.0)  # where the gaze starts
    targets = [d[1] for d in decisions]
    assert set(targets) == {"participant", "away"}
    assert all(a != b for a, b in itertools.pairwise(targets))  # switches only
    switches = {s.t: s for s in runs[mode].gaze.saccades}
    for t, target, amplitude, direction in decisions[1:]:
        s = switches[t]
        assert str(s.target) == target
        assert amplitude == pytest.approx(s.amplitude_deg, abs=1e-3)
        assert 0.0 <= direction < 360.0
        assert amplitude > (AWAY_MIN_DEG - MICRO_SCALE * 12 - 0.1)  # on/off the face


def test_decision_fields_and_log() -> None:
    log = DecisionLog()
    g, _, _ = make(log=log, name="eyes")
    g.sample(0.0)
    (d,) = log.drain()
    assert (d.t, d.type, d.behaviour) == (0.0, "gaze", "eyes")
    assert set(d.fields) == {"target", "amplitude_deg", "direction_deg"}
    assert log.latest("gaze") is d


# ---------------------------------------------------------------------- following
@pytest.mark.parametrize("rate", [60.0, 90.0, 120.0])
def test_follows_a_sideways_step_within_100_ms(rate: float) -> None:
    # always mutual gaze, no micro-saccades: the gaze is exactly on the participant
    g, p, _ = make((0.0, 1.65, 1.2), values={"mutual_share_listening": 1.0, "saccade_scale": 0})
    for i in range(int(5 * rate)):
        g.sample(i / rate)
    new = np.array([0.3, 1.65, 1.2])  # a 0.3 m step to the side: 14°
    p.feed(5.0, new)
    lag = None
    for i in range(int(5 * rate), int(6 * rate)):
        t = i / rate
        g.sample(t)
        if lag is None and angle_deg(np.asarray(g.look_direction), new - EYE) < 2.0:
            lag = t - 5.0
    # measured: 50 ms at 60 Hz, 56 ms at 90 Hz, 58 ms at 120 Hz (follow_time 0.03 s)
    assert lag is not None and lag <= 0.1
    assert angle_deg(np.asarray(g.look_direction), new - EYE) < 0.05


def test_follows_a_walking_participant() -> None:
    g, p, _ = make((-1.0, 1.65, 1.5), values={"mutual_share_listening": 1.0, "saccade_scale": 0})
    speed = 0.5  # m/s sideways, tracker at 30 Hz, frames at 90 Hz
    worst = 0.0
    for i in range(int(4 * RATE)):
        t = i / RATE
        if i % 3 == 0:
            p.feed(t, (-1.0 + speed * t, 1.65, 1.5))
        g.sample(t)
        if t > 0.5:
            late = np.array([-1.0 + speed * (t - 0.1), 1.65, 1.5]) - EYE
            now = np.array([-1.0 + speed * t, 1.65, 1.5]) - EYE
            worst = max(worst, float(angle_deg(np.asarray(g.look_direction), now)))
            # the gaze is never further behind than where the participant was 100 ms ago
            assert angle_deg(np.asarray(g.look_direction), now) <= angle_deg(
                late / np.linalg.norm(late), now
            )
    assert worst > 0.1  # it does lag a little (tracker hold + follow)


def test_participant_in_the_character_frame() -> None:
    root, heading = np.array([1.0, 0.0, 2.0]), 90.0  # facing +X
    target = root + np.array([1.2, 1.6, 0.3])  # ahead and a little to its right (-Z)
    g, _, _ = make(
        tuple(target),
        values={"mutual_share_listening": 1.0, "saccade_scale": 0},
        root_position=root,
        heading=heading,
    )
    pose = g.sample(0.0)
    for t in np.arange(0.0, 2.0, 1 / RATE):
        pose = g.sample(float(t))
    d = pose_gaze(pose, heading)
    assert angle_deg(d, target - root - EYE) < 0.01
    assert np.allclose(d, g.look_direction)
    assert g.look.angles.gaze_yaw == pytest.approx(-math.degrees(math.atan2(0.3, 1.2)), abs=0.01)


# ---------------------------------------------------------------------- limits
def test_limits_never_exceeded_in_conversation(runs: dict[Mode, Run]) -> None:
    for run in runs.values():
        m = run.max_abs
        assert m["head_yaw"] <= 60.0 and m["head_pitch"] <= 40.0
        assert m["eye_yaw"] <= 30.0 and m["eye_pitch"] <= 20.0
        # measured: the head turns at most about 50 °/s in conversation (head_time 0.25 s)
        assert run.max_head_speed < 100.0


@settings(max_examples=40, deadline=None)
@given(
    st.floats(-5, 5), st.floats(-1, 4), st.floats(-5, 5), st.floats(-180, 180), st.integers(0, 9)
)
def test_limits_hold_anywhere(x: float, y: float, z: float, heading: float, seed: int) -> None:
    g, _, _ = make((x, y, z), seed=seed, heading=heading, values={"saccade_scale": 3.0})
    for i in range(0, 400, 3):
        pose = g.sample(i / RATE)
        a = g.look.angles
        assert abs(a.head_yaw) <= 60.0 + 1e-9 and abs(a.head_pitch) <= 40.0 + 1e-9
        assert abs(a.eye_yaw) <= 30.0 + 1e-9 and abs(a.eye_pitch) <= 20.0 + 1e-9
        assert np.all(np.isfinite(pose.rotations))
        e = forward(pose.rotation("leftEye"))
        assert math.degrees(math.asin(-e[1])) <= 20.0 + 1e-6


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_participant_behind_is_followed_to_the_limit_without_flipping(side: float) -> None:
    rng = np.random.default_rng(0)
    # first on one side, then walking round to straight behind, with 2 cm tracker noise
    g, p, _ = make((side * 1.2, 1.6, 0.0), values={"saccade_scale": 0.0})
    signs = []
    for i in range(int(6 * RATE)):
        t = i / RATE
        if t > 1.0:
            ang = math.radians(90.0 + min(90.0, (t - 1.0) * 45.0))
            noise = rng.normal(0.0, 0.02, 3)
            p.feed(t, (side * 1.2 * math.sin(ang) + noise[0], 1.6, 1.2 * math.cos(ang)))
        g.sample(t)
        if t > 2.0:
            signs.append(math.copysign(1.0, g.look.angles.head_yaw))
    assert set(signs) == {side}
    assert abs(g.look.angles.head_yaw) > 50.0  # as far round as the head goes


# ---------------------------------------------------------------------- idle and bad input
def _targets(log: DecisionLog) -> set[str]:
    return {str(d.fields["target"]) for d in log.drain()}


@pytest.mark.parametrize(
    "kw",
    [
        {"position": None},  # never fed: the Input reads its scalar default
        {"present": 0.0},  # tracker stale
        {"present": math.nan},
    ],
)
def test_idle_gaze_looks_around_ahead(kw: dict[str, object]) -> None:
    options = dict(kw)
    position = options.pop("position", PARTICIPANT)
    g, _, log = make(position, **options)  # type: ignore[arg-type]
    worst = 0.0
    for i in range(int(60 * RATE)):
        pose = g.sample(i / RATE)
        worst = max(worst, float(angle_deg(np.asarray(g.look_direction), [0, 0, 1])))
    assert np.all(np.isfinite(pose.rotations))
    assert _targets(log) == {"ahead", "away"}
    assert not g.state.present
    assert worst <= AWAY_MIN_DEG + 10.0  # around straight ahead (at most 6° + the 10° cap)
    assert len(g.saccades) > 20  # it keeps making saccades


def test_participant_lost_and_found() -> None:
    present = Input("present", 1.0)
    g, _, log = make(present=present)
    for i in range(int(30 * RATE)):
        t = i / RATE
        if i == 10 * RATE:
            present.feed(t, 0.0)
        if i == 20 * RATE:
            present.feed(t, 1.0)
        g.sample(t)
    decisions = [(d.t, d.fields["target"]) for d in log.drain()]
    assert (10.0, "ahead") in decisions and (20.0, "participant") in decisions
    during = [target for t, target in decisions if 10.0 <= t < 20.0]
    assert set(during) <= {"ahead", "away"} and "participant" not in during
    assert g.state.target is not GazeTarget.AHEAD


@pytest.mark.parametrize(
    ("name", "bad"),
    [
        ("position", [math.nan, 1.6, 1.0]),  # dropout: keep the last valid position
        ("position", [1.0, 2.0]),
        ("position", 0.0),
        ("position", [0.0, 1.6, 0.0]),  # at the eyes
        ("root", [math.nan, 0.0, 0.0]),
        ("heading", math.nan),
        ("speaking", math.nan),
        ("present", math.inf),
    ],
)
def test_bad_inputs_keep_a_finite_gaze(name: str, bad: object) -> None:
    inputs = {k: Input(k) for k in ("root", "heading", "speaking", "present")}
    inputs["present"].feed(0.0, 1.0)
    g, p, _ = make(
        values={"mutual_share_listening": 1.0, "saccade_scale": 0},
        root_position=inputs["root"],
        heading=inputs["heading"],
        speaking=inputs["speaking"],
        present=inputs["present"],
    )
    for i in range(int(2 * RATE)):
        g.sample(i / RATE)
    (p if name == "position" else inputs[name]).feed(2.0, bad)  # type: ignore[arg-type]
    for i in range(int(2 * RATE), int(4 * RATE)):
        pose = g.sample(i / RATE)
        assert np.all(np.isfinite(pose.rotations))
        assert np.allclose(np.linalg.norm(pose.rotations, axis=1), 1.0)
    if name in ("position", "root", "heading", "speaking"):  # still on the participant
        assert angle_deg(np.asarray(g.look_direction), np.asarray(PARTICIPANT) - EYE) < 0.01


def test_no_target_at_all() -> None:
    g = Gaze()
    for i in range(100):
        assert np.all(np.isfinite(g.sample(i / RATE).rotations))
    assert g.state.target in (GazeTarget.AHEAD, GazeTarget.AWAY)


def test_time_backwards_and_long_jumps_restart_the_chain() -> None:
    g, _, log = make()
    for i in range(int(5 * RATE)):
        g.sample(i / RATE)
    log.drain()
    g.sample(2.0)  # backwards: restart and snap
    g.sample(100.0)  # a long jump: restart and snap
    restarts = log.drain()
    assert [(d.t, d.fields["amplitude_deg"]) for d in restarts] == [(2.0, 0.0), (100.0, 0.0)]
    g.restart()
    assert len(g.saccades) == 0


# ---------------------------------------------------------------------- determinism
def test_same_seed_same_gaze_other_seed_other_gaze() -> None:
    def trace(seed: int) -> tuple[list[tuple[float, object]], np.ndarray]:
        g, _, log = make(seed=seed)
        rots = [g.sample(i / RATE).rotations.copy() for i in range(int(60 * RATE))]
        return [(d.t, d.fields["target"]) for d in log.drain()], np.array(rots)

    a, b, c = trace(4), trace(4), trace(5)
    assert a[0] == b[0] and np.array_equal(a[1], b[1])
    assert a[0] != c[0]


def test_frame_rate_does_not_change_the_decisions() -> None:
    # saccades start at their drawn times, not at the next frame: 60 and 90 Hz agree
    def decisions(rate: float) -> list[tuple[float, object]]:
        g, _, log = make(seed=6)
        for i in range(int(60 * rate)):
            g.sample(i / rate)
        return [(round(d.t, 9), d.fields["target"]) for d in log.drain()]

    assert decisions(60.0) == decisions(90.0)


# ---------------------------------------------------------------------- live parameters
def test_head_share_changes_live() -> None:
    side = (1.2 * math.sin(math.radians(20.0)), 1.6, 1.2 * math.cos(math.radians(20.0)))
    g, _, _ = make(side, values={"mutual_share_listening": 1.0, "saccade_scale": 0})
    heads = []
    for k, share in enumerate((0.4, 0.0, 1.0)):
        g.set_parameter("head_share", share)
        for t in np.arange(k * 3.0, (k + 1) * 3.0, 1 / RATE):
            g.sample(float(t))
        heads.append((g.look.angles.head_yaw, g.look.angles.eye_yaw))
    assert heads[0] == pytest.approx((8.0, 12.0), abs=0.01)
    assert heads[1] == pytest.approx((0.0, 20.0), abs=0.01)
    assert heads[2] == pytest.approx((20.0, 0.0), abs=0.01)
    assert g.parameters["head_share"] == 1.0


def test_enabled_off_fades_to_identity_and_stops_deciding() -> None:
    g, _, log = make()
    for i in range(int(5 * RATE)):
        g.sample(i / RATE)
    g.set_parameter("enabled", 0, t=5.0)
    log.drain()
    mask = None
    for i in range(int(5 * RATE), int(40 * RATE)):
        pose = g.sample(i / RATE)
        mask = pose.joint_mask
    assert mask is not None
    assert np.array_equal(pose.rotations[mask], np.tile([0.0, 0.0, 0.0, 1.0], (mask.sum(), 1)))
    assert log.drain() == []
    g.set_parameter("enabled", 1, t=40.0)
    pose = g.sample(40.0)
    (d,) = log.drain()
    assert d.t == 40.0
    for i in range(int(40 * RATE), int(41 * RATE)):
        pose = g.sample(i / RATE)
    assert angle_deg(pose_gaze(pose), np.asarray(PARTICIPANT) - EYE) < 5.0


def test_speaking_cuts_a_long_listening_fixation() -> None:
    speaking = Input("speaking", 0.0)
    g, _, _ = make(speaking=speaking, values={"mutual_share_listening": 1.0})
    for i in range(int(2 * RATE)):
        g.sample(i / RATE)
    assert len(g.saccades) == 1  # one 7.9 s listening fixation
    speaking.feed(2.0, 1.0)
    for i in range(int(2 * RATE), int(8 * RATE)):
        g.sample(i / RATE)
    longest_speaking = 3.13 + 3 * 0.325
    assert g.saccades[1].t <= 2.0 + longest_speaking + 1e-9
    assert g.saccades[1].mode is Mode.SPEAKING


@pytest.mark.parametrize(
    ("name", "value"),
    [("mutual_share_listening", 1.5), ("head_share", -0.1), ("saccade_scale", 9), ("x", 1)],
)
def test_bad_parameters_are_refused(name: str, value: float) -> None:
    g = Gaze()
    with pytest.raises(ParameterError, match=name):
        g.set_parameter(name, value)
    with pytest.raises(ParameterError, match=name):
        Gaze(values={name: value})


def test_follow_time_is_checked() -> None:
    with pytest.raises(ValueError, match="follow_time"):
        Gaze(follow_time=-1.0)
    with pytest.raises(ValueError, match="target"):
        Gaze((1.0, 2.0))


# ---------------------------------------------------------------------- XML
def _doc(body: str) -> str:
    return f'<Behaviour version="1">{body}</Behaviour>'


def test_xml_defaults_read_the_shared_inputs() -> None:
    log = DecisionLog()
    b = parse_behaviour(_doc('<Gaze name="main"/>'), tags=xml_tags(log))
    assert b.inputs == frozenset(
        {
            "participant.position",
            "participant.present",
            "character.speaking",
            "character.root",
            "character.heading_deg",
        }
    )
    m = b.main
    assert m.sample(0.0).joints == frozenset({"neck", "head", "leftEye", "rightEye"})
    b.feed("participant.position", 0.5, list(PARTICIPANT))
    b.feed("participant.present", 0.5, 1.0)  # the runtime feeds it (0 until then)
    for i in range(int(3 * RATE)):
        pose = m.sample(i / RATE)
    assert angle_deg(pose_gaze(pose), np.asarray(PARTICIPANT) - EYE) < 5.0
    decisions = log.drain()
    assert [(d.t, d.fields["target"], d.behaviour) for d in decisions[:2]] == [
        (0.0, "ahead", "main"),
        (0.5, "participant", "main"),
    ]
    (gaze,) = [n for n in m.walk() if isinstance(n, Gaze)]
    assert gaze.parameters == {
        "enabled": 1.0,
        "mutual_share_listening": 0.75,
        "mutual_share_speaking": 0.41,
        "head_share": 0.4,
        "saccade_scale": 1.0,
    }


def test_xml_attributes_and_example() -> None:
    (spec,) = xml_tags(DecisionLog())
    b = parse_behaviour(_doc(spec.example.replace('name="gaze"', 'name="main"')), tags=(spec,))
    (gaze,) = [n for n in b.main.walk() if isinstance(n, Gaze)]
    assert gaze.parameter("mutual_share_listening") == 0.8
    assert gaze.look.head_share == 0.3
    b = parse_behaviour(
        _doc(
            '<Gaze name="main" target="0 1.6 2" speaking="1" present="$here" heading="10" '
            'eye_position="0 1.5 0.1" head_joints="upperChest neck head" mode="expression" '
            'follow_time="0" head_time="0.3" enabled="0"/>'
        ),
        tags=(spec,),
    )
    assert b.inputs == frozenset({"here", "character.root"})
    (gaze,) = [n for n in b.main.walk() if isinstance(n, Gaze)]
    assert (gaze.look.eye_position, gaze.look.head_joints, gaze.look.mode) == (
        (0.0, 1.5, 0.1),
        ("upperChest", "neck", "head"),
        "expression",
    )
    assert not gaze.enabled and gaze.follow_time == 0.0
    pose = b.main.sample(0.0)
    assert "lookLeft" in pose.morphs and "upperChest" in pose.joints


@pytest.mark.parametrize(
    ("body", "attribute"),
    [
        ('<Gaze name="main" mutual_share_listening="1.5"/>', "mutual_share_listening"),
        ('<Gaze name="main" mutual_share_speaking="-0.1"/>', "mutual_share_speaking"),
        ('<Gaze name="main" head_share="2"/>', "head_share"),
        ('<Gaze name="main" saccade_scale="4"/>', "saccade_scale"),
        ('<Gaze name="main" enabled="2"/>', "enabled"),
        ('<Gaze name="main" enabled="uniform(0, 1)"/>', "enabled"),
        ('<Gaze name="main" target="1 2"/>', "target"),
        ('<Gaze name="main" speaking="yes"/>', "speaking"),
        ('<Gaze name="main" eye_yaw_limit="0"/>', "eye_yaw_limit"),
        ('<Gaze name="main" head_time="-1"/>', "head_time"),
        ('<Gaze name="main" follow_time="-0.1"/>', "follow_time"),
        ('<Gaze name="main" head_joints="spine"/>', "head_joints"),
        ('<Gaze name="main" head_joints="neck neck"/>', "head_joints"),
        ('<Gaze name="main" mode="laser"/>', "mode"),
        ('<Gaze name="main" eye_height="1" eye_position="0 1 0"/>', "eye_position"),
        ('<Gaze name="main" gaze_share="1"/>', "gaze_share"),
    ],
)
def test_xml_bad_attributes_are_named(body: str, attribute: str) -> None:
    with pytest.raises(BehaviourError) as info:
        parse_behaviour(_doc(body), tags=xml_tags(DecisionLog()))
    assert info.value.attribute == attribute
    assert "<Gaze>" in str(info.value)

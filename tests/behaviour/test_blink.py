"""Automatic blinking: conversational rate, skewed intervals, double blinks, gaze-shift blinks."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.paths import REPO_ROOT
from woz_app.behaviour.automatic import Decision, DecisionLog, ParameterError
from woz_app.behaviour.blink import DOUBLE_GAP_S, Blink, xml_tags
from woz_app.motion import BehaviourError, Keyframes, Loop, MotionError, parse_behaviour

FPS = 90.0
ADA_CLIPS = REPO_ROOT / "characters" / "ada" / "clips"

# Doughty (2001): 95 % range of blink rates in conversation; Bentivoglio (1997): mean 26 /min
CONVERSATION_RANGE = (10.5, 32.5)


def _blink(seed: int = 1, log: DecisionLog | None = None, **options: object) -> Blink:
    values = options.pop("values", None)
    b = Blink(values, decisions=log if log is not None else DecisionLog(100_000), **options)  # type: ignore[arg-type]
    b.seed(seed)
    return b


def _run(b: Blink, seconds: float, start: float = 0.0) -> np.ndarray:
    """Sample at 90 Hz from ``start`` for ``seconds``; return the lid weight of each frame."""
    n = round(seconds * FPS)
    out = np.empty(n)
    morph = b.morphs[0]
    for k in range(n):
        out[k] = b.sample(start + k / FPS).weight(morph)
    return out


def _closures(decisions: list[Decision]) -> int:
    return sum(2 if d.fields["double"] else 1 for d in decisions)


# ---------------------------------------------------------------------- rate and intervals
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_default_rate_is_conversational_and_near_26(seed: int) -> None:
    b = _blink(seed)
    _run(b, 600.0)
    blinks = b.decisions.drain()
    rate = _closures(blinks) / 10.0
    assert CONVERSATION_RANGE[0] <= rate <= CONVERSATION_RANGE[1]
    assert rate == pytest.approx(26.0, rel=0.15)
    assert {d.fields["cause"] for d in blinks} == {"random"}
    assert all(d.type == "blink" and d.behaviour == "blink" for d in blinks)


@pytest.mark.parametrize("rate", [10.0, 20.0, 40.0])
def test_rate_follows_the_parameter(rate: float) -> None:
    b = _blink(5, values={"rate_per_min": rate})
    _run(b, 600.0)
    assert _closures(b.decisions.drain()) / 10.0 == pytest.approx(rate, rel=0.2)


def test_intervals_keep_the_minimum_gap_and_are_skewed() -> None:
    b = _blink(7, values={"rate_per_min": 40.0, "double_probability": 0.3})
    _run(b, 600.0)
    blinks = b.decisions.drain()
    starts = np.array([d.t for d in blinks])
    ends = starts + np.array(
        [2 * b.closure_s + DOUBLE_GAP_S if d.fields["double"] else b.closure_s for d in blinks]
    )
    gaps = starts[1:] - ends[:-1]
    assert gaps.min() >= b.min_interval_s - 1e-9
    intervals = np.diff(starts)
    # right-skewed (mean above median), not uniform, not periodic
    assert np.mean(intervals) > np.median(intervals)
    assert 0.3 < np.std(intervals) / np.mean(intervals) < 0.9


def test_lids_stay_open_between_blinks() -> None:
    """In the sampled weights, each stretch of open lids lasts at least min_interval_s."""
    b = _blink(3, values={"rate_per_min": 60.0, "double_probability": 0.0})
    shut = _run(b, 120.0) > 0.0
    lengths = []
    open_since = None
    for k in range(1, len(shut)):
        if shut[k - 1] and not shut[k]:
            open_since = k
        elif not shut[k - 1] and shut[k] and open_since is not None:
            lengths.append((k - open_since + 1) / FPS)  # at least the true open time
    assert len(lengths) > 80
    assert min(lengths) >= b.min_interval_s


def test_interval_shape_sets_the_regularity() -> None:
    cvs = []
    for shape in (1.0, 8.0):
        b = _blink(11, interval_shape=shape, values={"rate_per_min": 20.0})
        _run(b, 600.0)
        iv = np.diff([d.t for d in b.decisions.drain()])
        cvs.append(np.std(iv) / np.mean(iv))
    assert cvs[0] > cvs[1] + 0.2


@pytest.mark.parametrize("p", [0.0, 0.1, 0.4])
def test_double_blink_share_matches(p: float) -> None:
    b = _blink(4, values={"double_probability": p})
    _run(b, 600.0)
    blinks = b.decisions.drain()
    share = sum(bool(d.fields["double"]) for d in blinks) / len(blinks)
    sd = math.sqrt(max(p * (1 - p), 0.01) / len(blinks))
    assert abs(share - p) <= 3.5 * sd
    # closures per minute stay at the rate whatever the share of doubles
    assert _closures(blinks) / 10.0 == pytest.approx(26.0, rel=0.15)


# ---------------------------------------------------------------------- the closure
def test_one_closure_has_the_documented_shape() -> None:
    b = _blink(2, values={"rate_per_min": 1.0, "double_probability": 0.0})
    w = _run(b, 200.0)
    start = b.decisions.drain()[0].t
    k0 = math.ceil(start * FPS)
    closure = w[k0 : k0 + round(0.4 * FPS)]
    assert closure.max() == pytest.approx(1.0)
    shut = np.flatnonzero(closure > 0.0)
    assert (shut[-1] - shut[0] + 1) / FPS == pytest.approx(b.closure_s, abs=2 / FPS)
    assert b.closure_s == pytest.approx(0.06 + 0.05 + 0.12)
    assert np.max(np.abs(np.diff(w))) < 0.35  # smoothsteps: no frame jumps to shut
    assert 0.0 <= w.min() and w.max() <= 1.0


def test_a_double_blink_closes_twice() -> None:
    b = _blink(2, values={"rate_per_min": 1.0, "double_probability": 1.0})
    w = _run(b, 200.0)
    first = b.decisions.drain()[0]
    assert first.fields["double"] is True
    k0 = math.ceil(first.t * FPS)
    window = w[k0 : k0 + round(0.6 * FPS)] > 0.0
    rises = np.count_nonzero(np.diff(window.astype(int)) == 1) + int(window[0])
    assert rises == 2


def test_separate_lids_both_close_and_nothing_else_is_driven() -> None:
    b = _blink(2, morphs=("blinkLeft", "blinkRight"), values={"rate_per_min": 60.0})
    poses = [b.sample(k / FPS) for k in range(round(10 * FPS))]
    left = np.array([p.weight("blinkLeft") for p in poses])
    right = np.array([p.weight("blinkRight") for p in poses])
    assert left.max() > 0.9
    np.testing.assert_array_equal(left, right)
    assert all(p.morphs == {"blinkLeft", "blinkRight"} and not p.joints for p in poses)


def test_ada_blink_clip_is_played_for_each_closure() -> None:
    clip = Keyframes.from_file(ADA_CLIPS / "blink.clip.json")
    b = _blink(2, clip=clip, values={"rate_per_min": 30.0, "double_probability": 0.0})
    assert b.closure_s == pytest.approx(clip.duration)
    poses = [b.sample(k / FPS) for k in range(round(30 * FPS))]
    start = b.decisions.drain()[0].t
    for k in range(math.ceil(start * FPS), math.ceil(start * FPS) + 20):
        expected = clip.sample(k / FPS - start).weight("blink")
        assert poses[k].weight("blink") == pytest.approx(expected)
    assert max(p.weight("blink") for p in poses) > 0.9
    assert all(p.morphs == {"blink"} and not p.joints for p in poses)  # the clip's hands stay out


# ---------------------------------------------------------------------- gaze shifts
def _gaze(log: DecisionLog, t: float, amplitude: object) -> None:
    log.record(Decision(t, "gaze", "gaze", {"target": "away", "amplitude_deg": amplitude}))  # type: ignore[dict-item]


@pytest.mark.parametrize(
    ("amplitude", "blinks"),
    [
        (40.0, True),
        (-30.0, True),
        (25.0, True),
        (24.0, False),
        (5.0, False),
        (math.nan, False),
        ("big", False),
        (None, False),
    ],
)
def test_a_large_gaze_shift_brings_a_blink_within_one_frame(
    amplitude: object, blinks: bool
) -> None:
    log = DecisionLog()
    b = _blink(3, log, values={"rate_per_min": 1.0})
    for k in range(round(2 * FPS)):
        b.sample(k / FPS)
    assert log.drain() == []  # no random blink yet
    t_gaze = 2.0 + 0.3 / FPS  # between two frames
    _gaze(log, t_gaze, amplitude)
    log.drain()
    pose = b.sample(2.0 + 1 / FPS)
    out = log.drain()
    if blinks:
        assert [d.fields["cause"] for d in out] == ["gaze_shift"]
        assert out[0].t == pytest.approx(t_gaze)
        assert pose.weight("blink") > 0.0
    else:
        assert out == []
        assert pose.weight("blink") == 0.0


def test_gaze_shift_blinks_respect_the_refractory_time() -> None:
    log = DecisionLog()
    b = _blink(3, log, values={"rate_per_min": 1.0})
    times = []
    for k in range(round(10 * FPS)):
        t = k / FPS
        if k in (90, 100, 200):  # 1.0 s, 1.11 s (during the blink), 2.2 s (long after)
            _gaze(log, t, 45.0)
        b.sample(t)
        times += [d.t for d in log.drain() if d.type == "blink"]
    assert times == pytest.approx([1.0, 200 / FPS])


def test_gaze_decisions_from_before_a_restart_or_while_off_bring_no_blink() -> None:
    log = DecisionLog()
    _gaze(log, 0.0, 90.0)
    b = _blink(3, log, values={"rate_per_min": 1.0})
    b.sample(0.0)
    b.sample(0.5)
    b.set_parameter("enabled", 0.0)
    _gaze(log, 0.6, 90.0)
    b.sample(0.7)
    b.set_parameter("enabled", 1.0)
    b.sample(0.8)
    assert [d for d in log.drain() if d.type == "blink"] == []


def test_a_stale_gaze_decision_is_ignored() -> None:
    log = DecisionLog()
    b = _blink(3, log, values={"rate_per_min": 1.0})
    b.sample(0.0)
    _gaze(log, 0.1, 60.0)
    b.sample(2.0)  # a long frame: the shift is 1.9 s old
    assert [d for d in log.drain() if d.type == "blink"] == []


# ---------------------------------------------------------------------- live control
def test_rate_changes_live() -> None:
    b = _blink(8, values={"rate_per_min": 10.0})
    _run(b, 300.0)
    before = _closures(b.decisions.drain()) / 5.0
    b.set_parameter("rate_per_min", 50.0)
    _run(b, 300.0, start=300.0)
    after = _closures(b.decisions.drain()) / 5.0
    assert before == pytest.approx(10.0, rel=0.25)
    assert after == pytest.approx(50.0, rel=0.2)


def test_a_rate_change_applies_to_the_pending_interval() -> None:
    b = _blink(8, values={"rate_per_min": 1.0})
    _run(b, 1.0)
    b.set_parameter("rate_per_min", 60.0)
    _run(b, 5.0, start=1.0)
    assert len(b.decisions.drain()) >= 2  # not one 60-second wait first


def test_switching_off_fades_within_the_fade_time_and_stops_blinking() -> None:
    b = _blink(9, values={"rate_per_min": 60.0, "double_probability": 1.0})
    t_off = None
    after: list[tuple[float, float]] = []
    for k in range(round(60 * FPS)):
        t = k / FPS
        w = b.sample(t).weight("blink")
        if t_off is None and t > 20.0 and w > 0.5:  # switch off with the lids shut
            t_off = t
            b.set_parameter("enabled", 0.0, t)
        elif t_off is not None:
            after.append((t, w))
    assert t_off is not None
    fading = [w for t, w in after if t < t_off + b.enable_fade_s]
    assert max(fading) > 0.0  # a fade, not a cut
    assert all(w == 0.0 for t, w in after if t >= t_off + b.enable_fade_s)
    assert all(d.t <= t_off for d in b.decisions.drain())
    b.set_parameter("enabled", 1.0)
    _run(b, 10.0, start=60.0)
    assert len(b.decisions.drain()) > 3  # back on


@pytest.mark.parametrize(
    ("name", "value"),
    [
        ("rate_per_min", 0.5),
        ("rate_per_min", 61.0),
        ("double_probability", 1.5),
        ("gaze_shift_deg", -1.0),
        ("unknown", 1.0),
        ("rate_per_min", math.nan),
    ],
)
def test_bad_parameters_are_refused(name: str, value: float) -> None:
    b = Blink()
    with pytest.raises(ParameterError, match=name):
        b.set_parameter(name, value)
    with pytest.raises(ParameterError, match=name):
        Blink({name: value})


# ---------------------------------------------------------------------- determinism, live state
def _decisions(seed: int) -> list[tuple[float, object, object]]:
    b = _blink(seed)
    _run(b, 120.0)
    return [(d.t, d.fields["double"], d.fields["cause"]) for d in b.decisions.drain()]


def test_same_seed_same_blinks_other_seed_other_blinks() -> None:
    assert _decisions(21) == _decisions(21)
    assert _decisions(21) != _decisions(22)


def test_an_earlier_time_is_clamped_and_restart_starts_afresh() -> None:
    b = _blink(2, values={"rate_per_min": 60.0, "double_probability": 0.0})
    _run(b, 20.0)
    start = b.decisions.drain()[-1].t
    t = start + 0.08
    at = b.sample(t).weight("blink")
    assert at > 0.0
    assert b.sample(t - 5.0).weight("blink") == at  # clamped: the same pose again
    assert b.decisions.drain() == []
    b.restart()
    assert b.sample(0.0).weight("blink") == 0.0
    _run(b, 20.0)
    assert len(b.decisions.drain()) > 5  # time 0..20 again, not clamped to the old time


def test_a_long_jump_does_not_replay_skipped_blinks() -> None:
    b = _blink(2)
    b.sample(0.0)
    b.sample(3600.0)
    assert len(b.decisions.drain()) <= 1


@pytest.mark.parametrize(
    ("options", "needle"),
    [
        ({"morphs": ()}, "morphs"),
        ({"morphs": ("blink", "blink")}, "morphs"),
        ({"close_s": 0.0}, "close_s"),
        ({"open_s": -1.0}, "open_s"),
        ({"hold_s": math.inf}, "hold_s"),
        ({"min_interval_s": 1.0}, "min_interval_s"),
        ({"interval_shape": 0.0}, "interval_shape"),
    ],
)
def test_bad_constructor_keywords(options: dict[str, object], needle: str) -> None:
    with pytest.raises(MotionError, match=needle):
        Blink(**options)  # type: ignore[arg-type]


def test_an_unbounded_or_empty_clip_is_refused() -> None:
    clip = Keyframes.from_file(ADA_CLIPS / "blink.clip.json")
    with pytest.raises(MotionError, match="not forever"):
        Blink(clip=Loop(clip))
    still = Keyframes.from_keys(weights={"blink": [(0.0, 1.0)]})  # duration 0
    with pytest.raises(MotionError, match=r"0\.02 s or more"):
        Blink(clip=still)


# ---------------------------------------------------------------------- XML
def _parse(body: str, log: DecisionLog, seed: int | None = None):  # type: ignore[no-untyped-def]
    return parse_behaviour(
        f'<Behaviour version="1">{body}</Behaviour>',
        base_dir=ADA_CLIPS.parent,
        seed=seed,
        tags=xml_tags(log),
    )


def test_the_tag_builds_a_live_blink() -> None:
    log = DecisionLog(10_000)
    beh = _parse('<Blink name="main" rate_per_min="30" double_probability="0.2"/>', log)
    main = beh.main
    assert isinstance(main, Blink)
    assert main.parameters == {
        "enabled": 1.0,
        "rate_per_min": 30.0,
        "double_probability": 0.2,
        "gaze_shift_deg": 25.0,
    }
    assert beh.inputs == frozenset()
    for k in range(round(60 * FPS)):
        main.sample(k / FPS)
    assert 15 <= _closures(log.drain()) <= 45


def test_the_tag_takes_a_clip_child_and_separate_lids() -> None:
    log = DecisionLog()
    beh = _parse(
        '<Add name="main"><Keyframes src="clips/idle.clip.json"/>'
        '<Blink name="lids" morphs="blinkLeft blinkRight" enabled="false">'
        '<Keyframes src="clips/blink.clip.json"/></Blink></Add>',
        log,
    )
    lids = beh["lids"]
    assert isinstance(lids, Blink)
    assert lids.morphs == ("blinkLeft", "blinkRight")
    assert lids.clip is not None and not lids.enabled
    beh.main.sample(0.5)


def test_xml_seed_reproduces_the_blinks() -> None:
    def run(seed: int) -> list[float]:
        log = DecisionLog(10_000)
        main = _parse('<Blink name="main"/>', log, seed=seed).main
        for k in range(round(60 * FPS)):
            main.sample(k / FPS)
        return [d.t for d in log.drain()]

    assert run(3) == run(3)
    assert run(3) != run(4)


def test_the_example_loads() -> None:
    (spec,) = xml_tags(DecisionLog())
    beh = _parse(spec.example + '<Zero name="main"/>', DecisionLog())
    beh["blink"].sample(0.5)


@pytest.mark.parametrize(
    ("attrs", "attribute"),
    [
        ('rate_per_min="100"', "rate_per_min"),
        ('rate_per_min="fast"', "rate_per_min"),
        ('double_probability="-0.1"', "double_probability"),
        ('gaze_shift_deg="200"', "gaze_shift_deg"),
        ('enabled="maybe"', "enabled"),
        ('close_s="0"', "close_s"),
        ('min_interval_s="2"', "min_interval_s"),
        ('morphs="blink 3d"', "morphs"),
        ('blinks="2"', "blinks"),
        ('rate_per_min="uniform(10, 20)"', "rate_per_min"),
        ('interval_shape="1e-300"', "interval_shape"),
        ('open_s="5"', "open_s"),
        ('hold_s="1e9"', "hold_s"),
    ],
)
def test_a_bad_attribute_is_named(attrs: str, attribute: str) -> None:
    with pytest.raises(BehaviourError) as info:
        _parse(f'<Blink name="main" {attrs}/>', DecisionLog())
    assert info.value.attribute == attribute
    assert f"attribute '{attribute}'" in str(info.value)


def test_shape_attributes_with_a_clip_are_refused() -> None:
    with pytest.raises(BehaviourError) as info:
        _parse(
            '<Blink name="main" close_s="0.1"><Keyframes src="clips/blink.clip.json"/></Blink>',
            DecisionLog(),
        )
    assert info.value.attribute == "close_s"

"""Posture: mimicry delay, refractory period, spontaneous rate, cross-fades, root offset, XML."""

from __future__ import annotations

import functools
import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pytest

from tests.paths import REPO_ROOT
from woz_app.behaviour.automatic import (
    CHARACTER_HEADING,
    PARTICIPANT_POSTURE_SHIFT,
    Decision,
    DecisionLog,
)
from woz_app.behaviour.posture import NEUTRAL, Posture, xml_tags
from woz_app.motion import (
    Add,
    BehaviourError,
    ClipData,
    Input,
    Keyframes,
    Motion,
    MotionError,
    Pose,
    load_clip_json,
    parse_behaviour,
    quat,
)

ADA = REPO_ROOT / "characters" / "ada"
NAMES = ("posture_weight_left", "posture_weight_right", "posture_hands_clasped")
FPS = 30.0


@functools.cache
def _clip(name: str) -> ClipData:
    return load_clip_json(ADA / "clips" / f"{name}.clip.json")


@dataclass
class Rig:
    posture: Posture
    count: Input
    heading: Input
    log: DecisionLog
    shifts: int = 0  # the participant's shift count fed so far


def _rig(seed: int = 1, **options: object) -> Rig:
    log = DecisionLog(100_000)
    count = Input(PARTICIPANT_POSTURE_SHIFT, 0.0)
    heading = Input(CHARACTER_HEADING, 0.0)
    clips = [Keyframes(_clip(n)) for n in NAMES]
    posture = Posture(clips, count, heading, decisions=log, **options)  # type: ignore[arg-type]
    posture.seed(seed)
    return Rig(posture, count, heading, log)


def _run(
    rig: Rig,
    seconds: float,
    shifts: Sequence[float] = (),
    *,
    fps: float = FPS,
    start: float = 0.0,
    keep: bool = False,
    motion: Motion | None = None,
) -> tuple[list[Decision], list[Pose]]:
    """Sample at ``fps``; the participant's shift count goes up at each time in ``shifts``."""
    m = motion if motion is not None else rig.posture
    times = sorted(shifts)
    done = 0
    poses: list[Pose] = []
    for k in range(round(seconds * fps)):
        t = start + k / fps
        while done < len(times) and times[done] <= t + 1e-9:
            done += 1
            rig.shifts += 1
            rig.count.feed(t, float(rig.shifts))
        pose = m.sample(t)
        if keep:
            poses.append(pose)
    return rig.log.drain(), poses


def _quiet(**options: object) -> dict[str, object]:
    values = dict(options.pop("values", {}))  # type: ignore[call-overload]
    values.setdefault("spontaneous_per_min", 0.0)
    return {"values": values, **options}


# ---------------------------------------------------------------------- mimicry
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_shifts_follow_participant_shifts_within_the_delay_window(seed: int) -> None:
    participant = [5.0 + 15.0 * k for k in range(40)]  # far apart: every one answered
    rig = _rig(seed, **_quiet())
    decisions, _ = _run(rig, 610.0, participant)
    assert len(decisions) == len(participant)
    delays = np.array([d.t for d in decisions]) - np.array(participant)
    assert delays.min() >= 1.0 - 1e-9 and delays.max() <= 4.0 + 1e-9
    # uniform on [1, 4]: mean 2.5, spread over the window
    assert delays.mean() == pytest.approx(2.5, abs=0.45)
    assert delays.min() < 1.6 and delays.max() > 3.4
    assert {d.fields["cause"] for d in decisions} == {"participant"}
    assert all(d.type == "posture_shift" and d.behaviour == "posture" for d in decisions)


@pytest.mark.parametrize(("lo", "hi"), [(1.0, 4.0), (4.0, 4.0), (0.5, 2.0), (3.0, 1.0)])
def test_delay_window_follows_the_parameters(lo: float, hi: float) -> None:
    participant = [3.0 + 12.0 * k for k in range(20)]
    rig = _rig(4, **_quiet(values={"delay_min_s": lo, "delay_max_s": hi}))
    decisions, _ = _run(rig, 250.0, participant)
    delays = np.array([d.t for d in decisions]) - np.array(participant)[: len(decisions)]
    assert len(decisions) == len(participant)
    assert delays.min() >= min(lo, hi) - 1e-9 and delays.max() <= max(lo, hi) + 1e-9


@pytest.mark.parametrize("refractory", [0.0, 5.0, 8.0, 12.0])
def test_refractory_period_is_respected(refractory: float) -> None:
    rng = np.random.default_rng(9)
    participant = np.cumsum(rng.uniform(0.5, 6.0, size=200)).tolist()  # restless participant
    rig = _rig(5, values={"refractory_s": refractory, "spontaneous_per_min": 1.0})
    decisions, _ = _run(rig, participant[-1] + 10.0, participant)
    times = np.array([d.t for d in decisions])
    assert len(times) > 10
    assert np.diff(times).min() >= refractory - 1e-9
    shifts = np.array(participant)
    for d in decisions:
        if d.fields["cause"] == "participant":  # still within 1-4 s of a participant shift
            since = d.t - shifts[shifts <= d.t + 1e-9]
            assert np.any((since >= 1.0 - 1e-9) & (since <= 4.0 + 1e-9))
    assert rig.posture.ignored > 0


def test_one_response_per_burst() -> None:
    rig = _rig(2, **_quiet())
    decisions, _ = _run(rig, 20.0, [2.0, 2.3, 2.9])
    assert len(decisions) == 1
    assert 3.0 <= decisions[0].t <= 6.0
    assert rig.posture.ignored == 2


def test_count_baseline_nan_and_reset() -> None:
    rig = _rig(3, **_quiet())
    rig.count.feed(0.0, 5.0)  # already 5 at the start: no shift
    _run(rig, 10.0)
    rig.count.feed(10.0, 2.0)  # detector restarted: no shift
    rig.count.feed(12.0, math.nan)  # a dropout: no shift
    decisions, _ = _run(rig, 10.0, start=10.0)
    assert decisions == []
    rig.count.feed(20.0, 3.0)  # up by one from the new baseline
    decisions, _ = _run(rig, 10.0, start=20.0)
    assert len(decisions) == 1 and decisions[0].fields["cause"] == "participant"


@pytest.mark.parametrize("seed", [6, 7, 8])
def test_waits_for_a_proxemic_step_to_finish(seed: int) -> None:
    rig = _rig(seed, **_quiet())
    _run(rig, 2.0, [1.0], fps=100.0)
    due = rig.posture.pending_response
    assert due is not None and 2.0 <= due <= 5.0
    end = due + (5.0 - due) / 2.0  # a step over the due time, ending within the window
    rig.log.record(
        Decision(due - 0.2, "proxemic_step", "proxemics", {"duration_s": end - due + 0.2})
    )
    decisions, _ = _run(rig, 6.0, start=2.0, fps=100.0)
    (shift,) = [d for d in decisions if d.type == "posture_shift"]
    assert shift.t == pytest.approx(end)


def test_a_spontaneous_shift_waits_for_a_proxemic_step() -> None:
    rig = _rig(5, values={"spontaneous_per_min": 10.0})
    rig.posture.sample(0.0)
    due = rig.posture.next_spontaneous
    assert due is not None and math.isfinite(due)
    rig.log.record(Decision(due - 0.5, "proxemic_step", "proxemics", {"duration_s": 1.5}))
    decisions, _ = _run(rig, due + 2.0, start=1 / FPS)
    shifts = [d for d in decisions if d.type == "posture_shift"]
    assert shifts[0].t == pytest.approx(due + 1.0)
    assert shifts[0].fields["cause"] == "spontaneous"


def test_a_response_past_its_window_is_dropped() -> None:
    rig = _rig(6, **_quiet())
    rig.log.record(Decision(0.0, "proxemic_step", "proxemics", {"duration_s": 10.0}))
    decisions, _ = _run(rig, 12.0, [1.0])
    assert [d for d in decisions if d.type == "posture_shift"] == []
    assert rig.posture.ignored == 1


# ---------------------------------------------------------------------- spontaneous shifts
@pytest.mark.parametrize("rate", [0.5, 1.0, 2.0])
def test_spontaneous_rate_over_30_minutes_is_near_the_parameter(rate: float) -> None:
    counts = []
    for seed in range(8):
        rig = _rig(100 + seed, values={"spontaneous_per_min": rate})
        decisions, _ = _run(rig, 1800.0, fps=4.0)
        assert {d.fields["cause"] for d in decisions} <= {"spontaneous"}
        counts.append(len(decisions))
    # measured (20 seeds): 0.53, 1.03, 2.05 per minute
    assert np.mean(counts) / 30.0 == pytest.approx(rate, rel=0.2)
    assert np.std(counts) > 0  # random, not a fixed period


def test_no_spontaneous_shifts_at_rate_zero_and_a_live_change_starts_them() -> None:
    rig = _rig(7, **_quiet())
    assert _run(rig, 600.0, fps=4.0)[0] == []
    rig.posture.set_parameter("spontaneous_per_min", 6.0, 600.0)
    decisions, _ = _run(rig, 300.0, fps=4.0, start=600.0)
    assert len(decisions) >= 10


def test_at_least_three_postures_are_visited_and_neutral_is_one_of_them() -> None:
    rig = _rig(8, values={"spontaneous_per_min": 3.0})
    decisions, _ = _run(rig, 600.0, fps=10.0)
    visited = {str(d.fields["posture"]) for d in decisions}
    assert set(NAMES) <= visited and NEUTRAL in visited
    names = [str(d.fields["posture"]) for d in decisions]
    assert all(a != b for a, b in itertools.pairwise(names))  # always another
    assert names[0] != NEUTRAL  # it starts in neutral


def test_without_neutral_it_never_returns_to_the_neutral_stance() -> None:
    rig = _rig(8, values={"spontaneous_per_min": 3.0}, neutral=False)
    decisions, _ = _run(rig, 600.0, fps=10.0)
    assert len(decisions) > 10
    assert {str(d.fields["posture"]) for d in decisions} == set(NAMES)


# ---------------------------------------------------------------------- poses
def _clip_delta(name: str, u: float) -> tuple[Pose, Pose]:
    """The clip's pose at ``u`` and at its start."""
    m = Keyframes(_clip(name))
    return m.sample(u), m.sample(0.0)


def _max_step(poses: list[Pose], joints: Sequence[str]) -> tuple[float, float]:
    """Largest per-frame joint rotation change (deg) and root offset change (m)."""
    rot = np.array([[p.rotation(j) for j in joints] for p in poses])
    ang = quat.angle(rot[1:].reshape(-1, 4), rot[:-1].reshape(-1, 4))
    root = np.array([p.root_position for p in poses])
    return math.degrees(float(ang.max())), float(
        np.linalg.norm(np.diff(root, axis=0), axis=1).max()
    )


def _clip_max_step(fps: float) -> float:
    worst = 0.0
    for name in NAMES:
        m = Keyframes(_clip(name))
        poses = [m.sample(k / fps) for k in range(round(m.duration * fps) + 1)]
        joints = sorted(poses[0].joints)
        worst = max(worst, _max_step(poses, joints)[0])
    return worst


def test_cross_fades_are_continuous_and_hard_switches_are_not() -> None:
    fps = 90.0
    participant = [2.0, 12.0, 22.0, 32.0, 42.0, 52.0]
    rig = _rig(3, **_quiet(values={"delay_min_s": 1.0, "delay_max_s": 1.0}))
    decisions, poses = _run(rig, 60.0, participant, fps=fps, keep=True)
    assert len(decisions) == len(participant)
    joints = sorted(poses[-1].joints)
    clip_speed = _clip_max_step(fps)
    joint_step, root_step = _max_step(poses, joints)
    # at most a little faster than the clips' own motion (measured: 1.66° against 1.25° per
    # 90 Hz frame: the fade out of the old posture adds to the new clip's own motion)
    assert joint_step <= clip_speed * 1.5
    assert root_step < 0.002
    hard = _rig(3, **_quiet(values={"delay_min_s": 1.0, "delay_max_s": 1.0}), blend_s=0.0)
    _, hard_poses = _run(hard, 60.0, participant, fps=fps, keep=True)
    assert _max_step(hard_poses, joints)[0] > 3 * clip_speed  # the check can fail


def test_a_posture_is_held_at_its_plateau_until_the_next_shift() -> None:
    rig = _rig(3, **_quiet(values={"delay_min_s": 1.0, "delay_max_s": 1.0}))
    decisions, poses = _run(rig, 20.0, [2.0], keep=True)
    (d,) = decisions
    name = str(d.fields["posture"])
    assert name in NAMES and rig.posture.posture == name
    held = poses[round(10.0 * FPS)]
    later = poses[-1]
    np.testing.assert_array_equal(held.rotations, later.rotations)
    p, p0 = _clip_delta(name, 2.5)
    for j in sorted(p.joints):
        expected = quat.mul(p.rotation(j), quat.conj(p0.rotation(j)))
        assert float(quat.angle(held.rotation(j), expected)) < 1e-6
    np.testing.assert_allclose(held.root_position, p.root_position - p0.root_position, atol=1e-12)


def test_neutral_is_identity_and_the_root_offset_turns_with_the_heading() -> None:
    rig = _rig(3, **_quiet(values={"delay_min_s": 1.0, "delay_max_s": 1.0}))
    first = rig.posture.sample(0.0)
    assert all(float(quat.angle(first.rotation(j), quat.IDENTITY)) < 1e-12 for j in first.joints)
    assert np.all(first.root_position == 0.0)
    rig.heading.feed(0.0, 90.0)
    # force weight_left: the only posture besides neutral
    solo = Posture([Keyframes(_clip("posture_weight_left"))], rig.count, rig.heading, **_quiet())
    _run(Rig(solo, rig.count, rig.heading, solo.decisions), 10.0, [1.0])
    offset = solo.sample(10.0).root_position
    # the clip moves the root +3.5 cm in X (the character's left); facing +X that is -Z
    np.testing.assert_allclose(offset, (0.0, -0.004, -0.035), atol=1e-9)


def test_add_composes_the_posture_offset_onto_the_proxemics_root() -> None:
    from woz_app.behaviour.proxemics import Proxemics

    turns = {"turn_left": Keyframes(load_clip_json(ADA / "clips" / "turn_left.clip.json"))}
    # a character placed at (2, 0, 1) facing +X, with no participant: it stands there
    prox = Proxemics(turns, None, start_position=(2.0, 0.0, 1.0), start_heading_deg=90.0)
    count = Input(PARTICIPANT_POSTURE_SHIFT, 0.0)
    solo = Posture([Keyframes(_clip("posture_weight_left"))], count, 90.0, **_quiet())
    rig = Rig(solo, count, Input(CHARACTER_HEADING, 90.0), solo.decisions)
    decisions, poses = _run(rig, 10.0, [1.0], motion=Add(prox, solo), keep=True)
    assert len(decisions) == 1
    # the weight shift to the character's left (+X in its own frame) is -Z in the scene
    np.testing.assert_allclose(poses[-1].root_position, (2.0, -0.004, 1.0 - 0.035), atol=1e-9)
    assert quat.angle(poses[-1].root_rotation, prox.sample(10.0).root_rotation) < 1e-12


def test_switched_off_it_fades_back_to_neutral_and_answers_nothing() -> None:
    rig = _rig(3, **_quiet(values={"delay_min_s": 1.0, "delay_max_s": 1.0}))
    decisions, _ = _run(rig, 10.0, [1.0])
    assert len(decisions) == 1
    rig.posture.set_parameter("enabled", 0.0, 10.0)
    decisions, poses = _run(rig, 20.0, [11.0, 25.0], start=10.0, keep=True)
    assert decisions == []
    end = poses[-1]
    assert all(float(quat.angle(end.rotation(j), quat.IDENTITY)) < 1e-12 for j in end.joints)
    assert np.allclose(end.root_position, 0.0)
    joint_step, _ = _max_step(poses, sorted(end.joints))
    assert joint_step < 1.0  # a fade, not a pop
    rig.posture.set_parameter("enabled", 1.0, 30.0)
    decisions, _ = _run(rig, 10.0, [32.0], start=30.0)
    assert len(decisions) == 1


def test_same_seed_same_shifts_and_another_seed_differs() -> None:
    participant = [3.0 + 9.0 * k for k in range(30)]
    runs = [
        [
            (d.t, d.fields)
            for d in _run(
                _rig(seed, values={"spontaneous_per_min": 2}), 300.0, participant, fps=10.0
            )[0]
        ]
        for seed in (21, 21, 22)
    ]
    assert runs[0] == runs[1]
    assert runs[0] != runs[2]


def test_restart_returns_to_neutral_with_fresh_state() -> None:
    rig = _rig(3, **_quiet(values={"delay_min_s": 1.0, "delay_max_s": 1.0}))
    _run(rig, 10.0, [1.0, 9.5])
    assert rig.posture.posture != NEUTRAL and rig.posture.pending_response is not None
    rig.posture.restart()
    assert rig.posture.posture == NEUTRAL and rig.posture.pending_response is None
    pose = rig.posture.sample(0.0)
    assert np.all(pose.root_position == 0.0)


def test_earlier_times_are_clamped() -> None:
    rig = _rig(3, **_quiet(values={"delay_min_s": 1.0, "delay_max_s": 1.0}))
    _run(rig, 3.0, [1.0])
    late = rig.posture.sample(2.5)
    early = rig.posture.sample(0.5)
    np.testing.assert_array_equal(early.rotations, late.rotations)


def test_parameters_kind_and_rng() -> None:
    p = _rig().posture
    assert p.kind == "posture" and p.uses_rng and not p.random_access
    assert set(p.specs) == {
        "enabled",
        "delay_min_s",
        "delay_max_s",
        "refractory_s",
        "spontaneous_per_min",
    }
    assert p.states == (NEUTRAL, *NAMES)


@pytest.mark.parametrize(
    ("args", "options", "needle"),
    [
        ([], {}, "at least one posture"),
        (["neutral"], {}, "idle stance"),
        (["posture_weight_left"], {"neutral": False}, "at least two"),
        (["posture_weight_left"], {"hold_fraction": 0.0}, "hold_fraction"),
        (["posture_weight_left"], {"blend_s": -1.0}, "blend_s"),
        (["posture_weight_left"], {"values": {"refractory_s": -1.0}}, "refractory_s"),
    ],
)
def test_bad_constructor_arguments(
    args: list[str], options: dict[str, object], needle: str
) -> None:
    clips = {n: Keyframes(_clip("posture_weight_left")) for n in args}
    with pytest.raises(MotionError, match=needle):
        Posture(clips, **options)  # type: ignore[arg-type]


def test_unnamed_motions_are_refused() -> None:
    with pytest.raises(MotionError, match="named"):
        Posture([Keyframes.from_keys(root_position=[(0.0, (0, 0, 0)), (1.0, (0, 0, 0))], name="")])


# ---------------------------------------------------------------------- XML
XML = """<Behaviour version="1" seed="3">
  <Posture name="main" {attrs}>
    <Keyframes src="clips/posture_weight_left.clip.json"/>
    <Keyframes src="clips/posture_weight_right.clip.json" posture="right"/>
    <Keyframes name="clasped" src="clips/posture_hands_clasped.clip.json"/>
  </Posture>
</Behaviour>"""


def test_xml_builds_with_default_inputs_and_answers_shifts() -> None:
    log = DecisionLog()
    behaviour = parse_behaviour(
        XML.format(attrs='spontaneous_per_min="0" refractory_s="6"'), ADA, tags=xml_tags(log)
    )
    assert {PARTICIPANT_POSTURE_SHIFT, CHARACTER_HEADING} <= behaviour.inputs
    root = behaviour.main
    (main,) = [n for n in root.walk() if isinstance(n, Posture)]
    assert main.states == (NEUTRAL, "posture_weight_left", "right", "clasped")
    assert main.parameter("refractory_s") == 6.0 and main.decisions is log
    for k in range(round(60 * FPS)):
        t = k / FPS
        behaviour.feed(PARTICIPANT_POSTURE_SHIFT, t, float(int(t // 10)))
        root.sample(t)
    decisions = log.drain()
    assert len(decisions) == 5
    for d in decisions:
        assert 1.0 <= d.t % 10.0 <= 4.0 + 1e-9


def _build(text: str) -> Motion:
    """Parse ``text`` with the tag and build its main motion."""
    return parse_behaviour(text, ADA, tags=xml_tags(DecisionLog())).main


@pytest.mark.parametrize(
    ("attrs", "needle"),
    [
        ('refractory_s="-1"', "refractory_s"),
        ('delay_min_s="40"', "delay_min_s"),
        ('spontaneous_per_min="x"', "spontaneous_per_min"),
        ('neutral="maybe"', "neutral"),
        ('hold_fraction="0"', "hold_fraction"),
        ('delay_max_s="uniform(1, 4)"', "cannot be random"),
        ('mood="calm"', "unknown attribute"),
    ],
)
def test_xml_rejects_bad_attributes(attrs: str, needle: str) -> None:
    with pytest.raises(BehaviourError, match=needle):
        _build(XML.format(attrs=attrs))


@pytest.mark.parametrize(
    ("old", "new", "needle"),
    [
        ('posture="right"', 'posture="neutral"', "taken"),
        ('posture="right"', 'posture="clasped"', "taken"),
        ('posture="right"', 'posture="9lives"', "name"),
    ],
)
def test_xml_rejects_bad_posture_names(old: str, new: str, needle: str) -> None:
    with pytest.raises(BehaviourError, match=needle):
        _build(XML.format(attrs="").replace(old, new))

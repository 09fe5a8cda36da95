"""Backchannel nods: only while the participant speaks, most after pauses, never over speech."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.paths import REPO_ROOT
from woz_app.behaviour.automatic import (
    CHARACTER_SPEAKING,
    PARTICIPANT_SPEAKING,
    Decision,
    DecisionLog,
    ParameterError,
)
from woz_app.behaviour.nod import Nod, nod_shape, xml_tags
from woz_app.motion import (
    BehaviourError,
    Input,
    Keyframes,
    Loop,
    MotionError,
    Pose,
    parse_behaviour,
)

FPS = 90.0
ADA = REPO_ROOT / "characters" / "ada"

Schedule = list[tuple[float, float]]


def _conversation(seed: int, seconds: float) -> tuple[Schedule, Schedule]:
    """Participant speech and the character's speech for ``seconds``.

    The participant talks in turns of 2–6 segments (0.5–3 s each) separated by short gaps
    (0.05–0.15 s, no pause cue) or pauses (0.3–1 s); turns are 1–6 s apart.  The character
    speaks in some of those gaps and, sometimes, over the participant.
    """
    rng = np.random.default_rng(seed)
    participant: Schedule = []
    character: Schedule = []
    t = 1.0
    while t < seconds:
        for _ in range(int(rng.integers(2, 7))):
            length = float(rng.uniform(0.5, 3.0))
            participant.append((t, t + length))
            t += length
            t += float(rng.uniform(0.05, 0.15) if rng.random() < 0.5 else rng.uniform(0.3, 1.0))
        gap = float(rng.uniform(1.0, 6.0))
        if rng.random() < 0.3:  # the character answers
            character.append((t + 0.2, t + gap - 0.2))
        if rng.random() < 0.15:  # or talks over the participant
            character.append((t - 2.0, t - 0.5))
        t += gap
    return participant, character


def _signal(name: str, schedule: Schedule) -> Input:
    signal = Input(name, 0.0, history=100_000)
    for a, b in sorted(schedule):
        signal.feed(a, 1.0)
        signal.feed(b, 0.0)
    return signal


def _on(schedule: Schedule, t: float) -> bool:
    return any(a <= t < b for a, b in schedule)


def _nod(
    seed: int = 1,
    participant: Schedule = (),  # type: ignore[assignment]
    character: Schedule = (),  # type: ignore[assignment]
    **options: object,
) -> Nod:
    values = options.pop("values", None)
    n = Nod(
        values,  # type: ignore[arg-type]
        participant_speaking=_signal(PARTICIPANT_SPEAKING, list(participant)),
        character_speaking=_signal(CHARACTER_SPEAKING, list(character)),
        decisions=DecisionLog(100_000),
        **options,  # type: ignore[arg-type]
    )
    n.seed(seed)
    return n


def _pitch(pose: Pose, joints: tuple[str, ...] = ("neck", "head")) -> float:
    """Total pitch (degrees, + down) of a chain of pure-pitch rotations."""
    total = 0.0
    for j in joints:
        x, y, z, w = pose.rotation(j)
        assert abs(y) < 1e-12 and abs(z) < 1e-12
        total += 2.0 * math.degrees(math.atan2(x, w))
    return total


def _run(n: Nod, seconds: float, start: float = 0.0) -> list[Pose]:
    return [n.sample(start + k / FPS) for k in range(round(seconds * FPS))]


# ---------------------------------------------------------------------- when nods happen
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_nods_only_during_participant_speech_and_never_over_the_character(seed: int) -> None:
    participant, character = _conversation(seed, 600.0)
    n = _nod(seed, participant, character)
    _run(n, 600.0)
    nods = n.decisions.drain()
    assert len(nods) > 40
    grace = n.pause_s + n.grace_s + 1.0 / FPS
    for d in nods:
        assert d.type == "nod" and d.behaviour == "nod"
        assert not _on(character, d.t), d
        if d.fields["cause"] == "random":
            assert _on(participant, d.t), d
        else:
            assert d.fields["cause"] == "pause"
            last_end = max(b for a, b in participant if b <= d.t)
            assert not _on(participant, d.t)
            assert n.pause_s <= d.t - last_end <= grace, d
    starts = np.array([d.t for d in nods])
    assert np.diff(starts).min() >= n.parameter("min_interval_s") - 1e-9
    assert {d.fields["cause"] for d in nods} == {"random", "pause"}


def _windows_after_pauses(participant: Schedule, pause_s: float, width: float) -> Schedule:
    """``[end, end + width]`` after each stretch of speech followed by a pause >= pause_s."""
    out = []
    for (_, b), nxt in zip(participant, [*participant[1:], (math.inf, math.inf)], strict=True):
        if nxt[0] - b >= pause_s:
            out.append((b, min(b + width, nxt[0])))
    return out


@pytest.mark.parametrize("seed", [4, 5])
def test_nods_are_likelier_right_after_pauses_than_mid_speech(seed: int) -> None:
    participant, _ = _conversation(seed, 600.0)
    n = _nod(seed, participant)
    _run(n, 600.0)
    nods = [d.t for d in n.decisions.drain()]
    after = _windows_after_pauses(participant, n.pause_s, 0.6)
    after_s = sum(b - a for a, b in after)
    speech_s = sum(b - a for a, b in participant)
    in_after = sum(_on(after, t) for t in nods)
    in_speech = sum(_on(participant, t) for t in nods)
    rate_after, rate_speech = in_after / after_s, in_speech / speech_s
    assert in_after + in_speech == len(nods)  # nowhere else
    assert rate_after > 4.0 * rate_speech
    # random nods in speech: about probability / opportunity_s, thinned by the refractory time
    assert 0.03 < rate_speech < 0.2  # at most 0.4 / 3 s expected, before the refractory time


@pytest.mark.parametrize(
    ("participant", "nod_times"),
    [
        ([(1.0 + i, 1.9 + i) for i in range(5)], [5.9]),  # 0.1 s gaps are no pauses
        ([(1.0, 3.0), (4.0, 4.3)], [3.0]),  # 0.3 s of speech is too short for a cue
        ([(1.0, 1.6), (2.0, 3.0)], [3.0]),  # 0.6 s neither; 1 s after a pause is
        ([(1.0, 2.0), (2.3, 3.3)], [2.0, 3.3]),  # a 0.3 s pause is one
        ([(1.0, 2.0), (2.15, 3.3)], [3.3]),  # a 0.15 s one is not
    ],
)
def test_which_pauses_are_cues(participant: Schedule, nod_times: list[float]) -> None:
    n = _nod(
        2,
        participant,
        values={"probability": 0.0, "pause_probability": 1.0, "min_interval_s": 0.5},
    )
    _run(n, 10.0)
    nods = n.decisions.drain()
    assert [d.fields["cause"] for d in nods] == ["pause"] * len(nod_times)
    assert [d.t for d in nods] == pytest.approx([t + n.pause_s for t in nod_times], abs=1.5 / FPS)


def test_a_pause_while_the_character_speaks_brings_no_nod() -> None:
    n = _nod(2, [(1.0, 3.0)], [(2.5, 4.0)], values={"probability": 0.0, "pause_probability": 1.0})
    _run(n, 10.0)
    assert n.decisions.drain() == []


def test_probabilities_change_live() -> None:
    participant, _ = _conversation(6, 600.0)
    n = _nod(6, participant, values={"probability": 0.0, "pause_probability": 0.0})
    _run(n, 300.0)
    assert n.decisions.drain() == []
    n.set_parameter("probability", 1.0)
    _run(n, 300.0, start=300.0)
    nods = n.decisions.drain()
    assert len(nods) > 20
    assert {d.fields["cause"] for d in nods} == {"random"}


def test_min_interval_changes_live() -> None:
    n = _nod(7, [(0.0, 1e6)], values={"probability": 1.0, "min_interval_s": 10.0})
    _run(n, 120.0)
    slow = len(n.decisions.drain())
    n.set_parameter("min_interval_s", 2.0)
    _run(n, 120.0, start=120.0)
    fast = len(n.decisions.drain())
    assert slow <= 12
    assert fast > 2 * slow


# ---------------------------------------------------------------------- the nod itself
def test_the_procedural_nod_goes_down_up_and_settles() -> None:
    n = _nod(3, [(0.0, 1e6)], values={"probability": 1.0})
    poses = _run(n, 10.0)
    first = n.decisions.drain()[0]
    k0 = round(first.t * FPS)
    pitch = np.array([_pitch(p) for p in poses])
    nod = pitch[k0 : k0 + round(n.duration_s * FPS) + 1]
    amplitude = n.parameter("amplitude_deg")
    assert 0.8 * amplitude - 0.1 <= nod.max() <= 1.2 * amplitude
    assert np.argmax(nod) < np.argmin(nod)  # down first, then up
    assert -0.35 * nod.max() < nod.min() < 0.0  # a small overshoot up
    assert pitch[k0 - 1] == 0.0 and pitch[k0 + round(n.duration_s * FPS) + 1] == 0.0
    assert np.abs(np.diff(pitch)).max() < amplitude * 0.15  # no jumps
    assert poses[k0 + 20].rotation("head")[0] > poses[k0 + 20].rotation("neck")[0] > 0.0
    assert all(p.joints == {"neck", "head"} and not p.morphs for p in poses)


def test_nod_shape_is_normalised_and_zero_at_the_ends() -> None:
    u = np.linspace(0, 1, 2001)
    values = np.array([nod_shape(x) for x in u])
    assert values.max() == pytest.approx(1.0, abs=1e-4)
    assert values[0] == values[-1] == nod_shape(-1.0) == nod_shape(2.0) == 0.0
    assert abs(nod_shape(0.001)) < 1e-3 and abs(nod_shape(0.999)) < 1e-3  # zero velocity


def test_a_nod_fades_out_when_the_character_starts_speaking() -> None:
    probe = _nod(3, [(0.0, 1e6)], values={"probability": 1.0})
    _run(probe, 10.0)
    t_nod = probe.decisions.drain()[0].t
    t_talk = t_nod + 0.15  # near the bottom of the nod
    n = _nod(3, [(0.0, 1e6)], [(t_talk, 1e6)], values={"probability": 1.0})
    pitch = np.array([_pitch(p) for p in _run(n, 20.0)])
    k = math.ceil(t_talk * FPS)
    assert pitch[k - 1] > 2.0
    assert np.all(pitch[k + math.ceil(n.fade_s * FPS) :] == 0.0)
    assert np.abs(np.diff(pitch)).max() < 1.0  # smooth, no snap back
    assert [d.t for d in n.decisions.drain()] == [t_nod]  # and no nod afterwards


def test_ada_nod_clip_plays_on_the_nod_joints_only() -> None:
    clip = Keyframes.from_file(ADA / "clips" / "nod_small.clip.json")
    n = _nod(3, [(0.0, 1e6)], clip=clip, values={"probability": 1.0})
    assert n.duration_s == pytest.approx(0.7)
    poses = _run(n, 10.0)
    t0 = n.decisions.drain()[0].t
    k0 = round(t0 * FPS)
    for k in range(k0, k0 + 60):
        expected = clip.sample(k / FPS - t0).rotation("head")
        np.testing.assert_allclose(poses[k].rotation("head"), expected, atol=1e-12)
        expected = clip.sample(k / FPS - t0).rotation("neck")
        np.testing.assert_allclose(poses[k].rotation("neck"), expected, atol=1e-12)
    assert max(poses[k].rotation("head")[0] for k in range(k0, k0 + 60)) > 0.05
    assert all(p.joints == {"neck", "head"} for p in poses)  # the clip's hands stay out


# ---------------------------------------------------------------------- live control
def test_switching_off_fades_within_the_fade_time_and_stops_nodding() -> None:
    n = _nod(9, [(0.0, 1e6)], values={"probability": 1.0})
    t_off = None
    after: list[tuple[float, float]] = []
    for k in range(round(60 * FPS)):
        t = k / FPS
        p = _pitch(n.sample(t))
        if t_off is None and p > 2.0:
            t_off = t
            n.set_parameter("enabled", 0.0, t)
        elif t_off is not None:
            after.append((t, p))
    assert t_off is not None
    assert max(abs(p) for t, p in after if t < t_off + n.enable_fade_s) > 0.0
    assert all(p == 0.0 for t, p in after if t >= t_off + n.enable_fade_s)
    assert all(d.t <= t_off for d in n.decisions.drain())


@pytest.mark.parametrize(
    ("name", "value"),
    [
        ("probability", 1.1),
        ("pause_probability", -0.1),
        ("min_interval_s", 0.1),
        ("amplitude_deg", 45.0),
        ("frequency", 1.0),
    ],
)
def test_bad_parameters_are_refused(name: str, value: float) -> None:
    with pytest.raises(ParameterError, match=name):
        Nod().set_parameter(name, value)


@pytest.mark.parametrize(
    ("options", "needle"),
    [
        ({"joints": ()}, "joints"),
        ({"joints": ("head", "leftHand")}, "joints"),
        ({"joints": ("head", "head")}, "joints"),
        ({"duration_s": 0.0}, "duration_s"),
        ({"opportunity_s": -1.0}, "opportunity_s"),
        ({"pause_s": math.nan}, "pause_s"),
        ({"fade_s": 0.0}, "fade_s"),
    ],
)
def test_bad_constructor_keywords(options: dict[str, object], needle: str) -> None:
    with pytest.raises(MotionError, match=needle):
        Nod(**options)  # type: ignore[arg-type]


def test_an_unbounded_or_empty_clip_is_refused() -> None:
    clip = Keyframes.from_file(ADA / "clips" / "nod_small.clip.json")
    with pytest.raises(MotionError, match="not forever"):
        Nod(clip=Loop(clip))
    still = Keyframes.from_keys(rotations={"head": [(0.0, [0.0, 0.0, 0.0, 1.0])]})
    with pytest.raises(MotionError, match=r"0\.1 s or more"):
        Nod(clip=still)


# ---------------------------------------------------------------------- determinism, live state
def _decisions(seed: int) -> list[Decision]:
    participant, character = _conversation(1, 300.0)
    n = _nod(seed, participant, character)
    _run(n, 300.0)
    return n.decisions.drain()


def test_same_seed_same_nods_other_seed_other_nods() -> None:
    assert _decisions(41) == _decisions(41)
    assert _decisions(41) != _decisions(42)


def test_an_earlier_time_is_clamped_and_restart_starts_afresh() -> None:
    n = _nod(3, [(0.0, 1e6)], values={"probability": 1.0})
    k = 0
    while not n.decisions.drain():
        n.sample(k / FPS)
        k += 1
    t = (k - 1) / FPS + 0.2  # 0.2 s into the nod
    at = _pitch(n.sample(t))
    assert at > 0.0
    assert _pitch(n.sample(t - 5.0)) == at
    assert n.decisions.drain() == []
    n.restart()
    assert _pitch(n.sample(0.0)) == 0.0
    _run(n, 10.0)
    assert len(n.decisions.drain()) >= 2


# ---------------------------------------------------------------------- XML
def _parse(body: str, log: DecisionLog, seed: int | None = None):  # type: ignore[no-untyped-def]
    return parse_behaviour(
        f'<Behaviour version="1">{body}</Behaviour>', base_dir=ADA, seed=seed, tags=xml_tags(log)
    )


def test_the_tag_reads_both_speaking_inputs_by_default() -> None:
    log = DecisionLog(10_000)
    beh = _parse('<Nod name="main" probability="1"/>', log)
    assert beh.inputs == frozenset({PARTICIPANT_SPEAKING, CHARACTER_SPEAKING})
    main = beh.main
    beh.feed(PARTICIPANT_SPEAKING, 0.0, 1.0)
    beh.feed(CHARACTER_SPEAKING, 0.0, 1.0)
    for k in range(round(30 * FPS)):
        main.sample(k / FPS)
    assert log.drain() == []  # both speak: no nods
    beh.feed(CHARACTER_SPEAKING, 30.0, 0.0)
    for k in range(round(60 * FPS)):
        main.sample(30.0 + k / FPS)
    nods = log.drain()
    assert len(nods) > 6  # about one per 3.6 s
    assert all(d.behaviour == "main" and d.t >= 30.0 for d in nods)


@pytest.mark.parametrize(
    ("attrs", "inputs"),
    [
        ('participant_speaking="$mic"', {"mic", CHARACTER_SPEAKING}),
        ('participant_speaking="$mic" character_speaking="0"', {"mic"}),
    ],
)
def test_the_speaking_attributes(attrs: str, inputs: set[str]) -> None:
    beh = _parse(f'<Nod name="main" {attrs}/>', DecisionLog())
    assert beh.inputs == frozenset(inputs)
    beh.main.sample(0.0)


def test_the_tag_takes_ada_nod_clip() -> None:
    log = DecisionLog()
    beh = _parse(
        '<Add name="main"><Keyframes src="clips/idle.clip.json"/>'
        '<Nod name="nodding" joints="head" probability="1">'
        '<Keyframes src="clips/nod_small.clip.json"/></Nod></Add>',
        log,
        seed=0,  # the nods are random: an explicit seed makes the count reproducible
    )
    beh.feed(PARTICIPANT_SPEAKING, 0.0, 1.0)
    for k in range(round(10 * FPS)):
        beh.main.sample(k / FPS)
    assert len(log.drain()) >= 2


def test_the_example_loads() -> None:
    (spec,) = xml_tags(DecisionLog())
    beh = _parse(spec.example + '<Zero name="main"/>', DecisionLog())
    beh["nod"].sample(0.5)
    assert {PARTICIPANT_SPEAKING, CHARACTER_SPEAKING} <= beh.inputs


def test_xml_seed_reproduces_the_nods() -> None:
    def run(seed: int) -> list[float]:
        log = DecisionLog(10_000)
        beh = _parse('<Nod name="main" probability="0.5"/>', log, seed=seed)
        beh.feed(PARTICIPANT_SPEAKING, 0.0, 1.0)
        for k in range(round(120 * FPS)):
            beh.main.sample(k / FPS)
        return [d.t for d in log.drain()]

    assert run(3) == run(3)
    assert run(3) != run(4)


@pytest.mark.parametrize(
    ("attrs", "attribute"),
    [
        ('probability="1.5"', "probability"),
        ('pause_probability="x"', "pause_probability"),
        ('min_interval_s="0.1"', "min_interval_s"),
        ('amplitude_deg="90"', "amplitude_deg"),
        ('joints="leftHand"', "joints"),
        ('joints="chin"', "joints"),
        ('duration_s="0"', "duration_s"),
        ('participant_speaking="$"', "participant_speaking"),
        ('opportunity_s="1e-300"', "opportunity_s"),
        ('fade_s="0.001"', "fade_s"),
        ('pause_s="6"', "pause_s"),
        ('nods="3"', "nods"),
    ],
)
def test_a_bad_attribute_is_named(attrs: str, attribute: str) -> None:
    with pytest.raises(BehaviourError) as info:
        _parse(f'<Nod name="main" {attrs}/>', DecisionLog())
    assert info.value.attribute == attribute


def test_a_clip_and_duration_s_together_are_refused() -> None:
    with pytest.raises(BehaviourError) as info:
        _parse(
            '<Nod name="main" duration_s="1"><Keyframes src="clips/nod_small.clip.json"/></Nod>',
            DecisionLog(),
        )
    assert info.value.attribute == "duration_s"

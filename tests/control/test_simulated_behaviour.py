"""The living character judged by its logs: statistical behaviour tests from scenarios (issue 11).

Each scenario of ``tests/data/scenarios`` runs through ``woz-app simulate`` in-process (the
bundled Ada, her ``behaviour.xml`` and ``utterances/demo``) with a fixed seed, once per module,
and the tests read the session folder it wrote (``events.jsonl``, ``tracker.tsv``) as a
researcher would, against the reference numbers (``reference/peers.md`` §3, §7(c)):

=====================  ==============================================================
blink                  closures per minute within Doughty's conversational 10.5-32.5
                       /min (pooled, and each run long enough to say so alone); the
                       pooled rate near the parameter (26 /min)
mutual gaze            share of ``character_state`` samples whose gaze is within
                       ``MUTUAL_DEG`` of the participant's head: listening near 75 %,
                       speaking near 41 % (Eyes Alive), listening clearly above speaking
proxemics              back inside ``target ± tolerance`` within seconds after the
                       participant steps in or away; facing error under the turn
                       threshold once the turn after a move aside has finished
nods                   only while the participant speaks or within the pause cue's
                       grace after they stop, never while the character speaks
posture                a response 1-4 s after each detected participant shift;
                       spontaneous shifts rare
stale input            while the tracker is silent: no steps, gaze ahead, the run
                       completes; path jumps (across the gap, between two frames) are
                       no posture shifts and move the character only by ordinary turns
log                    same seed, same ``events.jsonl``; ``character_state`` every 0.1 s
=====================  ==============================================================

The measured numbers are printed (``pytest -s``) and recorded as properties
(``--junitxml``); the issue's closing note quotes them.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any, Final

import numpy as np
import pytest

from tests.scenario_logs import (
    SimRun,
    facing_error_deg,
    gaze_error_deg,
    horizontal_distance,
    inside,
    mutual_share,
    participant_speech_spans,
    run_scenario,
    utterance_spans,
)
from woz_app.behaviour.automatic import AutomaticBehaviour, DecisionLog
from woz_app.behaviour.nod import Nod
from woz_app.character.character_file import load_character
from woz_app.commands.simulate import bundled_character
from woz_app.control.character_motion import behaviour_path
from woz_app.control.living_character import LivingCharacter
from woz_app.control.simulate import RATE_HZ, load_simulated_behaviour

pytestmark = [pytest.mark.audio, pytest.mark.slow]  # the audio engine on its null backend

FRAME = 1.0 / RATE_HZ
"""One simulated frame (s): event times are frame times."""

MUTUAL_DEG = 5.0
"""Gaze within this of the participant's head counts as mutual gaze.

A mutual fixation lies ``0.25 · A`` ≤ 3° from the head (``A`` ≤ 12°), a gaze-away one
``6° + A`` ≥ 6.3° (``woz_app.behaviour.gaze``); 5° splits them and leaves about 2° for what
the log adds: the idle motion's head sway, the saccades in flight, and Ada's eyes sitting
2.2 cm lower and 5.5 cm further forward than the point the gaze behaviour aims from (1.6 m up
the root), about 1.2° at 1.2 m."""

# (scenario, simulated seconds, seed): one run each per module; different seeds, so the
# pooled statistics (blink rate, spontaneous shifts) come from independent random streams.
RUNS: dict[str, tuple[str, float, int]] = {
    "listening": ("listening", 150.0, 1),
    "speaking": ("speaking", 100.0, 2),
    "steps": ("step_in_and_away", 55.0, 3),
    "posture": ("posture_shifts", 62.0, 4),
    "stale": ("stale_input", 50.0, 5),
    # a second seed each for the gaze shares, shorter
    "listening2": ("listening", 100.0, 21),
    "speaking2": ("speaking", 70.0, 22),
}

CLOSURE_CV: Final = 0.55
"""Coefficient of variation of Ada's blink intervals (0.53 s of closure and minimum gap plus a
gamma(2) wait of mean 1.98 s: sd 1.40 s of a 2.54 s mean)."""

GAZE_BLINKS: Final = 2.0
"""Closures per minute the blinks at large gaze shifts may add (Ada's ``gaze_shift_deg`` is
15°; each restarts the interval, so they raise the rate by less than their own rate, which is
0-3 /min in these runs)."""


# ------------------------------------------------------------------------------ fixtures


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> Callable[[str], SimRun]:
    """Return ``get(key)``: the run of :data:`RUNS` ``[key]``, simulated on first use."""
    cache: dict[str, SimRun] = {}

    def get(key: str) -> SimRun:
        if key not in cache:
            scenario, seconds, seed = RUNS[key]
            cache[key] = run_scenario(scenario, seconds, tmp_path_factory.mktemp(key), seed=seed)
            run = cache[key]
            print(f"\n[simulate] {scenario}: {seconds:g} s in {run.wall_s:.1f} s "
                  f"({run.speed:.1f}x real time)")  # fmt: skip
        return cache[key]

    return get


@pytest.fixture(scope="module")
def all_runs(runs: Callable[[str], SimRun]) -> list[SimRun]:
    """Every run of :data:`RUNS`."""
    return [runs(key) for key in RUNS]


@pytest.fixture(scope="module")
def ada() -> dict[str, AutomaticBehaviour]:
    """Ada's automatic behaviours as her ``behaviour.xml`` builds them (for their parameters)."""
    folder = bundled_character()
    assert folder is not None
    character = load_character(folder)
    path = behaviour_path(character, folder)
    assert path is not None
    decisions = DecisionLog()
    behaviour = load_simulated_behaviour(path, character, decisions)
    return dict(LivingCharacter(behaviour, decisions).behaviours)


def report(record_property: Callable[[str, object], None], name: str, value: object) -> None:
    """Record a measured number (junit property) and print it."""
    record_property(name, value)
    print(f"\n[measured] {name} = {value}")


def _closures_per_min(run: SimRun) -> float:
    blinks = run.of_type("blink")
    closures = sum(2 if e.fields.get("double") is True else 1 for e in blinks)
    return 60.0 * closures / run.seconds


def _heads(run: SimRun) -> tuple[np.ndarray, np.ndarray]:
    """The participant's head at each state, and whether the tracker was fresh then."""
    heads, age = run.participant.at(run.states.t)
    return heads, age <= 0.5


# ------------------------------------------------------------------------------ blink


def _rate_sd(rate_per_min: float, seconds: float) -> float:
    """Sampling sd (/min) of a blink rate counted over ``seconds`` (renewal-process CLT)."""
    mean_interval = 60.0 / rate_per_min
    return rate_per_min * CLOSURE_CV / math.sqrt(seconds / mean_interval)


def test_blink_rate_is_in_the_conversational_range(all_runs: list[SimRun], record_property) -> None:
    low, high = 10.5, 32.5  # Doughty 2001, conversation, 95 % range (peers.md §7(c))
    rate_parameter = 26.0  # blink.rate_per_min (Bentivoglio 1997)
    minutes = closures = 0.0
    for run in all_runs:
        rate = _closures_per_min(run)
        name = f"{run.folder.name.split('_', 1)[1]}/{run.metadata['seed']}"
        report(record_property, f"blink_per_min[{name}]", round(rate, 1))
        # a run's count wanders about 2 /min over 100 s: judged alone only when the range lies
        # at least 2.5 sd of its sampling error beyond the expected rate (with the gaze blinks)
        if rate_parameter + GAZE_BLINKS + 2.5 * _rate_sd(rate_parameter, run.seconds) <= high:
            assert low <= rate <= high, (name, rate)
        minutes += run.seconds / 60.0
        closures += rate * run.seconds / 60.0
        causes = {e.fields.get("cause") for e in run.of_type("blink")}
        assert causes <= {"random", "gaze_shift"}
    pooled = closures / minutes
    report(record_property, "blink_per_min_pooled", round(pooled, 1))
    assert low <= pooled <= high
    # and the parameter is what comes out, within 3 sd of the pooled count (plus the gaze blinks)
    sd = _rate_sd(rate_parameter, minutes * 60.0)
    assert rate_parameter - 3 * sd <= pooled <= rate_parameter + GAZE_BLINKS + 3 * sd, (pooled, sd)


def test_double_blinks_are_occasional(all_runs: list[SimRun]) -> None:
    blinks = [e for run in all_runs for e in run.of_type("blink")]
    doubles = sum(1 for e in blinks if e.fields.get("double") is True)
    assert len(blinks) > 100
    assert 0.03 <= doubles / len(blinks) <= 0.2  # double_probability 0.1


# ------------------------------------------------------------------------------ gaze


def _shares(run: SimRun) -> tuple[float, float, np.ndarray, np.ndarray]:
    """Mutual-gaze share while listening and while speaking; the errors; the speaking mask."""
    states = run.states
    heads, present = _heads(run)
    errors = gaze_error_deg(states, heads)
    speaking = inside(states.t, utterance_spans(run))
    settled = states.t >= 1.0  # the first fixation starts at t = 0
    listen = mutual_share(errors, present & settled & ~speaking, MUTUAL_DEG)
    speak = mutual_share(errors, present & settled & speaking, MUTUAL_DEG)
    return listen, speak, errors, speaking


def test_mutual_gaze_is_higher_while_listening_than_while_speaking(
    runs: Callable[[str], SimRun], record_property
) -> None:
    pooled: dict[str, list[np.ndarray]] = {"listening": [], "speaking": []}
    for key, mode in (
        ("listening", "listening"),
        ("listening2", "listening"),
        ("speaking", "speaking"),
        ("speaking2", "speaking"),
    ):
        run = runs(key)
        listen, speak, errors, speaking = _shares(run)
        # who speaks in each scenario, as designed
        assert speaking.mean() < 0.1 if mode == "listening" else speaking.mean() > 0.85
        share = listen if mode == "listening" else speak
        report(
            record_property,
            f"mutual_gaze_share_{mode}[seed {run.metadata['seed']}]",
            round(share, 3),
        )
        _, present = _heads(run)
        mask = present & (run.states.t >= 1.0) & (~speaking if mode == "listening" else speaking)
        pooled[mode].append(errors[mask] < MUTUAL_DEG)
    listen = float(np.mean(np.concatenate(pooled["listening"])))
    speak = float(np.mean(np.concatenate(pooled["speaking"])))
    report(record_property, "mutual_gaze_share_listening", round(listen, 3))
    report(record_property, "mutual_gaze_share_speaking", round(speak, 3))
    # Eyes Alive: 75 % listening, 41 % speaking.  Tolerances ≈ 3 standard errors of a share
    # over 250 s of listening (mutual spans ≈ 9 s, away ≈ 3 s: se ≈ 0.04) and 150 s of
    # speaking (≈ 4 s / 5 s spans: se ≈ 0.06)
    assert abs(listen - 0.75) <= 0.12, listen
    assert abs(speak - 0.41) <= 0.18, speak
    assert listen - speak >= 0.2, (listen, speak)


def test_gaze_decisions_describe_the_logged_gaze(
    runs: Callable[[str], SimRun], record_property
) -> None:
    """While a ``gaze`` decision says ``participant`` the eyes are on them; ``away``: off."""
    for key in ("listening", "speaking"):
        run = runs(key)
        _, _, errors, _ = _shares(run)
        decisions = run.of_type("gaze")
        assert {e.fields.get("target") for e in decisions} <= {"participant", "away", "ahead"}
        times = np.array([e.t for e in decisions])
        targets = [e.fields.get("target") for e in decisions]
        idx = np.searchsorted(times, run.states.t + 1e-9, side="right") - 1
        mutual = np.array([i >= 0 and targets[i] == "participant" for i in idx])
        agree = float(np.mean((errors < MUTUAL_DEG) == mutual))
        report(record_property, f"gaze_decision_agreement[{key}]", round(agree, 3))
        assert agree >= 0.85, agree


# ------------------------------------------------------------------------------ proxemics


def _band(ada: dict[str, AutomaticBehaviour]) -> tuple[float, float, float, float]:
    p = ada["proxemics"]
    target, tolerance = p.parameter("target_distance"), p.parameter("tolerance")
    return target, tolerance, p.parameter("settle_s"), p.parameter("turn_threshold_deg")


def _seconds_to_band(
    t: np.ndarray, d: np.ndarray, lo: float, hi: float, start: float, end: float
) -> tuple[float, float]:
    """When the distance left the band after ``start``, and how long until it stayed in it."""
    window = (t >= start) & (t < end)
    tw, dw = t[window], d[window]
    out = (dw < lo) | (dw > hi)
    assert out.any(), "the participant never left the band"
    left = int(np.argmax(out))
    last_out = len(out) - 1 - int(np.argmax(out[::-1]))
    assert last_out < len(out) - 1, "the character never got back into the band"
    return float(tw[left]), float(tw[last_out + 1] - tw[left])


def test_distance_is_back_in_the_band_soon_after_the_participant_steps_in_or_away(
    runs: Callable[[str], SimRun], ada, record_property
) -> None:
    run = runs("steps")
    target, tolerance, settle, _ = _band(ada)
    lo, hi = target - tolerance, target + tolerance
    states = run.states
    heads, _ = _heads(run)
    d = horizontal_distance(states, heads)
    # standing 1.2 m in front: in band, no step
    before = states.t < 10.0
    assert np.all((d[before] >= lo) & (d[before] <= hi))
    # Proxemics takes whole steps of the clips (0.25-0.3 m, 1.5 s), each after the participant
    # has been out of band for settle_s (0.6 s): in to 0.6 m needs 2 steps back
    # (2 × 2.1 s), away to 2.5 m 4 steps forward (4 × 2.1 s); N adds 1.5 s of margin for the
    # participant's own walk and the band's edge
    limits = {"step in": 2 * (1.5 + settle) + 1.5, "step away": 4 * (1.5 + settle) + 1.5}
    for what, start, end in (("step in", 10.0, 25.0), ("step away", 25.0, 40.0)):
        left, seconds = _seconds_to_band(states.t, d, lo, hi, start, end)
        report(record_property, f"seconds_to_band[{what}]", round(seconds, 2))
        assert seconds <= limits[what], (what, left, seconds)
        settled = (states.t >= left + seconds) & (states.t < end)
        assert np.all((d[settled] >= lo) & (d[settled] <= hi))
        report(record_property, f"distance_after[{what}]", round(float(d[settled][-1]), 3))
    steps = run.of_type("proxemic_step")
    moves = [(e.fields["direction"], e.fields["distance_m"]) for e in steps]
    back = [m for m in moves if m[0] == "back"]
    forward = [m for m in moves if m[0] == "forward"]
    assert len(back) == 2 and len(forward) == 4, moves
    hysteresis = 0.05  # Proxemics' hysteresis_m: a step is wished for out of band, or just in
    for _, distance in back + forward:
        assert not (lo + hysteresis < float(distance) < hi - hysteresis), moves


def test_the_character_faces_the_participant_after_they_move_aside(
    runs: Callable[[str], SimRun], ada, record_property
) -> None:
    run = runs("steps")
    _, _, settle, threshold = _band(ada)
    states = run.states
    heads, _ = _heads(run)
    err = facing_error_deg(states, heads)
    facing_front = (states.t >= 34.0) & (states.t < 40.0)  # after the steps, before the move
    assert np.all(np.abs(err[facing_front]) < 3.0)
    report(
        record_property,
        "facing_error_before_deg",
        round(float(np.max(np.abs(err[facing_front]))), 2),
    )
    turns = [e for e in run.of_type("proxemic_step") if e.fields["direction"].startswith("turn")]
    assert len(turns) == 1, [e.fields for e in turns]
    (turn,) = turns
    # the participant walked 60° to the character's left (+X) in 40-41 s: one turn to the left
    # once the error has exceeded the threshold for settle_s
    assert turn.fields["direction"] == "turn_left"
    assert 40.0 < turn.t <= 41.0 + settle + 0.2, turn.t
    done = turn.t + float(turn.fields["duration_s"])
    after = states.t >= done + 0.1
    residual = np.abs(err[after])
    report(
        record_property, "facing_error_at_move_aside_deg", round(float(turn.fields["angle_deg"]), 1)
    )
    report(record_property, "facing_error_after_turn_deg", round(float(np.max(residual)), 2))
    report(record_property, "turn_deg", round(float(turn.fields["turn_deg"]), 1))
    # a turn clip turns 45°: the residual (60° - 45°) is under the threshold, so no second turn
    assert np.all(residual < threshold)
    assert np.all(residual < 20.0)
    heading_change = states.heading_deg[after][-1] - states.heading_deg[states.t < 40.0][-1]
    assert heading_change == pytest.approx(float(turn.fields["turn_deg"]), abs=1.0)


# ------------------------------------------------------------------------------ nods


def test_nods_come_only_while_the_participant_speaks_or_just_after(
    runs: Callable[[str], SimRun], ada, record_property
) -> None:
    nod = ada["nod"]
    assert isinstance(nod, Nod)
    grace = nod.pause_s + nod.grace_s  # the pause cue is taken up to this long after speech
    counted = 0
    for key in ("listening", "speaking", "stale"):
        run = runs(key)
        speech = participant_speech_spans(run)
        own = utterance_spans(run)
        nods = run.of_type("nod")
        counted += len(nods)
        for e in nods:
            t = e.t
            during = any(a <= t <= b + FRAME for a, b in speech)
            just_after = any(b < t <= b + grace + FRAME for a, b in speech)
            assert during or just_after, (key, t, e.fields)
            assert not any(a + FRAME < t < b - FRAME for a, b in own), (key, t, "character speaks")
            assert e.fields.get("cause") in {"random", "pause"}
        if key == "listening":
            causes = [e.fields.get("cause") for e in nods]
            minutes = sum(min(b, run.seconds) - a for a, b in speech) / 60.0
            report(
                record_property, "nods_per_min_of_participant_speech", round(len(nods) / minutes, 1)
            )
            report(
                record_property,
                "nods_after_pause_share",
                round(causes.count("pause") / len(nods), 2),
            )
            assert causes.count("random") >= 3 and causes.count("pause") >= 3, causes
        if key == "speaking":  # the participant is silent throughout
            assert nods == []
    assert counted >= 6


# ------------------------------------------------------------------------------ posture


def test_posture_shifts_follow_participant_shifts_within_the_delay_window(
    runs: Callable[[str], SimRun], ada, record_property
) -> None:
    run = runs("posture")
    posture = ada["posture"]
    lo, hi = posture.parameter("delay_min_s"), posture.parameter("delay_max_s")
    detected = run.times("participant_posture_shift")
    # five leans of 0.15 m in 0.2 s, 12 s apart: each is a detected shift, confirmed once the
    # head has settled (0.5 s after the lean)
    leans = [6.0, 18.0, 30.0, 42.5, 54.0]
    assert len(detected) == len(leans), detected
    for lean, t in zip(leans, detected, strict=True):
        assert lean < t <= lean + 1.5, (lean, t)
    responses = [e for e in run.of_type("posture_shift") if e.fields.get("cause") == "participant"]
    delays = []
    for e in responses:
        earlier = [t for t in detected if t <= e.t]
        assert earlier, e
        delays.append(e.t - earlier[-1])
    report(record_property, "posture_delays_s", [round(x, 2) for x in delays])
    # the leans are further apart than the refractory period plus the longest delay: every
    # one is answered, once, inside the window (a frame's rounding either side)
    assert len(responses) == len(detected)
    assert all(lo - FRAME <= x <= hi + FRAME for x in delays), delays
    names = [e.fields.get("posture") for e in run.of_type("posture_shift")]
    assert len(set(names)) >= 3  # the FSM moves between several postures
    assert all(a != b for a, b in itertools.pairwise(names))  # each a real change


def test_spontaneous_posture_shifts_are_rare(all_runs: list[SimRun], record_property) -> None:
    minutes = sum(run.seconds for run in all_runs) / 60.0
    spontaneous = [
        (run.folder.name, e.t)
        for run in all_runs
        for e in run.of_type("posture_shift")
        if e.fields.get("cause") == "spontaneous"
    ]
    report(
        record_property, "spontaneous_posture_shifts_per_min", round(len(spontaneous) / minutes, 2)
    )
    assert len(spontaneous) / minutes <= 1.5, spontaneous  # the parameter: 0.5 /min
    # without participant shifts (listening, speaking) none is answered as if there were
    for run in all_runs:
        if not run.of_type("participant_posture_shift"):
            causes = {e.fields.get("cause") for e in run.of_type("posture_shift")}
            assert "participant" not in causes, run.folder.name


# ------------------------------------------------------------------------------ stale input


def test_a_stale_tracker_makes_the_character_idle_and_the_run_completes(
    runs: Callable[[str], SimRun], record_property
) -> None:
    run = runs("stale")
    gap = (15.0, 35.0)  # participant.absent in the scenario
    stale_from = gap[0] + 0.5  # stale_after_s
    # the run went to its end
    assert run.events[-1].type == "session_end"
    assert run.events[-1].fields.get("reason") == "simulation_end"
    assert run.metadata["log_complete"] is True
    assert not run.of_type("error")
    # the tracker stream has the gap
    tracker_t = run.participant.t
    assert not np.any((tracker_t >= gap[0]) & (tracker_t < gap[1]))
    # no steps while stale
    steps = run.times("proxemic_step")
    assert not any(gap[0] <= t < gap[1] for t in steps), steps
    # gaze: an "ahead" decision as the input goes stale, never "participant" until it is back
    gaze = run.of_type("gaze")
    while_stale = [e for e in gaze if stale_from - FRAME <= e.t < gap[1]]
    assert while_stale and while_stale[0].fields.get("target") == "ahead", while_stale
    assert all(e.fields.get("target") in {"ahead", "away"} for e in while_stale)
    assert any(e.fields.get("target") == "participant" for e in gaze if e.t >= gap[1])
    # and the eyes really look ahead: the gaze's yaw from the heading, median over the gap,
    # against the participant's 20° to the left before it
    states = run.states
    yaw = np.degrees(np.arctan2(states.gaze[:, 0], states.gaze[:, 2])) - states.heading_deg
    before = (states.t >= 5.0) & (states.t < gap[0])
    during = (states.t >= stale_from + 1.0) & (states.t < gap[1])
    report(record_property, "gaze_yaw_median_tracked_deg", round(float(np.median(yaw[before])), 1))
    report(record_property, "gaze_yaw_median_stale_deg", round(float(np.median(yaw[during])), 1))
    assert np.median(yaw[before]) == pytest.approx(20.0, abs=5.0)
    assert abs(np.median(yaw[during])) < 5.0


def test_path_jumps_are_no_posture_shifts_and_the_character_only_steps_and_turns(
    runs: Callable[[str], SimRun], ada, record_property
) -> None:
    run = runs("stale")
    _, _, _, threshold = _band(ada)
    # two jumps: across the gap (from 20° left to 40° right, seen at 35 s) and between two
    # frames at 44 s (0.52 m, to 15° right); neither is a posture shift, so no response
    assert not run.of_type("participant_posture_shift")
    assert all(e.fields.get("cause") == "spontaneous" for e in run.of_type("posture_shift"))
    # the reappearance 60° off the facing direction: one ordinary turn, after settle_s
    turns = [e for e in run.of_type("proxemic_step") if e.t >= 35.0]
    assert [e.fields["direction"] for e in turns] == ["turn_right"], [e.fields for e in turns]
    assert 35.0 < turns[0].t <= 36.5
    states = run.states
    heads, _ = _heads(run)
    err = np.abs(facing_error_deg(states, heads))
    done = turns[0].t + float(turns[0].fields["duration_s"]) + 0.1
    facing = (states.t >= done) & (states.t < 44.0)
    after_glitch = states.t >= 44.0
    report(
        record_property, "facing_error_after_reappearing_deg", round(float(err[facing].max()), 2)
    )
    report(
        record_property, "facing_error_after_glitch_deg", round(float(err[after_glitch].max()), 2)
    )
    assert np.all(err[facing] < 10.0)
    # 25° after the glitch: under the turn threshold, so the character stays as it stands
    assert np.all(err[after_glitch] < threshold)
    root_after = states.root[after_glitch]
    assert float(np.ptp(root_after[:, 0])) < 0.05 and float(np.ptp(root_after[:, 2])) < 0.05


def test_the_character_never_teleports(all_runs: list[SimRun], record_property) -> None:
    """Between two ``character_state`` samples the root moves at walking pace at most."""
    worst_step = worst_turn = 0.0
    for run in all_runs:
        states = run.states
        step = np.linalg.norm(np.diff(states.root, axis=0), axis=1)
        turn = np.abs((np.diff(states.heading_deg) + 180.0) % 360.0 - 180.0)
        worst_step = max(worst_step, float(step.max()))
        worst_turn = max(worst_turn, float(turn.max()))
    report(record_property, "max_root_move_per_0.1s_m", round(worst_step, 4))
    report(record_property, "max_heading_change_per_0.1s_deg", round(worst_turn, 2))
    assert worst_step <= 0.06  # 0.6 m/s: a 0.3 m step in 1.5 s peaks near 0.4 m/s
    assert worst_turn <= 10.0  # 100 °/s: a 45° turn in 1.6 s peaks near 60 °/s


# ------------------------------------------------------------------------------ the log


def test_character_state_is_logged_every_tenth_of_a_second(all_runs: list[SimRun]) -> None:
    for run in all_runs:
        t = run.states.t
        assert len(t) >= 10 * run.seconds
        assert t[0] == 0.0 and t[-1] == pytest.approx(run.seconds)
        assert float(np.max(np.diff(t))) <= 0.1 + FRAME
        norms = np.linalg.norm(run.states.gaze, axis=1)
        assert np.allclose(norms, 1.0, atol=1e-3)


def test_the_same_seed_gives_the_same_events(runs: Callable[[str], SimRun], tmp_path: Path) -> None:
    scenario, _, seed = RUNS["listening"]
    a = run_scenario(scenario, 20.0, tmp_path / "a", seed=seed)
    b = run_scenario(scenario, 20.0, tmp_path / "b", seed=seed)
    other = run_scenario(scenario, 20.0, tmp_path / "other", seed=seed + 100)
    events_a = (a.folder / "events.jsonl").read_bytes()
    assert events_a == (b.folder / "events.jsonl").read_bytes()
    assert (a.folder / "tracker.tsv").read_bytes() == (b.folder / "tracker.tsv").read_bytes()
    assert events_a != (other.folder / "events.jsonl").read_bytes()

    # the module's 150 s run with that seed begins with the same events: a run does not
    # depend on how long it is going to be
    def prefix(run: SimRun) -> Iterator[Any]:
        return (e.to_record() for e in run.events if e.t < 19.95)

    assert list(prefix(a)) == list(prefix(runs("listening")))
    kinds = {e.type for e in a.events}
    assert {"blink", "gaze", "nod", "character_state", "participant_speaking"} <= kinds
    assert math.isclose(a.events[-1].t, 20.0)

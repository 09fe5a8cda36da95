"""Automatic smiling: the rate, the envelope, and no smiles while the character speaks."""

from __future__ import annotations

import math

import numpy as np
import pytest

from woz_app.behaviour.automatic import CHARACTER_SPEAKING, DecisionLog, ParameterError
from woz_app.behaviour.smile import Smile, xml_tags
from woz_app.motion import BehaviourError, Input, MotionError, parse_behaviour

FPS = 90.0


def _smile(seed: int = 1, **options: object) -> Smile:
    values = options.pop("values", None)
    s = Smile(values, decisions=DecisionLog(100_000), **options)  # type: ignore[arg-type]
    s.seed(seed)
    return s


def _run(s: Smile, seconds: float, start: float = 0.0, fps: float = FPS) -> np.ndarray:
    n = round(seconds * fps)
    out = np.empty(n)
    for k in range(n):
        out[k] = s.sample(start + k / fps).weight(s.morph)
    return out


def _speech_schedule(seed: int, seconds: float) -> list[tuple[float, float]]:
    """Random utterances: 1–8 s of speech, 2–20 s apart."""
    rng = np.random.default_rng(seed)
    out, t = [], float(rng.uniform(0, 5))
    while t < seconds:
        length = float(rng.uniform(1, 8))
        out.append((t, t + length))
        t += length + float(rng.uniform(2, 20))
    return out


def _speaking_input(schedule: list[tuple[float, float]]) -> Input:
    signal = Input(CHARACTER_SPEAKING, 0.0, history=100_000)
    for a, b in schedule:
        signal.feed(a, 1.0)
        signal.feed(b, 0.0)
    return signal


def _speaks(schedule: list[tuple[float, float]], t: float) -> bool:
    return any(a <= t < b for a, b in schedule)


# ---------------------------------------------------------------------- rate
def test_default_rate_over_ten_minutes() -> None:
    s = _smile(3)
    _run(s, 600.0)
    smiles = s.decisions.drain()
    assert len(smiles) / 10.0 == pytest.approx(2.5, rel=0.3)
    assert all(d.type == "smile" and d.behaviour == "smile" for d in smiles)


@pytest.mark.parametrize("rate", [1.0, 3.0, 8.0])
def test_rate_follows_the_parameter(rate: float) -> None:
    s = _smile(4, values={"rate_per_min": rate})
    _run(s, 7200.0, fps=10.0)  # two hours
    assert len(s.decisions.drain()) / 120.0 == pytest.approx(rate, rel=0.25)


def test_rate_zero_means_no_smiles_until_raised() -> None:
    s = _smile(5, values={"rate_per_min": 0.0})
    assert _run(s, 300.0).max() == 0.0
    assert s.decisions.drain() == []
    s.set_parameter("rate_per_min", 6.0)
    _run(s, 300.0, start=300.0)
    assert len(s.decisions.drain()) / 5.0 == pytest.approx(6.0, rel=0.3)


def test_rate_changes_live() -> None:
    s = _smile(6, values={"rate_per_min": 1.0})
    _run(s, 900.0, fps=30.0)
    before = len(s.decisions.drain()) / 15.0
    s.set_parameter("rate_per_min", 6.0)
    _run(s, 900.0, start=900.0, fps=30.0)
    after = len(s.decisions.drain()) / 15.0
    assert before == pytest.approx(1.0, rel=0.35)
    assert after == pytest.approx(6.0, rel=0.2)


# ---------------------------------------------------------------------- envelope
def test_a_smile_rises_holds_and_falls_smoothly() -> None:
    s = _smile(2, values={"rate_per_min": 1.0}, variation=0.0)
    w = _run(s, 200.0)
    first = s.decisions.drain()[0]
    assert first.fields["weight"] == pytest.approx(0.6)
    assert first.fields["duration_s"] == pytest.approx(0.5 + 1.5 + 0.8)
    k0 = round(first.t * FPS)
    window = w[k0 : k0 + round(4 * FPS)]
    on = np.flatnonzero(window > 0.0)
    assert (on[-1] - on[0] + 2) / FPS == pytest.approx(2.8, abs=2 / FPS)
    assert window.max() == pytest.approx(0.6)
    assert np.count_nonzero(np.isclose(window, 0.6)) / FPS == pytest.approx(1.5, abs=3 / FPS)
    steps = np.abs(np.diff(w))
    assert steps.max() < 0.6 * 1.5 / (0.5 * FPS) + 1e-9  # smoothstep's steepest slope, attack


def test_peaks_vary_around_the_intensity() -> None:
    s = _smile(7, values={"rate_per_min": 8.0, "intensity": 0.5})
    _run(s, 1800.0, fps=30.0)
    peaks = np.array([d.fields["weight"] for d in s.decisions.drain()])
    assert peaks.mean() == pytest.approx(0.5, abs=0.03)
    assert 0.05 < peaks.std() < 0.15  # variation 0.2 of 0.5
    assert peaks.min() >= 0.0 and peaks.max() <= 1.0


def test_only_the_smile_morph_is_driven() -> None:
    s = _smile(2, morph="relaxed", values={"rate_per_min": 10.0})
    poses = [s.sample(k / FPS) for k in range(round(30 * FPS))]
    assert all(p.morphs == {"relaxed"} and not p.joints for p in poses)
    assert max(p.weight("relaxed") for p in poses) > 0.3


# ---------------------------------------------------------------------- speech
@pytest.mark.parametrize("seed", [1, 2])
def test_no_smile_starts_while_the_character_speaks(seed: int) -> None:
    schedule = _speech_schedule(seed, 1200.0)
    s = _smile(seed, speaking=_speaking_input(schedule), values={"rate_per_min": 6.0})
    weights = _run(s, 1200.0)
    smiles = s.decisions.drain()
    assert len(smiles) > 40
    assert not any(_speaks(schedule, d.t) for d in smiles)
    # while speaking the weight never rises, and a smile in progress is gone release_s in
    for a, b in schedule:
        ka, kb = math.ceil(a * FPS), math.ceil(b * FPS)
        inside = weights[ka:kb]
        assert np.all(np.diff(inside) <= 1e-12)
        gone = weights[math.ceil((a + 0.8) * FPS) : kb]
        assert np.all(gone == 0.0)
    # speech lowers the rate (smiles due during speech are skipped)
    speaking_share = sum(b - a for a, b in schedule) / 1200.0
    assert len(smiles) / 20.0 < 6.0 * (1.0 - 0.5 * speaking_share)


def test_a_smile_in_progress_releases_when_speech_starts() -> None:
    s0 = _smile(2, values={"rate_per_min": 1.0}, variation=0.0)
    _run(s0, 200.0)
    t_smile = s0.decisions.drain()[0].t
    t_speech = t_smile + 0.3  # during the attack
    speaking = Input("talk")
    speaking.feed(t_speech, 1.0)
    s = _smile(2, speaking=speaking, values={"rate_per_min": 1.0}, variation=0.0)
    w = _run(s, t_smile + 3.0)
    k = math.ceil(t_speech * FPS)
    assert 0.0 < w[k] < 0.6
    assert np.all(np.diff(w[k:]) <= 1e-12)  # from the first frame with speech: a release
    assert w[k + round(0.8 * FPS) + 1] == 0.0
    assert np.abs(np.diff(w)).max() < 0.05


def test_without_suppression_smiles_start_during_speech() -> None:
    schedule = [(0.0, 1200.0)]
    s = _smile(
        3,
        speaking=_speaking_input(schedule),
        suppress_while_speaking=False,
        values={"rate_per_min": 6.0},
    )
    _run(s, 600.0, fps=30.0)
    assert len(s.decisions.drain()) / 10.0 == pytest.approx(6.0, rel=0.3)


def test_nan_speech_reads_as_silence() -> None:
    speaking = Input("talk")
    speaking.feed(0.0, math.nan)
    s = _smile(3, speaking=speaking, values={"rate_per_min": 6.0})
    _run(s, 120.0)
    assert len(s.decisions.drain()) > 3


# ---------------------------------------------------------------------- live control
def test_switching_off_fades_within_the_fade_time_and_stops_smiling() -> None:
    s = _smile(9, values={"rate_per_min": 10.0})
    t_off = None
    after: list[tuple[float, float]] = []
    for k in range(round(120 * FPS)):
        t = k / FPS
        w = s.sample(t).weight("happy")
        if t_off is None and w > 0.3:
            t_off = t
            s.set_parameter("enabled", 0.0, t)
        elif t_off is not None:
            after.append((t, w))
    assert t_off is not None
    assert max(w for t, w in after if t < t_off + s.enable_fade_s) > 0.0
    assert all(w == 0.0 for t, w in after if t >= t_off + s.enable_fade_s)
    assert all(d.t <= t_off for d in s.decisions.drain())


@pytest.mark.parametrize(
    ("name", "value"),
    [
        ("rate_per_min", -1.0),
        ("rate_per_min", 11.0),
        ("intensity", 1.2),
        ("attack_s", 0.0),
        ("hold_s", 31.0),
        ("release_s", math.inf),
        ("mood", 1.0),
    ],
)
def test_bad_parameters_are_refused(name: str, value: float) -> None:
    with pytest.raises(ParameterError, match=name):
        Smile().set_parameter(name, value)


@pytest.mark.parametrize(
    ("options", "needle"),
    [
        ({"morph": ""}, "morph"),
        ({"variation": -0.1}, "variation"),
        ({"min_interval_s": math.nan}, "min_interval_s"),
    ],
)
def test_bad_constructor_keywords(options: dict[str, object], needle: str) -> None:
    with pytest.raises(MotionError, match=needle):
        Smile(**options)  # type: ignore[arg-type]


# ---------------------------------------------------------------------- determinism, live state
def _decisions(seed: int) -> list[tuple[float, object]]:
    s = _smile(seed, values={"rate_per_min": 6.0})
    _run(s, 300.0, fps=30.0)
    return [(d.t, d.fields["weight"]) for d in s.decisions.drain()]


def test_same_seed_same_smiles_other_seed_other_smiles() -> None:
    assert _decisions(31) == _decisions(31)
    assert _decisions(31) != _decisions(32)


def test_an_earlier_time_is_clamped_and_restart_starts_afresh() -> None:
    s = _smile(2, values={"rate_per_min": 10.0}, variation=0.0)
    _run(s, 60.0)
    t = s.decisions.drain()[-1].t + 1.0
    at = s.sample(t).weight("happy")
    assert at > 0.0
    assert s.sample(t - 30.0).weight("happy") == at
    assert s.decisions.drain() == []
    s.restart()
    assert s.sample(0.0).weight("happy") == 0.0
    _run(s, 60.0)
    assert len(s.decisions.drain()) > 3


# ---------------------------------------------------------------------- XML
def _parse(body: str, log: DecisionLog, seed: int | None = None):  # type: ignore[no-untyped-def]
    return parse_behaviour(
        f'<Behaviour version="1">{body}</Behaviour>', seed=seed, tags=xml_tags(log)
    )


def test_the_tag_reads_character_speaking_by_default() -> None:
    log = DecisionLog(10_000)
    beh = _parse('<Smile name="main" rate_per_min="6" intensity="0.4"/>', log)
    assert beh.inputs == frozenset({CHARACTER_SPEAKING})
    main = beh.main
    beh.feed(CHARACTER_SPEAKING, 0.0, 1.0)
    for k in range(round(120 * FPS)):
        main.sample(k / FPS)
    assert log.drain() == []  # speaking the whole time
    beh.feed(CHARACTER_SPEAKING, 120.0, 0.0)
    for k in range(round(120 * FPS)):
        main.sample(120.0 + k / FPS)
    smiles = log.drain()
    assert len(smiles) > 5
    assert all(d.behaviour == "main" for d in smiles)


@pytest.mark.parametrize(
    ("attrs", "inputs"),
    [
        ('speaking="$talking"', {"talking"}),
        ('suppress_while_speaking="false"', set()),
        ('speaking="0"', set()),
    ],
)
def test_the_speaking_attribute(attrs: str, inputs: set[str]) -> None:
    beh = _parse(f'<Smile name="main" {attrs}/>', DecisionLog())
    assert beh.inputs == frozenset(inputs)
    beh.main.sample(0.0)


def test_the_example_loads() -> None:
    (spec,) = xml_tags(DecisionLog())
    beh = _parse(spec.example + '<Zero name="main"/>', DecisionLog())
    smile = beh["smile"]
    smile.sample(0.5)
    assert CHARACTER_SPEAKING in beh.inputs


def test_xml_seed_reproduces_the_smiles() -> None:
    def run(seed: int) -> list[float]:
        log = DecisionLog(10_000)
        main = _parse('<Smile name="main" rate_per_min="8"/>', log, seed=seed).main
        for k in range(120 * 30):
            main.sample(k / 30)
        return [d.t for d in log.drain()]

    assert run(3) == run(3)
    assert run(3) != run(4)


@pytest.mark.parametrize(
    ("attrs", "attribute"),
    [
        ('intensity="2"', "intensity"),
        ('rate_per_min="often"', "rate_per_min"),
        ('attack_s="0"', "attack_s"),
        ('morph="a b"', "morph"),
        ('variation="-1"', "variation"),
        ('variation="3"', "variation"),
        ('min_interval_s="1000"', "min_interval_s"),
        ('suppress_while_speaking="no"', "suppress_while_speaking"),
        ('suppress_while_speaking="false" speaking="$talk"', "speaking"),
        ('grin="1"', "grin"),
    ],
)
def test_a_bad_attribute_is_named(attrs: str, attribute: str) -> None:
    with pytest.raises(BehaviourError) as info:
        _parse(f'<Smile name="main" {attrs}/>', DecisionLog())
    assert info.value.attribute == attribute

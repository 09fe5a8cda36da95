"""Random values on attributes fixed at construction: drawn once per instance, reproducibly."""

from __future__ import annotations

import pytest

from woz_app.motion import BehaviourError, parse_behaviour

DOC = """<Behaviour version="1" seed="{seed}">
  <Keyframes name="a" interpolation="linear">
    <Key t="0" morph="blink" value="0"/><Key t="1" morph="blink" value="1"/>
  </Keyframes>
  <Sequence name="main" blend="{blend}">
    <Use name="a"/>
    <Use name="a"/>
  </Sequence>
</Behaviour>"""


def _duration(seed: int, blend: str) -> float:
    return parse_behaviour(DOC.format(seed=seed, blend=blend)).main.duration


def test_uniform_blend_is_drawn_within_its_range_and_sets_the_duration() -> None:
    # duration = 2·1 s − blend, so the draw is visible in the duration
    for seed in range(8):
        blend = 2.0 - _duration(seed, "uniform(0.1, 0.4)")
        assert 0.1 <= blend <= 0.4


def test_the_same_seed_draws_the_same_value_and_another_seed_usually_not() -> None:
    assert _duration(3, "uniform(0.1, 0.4)") == _duration(3, "uniform(0.1, 0.4)")
    draws = {_duration(s, "uniform(0.1, 0.4)") for s in range(8)}
    assert len(draws) > 1


def test_normal_draws_of_a_length_are_clamped_at_zero() -> None:
    for seed in range(8):
        assert _duration(seed, "normal(-5, 0.1)") == pytest.approx(2.0)


def test_each_use_copy_draws_its_own_value() -> None:
    doc = """<Behaviour version="1" seed="1">
      <Keyframes name="a" interpolation="linear">
        <Key t="0" morph="blink" value="0"/><Key t="1" morph="blink" value="1"/>
      </Keyframes>
      <Sequence name="s" blend="uniform(0.05, 0.45)"><Use name="a"/><Use name="a"/></Sequence>
      <Override name="main"><Use name="s"/><Use name="s"/></Override>
    </Behaviour>"""
    behaviour = parse_behaviour(doc)
    durations = {behaviour["s"].duration for _ in range(6)}
    assert len(durations) > 1


def test_round_trip_keeps_the_random_text() -> None:
    behaviour = parse_behaviour(DOC.format(seed=2, blend="uniform(0.1, 0.4)"))
    text = behaviour.to_xml()
    assert 'blend="uniform(0.1, 0.4)"' in text
    again = parse_behaviour(text)
    assert again.main.duration == behaviour.main.duration


def test_attributes_without_once_still_refuse_random_values() -> None:
    with pytest.raises(BehaviourError, match="cannot be random"):
        parse_behaviour(
            '<Behaviour version="1"><Loop name="main" count="uniform(1, 3)"><Zero/></Loop>'
            "</Behaviour>"
        )

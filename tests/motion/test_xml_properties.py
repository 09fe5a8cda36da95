"""Property: for random behaviour trees, load → save → load gives the same samples."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.motion.helpers import assert_pose_close
from woz_app.motion import parse_behaviour

num = st.floats(0.05, 3.0, allow_nan=False).map(lambda x: f"{x:.3f}")
duration = st.one_of(
    num,
    st.tuples(num, num).map(lambda ab: f"uniform({min(ab)}, {max(ab)})"),
    st.tuples(num, st.floats(0, 0.3)).map(lambda ms: f"normal({ms[0]}, {ms[1]:.3f})"),
)


@st.composite
def keyframes(draw: st.DrawFn) -> str:
    ticks = draw(st.lists(st.integers(0, 12), min_size=1, max_size=4, unique=True))
    times = sorted(0.17 * k for k in ticks)
    interp = draw(st.sampled_from(["cubic", "linear", "step"]))
    keys = "".join(
        f'<Key t="{t:.4f}" joint="head" euler="{10 * i} {-5 * i} 0"/>'
        f'<Key t="{t:.4f}" morph="blink" value="{(i % 2):d}"/>'
        for i, t in enumerate(times)
    )
    return f'<Keyframes interpolation="{interp}">{keys}</Keyframes>'


leaf = st.one_of(duration.map(lambda d: f'<Zero duration="{d}"/>'), keyframes())


def branches(kids: st.SearchStrategy[str]) -> st.SearchStrategy[str]:
    two = st.tuples(kids, kids)
    many = st.lists(kids, min_size=1, max_size=3).map("".join)
    weight = st.floats(0, 1).map(lambda w: f"{w:.3f}")
    return st.one_of(
        st.tuples(num, many).map(
            lambda x: f'<Sequence blend="{float(x[0]) / 4:.3f}">{x[1]}</Sequence>'
        ),
        st.tuples(weight, two).map(lambda x: f'<Blend weight="{x[0]}">{x[1][0]}{x[1][1]}</Blend>'),
        many.map(lambda k: f"<Add>{k}</Add>"),
        many.map(lambda k: f"<Override>{k}</Override>"),
        st.tuples(st.integers(1, 3), kids).map(lambda x: f'<Loop count="{x[0]}">{x[1]}</Loop>'),
        kids.map(lambda k: f"<Loop>{k}</Loop>"),
        st.tuples(num, kids).map(lambda x: f'<TimeScale factor="{x[0]}">{x[1]}</TimeScale>'),
        st.tuples(num, kids).map(lambda x: f'<Scale factor="{x[0]}">{x[1]}</Scale>'),
        st.tuples(duration, kids).map(lambda x: f'<TimeOffset offset="{x[0]}">{x[1]}</TimeOffset>'),
        kids.map(lambda k: f'<Mask joints="head" root="true">{k}</Mask>'),
        many.map(lambda k: f"<RandomChoice>{k}</RandomChoice>"),
    )


trees = st.recursive(leaf, branches, max_leaves=6)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(tree=trees, seed=st.integers(0, 2**31 - 1))
def test_round_trip_random_trees(tree: str, seed: int) -> None:
    cut = len(tree.split(" ")[0].split(">")[0].split("/")[0])  # end of "<Tag"
    main = tree[:cut] + ' name="main"' + tree[cut:]
    text = f'<Behaviour version="1" seed="{seed}">{main}</Behaviour>'
    first = parse_behaviour(text)
    second = parse_behaviour(first.to_xml())
    again = parse_behaviour(text)
    for t in np.arange(0.0, 8.0, 1 / 15):
        a, b = again.main.sample(float(t)), second.main.sample(float(t))
        assert_pose_close(a, b, atol=1e-12)

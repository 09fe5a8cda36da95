from __future__ import annotations

import numpy as np
import pytest

from woz_app.motion import ChannelLayout, MotionError, Pose


def test_with_layout_reindexes_by_name() -> None:
    p = Pose.from_channels(rotations={"head": [0, 0.1, 0, 1]}, weights={"blink": 0.5})
    wide = ChannelLayout.standard().extended(["tail"], ["custom"])
    q = p.with_layout(wide)
    assert q.layout is wide and q.joints == {"head"} and q.weight("blink") == 0.5
    np.testing.assert_allclose(q.rotation("head"), p.rotation("head"))
    assert p.with_layout(p.layout) is p
    r = Pose.from_channels(weights={"custom": 1.0}, layout=wide)
    with pytest.raises(MotionError, match="custom"):
        r.with_layout(ChannelLayout.standard())


def test_fast_flags_and_neutral_invariant() -> None:
    empty = Pose.empty()
    assert not empty.any_joint and not empty.any_morph
    n = Pose.neutral()
    assert n.any_joint and n.any_morph and n.has_root
    p = Pose.from_channels(weights={"aa": 0.3})
    assert p.any_morph and not p.any_joint
    undefined = ~p.joint_mask
    np.testing.assert_array_equal(p.rotations[undefined], np.tile([0, 0, 0, 1.0], (55, 1)))

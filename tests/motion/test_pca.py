"""PCA of clips in log-map space (after Piavca's EigenMotion)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from woz_app.motion import PCA, Curve, Keyframes, MotionError, PCAModel, quat
from woz_app.motion.pca import karcher_mean


def wavy_clip(phase: float = 0.0, name: str = "c") -> Keyframes:
    ts = np.linspace(0.0, 2.0, 11)
    return Keyframes.from_keys(
        rotations={
            "head": [
                (t, quat.from_euler([20 * math.sin(3 * t + phase), 10 * math.cos(2 * t), 5 * t]))
                for t in ts
            ],
            "neck": [(t, quat.from_euler([5 * t, 0, 3 * math.sin(t + phase)])) for t in ts],
        },
        weights={"blink": [(t, math.sin(t + phase) ** 2) for t in ts]},
        name=name,
    )


def test_reconstructs_each_frame_from_its_own_weights() -> None:
    clip = wavy_clip()
    model = PCAModel.fit([clip], variance=1.0)
    for t in np.linspace(0.0, 2.0, 23):
        pose = clip.sample(float(t))
        back = model.reconstruct(model.project(pose))
        for joint in ("head", "neck"):
            assert float(quat.angle(pose.rotation(joint), back.rotation(joint))) < 1e-6
        assert back.weight("blink") == pytest.approx(pose.weight("blink"), abs=1e-6)


def test_pca_motion_with_weight_signal_replays_the_clip() -> None:
    clip = wavy_clip()
    model = PCAModel.fit([clip], variance=1.0)
    ts = np.linspace(0.0, 2.0, 81)
    weights = np.array([model.project(clip.sample(float(t))) for t in ts])
    motion = PCA(model, Curve(ts, weights, "linear"))
    assert motion.duration == pytest.approx(2.0)
    for t in ts[::4]:
        a, b = clip.sample(float(t)), motion.sample(float(t))
        assert float(quat.angle(a.rotation("head"), b.rotation("head"))) < 1e-6
    per_component = PCA(model, [Curve(ts, weights[:, i]) for i in range(model.n_components)])
    assert (
        float(
            quat.angle(
                per_component.sample(1.0).rotation("head"), clip.sample(1.0).rotation("head")
            )
        )
        < 1e-6
    )


def test_zero_weights_give_the_mean_and_components_are_ordered() -> None:
    model = PCAModel.fit([wavy_clip(0.0), wavy_clip(1.0)], variance=0.99)
    assert np.all(np.diff(model.explained) <= 1e-12)
    assert float(np.sum(model.explained)) >= 0.99 - 1e-9
    assert np.allclose(model.components @ model.components.T, np.eye(model.n_components), atol=1e-9)
    mean_pose = PCA(model).sample(0.0)
    assert math.isinf(PCA(model).duration)
    assert mean_pose.root_position is not None and not mean_pose.has_root
    assert np.allclose(np.linalg.norm(mean_pose.rotations, axis=1), 1.0)


def test_components_limit_and_errors() -> None:
    model = PCAModel.fit([wavy_clip()], components=2)
    assert model.n_components == 2
    with pytest.raises(MotionError):
        PCA(model, [1.0, 2.0, 3.0])
    with pytest.raises(MotionError):
        PCAModel.fit([wavy_clip()], variance=0.0)
    with pytest.raises(MotionError):
        PCAModel.fit([], components=1)


def test_karcher_mean_of_symmetric_rotations() -> None:
    q = quat.from_euler([[30, 0, 0], [-30, 0, 0], [0, 0, 0]])
    assert float(quat.angle(karcher_mean(q), quat.identity(1)[0])) < 1e-9
    flipped = q.copy()
    flipped[0] *= -1  # sign does not matter
    assert float(quat.angle(karcher_mean(flipped), quat.identity(1)[0])) < 1e-9

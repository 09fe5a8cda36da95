from __future__ import annotations

import numpy as np
import pytest

from woz_app.render import OrbitCamera, look_at


def test_default_yaw_zero_camera_faces_the_character():
    cam = OrbitCamera(target=(0, 1, 0), yaw_deg=0, pitch_deg=0, distance_m=3)
    np.testing.assert_allclose(cam.eye, [0, 1, 3], atol=1e-12)
    pose = cam.pose()
    np.testing.assert_allclose(-pose[:3, 2], [0, 0, -1], atol=1e-12)  # looks down −Z
    np.testing.assert_allclose(pose[:3, 1], [0, 1, 0], atol=1e-12)


@pytest.mark.parametrize("yaw", [-170, -45, 0, 30, 90, 179])
@pytest.mark.parametrize("pitch", [-60, 0, 45])
def test_pose_is_a_rigid_look_at_the_target(yaw, pitch):
    cam = OrbitCamera(target=(0.5, 1.0, -0.2), yaw_deg=yaw, pitch_deg=pitch, distance_m=2.5)
    pose = cam.pose()
    r = pose[:3, :3]
    np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(r) == pytest.approx(1.0)
    to_target = np.asarray(cam.target) - cam.eye
    np.testing.assert_allclose(-r[:, 2], to_target / np.linalg.norm(to_target), atol=1e-12)
    assert np.linalg.norm(to_target) == pytest.approx(2.5)


def test_orbit_zoom_and_clamps():
    cam = OrbitCamera(yaw_deg=0, pitch_deg=0, distance_m=3)
    assert cam.orbited(10, 0).yaw_deg == pytest.approx(-4.0)
    assert cam.orbited(0, 10_000).pitch_deg == 85.0
    assert cam.orbited(0, -10_000).pitch_deg == -85.0
    assert cam.zoomed(1).distance_m == pytest.approx(2.7)
    assert cam.zoomed(-1000).distance_m == 30.0 and cam.zoomed(1000).distance_m == 0.3
    assert -180 <= cam.orbited(1000, 0).yaw_deg < 180


def test_pan_moves_target_in_the_view_plane():
    cam = OrbitCamera(target=(0, 1, 0), yaw_deg=0, pitch_deg=0, distance_m=3)
    moved = cam.panned(0.5, 0.25)
    np.testing.assert_allclose(moved.target, [0.5, 1.25, 0.0], atol=1e-12)


def test_look_at_rejects_degenerate_views():
    with pytest.raises(ValueError):
        look_at((0, 0, 0), (0, 0, 0))
    with pytest.raises(ValueError):
        look_at((0, 0, 0), (0, 5, 0))

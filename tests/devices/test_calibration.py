"""The tracker → scene calibration: applying, fitting, files."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from woz_app.devices import Calibration, CalibrationError
from woz_app.errors import InputLimitError

HALF = math.sqrt(0.5)

# calibration, tracker position -> scene position
POSITIONS = {
    "identity": (Calibration(), (1.0, 2.0, 3.0), (1.0, 2.0, 3.0)),
    "millimetres": (Calibration(scale=0.001), (1000.0, 1600.0, -500.0), (1.0, 1.6, -0.5)),
    "Z up, right-handed": (Calibration(axes=("x", "z", "-y")), (1.0, 2.0, 1.6), (1.0, 1.6, -2.0)),
    "left-handed, Y up": (Calibration(axes=("x", "y", "-z")), (1.0, 1.6, 2.0), (1.0, 1.6, -2.0)),
    "yaw 90° then move": (
        Calibration(rotation=(0.0, HALF, 0.0, HALF), translation=(0.0, 0.0, 1.0)),
        (0.0, 1.6, 1.0),  # +Z turns to +X
        (1.0, 1.6, 1.0),
    ),
    "all of it": (
        Calibration(
            scale=2.0,
            rotation=(0.0, HALF, 0.0, HALF),
            translation=(1.0, 0.0, 0.0),
            axes=("y", "x", "z"),
        ),
        (0.0, 0.0, 1.0),  # swap: (0, 0, 1); scale: (0, 0, 2); yaw: (2, 0, 0); move: (3, 0, 0)
        (3.0, 0.0, 0.0),
    ),
}


@pytest.mark.parametrize("calibration, tracker, scene", POSITIONS.values(), ids=POSITIONS.keys())
def test_positions_map_to_scene_space(calibration, tracker, scene) -> None:
    assert calibration.apply_position(tracker) == pytest.approx(scene, abs=1e-12)


def rotation_of(q) -> Rotation:
    return Rotation.from_quat(q)


# calibration, tracker orientation -> scene orientation (as rotations: q and -q are equal)
ORIENTATIONS = {
    "identity": (Calibration(), (0.0, HALF, 0.0, HALF), (0.0, HALF, 0.0, HALF)),
    "scale and translation change nothing": (
        Calibration(scale=0.001, translation=(5.0, 5.0, 5.0)),
        (HALF, 0.0, 0.0, HALF),
        (HALF, 0.0, 0.0, HALF),
    ),
    "turning about tracker up (z) is turning about scene up (y)": (
        Calibration(axes=("x", "z", "-y")),
        (0.0, 0.0, HALF, HALF),
        (0.0, HALF, 0.0, HALF),
    ),
    "a mirror flips the sense of turning": (
        Calibration(axes=("x", "y", "-z")),
        (0.0, HALF, 0.0, HALF),  # 90° about y in a left-handed frame
        (0.0, -HALF, 0.0, HALF),
    ),
    "the rotation applies to orientations too": (
        Calibration(rotation=(0.0, HALF, 0.0, HALF)),
        (0.0, 0.0, 0.0, 1.0),
        (0.0, HALF, 0.0, HALF),
    ),
}


@pytest.mark.parametrize(
    "calibration, tracker, scene", ORIENTATIONS.values(), ids=ORIENTATIONS.keys()
)
def test_orientations_map_to_scene_space(calibration, tracker, scene) -> None:
    got = calibration.apply_orientation(tracker)
    assert math.isclose(math.hypot(*got), 1.0)
    assert (rotation_of(got) * rotation_of(scene).inv()).magnitude() < 1e-9


def test_an_orientation_moves_the_way_positions_do() -> None:
    """A head's forward axis, mapped via its orientation, equals the mapped direction."""
    calibration = Calibration(
        scale=3.0, rotation=(0.1, 0.7, -0.2, 0.6), axes=("z", "-x", "y"), translation=(1, 2, 3)
    )
    head = Rotation.from_euler("xyz", [10, 40, -25], degrees=True)
    forward = np.array([0.0, 0.0, 1.0])
    tracker_dir = head.apply(forward)
    origin = np.array(calibration.apply_position((0.0, 0.0, 0.0)))
    mapped = np.array(calibration.apply_position(tuple(tracker_dir))) - origin
    mapped /= np.linalg.norm(mapped)
    # the head's own forward axis in the swapped convention is A·forward
    a_forward = np.array(Calibration(axes=("z", "-x", "y")).apply_position(tuple(forward)))
    scene_head = Rotation.from_quat(calibration.apply_orientation(tuple(head.as_quat())))
    assert scene_head.apply(a_forward) == pytest.approx(mapped, abs=1e-9)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"scale": 0.0}, "scale must be positive"),
        ({"scale": -1.0}, "scale must be positive"),
        ({"scale": math.nan}, "finite"),
        ({"rotation": (0.0, 0.0, 0.0, 0.0)}, "zero"),
        ({"translation": (0.0, math.inf, 0.0)}, "finite"),
        ({"translation": (0.0, 1e7, 0.0)}, "max_coordinate"),
        ({"axes": ("x", "x", "z")}, "twice"),
        ({"axes": ("x", "y", "w")}, "not x, y or z"),
        ({"axes": ("x", "y", "--z")}, "not x, y or z"),
    ],
)
def test_bad_calibrations_are_refused(kwargs, message) -> None:
    with pytest.raises(CalibrationError, match=message):
        Calibration(**kwargs)


# ---------------------------------------------------------------------- fitting
def test_fit_recovers_a_known_transform() -> None:
    truth = Calibration(
        scale=0.001,
        rotation=tuple(Rotation.from_euler("y", 35, degrees=True).as_quat()),
        translation=(0.4, -0.1, 2.0),
        axes=("x", "z", "-y"),
    )
    tracker = np.array([[0, 0, 0], [1000, 0, 0], [0, 1000, 0], [0, 0, 1500], [300, 700, 900]])
    scene = np.array([truth.apply_position(tuple(p)) for p in tracker])
    fitted = Calibration.fit(tracker, scene, axes=("x", "z", "-y"))
    assert fitted.scale == pytest.approx(0.001)
    assert (rotation_of(fitted.rotation) * rotation_of(truth.rotation).inv()).magnitude() < 1e-9
    assert fitted.translation == pytest.approx(truth.translation)
    assert fitted.rms_error_m(tracker, scene) < 1e-9


def test_fit_with_noise_is_close_and_says_how_close() -> None:
    rng = np.random.default_rng(7)
    tracker = rng.uniform(-2, 2, size=(12, 3))
    truth = Calibration(rotation=(0.0, 0.3, 0.0, 0.95), translation=(1.0, 0.0, -1.0))
    scene = np.array([truth.apply_position(tuple(p)) for p in tracker])
    noisy = scene + rng.normal(0, 0.005, size=scene.shape)
    fitted = Calibration.fit(tracker, noisy)
    assert 0.001 < fitted.rms_error_m(tracker, noisy) < 0.01
    assert fitted.translation == pytest.approx(truth.translation, abs=0.02)


def test_fit_without_scale_keeps_metres() -> None:
    tracker = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], dtype=float)
    scene = tracker * 2.0
    assert Calibration.fit(tracker, scene, with_scale=False).scale == 1.0


@pytest.mark.parametrize(
    "tracker, scene, message",
    [
        ([[0, 0, 0], [1, 0, 0]], [[0, 0, 0], [1, 0, 0]], "at least 3"),
        ([[0, 0, 0], [1, 0, 0], [2, 0, 0]], [[0, 0, 0], [1, 0, 0], [2, 0, 0]], "one line"),
        ([[1, 1, 1]] * 4, [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], "one line"),
        ([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 0, 0], [1, 0, 0]], "same N"),
        ([[0, 0], [1, 0], [0, 1]], [[0, 0], [1, 0], [0, 1]], "same N"),
        ([[0, 0, 0], [1, 0, 0], [0, math.nan, 0]], [[0, 0, 0], [1, 0, 0], [0, 1, 0]], "finite"),
        ([["a", 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 0, 0], [1, 0, 0], [0, 1, 0]], "numbers"),
    ],
)
def test_fit_refuses_points_that_cannot_give_a_transform(tracker, scene, message) -> None:
    with pytest.raises(CalibrationError, match=message):
        Calibration.fit(tracker, scene)


def test_a_mirrored_tracker_fits_once_its_axes_are_given() -> None:
    tracker = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 1]], dtype=float)
    scene = tracker * np.array([1.0, 1.0, -1.0])  # left-handed: z flipped
    wrong = Calibration.fit(tracker, scene)
    assert wrong.rms_error_m(tracker, scene) > 0.1  # a rotation cannot undo a mirror
    right = Calibration.fit(tracker, scene, axes=("x", "y", "-z"))
    assert right.rms_error_m(tracker, scene) < 1e-9


finite = st.floats(-5, 5, allow_nan=False, allow_infinity=False)
point = st.tuples(finite, finite, finite)


@given(
    points=st.lists(point, min_size=3, max_size=10),
    rotation=st.tuples(finite, finite, finite, finite),
    scale=st.floats(0.01, 100),
    translation=point,
    axes=st.sampled_from([("x", "y", "z"), ("x", "z", "-y"), ("x", "y", "-z"), ("-z", "x", "y")]),
)
def test_fit_then_apply_gives_the_scene_points_back(
    points, rotation, scale, translation, axes
) -> None:
    tracker = np.array(points)
    centred = tracker - tracker.mean(axis=0)
    spread = np.linalg.svd(centred, compute_uv=False)
    assume(spread[0] > 0.1 and spread[1] > 0.05 * spread[0])  # a real triangle, not a line
    assume(math.hypot(*rotation) > 0.1)
    truth = Calibration(scale=scale, rotation=rotation, translation=translation, axes=axes)
    scene = np.array([truth.apply_position(tuple(p)) for p in tracker])
    fitted = Calibration.fit(tracker, scene, axes=axes)
    mapped = np.array([fitted.apply_position(tuple(p)) for p in tracker])
    assert mapped == pytest.approx(scene, abs=1e-6 * max(1.0, scale))


# ---------------------------------------------------------------------- files
def test_a_file_round_trips(tmp_path) -> None:
    original = Calibration(
        scale=0.001,
        rotation=(0.0, 0.6, 0.0, 0.8),
        translation=(0.5, 0.0, 2.0),
        axes=("x", "z", "-y"),
    )
    path = tmp_path / "calibration.toml"
    path.write_text(original.to_toml())
    assert Calibration.from_file(path) == original


FILES = {
    "empty: the identity": ("", Calibration()),
    "yaw": ("yaw_deg = 90.0\n", Calibration(rotation=(0.0, HALF, 0.0, HALF))),
    "scale and axes": (
        'scale = 0.001\naxes = ["x", "z", "-y"]\n',
        Calibration(scale=0.001, axes=("x", "z", "-y")),
    ),
    "integers are numbers": ("translation = [1, 0, 2]\n", Calibration(translation=(1, 0, 2))),
}


@pytest.mark.parametrize("text, expected", FILES.values(), ids=FILES.keys())
def test_files_give_calibrations(tmp_path, text, expected) -> None:
    path = tmp_path / "c.toml"
    path.write_text(text)
    got = Calibration.from_file(path)
    assert got.scale == pytest.approx(expected.scale)
    assert got.translation == pytest.approx(expected.translation)
    assert got.axes == expected.axes
    assert (rotation_of(got.rotation) * rotation_of(expected.rotation).inv()).magnitude() < 1e-12


def test_a_file_of_points_is_fitted(tmp_path) -> None:
    path = tmp_path / "c.toml"
    path.write_text(
        "tracker_points = [[0, 0, 0], [1000, 0, 0], [0, 0, 1000]]\n"
        "scene_points = [[0, 0, 1], [1, 0, 1], [0, 1, 1]]\n"
        'axes = ["x", "z", "-y"]\n'
    )
    c = Calibration.from_file(path)
    assert c.apply_position((0.0, 0.0, 1000.0)) == pytest.approx((0.0, 1.0, 1.0))
    assert c.scale == pytest.approx(0.001)


BAD_FILES = {
    "not TOML": ("scale = = 1\n", "not a TOML calibration file"),
    "unknown key": ("scael = 1.0\n", "unknown key(s) 'scael'"),
    "a string scale": ('scale = "big"\n', "scale must be a number"),
    "a boolean": ("scale = true\n", "scale must be a number"),
    "short rotation": ("rotation = [0, 0, 1]\n", "rotation must be a list of 4 numbers"),
    "rotation and yaw": ("rotation = [0, 0, 0, 1]\nyaw_deg = 3\n", "rotation or yaw_deg"),
    "points and a scale": (
        "scale = 2\ntracker_points = [[0,0,0]]\nscene_points = [[0,0,0]]\n",
        "either points to fit or scale",
    ),
    "too few points": (
        "tracker_points = [[0,0,0],[1,0,0]]\nscene_points = [[0,0,0],[1,0,0]]\n",
        "at least 3",
    ),
    "axes not a list": ('axes = "xyz"\n', "axes must be a list of 3 strings"),
    "zero scale": ("scale = 0\n", "scale must be positive"),
    "nan": ("scale = nan\n", "scale must be finite"),
    "huge": ("translation = [1e300, 0, 0]\n", "max_coordinate"),
}


@pytest.mark.parametrize("text, message", BAD_FILES.values(), ids=BAD_FILES.keys())
def test_bad_files_give_one_line_naming_the_file(tmp_path, text, message) -> None:
    path = tmp_path / "c.toml"
    path.write_text(text)
    with pytest.raises(CalibrationError) as caught:
        Calibration.from_file(path)
    text_of = str(caught.value)
    assert text_of.startswith(f"{path}: ")
    assert message in text_of
    assert "\n" not in text_of


def test_a_deeply_nested_file_hits_the_depth_limit(tmp_path) -> None:
    path = tmp_path / "c.toml"
    path.write_text("x = " + "[" * 100 + "]" * 100 + "\n")
    with pytest.raises(InputLimitError, match="max_toml_depth"):
        Calibration.from_file(path)

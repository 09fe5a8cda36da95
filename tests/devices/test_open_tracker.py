"""Tracker specs: what each form makes, and one-line errors for the rest."""

from __future__ import annotations

import time

import pytest

from woz_app.devices import (
    Calibration,
    DraggedTracker,
    LslTracker,
    OscTracker,
    ReplayTracker,
    TrackerSpecError,
    open_tracker,
)
from woz_app.errors import InputFileError, WozError

OSC_SPECS = {
    "osc:9000": ("127.0.0.1", 9000, "/participant/head", "x y z"),
    "osc:0": ("127.0.0.1", 0, "/participant/head", "x y z"),
    "osc:0.0.0.0:9001": ("0.0.0.0", 9001, "/participant/head", "x y z"),
    "osc:localhost:9002/vicon/head": ("localhost", 9002, "/vicon/head", "x y z"),
    "osc:9003/a/b?layout=t,x,y,z": ("127.0.0.1", 9003, "/a/b", "t x y z"),
    "osc:[::1]:9004": ("::1", 9004, "/participant/head", "x y z"),
    "  OSC:9005  ": ("127.0.0.1", 9005, "/participant/head", "x y z"),
}


@pytest.mark.parametrize("spec, expected", OSC_SPECS.items(), ids=OSC_SPECS.keys())
def test_osc_specs(spec, expected) -> None:
    source = open_tracker(spec, time.monotonic)
    assert isinstance(source, OscTracker) and not source.running
    assert (source.host, source.port, source.address, str(source.layout)) == expected


LSL_SPECS = {
    "lsl:name=HeadTracker": ("name", "HeadTracker", "x y z"),
    "lsl:type=Mocap": ("type", "Mocap", "x y z"),
    "lsl:type=Mocap?layout=x,y,z,qx,qy,qz,qw": ("type", "Mocap", "x y z qx qy qz qw"),
    "lsl:name=with spaces=and equals": ("name", "with spaces=and equals", "x y z"),
}


@pytest.mark.parametrize("spec, expected", LSL_SPECS.items(), ids=LSL_SPECS.keys())
def test_lsl_specs(spec, expected) -> None:
    source = open_tracker(spec, time.monotonic)
    assert isinstance(source, LslTracker) and not source.running
    assert (source.prop, source.value, str(source.layout)) == expected


def test_the_layout_argument_overrides_the_spec() -> None:
    source = open_tracker("osc:9000?layout=x,y,z", time.monotonic, layout="t x y z")
    assert str(source.layout) == "t x y z"


def test_simulated_and_replay(tmp_path) -> None:
    assert isinstance(open_tracker("simulated", time.monotonic), DraggedTracker)
    (tmp_path / "tracker.tsv").write_text("t\tx\ty\tz\n0\t0\t1.6\t1.2\n")
    source = open_tracker(f"replay:{tmp_path}", time.monotonic)
    assert isinstance(source, ReplayTracker) and source.rows == 1
    with pytest.raises(InputFileError):
        open_tracker(f"replay:{tmp_path / 'missing'}", time.monotonic)


def test_a_calibration_goes_to_osc_and_lsl_only(tmp_path) -> None:
    calibration = Calibration(scale=0.001)
    assert open_tracker("osc:9000", time.monotonic, calibration).calibration is calibration
    assert open_tracker("lsl:name=x", time.monotonic, calibration).calibration is calibration
    assert isinstance(open_tracker("simulated", time.monotonic, Calibration()), DraggedTracker)
    with pytest.raises(TrackerSpecError, match="osc and lsl trackers only"):
        open_tracker("simulated", time.monotonic, calibration)


BAD_SPECS = {
    "": "",
    "serial:/dev/ttyUSB0": "",
    "simulated:fast": "",
    "osc": "",
    "osc:": "",
    "osc:port": "the port is a number",
    "osc:70000": "the port is a number",
    "osc:-1": "the port is a number",
    "osc:" + "9" * 5000: "the port is a number",
    "osc:host:": "the port is a number",
    "osc::9000": "IPv6",
    "osc:::1:9000": "IPv6",
    "osc:[::1]9000": "IPv6",
    "osc:9000/": "an empty OSC address",
    "osc:9000?layout=a,b,c": "unknown field 'a'",
    "osc:9000?layout=x,y": "needs x, y and z",
    "osc:9000?format=x,y,z": "the only option is ?layout=",
    "lsl:": "",
    "lsl:Mocap": "lsl needs name=NAME or type=TYPE",
    "lsl:name=": "lsl needs name=NAME or type=TYPE",
    "lsl:source_id=abc": "lsl needs name=NAME or type=TYPE",
    "lsl:name=x?layout=t,x,y,z": "no 't'",
    "replay:": "",
}


@pytest.mark.parametrize("spec, detail", BAD_SPECS.items(), ids=[s[:30] for s in BAD_SPECS])
def test_bad_specs_say_which_forms_are_accepted(spec, detail) -> None:
    with pytest.raises(TrackerSpecError) as caught:
        open_tracker(spec, time.monotonic)
    message = str(caught.value)
    assert isinstance(caught.value, WozError) and isinstance(caught.value, ValueError)
    assert message.startswith("tracker '")
    assert "expected simulated, osc:[HOST:]PORT[/address], lsl:name=NAME" in message
    assert detail in message
    assert "\n" not in message and len(message) < 400

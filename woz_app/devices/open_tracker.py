"""Making a tracker source from a one-line spec (the desk's and the CLI's ``--tracker``).

Accepted specs::

    simulated                          the wizard drags the participant on the desk
    osc:PORT                           OSC on 127.0.0.1:PORT, address /participant/head
    osc:HOST:PORT[/address]            e.g. osc:0.0.0.0:9000/vicon/head, osc:[::1]:9000
    lsl:name=NAME | lsl:type=TYPE      the first LSL stream with that name or type
    replay:SESSION_DIR                 a recorded session's tracker.tsv

``osc`` and ``lsl`` take a message layout after ``?layout=`` with fields separated by commas
(``osc:9000?layout=t,x,y,z``, ``lsl:type=Mocap?layout=x,y,z,qx,qy,qz,qw``); the ``layout``
argument of :func:`open_tracker` does the same.  The source comes back *not started*: call
``start()`` (which can raise :class:`~woz_app.devices.errors.DeviceOpenError`).

>>> import time
>>> open_tracker("osc:9000/vicon/head", time.monotonic).name
'osc 127.0.0.1:9000 /vicon/head'
>>> open_tracker("serial:/dev/ttyUSB0", time.monotonic)  # doctest: +ELLIPSIS
Traceback (most recent call last):
...
woz_app.devices.errors.TrackerSpecError: tracker 'serial:/dev/ttyUSB0': expected simulated, ...
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from woz_app.devices.calibration import Calibration
from woz_app.devices.dragged_tracker import DraggedTracker
from woz_app.devices.errors import TrackerSpecError
from woz_app.devices.lsl_tracker import LslTracker
from woz_app.devices.message_layout import DEFAULT_LAYOUT, MessageLayout
from woz_app.devices.osc_tracker import DEFAULT_ADDRESS, DEFAULT_HOST, OscTracker
from woz_app.devices.replay_tracker import ReplayTracker
from woz_app.devices.tracker_source import TrackerSource

__all__ = ["TRACKER_SPECS", "open_tracker"]

TRACKER_SPECS = (
    "simulated, osc:[HOST:]PORT[/address], lsl:name=NAME, lsl:type=TYPE or replay:SESSION_DIR "
    "(osc and lsl may end in ?layout=x,y,z,...)"
)
"""The accepted forms, as error messages and ``--help`` name them."""


def _bad(spec: str, detail: str = "") -> TrackerSpecError:
    shown = spec if len(spec) <= 80 else spec[:77] + "..."
    extra = f" ({detail})" if detail else ""
    return TrackerSpecError(f"tracker {shown!r}: expected {TRACKER_SPECS}{extra}")


def open_tracker(
    spec: str,
    now: Callable[[], float],
    calibration: Calibration | None = None,
    *,
    layout: str | None = None,
) -> TrackerSource:
    """Make the (unstarted) tracker source that ``spec`` names.

    Parameters
    ----------
    spec
        One of the forms above.
    now
        The desk clock (s).
    calibration
        Tracker → scene map for ``osc`` and ``lsl`` (``simulated`` and ``replay`` are scene
        space already and refuse one that is not the identity).
    layout
        The message layout for ``osc`` and ``lsl`` (``"t x y z"``); overrides ``?layout=``.

    Raises
    ------
    TrackerSpecError
        A spec of no accepted form, a bad port or layout, a calibration given to a source
        that takes none.
    InputFileError, OutsideFolderError, InputLimitError, TrackerFileError
        ``replay``: the session's ``tracker.tsv`` cannot be read.
    """
    text = spec.strip()
    kind, sep, rest = text.partition(":")
    kind = kind.lower()
    if kind == "simulated" and not sep:
        _no_calibration(text, calibration)
        return DraggedTracker(now)
    if kind == "replay" and rest:
        _no_calibration(text, calibration)
        return ReplayTracker(now, Path(rest))
    if kind not in ("osc", "lsl") or not rest:
        raise _bad(text)
    rest, _, query = rest.partition("?")
    message_layout = _layout(text, query, layout)
    try:
        if kind == "osc":
            host, port, address = _osc_target(text, rest)
            return OscTracker(
                now,
                port,
                host=host,
                address=address,
                layout=message_layout,
                calibration=calibration,
            )
        prop, eq, value = rest.partition("=")
        if prop not in ("name", "type") or not eq or not value:
            raise _bad(text, "lsl needs name=NAME or type=TYPE")
        if prop == "name":
            return LslTracker(now, name=value, layout=message_layout, calibration=calibration)
        return LslTracker(now, stream_type=value, layout=message_layout, calibration=calibration)
    except TrackerSpecError as exc:
        if str(exc).startswith("tracker "):
            raise
        raise _bad(text, str(exc)) from None
    except ValueError as exc:
        raise _bad(text, str(exc)) from None


def _no_calibration(spec: str, calibration: Calibration | None) -> None:
    if calibration is not None and not calibration.is_identity:
        raise _bad(spec, "a calibration applies to osc and lsl trackers only")


def _layout(spec: str, query: str, layout: str | None) -> MessageLayout:
    text = layout
    if text is None and query:
        key, eq, value = query.partition("=")
        if key != "layout" or not eq:
            raise _bad(spec, "the only option is ?layout=x,y,z,...")
        text = value
    if text is None:
        return DEFAULT_LAYOUT
    try:
        return MessageLayout.parse(text)
    except TrackerSpecError as exc:
        raise _bad(spec, str(exc)) from None


def _osc_target(spec: str, rest: str) -> tuple[str, int, str]:
    """``[HOST:]PORT[/address]`` → host, port, address."""
    target, slash, path = rest.partition("/")
    address = "/" + path if slash else DEFAULT_ADDRESS
    if slash and not path:
        raise _bad(spec, "an empty OSC address")
    host = DEFAULT_HOST
    if target.startswith("["):  # [IPv6]:PORT
        inner, bracket, after = target[1:].partition("]")
        if not bracket or not after.startswith(":") or not inner:
            raise _bad(spec, "write an IPv6 host as [::1]:PORT")
        host, port_text = inner, after[1:]
    elif ":" in target:
        host, _, port_text = target.rpartition(":")
        if not host or ":" in host:
            raise _bad(spec, "write an IPv6 host as [::1]:PORT")
    else:
        port_text = target
    if not (port_text.isdigit() and len(port_text) <= 5 and int(port_text) <= 65535):
        raise _bad(spec, "the port is a number from 0 to 65535")
    return host, int(port_text), address

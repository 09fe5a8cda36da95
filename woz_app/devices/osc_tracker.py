"""A tracker that receives OSC messages over UDP (python-osc).

A motion-capture bridge, a phone app or a script sends one OSC message per sample to an
address (default ``/participant/head``) whose arguments follow a
:class:`~woz_app.devices.message_layout.MessageLayout` (default ``x y z``; e.g.
``x y z qx qy qz qw``, or ``t x y z`` with the sender's own time first).  Messages inside
bundles count one by one; bundle time tags are ignored (samples are stamped on arrival).

The server (:class:`pythonosc.osc_server.BlockingOSCUDPServer`) binds to ``127.0.0.1`` unless
told otherwise, so nothing off the machine can feed the participant's position by default.
It is served on the source's thread with ``handle_request`` and a short timeout, so
:meth:`~woz_app.devices.tracker_source.TrackerSource.stop` ends it within that timeout.

Counted as ``malformed`` and dropped, never raised: a datagram that is not OSC or does not
parse, one longer than ``max_packet_bytes``, a message to another address, a message with
the wrong number of arguments or a non-number among them.  With a ``t`` field the device
time orders the samples (UDP can reorder and duplicate datagrams; see
:mod:`~woz_app.devices.tracker_source`).

Latency: a sample is queued as soon as its datagram is read; what the frame loop sees is
bounded by its own frame period (measured on loopback in ``tests/devices``).
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

from pythonosc import osc_packet
from pythonosc.dispatcher import Dispatcher
from pythonosc.osc_server import BlockingOSCUDPServer

from woz_app.devices.calibration import Calibration
from woz_app.devices.errors import DeviceOpenError
from woz_app.devices.message_layout import DEFAULT_LAYOUT, MessageLayout
from woz_app.devices.tracker_source import (
    DEFAULT_CAPACITY,
    DEFAULT_STALE_AFTER_S,
    DropReason,
    TrackerSource,
)

__all__ = ["DEFAULT_ADDRESS", "DEFAULT_HOST", "DEFAULT_MAX_PACKET_BYTES", "OscTracker"]

DEFAULT_HOST = "127.0.0.1"
"""The interface the server binds to unless told otherwise (this machine only)."""
DEFAULT_ADDRESS = "/participant/head"
"""The OSC address of the head's samples."""
DEFAULT_MAX_PACKET_BYTES = 8192
"""Longest datagram accepted (bytes); a tracker message is about 50, a bundle a few hundred."""
_POLL_S = 0.1  # how long one handle_request waits: the longest stop() waits for the thread


class _CountingDispatcher(Dispatcher):
    """Hands the messages of a packet to the source; counts what does not parse.

    python-osc's own dispatcher drops unparseable packets silently, sleeps until a bundle's
    time tag (a hostile one could block the thread for years) and sends handler results back
    to the sender; this one does none of that.
    """

    def __init__(self, source: OscTracker) -> None:
        super().__init__()
        self._source = source

    def call_handlers_for_packet(self, data: bytes, client_address: tuple[str, int]) -> list[Any]:
        self._source._packet(data)
        return []


class _Server(BlockingOSCUDPServer):
    """The server, with datagrams bounded in size and non-OSC ones counted."""

    def __init__(self, address: tuple[str, int], source: OscTracker) -> None:
        self._source = source
        super().__init__(address, _CountingDispatcher(source))
        self.timeout = _POLL_S

    def get_request(self) -> tuple[tuple[bytes, Any], Any]:  # type: ignore[override]
        """Read one datagram, one byte more than the limit (a full buffer: it was longer)."""
        data, client = self.socket.recvfrom(self._source.max_packet_bytes + 1)
        return (data, self.socket), client

    def verify_request(self, request: Any, client_address: Any) -> bool:
        """Count (as malformed) a datagram that is not OSC instead of ignoring it."""
        if super().verify_request(request, client_address):
            return True
        self._source._reject(DropReason.MALFORMED)
        return False

    def handle_error(self, request: Any, client_address: Any) -> None:
        """Count a datagram whose handling raised (a bug: bad packets are counted) and go on."""
        self._source._reject(DropReason.MALFORMED)


class OscTracker(TrackerSource):
    """Tracker samples from OSC messages on a UDP port.

    Parameters
    ----------
    now
        The desk clock (s).
    port
        The UDP port (0: any free port; :attr:`server_address` tells which after start).
    host
        The interface to bind to (default ``127.0.0.1``; ``0.0.0.0`` for every interface).
    address
        The OSC address of the samples, matched exactly: a sender's address pattern
        (``/participant/*``) is not expanded, because python-osc turns patterns into
        regular expressions that a hostile one can make backtrack for hours.
    layout
        What the arguments are (default ``x y z``).
    calibration
        Tracker → scene map (default identity).
    max_packet_bytes
        Longest datagram accepted (bytes, 64 to 65507).
    capacity, stale_after_s
        As for :class:`~woz_app.devices.tracker_source.TrackerSource`.
    """

    def __init__(
        self,
        now: Callable[[], float],
        port: int,
        *,
        host: str = DEFAULT_HOST,
        address: str = DEFAULT_ADDRESS,
        layout: MessageLayout = DEFAULT_LAYOUT,
        calibration: Calibration | None = None,
        max_packet_bytes: int = DEFAULT_MAX_PACKET_BYTES,
        capacity: int = DEFAULT_CAPACITY,
        stale_after_s: float = DEFAULT_STALE_AFTER_S,
    ) -> None:
        if not 0 <= port <= 65535:
            raise ValueError(f"port must be 0 to 65535, not {port}")
        if not address.startswith("/"):
            raise ValueError(f"an OSC address starts with '/', not {address[:40]!r}")
        if not 64 <= max_packet_bytes <= 65507:
            raise ValueError(f"max_packet_bytes must be 64 to 65507, not {max_packet_bytes}")
        super().__init__(
            f"osc {host}:{port} {address}",
            now,
            calibration=calibration,
            capacity=capacity,
            stale_after_s=stale_after_s,
        )
        self.host = host
        self.port = port
        self.address = address
        self.layout = layout
        self.max_packet_bytes = max_packet_bytes
        self._server: _Server | None = None

    @property
    def server_address(self) -> tuple[str, int] | None:
        """``(host, port)`` the server is bound to while it runs, else ``None``."""
        server = self._server
        if server is None:
            return None
        host, port = server.server_address[:2]
        return str(host), int(port)

    def _open(self) -> None:
        try:
            self._server = _Server((self.host, self.port), self)
        except (OSError, OverflowError) as exc:
            reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
            raise DeviceOpenError(
                f"OSC tracker: cannot listen on UDP {self.host}:{self.port} ({reason})"
            ) from None
        host, port = self.server_address or (self.host, self.port)
        self.name = f"osc {host}:{port} {self.address}"

    def _run(self, stop: threading.Event) -> None:
        server = self._server
        if server is None:
            return
        while not stop.is_set():
            try:
                server.handle_request()
            except (OSError, ValueError):  # the socket was closed under us (stop timed out)
                if stop.is_set():
                    return
                raise

    def _close(self) -> None:
        server, self._server = self._server, None
        if server is not None:
            server.server_close()

    # ------------------------------------------------------------------ packets
    def _packet(self, data: bytes) -> None:
        """One datagram, on the source's thread."""
        if len(data) > self.max_packet_bytes:
            self._reject(DropReason.MALFORMED)
            return
        try:
            packet = osc_packet.OscPacket(data)
        except (
            osc_packet.ParseError,
            ValueError,
            TypeError,
            IndexError,
            OverflowError,
            RecursionError,  # bundles nested thousands deep
        ):
            self._reject(DropReason.MALFORMED)
            return
        for timed in packet.messages:
            message = timed.message
            if message.address != self.address:
                self._reject(DropReason.MALFORMED)
                continue
            raw = self.layout.unpack(list(message.params))
            if raw is None:
                self._reject(DropReason.MALFORMED)
                continue
            self._offer(raw.position, raw.orientation, device_t=raw.device_t)

"""The OSC tracker over loopback with real UDP packets (python-osc's SimpleUDPClient)."""

from __future__ import annotations

import math
import socket
import time

import pytest
from pythonosc.osc_bundle_builder import OscBundleBuilder
from pythonosc.osc_message_builder import OscMessageBuilder
from pythonosc.udp_client import SimpleUDPClient

from tests.devices.tracker_fakes import wait_for
from woz_app.devices import Calibration, DeviceOpenError, MessageLayout, OscTracker

ADDRESS = "/participant/head"


@pytest.fixture
def osc():
    """Make started OSC trackers on free loopback ports; stop them after the test."""
    made: list[OscTracker] = []
    clients: list[SimpleUDPClient] = []

    def make(**kwargs) -> tuple[OscTracker, SimpleUDPClient]:
        source = OscTracker(time.monotonic, 0, **kwargs)
        source.start()
        made.append(source)
        assert source.server_address is not None
        clients.append(SimpleUDPClient(*source.server_address))
        return source, clients[-1]

    yield make
    for source in made:
        source.stop()
    for client in clients:
        client._sock.close()


def handled(source: OscTracker, count: int) -> bool:
    """Whether the source has judged ``count`` samples (overflow drops were accepted first)."""
    health = source.health()
    rejected = health.dropped_total - health.dropped.get("overflow", 0)
    return health.accepted + rejected >= count


def message(address: str, *args: object) -> bytes:
    builder = OscMessageBuilder(address)
    for arg in args:
        builder.add_arg(arg, "d" if isinstance(arg, float) else None)  # doubles: 1e300 fits
    return builder.build().dgram


def test_it_binds_to_loopback_by_default_and_names_itself(osc) -> None:
    source, _ = osc()
    host, port = source.server_address
    assert host == "127.0.0.1" and port > 0
    assert source.name == f"osc 127.0.0.1:{port} /participant/head"
    assert source.health().running


def test_positions_arrive_in_order_stamped_on_arrival(osc) -> None:
    source, client = osc()
    sent = [(0.0, 1.6, 1.2), (0.25, 1.6, 1.2), (0.5, 1.5, 1.0)]
    before = time.monotonic()
    for position in sent:
        client.send_message(ADDRESS, list(position))
    assert wait_for(lambda: handled(source, 3))
    after = time.monotonic()
    samples = source.drain()
    assert [s.position for s in samples] == [pytest.approx(p) for p in sent]
    assert all(before <= s.t <= after for s in samples)
    assert [s.t for s in samples] == sorted(s.t for s in samples)
    assert all(s.orientation is None for s in samples)


def test_orientation_and_calibration(osc) -> None:
    calibration = Calibration(scale=0.001, axes=("x", "z", "-y"))
    source, client = osc(layout=MessageLayout.parse("x y z qx qy qz qw"), calibration=calibration)
    half = math.sqrt(0.5)
    client.send_message(ADDRESS, [100.0, 2000.0, 1600.0, 0.0, 0.0, half, half])
    assert wait_for(lambda: handled(source, 1))
    (sample,) = source.drain()
    assert sample.position == pytest.approx((0.1, 1.6, -2.0), abs=1e-6)
    # 90° about tracker z (up) is 90° about scene y (up) after the Z-up → Y-up swap
    assert sample.orientation == pytest.approx((0.0, half, 0.0, half), abs=1e-6)


def test_bad_packets_are_counted_and_the_thread_keeps_going(osc) -> None:
    source, client = osc(layout=MessageLayout.parse("x y z"))
    raw = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    packets = [
        b"not osc at all",  # not a message or bundle: rejected before parsing
        b"/participant/head\x00\x00\x00,fff\x00\x00\x00\x00\x01",  # truncated arguments
        message(ADDRESS, 1.0, 2.0),  # wrong arity
        message(ADDRESS, 1.0, 2.0, 3.0, 4.0),  # wrong arity
        message(ADDRESS, "one", 1.6, 1.2),  # text argument
        message(ADDRESS, True, 1.6, 1.2),  # a boolean
        message("/participant/hand", 0.0, 1.6, 1.2),  # another address
        message("/" + "*" * 300 + "x", 0.0, 1.6, 1.2),  # a pattern: never expanded
        message(ADDRESS, math.nan, 1.6, 1.2),  # NaN
        message(ADDRESS, 0.0, math.inf, 1.2),  # Inf
        message(ADDRESS, 1e300, 1.6, 1.2),  # far beyond max_coordinate (a double)
    ]
    for packet in packets:
        raw.sendto(packet, source.server_address)
    raw.close()
    client.send_message(ADDRESS, [0.0, 1.6, 1.2])
    assert wait_for(lambda: handled(source, len(packets) + 1))
    health = source.health()
    assert health.running and health.error is None
    assert health.accepted == 1
    assert health.dropped == {"malformed": 8, "nan": 2, "out_of_range": 1}
    assert [s.position for s in source.drain()] == [pytest.approx((0.0, 1.6, 1.2))]


def test_a_datagram_longer_than_the_limit_is_malformed(osc) -> None:
    source, _ = osc(max_packet_bytes=256)
    padded = message(ADDRESS, 0.0, 1.6, 1.2, "x" * 400)  # wrong arity too, but too long first
    long_but_fine = message(ADDRESS, 0.0, 1.6, 1.2)
    raw = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    raw.sendto(padded, source.server_address)
    raw.sendto(long_but_fine, source.server_address)
    raw.close()
    assert wait_for(lambda: handled(source, 2))
    assert source.health().dropped == {"malformed": 1}
    assert source.health().accepted == 1


def test_a_device_time_orders_packets_and_spots_resent_ones(osc) -> None:
    source, client = osc(layout=MessageLayout.parse("t x y z"))
    for t, x in [(1.0, 0.0), (1.0, 0.0), (0.5, 0.1), (2.0, 0.2), (1.5, 0.3), (3.0, 0.4)]:
        client.send_message(ADDRESS, [t, x, 1.6, 1.2])
    assert wait_for(lambda: handled(source, 6))
    assert [s.position[0] for s in source.drain()] == pytest.approx([0.0, 0.2, 0.4])
    assert source.health().dropped == {"duplicate": 1, "out_of_order": 2}


def test_bundles_deliver_each_message_without_waiting_for_their_time_tag(osc) -> None:
    source, client = osc()
    far_future = time.time() + 365 * 86400  # a year (NTP seconds wrap in 2036)
    builder = OscBundleBuilder(far_future)
    for x in (0.1, 0.2):
        m = OscMessageBuilder(ADDRESS)
        for v in (x, 1.6, 1.2):
            m.add_arg(v)
        builder.add_content(m.build())
    client.send(builder.build())
    assert wait_for(lambda: handled(source, 2))
    assert [s.position[0] for s in source.drain()] == pytest.approx([0.1, 0.2])


def test_a_flood_overflows_the_queue_dropping_the_oldest(osc) -> None:
    source, client = osc(capacity=16)
    count = 200
    for i in range(count):
        client.send_message(ADDRESS, [float(i), 1.6, 1.2])
        if i % 20 == 19:  # let the reader keep up: the kernel drops what its buffer cannot hold
            assert wait_for(lambda n=i + 1: handled(source, n))
    assert wait_for(lambda: handled(source, count))
    samples = source.drain()
    health = source.health()
    assert health.accepted == count
    assert health.dropped == {"overflow": count - 16}
    assert [s.position[0] for s in samples] == [float(i) for i in range(count - 16, count)]


def test_a_port_in_use_fails_at_start_and_stop_frees_the_port(osc) -> None:
    first, _ = osc()
    port = first.server_address[1]
    second = OscTracker(time.monotonic, port)
    with pytest.raises(DeviceOpenError, match=f"cannot listen on UDP 127.0.0.1:{port}"):
        second.start()
    assert not second.running
    first.stop()
    assert first.server_address is None and not first.health().running
    second.start()
    try:
        assert second.server_address == ("127.0.0.1", port)
    finally:
        second.stop()


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"port": 70000}, "port"),
        ({"port": 9000, "address": "participant"}, "starts with '/'"),
        ({"port": 9000, "max_packet_bytes": 10}, "max_packet_bytes"),
    ],
)
def test_bad_settings_are_refused(kwargs, message) -> None:
    with pytest.raises(ValueError, match=message):
        OscTracker(time.monotonic, **kwargs)

"""Tests for steertune_ros.canbus.bus on python-can's virtual interface."""

import logging
import sys
import threading
import time
import uuid
from pathlib import Path

import can
import pytest

from steertune_ros.canbus.bus import (BusConfigError, BusError, bus_state_name, open_bus,
                                      release_bus)
from steertune_ros.canbus.protocol import SteeringProtocol


@pytest.fixture
def channel():
    return f"steertune-test-{uuid.uuid4().hex}"


@pytest.fixture(scope="module")
def proto():
    return SteeringProtocol()


def test_two_virtual_buses_exchange_frames(channel, proto):
    with open_bus("virtual", channel) as sensor, open_bus("virtual", channel) as bridge:
        for counter in range(5):
            sensor.send(proto.encode_angle(0.1 * counter, counter))
            sample = proto.decode_angle(bridge.recv(timeout=1.0))
            assert sample.counter == counter
            assert sample.angle == pytest.approx(0.1 * counter, abs=1e-6)
            bridge.send(proto.encode_valve(12.3 * counter, sample.counter))
            fields = proto.decode_valve(sensor.recv(timeout=1.0))
            assert fields.counter == counter
            assert fields.current_ma == pytest.approx(12.3 * counter, abs=0.05)
        assert sensor.recv(timeout=0.01) is None  # no own messages by default
        assert bridge.recv(timeout=0.01) is None


def test_preserve_timestamps_carries_sender_time(channel, proto):
    with open_bus("virtual", channel, preserve_timestamps=True) as tx, \
            open_bus("virtual", channel) as rx:
        tx.send(proto.encode_angle(0.2, 1, timestamp=42.125))
        assert proto.decode_angle(rx.recv(timeout=1.0)).timestamp == 42.125


def test_without_preserve_timestamps_send_time_is_used(channel, proto):
    with open_bus("virtual", channel) as tx, open_bus("virtual", channel) as rx:
        tx.send(proto.encode_angle(0.2, 1, timestamp=42.125))
        assert rx.recv(timeout=1.0).timestamp != 42.125


def test_receive_own_messages(channel, proto):
    with open_bus("virtual", channel, receive_own_messages=True) as bus:
        bus.send(proto.encode_valve(1.0, 3))
        assert proto.decode_valve(bus.recv(timeout=1.0)).counter == 3


def test_bitrate_ignored_for_virtual(channel, caplog):
    with caplog.at_level(logging.INFO, logger="steertune_ros.canbus.bus"):
        with open_bus("virtual", channel, bitrate=500_000) as bus:
            assert isinstance(bus, can.BusABC)
    assert "ignored" in caplog.text


def test_unknown_interface_is_bus_error(channel):
    with pytest.raises(BusError, match="no_such_interface"):
        open_bus("no_such_interface", channel)


def test_missing_socketcan_device_is_bus_error():
    # No SocketCAN here (address family unsupported); on a CAN host the device is missing.
    with pytest.raises(BusError, match="steertune_nodev0"):
        open_bus("socketcan", "steertune_nodev0")


@pytest.mark.parametrize("args, kwargs", [
    (("", "x"), {}),
    (("virtual", ""), {}),
    (("virtual", None), {}),
    (("virtual", "x", 0), {}),
    (("virtual", "x", -5), {}),
    (("virtual", "x", 1.5), {}),
    (("socketcan", "can0"), {"preserve_timestamps": True}),
    (("virtual", "x"), {"bustype": "virtual"}),
])
def test_bad_arguments(args, kwargs):
    with pytest.raises(BusConfigError):
        open_bus(*args, **kwargs)
    assert issubclass(BusConfigError, ValueError) and issubclass(BusConfigError, BusError)


def test_bus_state_name(channel):
    with open_bus("virtual", channel) as bus:
        assert bus_state_name(bus) == "ACTIVE"

    class Fake:
        def __init__(self, state):
            self._state = state

        @property
        def state(self):
            if isinstance(self._state, Exception):
                raise self._state
            return self._state

    assert bus_state_name(Fake(can.BusState.PASSIVE)) == "PASSIVE"
    assert bus_state_name(Fake(can.BusState.ERROR)) == "ERROR"
    assert bus_state_name(Fake(NotImplementedError())) == "UNKNOWN"
    assert bus_state_name(Fake(can.CanOperationError("x"))) == "UNKNOWN"
    assert bus_state_name(Fake("weird")) == "UNKNOWN"
    assert bus_state_name(object()) == "UNKNOWN"


class _ScriptedBus:
    """recv() returns the scripted frames (or raises the scripted exceptions), then None."""

    def __init__(self, items):
        self.items = list(items)
        self.lock = threading.Lock()

    def recv(self, timeout=None):
        with self.lock:
            item = self.items.pop(0) if self.items else None
        if isinstance(item, Exception):
            raise item
        if item is None:
            time.sleep(min(timeout or 0.0, 0.01))
        return item


def test_bounded_receiver_drops_the_oldest_waiting_frames_and_counts_them():
    from steertune_ros.canbus.bus import BoundedReceiver

    frames = [can.Message(arbitration_id=0x181, data=bytes([k % 256]) * 8) for k in range(50)]
    release = threading.Event()
    handled = []

    def on_frame(msg):
        handled.append(msg.data[0])
        if len(handled) == 1:
            release.wait(10.0)           # the handler stalls on the first frame

    bus = _ScriptedBus(frames)
    receiver = BoundedReceiver(bus, on_frame, lambda exc: None, capacity=8)
    try:
        deadline = time.monotonic() + 10.0
        while bus.items and time.monotonic() < deadline:
            time.sleep(0.005)
        assert not bus.items
        time.sleep(0.05)
        release.set()
        while (not handled or handled[-1] != 49) and time.monotonic() < deadline:
            time.sleep(0.005)
    finally:
        receiver.stop()
    # The frame the handler stalled on, then the newest 8 in order; all others dropped.
    assert handled[1:] == list(range(42, 50)) or handled == list(range(42, 50))
    assert receiver.dropped == 50 - len(handled)


def test_bounded_receiver_reports_receive_errors_and_keeps_reading():
    from steertune_ros.canbus.bus import BoundedReceiver

    errors, handled = [], []
    bus = _ScriptedBus([can.CanOperationError("bus-off"),
                        can.Message(arbitration_id=0x181, data=bytes(8))])
    receiver = BoundedReceiver(bus, handled.append, errors.append, pause=0.01)
    try:
        deadline = time.monotonic() + 10.0
        while not handled and time.monotonic() < deadline:
            time.sleep(0.005)
    finally:
        receiver.stop()
    assert [type(e).__name__ for e in errors] == ["CanOperationError"] and len(handled) == 1


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="thread names in /proc")
def test_bounded_receiver_threads_carry_their_names_in_the_os():
    """``top -H`` and ``ps -L`` tell the CAN receive threads from the executors."""
    from steertune_ros.canbus.bus import BoundedReceiver

    handled = []
    bus = _ScriptedBus([can.Message(arbitration_id=0x181, data=bytes(8))])
    receiver = BoundedReceiver(bus, handled.append, lambda exc: None)
    try:
        deadline = time.monotonic() + 10.0
        while not handled and time.monotonic() < deadline:
            time.sleep(0.005)
        # both threads named themselves before reading and handling the frame
        names = {(task / "comm").read_text().strip()
                 for task in Path("/proc/self/task").iterdir()}
    finally:
        receiver.stop()
    assert handled and {"can-rx", "can-rx-handler"} <= names, names


class _StuckBus:
    """A network bus whose close waits for a server answer that never comes."""

    def __init__(self):
        self.released = threading.Event()
        self.calls = 0

    def shutdown(self):
        self.calls += 1
        self.released.wait()


class _BrokenBus:
    def shutdown(self):
        raise can.CanError("the server is gone")


def test_release_bus_does_not_wait_for_a_peer_that_never_answers(channel, caplog):
    stuck = _StuckBus()
    with caplog.at_level(logging.WARNING, logger="steertune_ros.canbus.bus"):
        assert release_bus(stuck, timeout=0.05) is False
    assert stuck.calls == 1 and "did not close" in caplog.text
    stuck.released.set()
    assert release_bus(_BrokenBus()) is True            # a broken bus is released all the same
    bus = open_bus("virtual", channel)
    assert release_bus(bus) is True
    with pytest.raises(can.CanOperationError):
        bus.send(can.Message(arbitration_id=1, data=b""))

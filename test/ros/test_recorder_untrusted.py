"""The Recorder against frames its bag cannot encode (CAN FD frames with 12 data bytes).

Such a frame is dropped and counted (``dropped`` on /diagnostics), the recorder stays healthy
and takes the next frame at once, and closing finalises the bag even with one still queued.
Frames are handled in order, so once a valid sentinel frame sent after the bad ones is in the
bag, every bad one has been handled: no sleeps.
"""

from __future__ import annotations

import can
from diagnostic_msgs.msg import DiagnosticArray

from steertune_ros.bag.reader import BagReader
from steertune_ros.canbus.bus import open_bus
from steertune_ros.canbus.protocol import SteeringProtocol
from steertune_ros.nodes.interfaces import status_values
from steertune_ros.nodes.recorder import CAN_RX_TOPIC, Recorder

PROTOCOL = SteeringProtocol()
N_UNENCODABLE = 20


def _fd_frame() -> can.Message:
    return can.Message(arbitration_id=PROTOCOL.angle_frame_id, data=bytes(range(12)),
                       is_fd=True)


def _sentinel() -> can.Message:
    return can.Message(arbitration_id=PROTOCOL.angle_frame_id, data=bytes(8))


def _recorder(ros, can_channel, tmp_path) -> Recorder:
    return ros.node(Recorder, params={"output_dir": str(tmp_path), "bag_name": "bag",
                                      "interface": "virtual", "channel": can_channel})


def test_unencodable_frames_are_dropped_counted_and_reported(ros, can_channel, tmp_path):
    recorder = _recorder(ros, can_channel, tmp_path)
    listener = ros.plain_node("diagnostics_listener")
    reports = []
    listener.create_subscription(DiagnosticArray, "/diagnostics", lambda msg: reports.extend(
        status_values(s) for s in msg.status if s.name == "steertune/recorder"), 10)
    ros.spin(recorder, listener)
    bus = open_bus("virtual", can_channel)
    try:
        for _ in range(N_UNENCODABLE):
            bus.send(_fd_frame())
        bus.send(_sentinel())
        ros.wait_for(lambda: recorder._writer._topics[CAN_RX_TOPIC].count == 1,
                     "the sentinel frame in the bag")
        assert recorder.healthy, recorder.last_error      # a dropped frame is not a failure
        assert recorder.dropped == N_UNENCODABLE
        ros.wait_for(lambda: any(r.get("dropped") == str(N_UNENCODABLE) for r in reports),
                     "the recorder's diagnostics to report the dropped frames")
    finally:
        bus.shutdown()
    recorder.close()
    assert BagReader(tmp_path / "bag").message_counts[CAN_RX_TOPIC] == 1


def test_close_finalises_the_bag_with_an_unencodable_frame_queued(ros, can_channel, tmp_path):
    recorder = _recorder(ros, can_channel, tmp_path)
    recorder._notifier.stop(timeout=1.0)     # as close() begins: frames now stay queued
    bus = open_bus("virtual", can_channel)
    try:
        bus.send(_fd_frame())
        bus.send(_sentinel())
    finally:
        bus.shutdown()
    recorder.close()                         # drains the queue, then finalises
    assert recorder.dropped == 1 and recorder.healthy, recorder.last_error
    reader = BagReader(tmp_path / "bag")     # strict read: the bag is finalised
    assert reader.message_counts[CAN_RX_TOPIC] == 1

"""The shared simulation bus: frames between processes' bus objects keep their timestamps and
their filters, on loopback only; its command line fails in one line."""

from __future__ import annotations

import socket
import threading

import can
import pytest

from steertune_ros.canbus.bus import open_bus
from steertune_ros.canbus.sim_bus import HOST, channel_url, main, serve


@pytest.fixture
def server():
    srv = serve(0)
    thread = threading.Thread(target=srv.serve_forever, daemon=True)
    thread.start()
    yield srv
    srv.shutdown()
    srv.server_close()


def test_frames_keep_the_senders_timestamp_and_the_receivers_filter(server):
    assert server.server_address[0] == HOST == "127.0.0.1"      # nothing beyond loopback
    url = channel_url(server.server_port)
    sender = open_bus("remote", url)
    receiver = open_bus("remote", url, can_filters=[{"can_id": 0x181, "can_mask": 0x7FF}])
    try:
        sender.send(can.Message(arbitration_id=0x123, data=b"\x01", is_extended_id=False,
                                timestamp=2.0))
        sender.send(can.Message(arbitration_id=0x181, data=b"\x01\x02", is_extended_id=False,
                                timestamp=12.34))
        msg = receiver.recv(timeout=10.0)
        assert (msg.arbitration_id, bytes(msg.data), msg.timestamp) == (0x181, b"\x01\x02",
                                                                        12.34)
        assert receiver.recv(timeout=0.2) is None          # 0x123 filtered, own frames not back
        assert sender.recv(timeout=0.2) is None
    finally:
        sender.shutdown()
        receiver.shutdown()


def test_a_port_in_use_is_one_line_and_exit_status_1(capsys):
    with socket.socket() as taken:
        taken.bind((HOST, 0))
        taken.listen()
        assert main(["--port", str(taken.getsockname()[1])]) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"sim_bus: cannot listen on {HOST}:") and "\n" not in err


def test_a_port_out_of_range_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as usage:
        main(["--port", "70000"])
    assert usage.value.code == 64
    assert "--port must be in 0..65535" in capsys.readouterr().err

"""NodeProcess: nodes in a child process, ready only once matched, gone with their parent."""

from __future__ import annotations

import multiprocessing
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
from sensor_msgs.msg import JointState

from steertune_ros.nodes.interfaces import (ANGLE_TOPIC, CONTROL_QOS, VALVE_CMD_TOPIC,
                                            angle_message, sec_to_stamp)
from steertune_ros.nodes.node_process import NodeProcess, NodeProcessError
from steertune_ros.nodes.ramp_experiment import RampExperimentNode

from .conftest import wait_for

RAMP = RampExperimentNode
ROOT = Path(__file__).resolve().parents[2]


def test_ready_only_once_matched_then_angle_once_a_sample_arrived(ros):
    proc = NodeProcess(["test"], [[(RAMP, [])]], expect={("pub", VALVE_CMD_TOPIC): 1,
                                                         ("sub", ANGLE_TOPIC): 1})
    try:
        time.sleep(3.0)                     # built and spinning long before this
        assert not proc.reported("ready")   # nobody subscribes to its valve command yet
        node = ros.plain_node("peer")
        node.create_subscription(JointState, VALVE_CMD_TOPIC, lambda m: None, CONTROL_QOS)
        angle = node.create_publisher(JointState, ANGLE_TOPIC, CONTROL_QOS)
        ros.spin(node)
        wait_for(lambda: proc.reported("ready"), "ready", 30.0)
        assert not proc.reported("angle")
        # "ready" is the child's side of the match; a message is delivered once this side's
        # writer has matched too (autotune waits for both).
        wait_for(lambda: angle.get_subscription_count() >= 1, "the writer's match", 30.0)
        angle.publish(angle_message(sec_to_stamp(1.0), 0.0, 0.0, 0.0))
        wait_for(lambda: proc.reported("angle"), "angle", 30.0)
        if sys.platform.startswith("linux"):
            # the executor named its thread before it took the sample: `top -H` tells it apart
            names = {(task / "comm").read_text().strip()
                     for task in Path(f"/proc/{proc.pid}/task").iterdir()}
            assert "node_process0" in names, names
    finally:
        assert proc.stop(timeout=20.0)      # stopped on request, not terminated


@pytest.mark.parametrize("groups, expect, match", [
    ([[(RAMP, [("margin", "wide")])]], {}, "margin"),
    ([[(RAMP, [])]], {("pub", VALVE_CMD_TOPIC): 1}, "not matched within 1 s"),
], ids=["node-cannot-be-built", "endpoints-never-matched"])
def test_a_failure_in_the_process_is_reported(groups, expect, match):
    proc = NodeProcess(["test"], groups, expect=expect, match_timeout=1.0)
    try:
        with pytest.raises(NodeProcessError, match=match):
            wait_for(lambda: proc.reported("ready"), "the failure", 60.0)
    finally:
        proc.stop(timeout=20.0)


def test_the_process_ends_when_its_parent_is_gone():
    """The pipe's end is the parent's death (even kill -9): the child stops by itself."""
    proc = NodeProcess(["test"], [[(RAMP, [])]], expect={})
    wait_for(lambda: proc.reported("ready"), "ready", 60.0)
    child = proc._proc
    proc._conn.close()                      # what the parent's death does to the pipe
    child.join(20.0)
    assert not child.is_alive() and child.exitcode == 0
    assert child not in multiprocessing.active_children()


def test_an_owner_that_never_stops_it_still_exits(tmp_path):
    """multiprocessing joins the child at exit; the pipe is closed before, so the child ends."""
    script = tmp_path / "owner.py"
    script.write_text(
        "import time\n"
        "from steertune_ros.nodes.node_process import NodeProcess\n"
        "from steertune_ros.nodes.ramp_experiment import RampExperimentNode\n"
        "if __name__ == '__main__':\n"
        "    proc = NodeProcess(['owner'], [[(RampExperimentNode, [])]], expect={})\n"
        "    while not proc.reported('ready'):\n"
        "        time.sleep(0.05)\n"
        "    print('ready', flush=True)\n")           # and exits without proc.stop()
    done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                          timeout=60, cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert done.returncode == 0 and "ready" in done.stdout, done.stderr[-2000:]

"""Topic names, QoS profiles and message helpers shared by the nodes (the ROS interface contract).

Every topic uses a standard message type:

- ``/steering/angle`` (sensor_msgs/JointState): ``name = ["articulation"]``,
  ``position = [angle rad]``, ``velocity = [finite-difference rate rad/s]``,
  ``effort = [last normalised valve command sent to the valve]``; ``header.stamp`` is the time
  the sensor frame was taken.
- ``/steering/valve_cmd`` (sensor_msgs/JointState): ``effort = [normalised valve command in
  [-1, 1]]`` (valve current / V_max, after deadband compensation); ``position`` and ``velocity``
  are NaN (not applicable); ``header.stamp`` is the stamp of the angle sample the command was
  computed from, so the bridge can tell a fresh command from a stale one in any time base.
  The same writer arms and disarms its node at the bridge: ``header.frame_id = "claim"`` or
  ``"release"`` with ``name = [fully qualified node name]`` and ``effort = [0]``
  (`valve_arm_message`). The bridge forwards commands only from the writer that holds the arm.
- ``/steering/valve_arm`` (std_msgs/String, latched): YAML ``{event, commander, reason}`` from
  the bridge, event one of granted, refused, released, revoked; a commander that is refused or
  revoked stops commanding (`ValveArm`).
- ``/steering/reference`` (std_msgs/Float64): articulation angle reference [rad].
- ``~/config`` of the bridge and the experiment nodes (std_msgs/String, latched): YAML
  ``{node, parameters}`` (plus ``start_stamp`` [s], the stamp of the angle sample an experiment
  started on, published at each start), so a bag says how its experiments were run and
  ``replay`` can run them again identically.

All arrays are filled (never empty): rosbags rejects the CDR that rclpy writes for messages that
end in empty float64 arrays.
"""

from __future__ import annotations

import math

import yaml
from builtin_interfaces.msg import Time as TimeMsg
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy)
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from ..topics import (ANGLE_TOPIC, CONFIG_TOPIC, CONTROLLER_OUTPUT_TOPIC, RAMP_DATA_TOPIC,
                      REFERENCE_TOPIC, STEP_DATA_TOPIC, TUNER_SUMMARY_TOPIC, VALIDATION_TOPIC,
                      VALVE_ARM_TOPIC, VALVE_CMD_TOPIC)

__all__ = [
    "ANGLE_TOPIC", "VALVE_CMD_TOPIC", "VALVE_ARM_TOPIC", "REFERENCE_TOPIC",
    "CONTROLLER_OUTPUT_TOPIC",
    "RAMP_DATA_TOPIC", "STEP_DATA_TOPIC", "TUNER_SUMMARY_TOPIC", "VALIDATION_TOPIC",
    "JOINT_NAME",
    "CONTROL_QOS", "LATCHED_QOS", "REFERENCE_QOS", "NO_QOS_EVENTS_PUB", "NO_QOS_EVENTS_SUB",
    "LatestAngle", "ValveArm", "angle_message", "valve_command_message", "valve_arm_message",
    "CLAIM", "RELEASE", "stamp_to_sec", "sec_to_stamp",
    "status_message", "status_values", "diagnostics_message", "CONFIG_TOPIC",
    "parameter_values", "config_message",
]

JOINT_NAME = "articulation"
CLAIM = "claim"        # header.frame_id of the message that arms a commander at the bridge
RELEASE = "release"    # ... and of the one that disarms it


# The 100 Hz loop is event-driven (the sensor frame triggers the control step), so a lost sample
# is a lost control step: reliable delivery, shallow history so nothing queues up behind a pause.
CONTROL_QOS = QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)

# Results (experiment data, tuning summary, node status): the latest value reaches late joiners.
LATCHED_QOS = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)

# A reference is a set point: only the newest one matters.
REFERENCE_QOS = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                           reliability=ReliabilityPolicy.RELIABLE,
                           durability=DurabilityPolicy.VOLATILE)

# rclpy gives every publisher and subscription a default QoS event handler (it logs an
# incompatible-QoS warning), and a wait-set based executor adds each one to the wait set on every
# wake. On the 100 Hz path those handlers were a fifth of a simulated run's CPU time, so the
# nodes of this package create their endpoints without them: all their QoS profiles are the
# fixed ones above, and `ros2 topic info -v` shows offered and requested QoS of any mismatch.
NO_QOS_EVENTS_PUB = PublisherEventCallbacks(use_default_callbacks=False)
NO_QOS_EVENTS_SUB = SubscriptionEventCallbacks(use_default_callbacks=False)


class LatestAngle:
    """The newest ``/steering/angle`` sample a commanding node has seen.

    ``sample`` is ``(stamp, t, angle)`` or None; its age is measured against the sample's own
    stamp, so a coarse simulated clock never makes a fresh sample look old.
    """

    def __init__(self):
        self.sample = None

    def update(self, msg: JointState):
        """Take a message; return the new sample, or None for a malformed one."""
        if len(msg.position) != 1:
            return None
        self.sample = (msg.header.stamp, stamp_to_sec(msg.header.stamp), float(msg.position[0]))
        return self.sample

    def age(self, now: float):
        """Seconds since the newest sample was taken, or None before the first one."""
        return None if self.sample is None else now - self.sample[1]

    def problem(self, now: float, timeout: float) -> str:
        """Why the newest sample cannot start a commander ('' if it can)."""
        if self.sample is None:
            return "no angle sample received yet"
        if self.age(now) > timeout:
            return "angle is stale"
        return ""


def sec_to_stamp(t: float) -> TimeMsg:
    """Convert seconds to a builtin_interfaces/Time."""
    ns = int(round(t * 1e9))
    return TimeMsg(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def stamp_to_sec(stamp: TimeMsg) -> float:
    """Convert a builtin_interfaces/Time to seconds."""
    return stamp.sec + stamp.nanosec * 1e-9


def angle_message(stamp: TimeMsg, angle: float, rate: float, valve: float) -> JointState:
    """Build the ``/steering/angle`` message."""
    msg = JointState()
    msg.header.stamp = stamp
    msg.header.frame_id = JOINT_NAME
    msg.name = [JOINT_NAME]
    msg.position = [float(angle)]
    msg.velocity = [float(rate)]
    msg.effort = [float(valve)]
    return msg


def valve_command_message(stamp: TimeMsg, command: float) -> JointState:
    """Build the ``/steering/valve_cmd`` message for a normalised valve command."""
    msg = JointState()
    msg.header.stamp = stamp
    msg.header.frame_id = JOINT_NAME
    msg.name = [JOINT_NAME]
    msg.position = [math.nan]
    msg.velocity = [math.nan]
    msg.effort = [float(command)]
    return msg


def valve_arm_message(stamp: TimeMsg, kind: str, commander: str) -> JointState:
    """Build `commander`'s claim (`CLAIM`) or release (`RELEASE`) for /steering/valve_cmd."""
    if kind not in (CLAIM, RELEASE):
        raise ValueError(f"valve arm message kind must be {CLAIM!r} or {RELEASE!r}")
    msg = valve_command_message(stamp, 0.0)
    msg.header.frame_id = kind
    msg.name = [commander]
    return msg


class ValveArm:
    """A commander's view of the bridge's arm: claim, release, and hear whether it was lost.

    `claim` and `release` go out on the commander's own command publisher (one writer, so the
    bridge sees them in order with the commands). `on_arm` takes ``/steering/valve_arm``
    messages and returns the bridge's reason when this commander was refused or revoked.
    """

    def __init__(self, node, publisher):
        self._name = node.get_fully_qualified_name()
        self._pub = publisher

    def claim(self, stamp: TimeMsg) -> None:
        self._pub.publish(valve_arm_message(stamp, CLAIM, self._name))

    def release(self, stamp: TimeMsg) -> None:
        self._pub.publish(valve_arm_message(stamp, RELEASE, self._name))

    def lost(self, msg: String) -> str:
        """The bridge's reason if `msg` says this commander lost (or never got) the arm."""
        try:
            event = yaml.safe_load(msg.data)
        except yaml.YAMLError:
            return ""
        if not isinstance(event, dict) or event.get("commander") != self._name:
            return ""
        if event.get("event") in ("refused", "revoked"):
            return f"valve arm {event['event']} by the bridge: {event.get('reason', '')}"
        return ""


def status_message(name: str, level: int, message: str, values: dict) -> DiagnosticStatus:
    """Build a DiagnosticStatus with string key/values (for ``~/status`` and /diagnostics)."""
    status = DiagnosticStatus()
    status.level = bytes([level]) if isinstance(level, int) else level
    status.name = name
    status.message = message
    status.hardware_id = "steering"
    status.values = [KeyValue(key=str(k), value=str(v)) for k, v in values.items()] or \
        [KeyValue(key="state", value="none")]
    return status


def diagnostics_message(node, *statuses: DiagnosticStatus) -> DiagnosticArray:
    """Wrap statuses in a /diagnostics DiagnosticArray stamped with the node clock."""
    array = DiagnosticArray()
    array.header.stamp = node.get_clock().now().to_msg()
    array.status = list(statuses)
    return array


def status_values(status: DiagnosticStatus) -> dict:
    """Return the key/values of a DiagnosticStatus as a dict of strings."""
    return {kv.key: kv.value for kv in status.values}


def parameter_values(node) -> dict:
    """Return every parameter of `node` as plain Python values (arrays as lists)."""
    names = node.list_parameters([], 0).names
    out = {}
    for param in node.get_parameters(sorted(names)):
        value = param.value
        out[param.name] = value if value is None or isinstance(value, (bool, int, float, str)) \
            else list(value)
    return out


def config_message(node, **extra) -> String:
    """Build the ``~/config`` message: ``{node, parameters, **extra}`` as YAML."""
    return String(data=yaml.safe_dump({"node": node.get_name(), **extra,
                                       "parameters": parameter_values(node)}, sort_keys=False))

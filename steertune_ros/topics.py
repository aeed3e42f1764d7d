"""Topic names of the steertune_ros interface and the values it carries (no rclpy: bag tools
use them without ROS).

`steertune_ros.nodes.interfaces` documents each topic's type and QoS; the recorder writes the
raw CAN frames under `CAN_RX_TOPIC` and `CAN_TX_TOPIC`.
"""

__all__ = [
    "ANGLE_TOPIC", "VALVE_CMD_TOPIC", "REFERENCE_TOPIC", "CONTROLLER_OUTPUT_TOPIC",
    "RAMP_DATA_TOPIC", "STEP_DATA_TOPIC", "TUNER_SUMMARY_TOPIC", "VALIDATION_TOPIC",
    "VALVE_ARM_TOPIC", "CONFIG_TOPIC", "CAN_RX_TOPIC", "CAN_TX_TOPIC", "BRIDGE_CONFIG_TOPIC",
    "BRIDGE_STATUS_NAME", "STATUS_TOPIC", "TUNER_STATUS_TOPIC", "node_topic", "TunerStatus",
]

ANGLE_TOPIC = "/steering/angle"
VALVE_CMD_TOPIC = "/steering/valve_cmd"
VALVE_ARM_TOPIC = "/steering/valve_arm"            # the bridge announces who holds the valve
REFERENCE_TOPIC = "/steering/reference"
CONTROLLER_OUTPUT_TOPIC = "/controller/output"
RAMP_DATA_TOPIC = "/ramp_experiment/data"
STEP_DATA_TOPIC = "/step_experiment/data"
TUNER_SUMMARY_TOPIC = "/tuner/summary"
VALIDATION_TOPIC = "/controller/validation"
CONFIG_TOPIC = "~/config"                      # relative: /<node>/config
STATUS_TOPIC = "~/status"                      # relative: /<node>/status (DiagnosticStatus)
BRIDGE_CONFIG_TOPIC = "/can_bridge/config"
CAN_RX_TOPIC = "/can/rx"                       # bag only: angle-sensor (and unknown) frames
CAN_TX_TOPIC = "/can/tx"                       # bag only: valve frames
BRIDGE_STATUS_NAME = "steertune/can_bridge"  # the bridge's DiagnosticStatus on /diagnostics

CLOCK_EVERY = 10
"""Samples between two ``/clock`` messages of a simulated or replayed run (the default of
autotune's and replay's ``--clock-every``): node timers tick at that granularity of simulated
time. Every ``/clock`` message is a callback in every node on simulated time, about half the
cost of a replayed sample when sent with each one."""


def node_topic(node: str, relative: str) -> str:
    """The absolute name of the private topic `relative` (``~/...``) of the node `node` in the
    root namespace: ``node_topic("tuner", STATUS_TOPIC) == "/tuner/status"``."""
    if not relative.startswith("~/"):
        raise ValueError(f"not a private topic name: {relative!r}")
    return f"/{node}/{relative[2:]}"


TUNER_STATUS_TOPIC = node_topic("tuner", STATUS_TOPIC)


class TunerStatus:
    """Values of ``status`` in a ``/tuner/summary`` (plain strings: the summary is YAML)."""

    WAITING = "waiting"                      # nothing identified yet
    OK = "ok"                                # the ramp's deadband identified (stage deadband)
    REJECTED = "rejected"                    # a stage could not identify the plant (reason)
    TUNED = "tuned"                          # tuned; being applied
    APPLIED = "applied"                      # tuned and set on the controller
    TUNED_NOT_APPLIED = "tuned_not_applied"  # tuned; no controller to apply it to
    APPLY_FAILED = "apply_failed"            # tuned; the controller refused it (reason)
    TUNED_ALL = (TUNED, APPLIED, TUNED_NOT_APPLIED, APPLY_FAILED)
    """Every status of a summary that holds a tuning."""

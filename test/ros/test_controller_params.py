"""Controller parameters through the ROS parameter services, as ``ros2 param set`` uses them.

A client node in the same private context talks to ``/controller/set_parameters`` (one
parameter per call, like ``ros2 param set``) and ``/controller/set_parameters_atomically``. The
retune test runs the controller in lockstep: the test publishes one ``/steering/angle`` sample,
waits for the ``/steering/valve_cmd`` answering it (same stamp), and only then sends the next,
so every command is tied to a known sample and no wall-clock timing is involved.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from rcl_interfaces.msg import ParameterType
from rcl_interfaces.srv import GetParameters, SetParameters, SetParametersAtomically
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import SetBool

from steertune_ros.nodes.controller import OUTPUT_FIELDS, Controller
from steertune_ros.nodes.interfaces import (ANGLE_TOPIC, CONTROL_QOS, CONTROLLER_OUTPUT_TOPIC,
                                            VALVE_CMD_TOPIC, angle_message, stamp_to_sec)

# Generous staleness limit: a slow machine must not disarm the controller between samples.
BASE_PARAMS = {"angle_timeout": 5.0}
HELD_ANGLE = 0.01      # rad; reference stays 0, so the error is constant
DEADBAND = 0.05        # normalised, both sides


class ControllerClient:
    """The test side: parameter and arm services, angle publisher, command capture."""

    def __init__(self, ros, controller):
        self.ros = ros
        self.controller = controller
        self.node = ros.plain_node("test_client")
        n = self.node
        self.set_client = n.create_client(SetParameters, "/controller/set_parameters")
        self.atomic_client = n.create_client(SetParametersAtomically,
                                             "/controller/set_parameters_atomically")
        self.get_client = n.create_client(GetParameters, "/controller/get_parameters")
        self.arm_client = n.create_client(SetBool, "/controller/arm")
        self.angle_pub = n.create_publisher(JointState, ANGLE_TOPIC, CONTROL_QOS)
        self.commands = {}     # (sec, nanosec) -> valve command
        self.outputs = {}      # t -> /controller/output sample
        n.create_subscription(JointState, VALVE_CMD_TOPIC, self._on_command, CONTROL_QOS)
        n.create_subscription(Float64MultiArray, CONTROLLER_OUTPUT_TOPIC, self._on_output,
                              CONTROL_QOS)
        self._last_ns = 0
        ros.spin(controller, self.node)
        ros.wait_for(lambda: self.angle_pub.get_subscription_count() >= 1 and
                     n.count_publishers(VALVE_CMD_TOPIC) >= 1 and
                     n.count_publishers(CONTROLLER_OUTPUT_TOPIC) >= 1,
                     "controller topics to match")

    def _on_command(self, msg):
        self.commands[(msg.header.stamp.sec, msg.header.stamp.nanosec)] = msg.effort[0]

    def _on_output(self, msg):
        self.outputs[round(msg.data[0], 9)] = dict(zip(OUTPUT_FIELDS, msg.data))

    # ------------------------------------------------------------------ services
    def set(self, name, value):
        """``ros2 param set /controller name value``: returns the SetParametersResult."""
        msg = Parameter(name, value=value).to_parameter_msg()
        response = self.ros.call(self.set_client, SetParameters.Request(parameters=[msg]))
        assert len(response.results) == 1
        return response.results[0]

    def set_atomically(self, values: dict):
        request = SetParametersAtomically.Request(
            parameters=[Parameter(k, value=v).to_parameter_msg() for k, v in values.items()])
        return self.ros.call(self.atomic_client, request).result

    def get(self, *names):
        """``ros2 param get``: values as Python objects."""
        response = self.ros.call(self.get_client, GetParameters.Request(names=list(names)))
        return [_value_of(v) for v in response.values]

    def arm(self):
        response = self.ros.call(self.arm_client, SetBool.Request(data=True))
        assert response.success, f"controller refused to arm: {response.message}"

    # ------------------------------------------------------------------ samples
    def _stamp(self):
        # Node clock (the controller's staleness check uses it), strictly increasing.
        ns = max(self.node.get_clock().now().nanoseconds, self._last_ns + 1_000_000)
        self._last_ns = ns
        sec, nanosec = divmod(ns, 1_000_000_000)
        return Time(sec=sec, nanosec=nanosec)

    def publish(self, angle=HELD_ANGLE):
        stamp = self._stamp()
        self.angle_pub.publish(angle_message(stamp, angle, 0.0, 0.0))
        return stamp

    def sample(self, angle=HELD_ANGLE) -> float:
        """Publish one angle sample and return the valve command answering it."""
        stamp = self.publish(angle)
        key = (stamp.sec, stamp.nanosec)
        self.ros.wait_for(lambda: key in self.commands, f"valve command for sample {key}")
        return self.commands[key]

    def start(self) -> float:
        """Give the controller an angle, arm it; return the command it answers at once."""
        stamp = self.publish()
        self.ros.wait_for(lambda: self.controller._angle.sample is not None and
                          self.controller._angle.sample[0] == stamp, "first angle sample")
        self.arm()
        key = (stamp.sec, stamp.nanosec)
        self.ros.wait_for(lambda: key in self.commands, "command answering the arming sample")
        return self.commands[key]


def _value_of(value_msg):
    """Python value of an rcl_interfaces/ParameterValue."""
    return {ParameterType.PARAMETER_BOOL: value_msg.bool_value,
            ParameterType.PARAMETER_INTEGER: value_msg.integer_value,
            ParameterType.PARAMETER_DOUBLE: value_msg.double_value,
            ParameterType.PARAMETER_STRING: value_msg.string_value}[value_msg.type]


@pytest.fixture
def client(ros):
    controller = ros.node(Controller, params={**BASE_PARAMS, "deadband_pos": DEADBAND,
                                              "deadband_neg": DEADBAND})
    return ControllerClient(ros, controller)


def test_omega_cl_set_like_ros2_param_set_is_applied_bumpless_at_next_sample(client):
    ctl = client.controller
    assert ctl._adrc.params.omega_cl == 2.0
    u = [client.start()]
    u += [client.sample() for _ in range(80)]

    k_d_old = np.array(ctl._adrc.k_d, dtype=float)
    x_old = np.array(ctl._adrc.state, dtype=float)

    result = client.set("omega_cl", 4.0)
    assert result.successful, result.reason
    assert ctl.get_parameter("omega_cl").value == 4.0
    assert client.get("omega_cl") == [4.0]
    # Accepted, but not yet applied: no sample since the change.
    assert ctl._adrc.params.omega_cl == 2.0

    u.append(client.sample())
    assert ctl._adrc.params.omega_cl == 4.0, "new omega_cl not applied at the next sample"
    assert ctl.armed
    u += [client.sample() for _ in range(10)]

    u = np.array(u)
    change = 81                       # index of the first command computed with omega_cl = 4
    steps = np.abs(np.diff(u))        # steps[i] = |u[i+1] - u[i]|
    normal_before = steps[change - 6:change - 1]
    normal_after = steps[change:change + 5]
    jump = steps[change - 1]
    # Precondition: outside the compensator window, where valve command is linear in u_comp.
    u_comp = [o["u_comp"] for o in client.outputs.values()]
    assert min(abs(v) for v in u_comp[change - 6:change + 6]) > ctl.get_parameter("g").value
    normal = max(normal_before.max(), normal_after.max())
    assert normal > 0.0
    assert jump <= 1.5 * normal, (
        f"valve command jumped by {jump:.5f} at the retune; normal steps are "
        f"{normal_before} before and {normal_after} after")
    # The check can fail: swapping the gains without the bumpless transfer would jump by
    # (k_d' - k_d) x_hat / b0 in u_comp, several normal steps here.
    k_d_new = np.array(ctl._adrc.k_d, dtype=float)
    order = ctl._adrc.params.order
    naive = abs(float((k_d_new - k_d_old) @ x_old[:order])) / ctl._adrc.params.b0
    assert naive > 3.0 * normal


INVALID = [
    pytest.param("omega_cl", math.nan, "omega_cl", id="nan"),
    pytest.param("omega_cl", math.inf, "omega_cl", id="inf"),
    pytest.param("omega_cl", -1.0, "out of range", id="negative"),
    pytest.param("omega_cl", 100.0, "out of range", id="above-range"),
    pytest.param("k_eso", 0.5, "out of range", id="below-range"),
    pytest.param("omega_cl", "fast", "Wrong parameter type", id="string-for-double"),
    pytest.param("reference_mode", 3, "Wrong parameter type", id="integer-for-string"),
    pytest.param("order", 3, "order", id="order-3"),
    pytest.param("deadband_stop_pos", 0.1, "deadband_stop_pos must not exceed deadband_pos",
                 id="stop-above-start"),
    pytest.param("reference_mode", "bogus", "reference_mode", id="reference-mode"),
    pytest.param("Ts", 0.02, "read-only", id="read-only-Ts"),
]


@pytest.mark.parametrize("name, value, reason", INVALID)
def test_invalid_value_is_rejected_with_reason_and_old_value_kept(client, name, value, reason):
    ctl = client.controller
    before = ctl.get_parameter(name).value
    adrc_before = ctl._adrc.params
    result = client.set(name, value)
    assert not result.successful
    assert reason in result.reason, result.reason
    assert ctl.get_parameter(name).value == before
    assert client.get(name) == [before]
    assert not ctl._pending
    client.start()
    assert ctl._adrc.params == adrc_before


def test_atomic_set_applies_all_or_nothing(client):
    ctl = client.controller
    # deadband_stop_pos = 0.04 alone would exceed the current start width 0.0 -> only the
    # atomic set with deadband_pos can pass the cross-parameter check.
    ctl_params = {"omega_cl": 3.0, "k_eso": 6.0, "deadband_pos": 0.08,
                  "deadband_stop_pos": 0.04}
    result = client.set_atomically(ctl_params)
    assert result.successful, result.reason
    assert client.get(*ctl_params) == list(ctl_params.values())
    assert not client.set("deadband_stop_pos", 0.09).successful

    for bad in ({"omega_cl": 5.0, "k_eso": math.nan},
                {"omega_cl": 5.0, "order": 3},
                {"deadband_pos": 0.02, "deadband_stop_pos": 0.03},  # each valid alone
                {"k_eso": 7.0, "reference_mode": "bogus"}):
        result = client.set_atomically(bad)
        assert not result.successful, bad
        assert result.reason
        assert client.get(*ctl_params) == list(ctl_params.values()), bad

    client.start()                    # arming applies the accepted set
    p = ctl._adrc.params
    assert (p.omega_cl, p.k_eso) == (3.0, 6.0)
    assert ctl._compensator.start.d_pos == 0.08
    assert ctl._compensator.stop.d_pos == 0.04


def test_a_side_scaled_up_is_limited_where_it_opens_the_valve_and_a_users_limit_is_kept(client):
    """The command the controller reports never leaves the user's output limits, nor, on a side
    the direction scaling scales up (``ros2 param set`` or the tuner's atomic set, which names
    no limit), the command at which that side's valve opens fully (``1 / scale``): beyond it
    the valve would be saturated without the anti-windup or the observer knowing."""
    assert client.set("u_min", -0.9).successful and client.set("u_max", 0.6).successful
    result = client.set_atomically({"omega_cl": 4.0, "gain_scale_pos": 0.8,
                                    "gain_scale_neg": 2.0})
    assert result.successful, result.reason
    def lowest_output_after_winding_down_to(u):
        # held error, reference 0: the output winds down; at most 600 samples to reach `u`
        for _ in range(600):
            client.sample()
            if client.outputs[max(client.outputs)]["u_comp"] <= u:
                break
        return min(o["u_comp"] for o in client.outputs.values())

    client.start()
    assert lowest_output_after_winding_down_to(-0.5) == -0.5   # 1 / 2.0 on the negative side
    assert client.sample() == -1.0          # -0.5 scaled by 2.0: the full valve, not beyond
    assert client.set("gain_scale_neg", 1.0).successful          # by hand: the user's limit
    assert lowest_output_after_winding_down_to(-0.9) == -0.9
    assert client.set("gain_scale_neg", 2.0).successful     # tightened while held at -0.9
    stamp = client.publish()
    key, t = (stamp.sec, stamp.nanosec), round(stamp_to_sec(stamp), 9)
    client.ros.wait_for(lambda: key in client.commands and t in client.outputs,
                        "the command and output answering that sample")
    assert client.outputs[t]["u_comp"] == -0.5              # clipped at once
    assert client.commands[key] == -1.0                     # -0.5 x 2.0: the full valve
    assert client.get("u_min", "u_max") == [-0.9, 0.6]

"""Step experiment parameters through the ROS parameter services, as ``ros2 param set`` does."""

from __future__ import annotations

import pytest
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy.parameter import Parameter, parameter_value_to_python

from steertune_ros.core.experiments import MAX_STEP_REPEATS, ExperimentError, StepConfig
from steertune_ros.nodes.step_experiment import StepExperimentNode


@pytest.fixture
def step_node(ros):
    node = ros.node(StepExperimentNode)
    client = ros.plain_node("test_client")
    setter = client.create_client(SetParameters, "/step_experiment/set_parameters")
    getter = client.create_client(GetParameters, "/step_experiment/get_parameters")
    ros.spin(node, client)

    def set_(name, value):
        request = SetParameters.Request(parameters=[Parameter(name, value=value)
                                                    .to_parameter_msg()])
        (result,) = ros.call(setter, request).results
        return result

    def get(name):
        (value,) = ros.call(getter, GetParameters.Request(names=[name])).values
        return parameter_value_to_python(value)

    return node, set_, get


def test_repeats_default_and_range(step_node):
    node, set_, get = step_node
    assert get("repeats") == StepConfig.repeats == 4
    (desc,) = node.describe_parameters(["repeats"])
    assert (desc.integer_range[0].from_value, desc.integer_range[0].to_value) == \
        (1, MAX_STEP_REPEATS)
    for bad in (0, MAX_STEP_REPEATS + 1):
        result = set_("repeats", bad)
        assert not result.successful and result.reason
        assert get("repeats") == 4
    assert not set_("repeats", 2.5).successful          # a double is not an integer
    assert set_("repeats", 2).successful and get("repeats") == 2


def test_repeats_sets_the_step_sequence(step_node):
    node, set_, _ = step_node
    assert set_("repeats", 2).successful
    exp = node._make_experiment()
    assert exp.config.repeats == 2
    assert exp._directions == [1, -1, 1, -1]


def test_rounds_parameters_reach_the_experiment(step_node):
    node, set_, get = step_node
    assert get("repeats_max") == StepConfig.repeats_max
    assert get("delay_se") == StepConfig.delay_se
    assert not set_("delay_se", 0.0).successful                # below its range
    assert set_("repeats_max", 6).successful and set_("delay_se", 0.002).successful
    exp = node._make_experiment()
    assert (exp.config.repeats_max, exp.config.delay_se) == (6, 0.002)
    # repeats above repeats_max: the experiment is refused (`start` says why)
    assert set_("repeats", 8).successful
    with pytest.raises(ExperimentError, match="repeats_max"):
        node._make_experiment()


def test_the_square_wave_parameter_reaches_the_experiment(step_node):
    node, set_, get = step_node
    assert get("wave") is StepConfig.wave is True
    assert not set_("wave", 1).successful               # a bool, not a number
    assert set_("wave", False).successful
    assert get("lag_rse") == StepConfig.lag_rse
    assert not set_("lag_rse", 0.0).successful                 # below its range
    assert set_("lag_rse", 0.05).successful
    config = node._make_experiment().config
    assert (config.wave, config.lag_rse) == (False, 0.05)

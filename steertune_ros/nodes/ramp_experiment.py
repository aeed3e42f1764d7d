"""Ramp experiment node: slow valve ramp in each direction for the deadband (thesis 3.4.2.1)."""

from __future__ import annotations

import sys

from rcl_interfaces.msg import ParameterDescriptor

from ..core.experiments import RampConfig, RampExperiment
from .experiment_base import ExperimentNode
from .spin import spin_node
from .interfaces import RAMP_DATA_TOPIC

__all__ = ["RampExperimentNode", "main"]


class RampExperimentNode(ExperimentNode):
    """Run `RampExperiment` on the live angle; publish its records on /ramp_experiment/data."""

    DATA_TOPIC = RAMP_DATA_TOPIC
    CONFIG = RampConfig
    EXPERIMENT_PARAMS = {
        "start": ("Highest normalised valve command the slow ramp starts from (the probe "
                  "lowers it below the deadband)", 0.0, 0.95),
        "probe_slope": ("Slope of the probe for motion onset [1/s]", 1e-3, 1.0),
        "probe_backoff": ("The slow ramp starts at most this far below the probe's onset "
                          "[normalised]", 0.01, 1.0),
        "min_rest": ("Ramp time needed at rest below the deadband [s]", 0.0, 60.0),
        "slope": ("Ramp slope alpha [1/s, normalised valve]", 1e-4, 1.0),
        "u_end": ("Largest normalised command; reaching it without motion aborts",
                  0.01, 1.0),
        "motion_threshold": ("Angle change that counts as motion [rad]", 1e-4, 0.2),
        "active_travel": ("Travel recorded past the motion threshold [rad]", 1e-3, 1.0),
        "rest_rate": ("Rate below which the vehicle counts as stopped on the way "
                      "down [rad/s]", 1e-5, 0.5),
        "rest_window": ("Shortest window of the stop-rate estimate [s] (longer where "
                        "the measured noise needs it)", 0.06, 10.0),
    }

    def __init__(self, **kwargs):
        super().__init__("ramp_experiment", **kwargs)

    def _declare_extra(self) -> None:
        self.declare_parameter("probe", True, ParameterDescriptor(
            description="Find the motion onset with a fast probe before each slow ramp"))
        self.declare_parameter("ramp_down", True, ParameterDescriptor(
            description="Ramp back down after motion to measure the stop current "
                        "(deadband hysteresis)"))

    def _make_experiment(self) -> RampExperiment:
        p = self.get_parameter
        config = RampConfig(
            directions=self._directions(), ramp_down=bool(p("ramp_down").value),
            probe=bool(p("probe").value),
            safety=self._safety(),
            **{k: float(p(k).value) for k in self.EXPERIMENT_PARAMS})
        return RampExperiment(config)


def main(args=None):
    return spin_node(RampExperimentNode, args)


if __name__ == "__main__":
    sys.exit(main())

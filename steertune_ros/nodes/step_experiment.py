"""Step experiment node: repeated deadband-compensated steps in each direction (thesis 3.6.1)."""

from __future__ import annotations

import sys

from rcl_interfaces.msg import IntegerRange, ParameterDescriptor

from ..core.experiments import MAX_STEP_REPEATS, StepConfig, StepExperiment
from .experiment_base import ExperimentNode
from .spin import spin_node
from .interfaces import STEP_DATA_TOPIC

__all__ = ["StepExperimentNode", "main"]


class StepExperimentNode(ExperimentNode):
    """Run `StepExperiment` on the live angle; publish its records on /step_experiment/data."""

    DATA_TOPIC = STEP_DATA_TOPIC
    CONFIG = StepConfig
    EXPERIMENT_PARAMS = {
        "u_step": ("Step amplitude in normalised useful actuation", 0.01, 1.0),
        "u_step_low": ("Amplitude of the first repeat, for the valve flow line (0: all at "
                       "u_step; else below u_step)", 0.0, 1.0),
        "duration": ("Step length [s]", 0.1, 60.0),
        "duration_max": ("Longest step, for a slow response [s]", 0.1, 120.0),
        "pre_time": ("Zero-valve samples kept before the onset [s]", 0.0, 10.0),
        "post_time": ("Shortest zero-valve hold after the step, recorded as its coast "
                      "[s]", 0.0, 10.0),
        "d_pos": ("Identified deadband half-width, positive side [normalised]", 0.0, 0.99),
        "d_neg": ("Identified deadband half-width, negative side [normalised]", 0.0, 0.99),
        "travel_limit": ("Largest angle travel of a step [rad]", 0.01, 2.0),
        "motion_threshold": ("A step moving less than this aborts with no motion [rad]",
                             1e-4, 0.5),
        "delay_se": ("Standard error of the transport delay the steps aim for: rounds of steps "
                     "are added beyond repeats (up to repeats_max) while the steps so far "
                     "predict a larger one [s]", 1e-4, 1.0),
        "lag_rse": ("Relative standard error of the lag the square wave aims for besides "
                    "delay_se: it runs on while either is predicted larger", 1e-3, 1.0),
    }

    def __init__(self, **kwargs):
        super().__init__("step_experiment", **kwargs)

    def _declare_extra(self) -> None:
        self.declare_parameter("repeats", StepConfig.repeats, ParameterDescriptor(
            description="Steps per direction, run in turn; each adds an onset and a close to "
                        "the fit of delay and lag",
            integer_range=[IntegerRange(from_value=1, to_value=MAX_STEP_REPEATS, step=1)]))
        self.declare_parameter("repeats_max", StepConfig.repeats_max, ParameterDescriptor(
            description="Most steps per direction, at least repeats: further rounds run while "
                        "the delay's predicted standard error exceeds delay_se",
            integer_range=[IntegerRange(from_value=1, to_value=MAX_STEP_REPEATS, step=1)]))
        self.declare_parameter("wave", StepConfig.wave, ParameterDescriptor(
            description="After repeats, where the delay's predicted standard error exceeds "
                        "delay_se: a square wave across the deadband (u_step either way, "
                        "reversed about the start angle within travel_limit) instead of more "
                        "rounds of steps"))

    def _make_experiment(self) -> StepExperiment:
        p = self.get_parameter
        config = StepConfig(directions=self._directions(), safety=self._safety(),
                            repeats=int(p("repeats").value),
                            repeats_max=int(p("repeats_max").value),
                            wave=bool(p("wave").value),
                            **{k: float(p(k).value) for k in self.EXPERIMENT_PARAMS})
        return StepExperiment(config)


def main(args=None):
    return spin_node(StepExperimentNode, args)


if __name__ == "__main__":
    sys.exit(main())

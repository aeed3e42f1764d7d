"""The information on the lag and the delay per second: the step experiment against square waves

How much the lag and the delay an excitation tells per second of experiment, for the step
experiment the tool runs and for bidirectional square waves, over the robustness benchmark's
plant family.

Run: ``python bench/bench_excitation_information.py [--plants 200] [--jobs 2]``. Prints tables;
not part of the test suite.

What any fit of a record can reach is its Cramér-Rao bound: for white sensor noise ``sigma`` the
covariance of ``(tau, theta)`` is at least ``sigma^2`` times the inverse of the Fisher
information left once the record's own linear parameters (initial angle, gains) are projected
out. Information adds over independent samples, so an excitation is measured by its
information per second of experiment.

- **Steps**: for each plant of `bench_identification_robustness.draw_family` the default step
  experiment (`StepConfig`, compensated with the plant's own half-widths, as after an exact
  ramp) runs against the plant offline, as the node runs it; `plant_id.lag_standard_errors`
  gives the bound of its records (each step's initial angle and gain free), over the whole time
  the experiment took (steps, coasts, returns, standstill checks).
- **Square waves**: the useful actuation switches between ``+A`` and ``-A`` (through the
  deadband inverse, so the valve jumps across the deadband at each switch) every ``H (tau +
  theta)``, at least `MIN_HALF_PERIOD`, from rest, for `SQUARE_DURATION`; the initial angle
  and each direction's gain are free (an error of one side's half-width scales that side's
  input, which its gain absorbs). The angle moves back and forth over ``K A`` times the
  half-period, so the half-period is shortened where that would exceed the step experiment's
  `StepConfig.travel_limit` (0.3 rad); the last column says on how many plants. A real run
  would take the half-period from the steps' own estimate of the delay plus lag.

Printed per excitation: the information per second against the steps' (tau and theta, the
ratio of the variance bounds per second; median and percentiles over the family), and the share
of the family on which ``max_duration`` (300 s) of that excitation would bound tau's standard
error by `TAU_SE_GOAL` (2.5 %, about 5 % at two of them) and theta's by `THETA_SE_GOAL`:
alone, and after the steps as they ran or after `FEW_STEPS` per direction (the square wave for
the rest of the 300 s, both records fitted together; their marginal informations added, which
the joint fit's is at least, the Schur complement being superadditive). The steps are also
shown for the time they ran: they stop once the delay's predicted error is
`StepConfig.delay_se`. This is a bound on what a design can tell, not a run of one: the
identification the tool ships fits the steps (bench_identification_robustness.py).
"""

from __future__ import annotations

import argparse
import multiprocessing
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_identification_robustness import TAU_SE_GOAL, draw_family  # noqa: E402

from steertune_ros.core.experiments import SafetyConfig, StepConfig, StepExperiment  # noqa: E402
from steertune_ros.core.pipeline import PipelineError, run_experiment  # noqa: E402
from steertune_ros.core.plant import SteeringPlant  # noqa: E402
from steertune_ros.core.plant_id import _jacobian, lag_standard_errors  # noqa: E402

THETA_SE_GOAL = 0.0075   # s: about 15 ms at two standard errors (the p95 goal)
SQUARE_DURATION = 20.0   # s of each square wave (its information per second is about steady)
MIN_HALF_PERIOD = 0.1    # s
FEW_STEPS = 2            # steps per direction before a square wave that takes the rest
SQUARE_WAVES = ((0.8, 2.0), (0.8, 1.0), (0.4, 2.0), (0.4, 1.0))
"""(amplitude A of useful actuation, half-period in units of tau + theta) of the square waves."""


class _CountingPlant(SteeringPlant):
    """A `SteeringPlant` that counts the samples an experiment drives."""

    samples = 0

    def step(self, u):
        self.samples += 1
        return super().step(u)


def step_information(plant, repeats=None) -> tuple:
    """Information per second of the step experiment on `plant` (`_information`), the default
    one or exactly `repeats` steps per direction: ``(2-vector, experiment seconds, steps)``;
    ``None`` where the experiment aborts."""
    sim = _CountingPlant(plant)
    sim.reset(seed=0)
    fixed = {} if repeats is None else {"repeats": repeats, "repeats_max": repeats}
    config = StepConfig(d_pos=plant.d_pos, d_neg=plant.d_neg, **fixed)
    try:
        records = run_experiment(sim, StepExperiment(config), Ts=plant.Ts)
    except PipelineError:
        return None
    steps = []
    for rec in records:
        gain = plant.K if rec.direction > 0 else (plant.K_neg or plant.K)
        steps.append((np.asarray(rec.t), gain, rec.u_lti, rec.close_time()))
    seconds = sim.samples * plant.Ts
    tau_se, theta_se = lag_standard_errors(steps, plant.tau, plant.delay, plant.noise_sigma)
    return _information(tau_se, theta_se) / seconds, seconds, len(steps)


def _information(tau_se: float, theta_se: float) -> np.ndarray:
    """The diagonal of the inverse variance bound: what this bench compares."""
    return np.array([tau_se ** -2, theta_se ** -2])


def square_wave_information(plant, amplitude: float, half_period_lags: float) -> tuple:
    """Fisher information per second of a square wave of `amplitude` switching every
    `half_period_lags` (tau + theta), at most the travel limit's worth: ``(2-vector, whether
    the travel limit shortened the half-period)``. Each half-period is a pulse of one
    direction (`plant_id`'s step model and its Jacobian), the positive one first."""
    tau, theta, sigma = plant.tau, plant.delay, plant.noise_sigma
    gains = (plant.K, plant.K_neg or plant.K)
    half = max(MIN_HALF_PERIOD, half_period_lags * (tau + theta))
    travel_half = StepConfig().travel_limit / (max(gains) * amplitude)
    capped = travel_half < half
    half = min(half, travel_half)
    t = np.arange(0.0, SQUARE_DURATION, plant.Ts)
    unit = np.zeros((2, t.size))       # each direction's response per unit of its gain
    shared = np.zeros((t.size, 2))     # the response's derivatives by tau and theta
    for k, onset in enumerate(np.arange(0.0, SQUARE_DURATION, half)):
        side = k % 2
        J = _jacobian(t - onset, gains[side], tau, theta, amplitude * (1 - 2 * side), True,
                      half)
        unit[side] += J[:, 0]
        shared += J[:, 1:]
    own = np.column_stack([np.ones(t.size), unit[0], unit[1]])
    A, B = own.T @ own, own.T @ shared
    info = (shared.T @ shared - B.T @ np.linalg.solve(A, B)) / sigma ** 2
    cov = np.linalg.inv(info)
    return _information(*np.sqrt(np.diag(cov))) / SQUARE_DURATION, capped


def run(plant):
    steps, few = step_information(plant), step_information(plant, FEW_STEPS)
    if steps is None or few is None:
        return None
    waves = [square_wave_information(plant, a, h) for a, h in SQUARE_WAVES]
    return plant, steps, few, waves


def _goal_share(information: np.ndarray, plants) -> tuple:
    """Shares of the plants whose `information` (one row each, `_information`) bounds tau's
    relative and theta's standard error by the goals."""
    tau = np.array([p.tau for p in plants])
    tau_se, theta_se = 1.0 / np.sqrt(information.T)
    return float(np.mean(tau_se / tau <= TAU_SE_GOAL)), float(np.mean(theta_se <= THETA_SE_GOAL))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--plants", type=int, default=200)
    ap.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args(argv)
    plants = draw_family(args.plants)
    t0 = time.perf_counter()
    with multiprocessing.get_context("spawn").Pool(args.jobs) as pool:
        results = pool.map(run, plants, chunksize=4)
    done = [r for r in results if r is not None]
    print(f"{len(done)} of {len(plants)} plants (the step experiment aborted on "
          f"{len(plants) - len(done)}), {time.perf_counter() - t0:.0f} s")
    kept = [r[0] for r in done]
    step_info = np.array([r[1][0] for r in done])
    seconds = np.array([r[1][1] for r in done])
    n_steps = np.array([r[1][2] for r in done])
    few_info = np.array([r[2][0] for r in done])
    few_seconds = np.array([r[2][1] for r in done])
    budget = SafetyConfig().max_duration
    print(f"step experiment: {np.median(n_steps):.0f} steps in {np.median(seconds):.0f} s "
          f"(median; p5-p95 {np.percentile(seconds, 5):.0f}-{np.percentile(seconds, 95):.0f} s)")
    print(f"share of the family where {budget:g} s bound tau SE by {100 * TAU_SE_GOAL:g} % "
          f"and theta SE by {1e3 * THETA_SE_GOAL:g} ms (tau / theta):")
    as_run = step_info * seconds[:, None]
    tau_ok, theta_ok = _goal_share(step_info * budget, kept)
    print(f"  steps for {budget:g} s at the experiment's rate  {100 * tau_ok:5.1f} % / "
          f"{100 * theta_ok:5.1f} %")
    tau_ok, theta_ok = _goal_share(as_run, kept)
    print(f"  (the steps as run, for their own time:  {100 * tau_ok:5.1f} % / "
          f"{100 * theta_ok:5.1f} %)")
    print()
    print(f"{FEW_STEPS} steps per direction: {np.median(few_seconds):.0f} s (median)")
    print()
    print("excitation                         information per second / steps'     share at "
          f"{budget:g} s, tau / theta                  travel-")
    print("                                   tau p5 / p50 / p95  theta p5 / p50 / p95  "
          f"alone         after the steps  after {FEW_STEPS} steps    capped")
    rest = np.maximum(budget - seconds, 0.0)[:, None]
    few_run = few_info * few_seconds[:, None]
    few_rest = np.maximum(budget - few_seconds, 0.0)[:, None]
    for i, (a, h) in enumerate(SQUARE_WAVES):
        info = np.array([r[3][i][0] for r in done])
        ratio = info / step_info
        capped = np.mean([r[3][i][1] for r in done])
        alone = _goal_share(info * budget, kept)
        after = _goal_share(as_run + info * rest, kept)
        after_few = _goal_share(few_run + info * few_rest, kept)
        rt = np.percentile(ratio[:, 0], [5, 50, 95])
        rh = np.percentile(ratio[:, 1], [5, 50, 95])
        print(f"square +-{a:g}, half {h:g}(tau+theta)  {rt[0]:6.2f} /{rt[1]:6.2f} /{rt[2]:6.2f}"
              f"  {rh[0]:6.2f} /{rh[1]:6.2f} /{rh[2]:6.2f}  {100 * alone[0]:5.1f} / "
              f"{100 * alone[1]:5.1f} %  {100 * after[0]:5.1f} / {100 * after[1]:5.1f} %  "
              f"{100 * after_few[0]:5.1f} / {100 * after_few[1]:5.1f} %   {100 * capped:5.1f} %")
    return 0


if __name__ == "__main__":
    sys.exit(main())

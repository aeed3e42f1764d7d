"""Tests for steertune_ros.core.plant_id (step-experiment identification)."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from steertune_ros.core.plant import PlantConfig, SteeringPlant
from steertune_ros.core.plant_id import (PlantIdentificationError, StepFit, _jacobian, fit_step,
                                         fit_steps, lag_standard_errors, step_response)

TS = 0.01


def step_experiment(K, tau, sigma, seed, u_step, T, delay=0.0, n_pre=20, **cfg):
    """Hold zero for n_pre samples, then step; t = 0 is the step instant."""
    t, y, _ = pulse_experiment(K, tau, sigma, seed, u_step, T, 0.0, delay, n_pre, **cfg)
    return t, y


@pytest.mark.parametrize("K, tau, u, theta", [(1.0, 0.1, 1.0, 0.0), (0.145, 0.118, 0.5, 0.17),
                                              (2.0, 1.0, -0.3, 0.05), (0.5, 0.01, 1.0, 0.013)])
def test_step_response_matches_ode(K, tau, u, theta):
    t_eval = np.linspace(0.0, 3.0, 301)

    def rhs(t, x):
        u_del = u if t >= theta else 0.0
        return [x[1], (K * u_del - x[1]) / tau]

    # Integrate the delay interval and the active interval separately (input jumps at theta).
    y = np.zeros_like(t_eval)
    after = t_eval >= theta
    sol = solve_ivp(rhs, (theta, 3.0), [0.0, 0.0], t_eval=t_eval[after], rtol=1e-11,
                    atol=1e-13, method="LSODA" if tau < 0.05 else "DOP853")
    y[after] = sol.y[0]
    np.testing.assert_allclose(step_response(t_eval, K, tau, u, theta), y, rtol=1e-7, atol=1e-10)


@pytest.mark.parametrize("delay", [0.0, 0.17, 0.0437])
def test_step_response_equals_exact_zoh_plant_samples(delay):
    K, tau, u = 0.145, 0.118, 0.5
    t, y = step_experiment(K, tau, 0.0, 0, u, 2.0, delay=delay)
    np.testing.assert_allclose(y, step_response(t, K, tau, u, delay), rtol=1e-10, atol=1e-14)


def test_analytic_jacobian_matches_finite_differences():
    ts = np.linspace(0.0, 2.0, 201)
    p = np.array([0.7, 0.2, 0.1337])
    J = _jacobian(ts, *p, -0.4, True)
    h = 1e-6
    for j in range(3):
        dp = np.zeros(3)
        dp[j] = h
        fd = (step_response(ts, *(p + dp)[:2], -0.4, (p + dp)[2])
              - step_response(ts, *(p - dp)[:2], -0.4, (p - dp)[2])) / (2 * h)
        np.testing.assert_allclose(J[:, j], fd, rtol=1e-5, atol=1e-8)


def test_step_response_rejects_bad_parameters():
    with pytest.raises(ValueError, match="tau"):
        step_response([0.0, 1.0], 1.0, 0.0, 1.0)
    with pytest.raises(ValueError, match="theta"):
        step_response([0.0, 1.0], 1.0, 0.1, 1.0, theta=-0.1)
    for t_close in (0.0, -1.0, float("nan")):
        with pytest.raises(ValueError, match="t_close"):
            step_response([0.0, 1.0], 1.0, 0.1, 1.0, t_close=t_close)


def pulse_experiment(K, tau, sigma, seed, u_step, T_on, T_off, delay=0.0, n_pre=20, **cfg):
    """Hold zero for n_pre samples, step for `T_on`, then zero again for `T_off` more seconds:
    ``(t, y, t_close)``; t = 0 is the step instant."""
    cfg.setdefault("gamma_min", -10.0)
    cfg.setdefault("gamma_max", 10.0)
    plant = SteeringPlant(PlantConfig(K=K, tau=tau, delay=delay, noise_sigma=sigma, seed=seed,
                                      Ts=TS, **cfg))
    n_on, n_off = int(round(T_on / TS)), int(round(T_off / TS))
    y = plant.simulate(np.r_[np.zeros(n_pre), np.full(n_on, u_step), np.zeros(n_off)])
    # Sample k is read before input k is applied: the step starts at the last pre-step sample.
    t = np.arange(-n_pre + 1, n_on + n_off + 1) * TS
    return t, y, n_on * TS


@pytest.mark.parametrize("delay", [0.0, 0.17, 0.0437])
def test_pulse_response_equals_exact_zoh_plant_samples(delay):
    """With the input back at zero from `t_close`, the coast (the delay, then the lag's decay
    to a standstill at ``K u t_close``) matches the exactly discretised plant."""
    K, tau, u = 0.145, 0.118, 0.5
    t, y, t_close = pulse_experiment(K, tau, 0.0, 0, u, 1.0, 1.5, delay=delay)
    np.testing.assert_allclose(y, step_response(t, K, tau, u, delay, t_close), rtol=1e-10,
                               atol=1e-14)
    assert y[-1] == pytest.approx(K * u * t_close, rel=1e-4)


def test_pulse_jacobian_matches_finite_differences():
    ts = np.linspace(0.0, 3.0, 301)
    p = np.array([0.7, 0.2, 0.1337])
    J = _jacobian(ts, *p, -0.4, True, 1.23)
    h = 1e-6
    for j in range(3):
        dp = np.zeros(3)
        dp[j] = h
        fd = (step_response(ts, *(p + dp)[:2], -0.4, (p + dp)[2], 1.23)
              - step_response(ts, *(p - dp)[:2], -0.4, (p - dp)[2], 1.23)) / (2 * h)
        np.testing.assert_allclose(J[:, j], fd, rtol=1e-5, atol=1e-8)


def test_the_coast_after_the_close_narrows_delay_and_lag():
    """A slow noisy plant: fitting the coast as well as the step gives smaller standard errors
    of the delay and the lag (the close shows them a second time), and the errors stay within
    their standard errors."""
    K, tau, delay, sigma, u = 0.06, 0.4, 0.12, 0.004, 0.8
    ratios, z = [], []
    for seed in range(12):
        t, y, t_close = pulse_experiment(K, tau, sigma, seed, u, 2.5, 1.5, delay=delay)
        both = fit_step(t, y, u, fit_delay=True, Ts=TS, t_close=t_close)
        step = fit_step(t[t < t_close], y[t < t_close], u, fit_delay=True, Ts=TS)
        ratios.append((both.theta_se / step.theta_se, both.tau_se / step.tau_se))
        z += [(both.theta - delay) / both.theta_se, (both.tau - tau) / both.tau_se]
    assert np.all(np.median(ratios, axis=0) < 0.8), np.median(ratios, axis=0)
    assert max(map(abs, z)) < 3.5 and np.sqrt(np.mean(np.square(z))) < 1.6, z


def test_thesis_fit_uses_the_samples_before_the_close():
    """(3.16)-(3.18) model a step that stays on: the lag-only fit with `t_close` is the fit of
    the samples before it, bit for bit."""
    t, y, t_close = pulse_experiment(0.5, 0.2, 1e-3, 3, 0.5, 2.0, 1.0)
    assert reason(t, y, 0.5) == "saturated"           # switched off, and not told
    on = t < t_close
    np.testing.assert_equal(fit_step(t, y, 0.5, t_close=t_close).as_dict(),
                            fit_step(t[on], y[on], 0.5).as_dict())
    fit = fit_step(t, y, 0.5, fit_delay=True, t_close=t_close)
    assert fit.K == pytest.approx(0.5, rel=0.01) and fit.n_samples == np.count_nonzero(t >= 0)


@pytest.mark.parametrize("fit_delay", [False, True])
def test_noise_free_fit_is_exact(fit_delay):
    K, tau, theta = 0.6, 0.25, (0.0437 if fit_delay else 0.0)
    t, y = step_experiment(K, tau, 0.0, 0, 0.8, 3.0, delay=theta)
    fit = fit_step(t, y, 0.8, fit_delay=fit_delay)
    np.testing.assert_allclose([fit.K, fit.tau, fit.theta], [K, tau, theta], rtol=1e-6,
                               atol=1e-8)
    assert fit.rmse < 1e-9 and fit.r2 == pytest.approx(1.0)
    assert fit.model == ("lag_delay" if fit_delay else "lag")
    assert fit.n_samples == 301  # t = 0 (the last pre-step sample) counts
    assert math.isnan(fit.theta_se) != fit_delay


# Tolerances at sigma = 1e-3, u_step = 0.5, 4 s step, six seeds each: K within 2 %, tau within
# 5 %, except K = 0.1, tau = 0.05 whose lag offset K u tau = 2.5 mrad is only 2.5 sigma (25 %).
@pytest.mark.parametrize("K", [0.1, 0.5, 1.0])
@pytest.mark.parametrize("tau", [0.05, 0.3, 1.0])
def test_fit_recovers_K_and_tau_on_noisy_steps(K, tau):
    tol_tau = 0.25 if K * tau < 0.01 else 0.05
    for seed in range(6):
        t, y = step_experiment(K, tau, 1e-3, seed, 0.5, 4.0)
        fit = fit_step(t, y, 0.5)
        assert fit.K == pytest.approx(K, rel=0.02)
        assert fit.tau == pytest.approx(tau, rel=tol_tau)
        # The reported standard errors explain the error.
        assert abs(fit.K - K) < 4 * fit.K_se
        assert abs(fit.tau - tau) < 4 * fit.tau_se
        assert fit.nfev < 50


@pytest.mark.parametrize("fit_delay", [False, True])
def test_standard_errors_are_calibrated(fit_delay):
    K, tau, theta, sigma = 0.5, 0.2, (0.1 if fit_delay else 0.0), 0.003
    est, se = [], []
    for seed in range(24):
        t, y = step_experiment(K, tau, sigma, seed, 0.5, 3.0, delay=theta)
        f = fit_step(t, y, 0.5, fit_delay=fit_delay)
        est.append((f.K, f.tau, f.theta))
        se.append((f.K_se, f.tau_se, f.theta_se))
    est, se = np.array(est), np.array(se)
    p = 3 if fit_delay else 2
    ratio = est[:, :p].std(axis=0, ddof=1) / se[:, :p].mean(axis=0)
    assert np.all((ratio > 0.6) & (ratio < 1.6)), ratio
    # No bias beyond the Monte-Carlo error of the mean.
    bias = est[:, :p].mean(axis=0) - np.array([K, tau, theta])[:p]
    assert np.all(np.abs(bias) < 3 * se[:, :p].mean(axis=0) / math.sqrt(24)), bias


def test_negative_step_and_offset_initial_angle():
    t, y = step_experiment(0.5, 0.2, 1e-3, 3, -0.6, 3.0)
    ref = fit_step(t, y, -0.6)
    shifted = fit_step(t, y + 0.3, -0.6)
    explicit = fit_step(t[t > 0], y[t > 0] + 0.3, -0.6, y0=float(np.mean(y[t <= 0]) + 0.3))
    assert ref.K == pytest.approx(0.5, rel=0.02) and ref.tau == pytest.approx(0.2, rel=0.05)
    np.testing.assert_allclose([shifted.K, shifted.tau], [ref.K, ref.tau], rtol=1e-8)
    np.testing.assert_allclose([explicit.K, explicit.tau], [ref.K, ref.tau], rtol=1e-8)
    d = fit_step(t, y, -0.6, fit_delay=True)
    assert d.K == pytest.approx(0.5, rel=0.02) and d.theta < 0.02


THESIS = dict(K=0.145, tau=0.118, delay=0.17)


def test_delay_free_fit_folds_the_delay_into_tau():
    """Thesis 4.3/4.5.1: the delay-free NLS gives tau ~ 0.288 s on a 0.118 s lag + 0.17 s delay."""
    for seed in range(5):
        t, y = step_experiment(THESIS["K"], THESIS["tau"], 0.002, seed, 0.5, 5.0,
                               delay=THESIS["delay"])
        fit = fit_step(t, y, 0.5)
        assert 0.27 < fit.tau < 0.33
        assert fit.tau > 2.0 * THESIS["tau"]
        assert fit.K == pytest.approx(THESIS["K"], rel=0.02)


def test_delay_fit_recovers_the_thesis_plant():
    # sigma = 0.002 rad, one 5 s step of u = 1.0, 20 pre-step samples. The reported standard
    # errors are ~10 ms for theta and ~8 % for tau, so the 20 ms / 15 % targets are ~2 SE: they
    # hold for the median over seeds and for the reported SE, and each seed is checked against
    # 3.5 of its own SE (a per-seed 20 ms bound would fail ~1 seed in 10 by chance alone).
    errs = []
    for seed in range(8):
        t, y = step_experiment(THESIS["K"], THESIS["tau"], 0.002, seed, 1.0, 5.0,
                               delay=THESIS["delay"])
        f = fit_step(t, y, 1.0, fit_delay=True)
        e_theta, e_tau = f.theta - THESIS["delay"], f.tau / THESIS["tau"] - 1.0
        errs.append((abs(e_theta), abs(e_tau)))
        assert abs(e_theta) < 3.5 * f.theta_se
        assert abs(f.tau - THESIS["tau"]) < 3.5 * f.tau_se
        assert f.theta_se < 0.02 and f.tau_se < 0.15 * THESIS["tau"]
        assert f.K == pytest.approx(THESIS["K"], rel=0.01)
    med = np.median(errs, axis=0)
    assert med[0] < 0.020 and med[1] < 0.15
    assert np.mean(np.array(errs)[:, 0] < 0.020) >= 0.75


def test_delay_fit_is_robust_to_tilt_and_wiggle():
    """Thesis 4.1: a sensitive sensor adds body tilt; a slow small drift must not derail the fit."""
    t, y = step_experiment(THESIS["K"], THESIS["tau"], 0.002, 1, 1.0, 5.0, delay=THESIS["delay"])
    tilt = 0.002 * np.sin(2 * np.pi * 0.4 * t) * (t > 0) + 0.001 * np.exp(-t / 0.3) * (t > 0) \
        * np.sin(2 * np.pi * 3.0 * t)
    f = fit_step(t, y + tilt, 1.0, fit_delay=True)
    # A correlated 2 mrad tilt biases the split by a few SE (~35 ms here) but must not derail it.
    assert abs(f.theta - THESIS["delay"]) < 0.05
    assert f.tau == pytest.approx(THESIS["tau"], rel=0.4)
    assert f.K == pytest.approx(THESIS["K"], rel=0.02)
    assert f.r2 > 0.999
    lag = fit_step(t, y + tilt, 1.0)
    assert 0.27 < lag.tau < 0.34


def test_fit_delay_zero_delay_plant_and_theta_max():
    t, y = step_experiment(1.0, 0.3, 1e-3, 0, 0.5, 3.0)
    f = fit_step(t, y, 0.5, fit_delay=True)
    assert f.theta < 0.01 and f.tau == pytest.approx(0.3, rel=0.05)
    t, y = step_experiment(1.0, 0.1, 1e-3, 0, 0.5, 3.0, delay=0.3)
    capped = fit_step(t, y, 0.5, fit_delay=True, theta_max=0.1)
    assert capped.theta <= 0.1 + 1e-12


def test_as_dict():
    t, y = step_experiment(1.0, 0.3, 1e-3, 0, 0.5, 3.0)
    d = fit_step(t, y, 0.5).as_dict()
    assert set(d) == {f for f in StepFit.__dataclass_fields__}
    assert isinstance(d["n_samples"], int) and isinstance(d["K"], float) and d["model"] == "lag"


# ---- failure reasons -------------------------------------------------------------------------

def reason(*args, **kwargs):
    with pytest.raises(PlantIdentificationError) as info:
        fit_step(*args, **kwargs)
    assert isinstance(info.value, ValueError)
    return info.value.reason


@pytest.mark.parametrize("fit_delay", [False, True])
def test_no_motion_inside_the_deadband(fit_delay):
    t, y = step_experiment(1.0, 0.1, 2e-3, 0, 0.25, 3.0, d_pos=0.3, d_neg=0.3)
    assert reason(t, y, 0.25, fit_delay=fit_delay) == "no_motion"
    assert reason(t, np.zeros_like(t), 0.25, fit_delay=fit_delay) == "no_motion"


@pytest.mark.parametrize("fit_delay", [False, True])
def test_saturated_at_the_mechanical_stop(fit_delay):
    t, y = step_experiment(1.0, 0.1, 1e-3, 0, 0.5, 4.0, gamma_max=0.5)
    assert reason(t, y, 0.5, fit_delay=fit_delay) == "saturated"
    active = y < 0.48  # the caller may pass only the part before the stop
    f = fit_step(t[active], y[active], 0.5, fit_delay=fit_delay)
    assert f.K == pytest.approx(1.0, rel=0.02)


def test_saturated_when_input_switched_off_inside_the_data():
    plant = SteeringPlant(PlantConfig(K=0.5, tau=0.1, noise_sigma=1e-3, gamma_max=5.0))
    y = plant.simulate(np.r_[np.full(200, 0.5), np.zeros(200)])
    t = np.arange(1, 401) * TS
    assert reason(t, y, 0.5) == "saturated"


def test_too_short():
    t, y = step_experiment(1.0, 0.1, 1e-3, 0, 0.5, 0.15)  # 15 samples after the step
    assert reason(t, y, 0.5) == "too_short"
    t, y = step_experiment(1.0, 1.0, 1e-3, 0, 0.5, 0.6)  # 60 samples but only 0.6 tau
    assert reason(t, y, 0.5) == "too_short"
    assert reason(t, y, 0.5, fit_delay=True) == "too_short"
    assert reason(np.array([0.0]), np.array([0.0]), 0.5) == "too_short"


@pytest.mark.parametrize("fit_delay", [False, True])
def test_not_converged_when_the_angle_moves_against_the_input(fit_delay):
    t, y = step_experiment(0.5, 0.2, 1e-3, 0, 0.5, 3.0)
    assert reason(t, -y, 0.5, fit_delay=fit_delay) == "not_converged"


@pytest.mark.parametrize("mutate", [
    lambda t, y: (t, np.r_[y[:-1], np.nan], 0.5),
    lambda t, y: (t, y[:-1], 0.5),
    lambda t, y: (t[::-1], y, 0.5),
    lambda t, y: (np.r_[t[:5], t[4], t[6:]], y, 0.5),
    lambda t, y: (t, y, 0.0),
    lambda t, y: (t, y, float("inf")),
    lambda t, y: (t, np.c_[y, y], 0.5),
    lambda t, y: (t, np.r_[y[:-1], np.inf], 0.5),
])
def test_bad_input(mutate):
    t, y = step_experiment(0.5, 0.2, 1e-3, 0, 0.5, 1.0)
    assert reason(*mutate(t, y)) == "bad_input"


def test_bad_options():
    t, y = step_experiment(0.5, 0.2, 1e-3, 0, 0.5, 1.0)
    assert reason(t, y, 0.5, Ts=0.0) == "bad_input"
    for t_close in (0.0, float("nan"), "1", True):
        assert reason(t, y, 0.5, t_close=t_close) == "bad_input"
    assert reason(t, y, 0.5, t_close=0.1) == "too_short"
    assert reason(t, y, 0.5, theta_max=-1.0, fit_delay=True) == "bad_input"
    assert reason(t, y, 0.5, y0=float("nan")) == "bad_input"


# ------------------------------------------------------------------------- several steps at once
def shared_plant_steps(seed, sigma, K=0.06, tau=0.05, delay=0.2, n=8, T=2.5):
    """`n` steps of one plant, alternating sign, gains differing by 10 % from step to step."""
    steps = []
    for i in range(n):
        u = (0.8 if i % 2 == 0 else -0.6)
        k = K * (1.0 + 0.1 * (i % 3))
        t, y = step_experiment(k, tau, sigma, 100 * seed + i, u, T, delay=delay, n_pre=50)
        steps.append((t, y, u))
    return steps


def test_fit_steps_noise_free_is_exact_with_a_gain_per_step():
    steps = shared_plant_steps(0, 0.0, n=4)
    joint = fit_steps(steps, Ts=TS)
    np.testing.assert_allclose([joint.fits[0].tau, joint.fits[0].theta], [0.05, 0.2],
                               rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose([f.K for f in joint.fits],
                               [0.06 * (1.0 + 0.1 * (i % 3)) for i in range(4)], rtol=1e-6)
    assert joint.fitted == (0, 1, 2, 3) and joint.excluded == ()


def test_fit_steps_of_one_step_is_fit_step():
    (t, y, u), = shared_plant_steps(3, 0.002, n=1)
    one = fit_steps([(t, y, u)], Ts=TS).fits[0]
    assert one == fit_step(t, y, u, fit_delay=True, Ts=TS)


def test_fit_steps_leaves_out_a_step_without_motion():
    steps = shared_plant_steps(1, 0.002, n=3)
    t, y, _ = steps[1]
    flat = (t, np.random.default_rng(0).normal(0.0, 0.002, t.size), -0.6)
    joint = fit_steps([steps[0], flat, steps[2]], Ts=TS)
    assert joint.fitted == (0, 2) and len(joint.fits) == 2
    (index, exc), = joint.excluded
    assert index == 1 and exc.step == 1 and exc.reason == "no_motion"
    with pytest.raises(PlantIdentificationError, match="no_motion") as info:
        fit_steps([flat], Ts=TS)
    assert info.value.step == 0


def test_fit_steps_is_unbiased_where_separate_fits_combined_are_not():
    """A short lag behind a long delay under noise: the split is poorly determined in each
    step, and a lag estimate's error grows as the lag shrinks, so weighting separate fits by
    their own errors leans toward lags that came out large. Over 20 seeds the shared fit's
    mean lag error is within two standard errors of the mean, the combination's is not; the
    shared fit's delay error stays within three of its own standard errors."""
    joint_err, combined_err = [], []
    for seed in range(20):
        steps = shared_plant_steps(seed, 0.006)
        joint = fit_steps(steps, Ts=TS).fits[0]
        assert abs(joint.theta - 0.2) < 3 * joint.theta_se
        joint_err.append(joint.tau - 0.05)
        alone = [fit_step(t, y, u, fit_delay=True, Ts=TS) for t, y, u in steps]
        w = np.array([1.0 / f.tau_se ** 2 for f in alone])
        combined_err.append(float(np.sum(w * [f.tau for f in alone]) / np.sum(w)) - 0.05)
    joint_err, combined_err = np.array(joint_err), np.array(combined_err)
    assert abs(joint_err.mean()) < 2.0 * joint_err.std() / math.sqrt(joint_err.size)
    assert combined_err.mean() > 2.5 * combined_err.std() / math.sqrt(combined_err.size)


def test_fit_steps_split_error_spans_the_flat_valley():
    """Where delay and lag trade off, the shared fit's delay error is at least the reach of
    the profile RSS (over the delay grid) one noise variance above the optimum."""
    steps = shared_plant_steps(2, 0.006)
    joint = fit_steps(steps, Ts=TS)
    f = joint.fits[0]
    # The profile recomputed independently: at each grid delay the best lag by a fine grid.
    thetas = np.arange(0.0, 0.31, TS)
    taus = np.exp(np.linspace(math.log(5e-4), math.log(1.0), 400))
    n = sum(int(np.count_nonzero(t >= 0)) for t, _, _ in steps)
    rss_min, prof = None, []
    for th in thetas:
        best = np.inf
        for tau in taus:
            rss = 0.0
            for t, y, u in steps:
                a = t >= 0
                g = step_response(t[a], 1.0, tau, u, th)
                ya = y[a] - np.mean(y[t <= 0])
                rss += float(ya @ ya - (g @ ya) ** 2 / (g @ g))
            best = min(best, rss)
        prof.append(best)
    prof = np.array(prof)
    rss_min = prof.min()
    s2 = rss_min / (n - len(steps) - 2)
    inside = thetas[prof <= rss_min + s2]
    reach = max(f.theta - inside.min(), inside.max() - f.theta)
    assert f.theta_se >= 0.9 * reach
    assert f.tau_se >= 0.9 * reach


def creeping_step(v0, seed, K=0.1, tau=1.2, theta=0.1, u=0.8, sigma=0.0005):
    """A step taken while the angle still creeps at `v0` [rad/s], decaying through the lag:
    the exact response ``y0 + v0 tau (1 - e^{-t/tau}) + step_response``, zero input before."""
    t = np.arange(-50, 400) * TS
    y = 0.2 + v0 * tau * -np.expm1(-t / tau) + step_response(t, K, tau, u, theta)
    return t, y + np.random.default_rng(seed).normal(0.0, sigma, t.size), u


def test_fit_steps_takes_in_a_creep_at_the_onset():
    """A creep of 1 % of the step rate would bias the delay ~12 ms low; the fit includes each
    step's initial rate where it is significant, and not where there is none."""
    steps = [creeping_step(0.0008, seed) for seed in range(4)]
    joint = fit_steps(steps, Ts=TS)
    f = joint.fits[0]
    assert joint.creep and abs(f.theta - 0.1) < max(3 * f.theta_se, 0.002)
    assert abs(f.K - 0.1) < 3 * f.K_se
    still = fit_steps([creeping_step(0.0, seed) for seed in range(4)], Ts=TS)
    assert not still.creep and abs(still.fits[0].theta - 0.1) < 3 * still.fits[0].theta_se


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_fit_steps_takes_in_a_creep_too_small_to_detect_that_biases_the_delay(seed):
    """A long delay and lag on a noisy sensor: a creep of 0.75 % of the step rate reduces the
    residuals by less than a significance test would notice (F about 1.4), yet left out it
    biases the delay about two of its standard errors low. The fit takes the rates in where
    the two fits' difference says the bias outweighs the variance they add, and leaves them
    out on the same steps without a creep."""
    def steps(v0):
        return [creeping_step(v0, 10 * seed + k, tau=0.9, theta=0.3, sigma=0.002)
                for k in range(4)]

    crept = fit_steps(steps(0.0006), Ts=TS)
    f = crept.fits[0]
    assert crept.creep and abs(f.theta - 0.3) < 1.5 * f.theta_se, (f.theta, f.theta_se)
    still = fit_steps(steps(0.0), Ts=TS)
    assert not still.creep and abs(still.fits[0].theta - 0.3) < 2 * still.fits[0].theta_se


def _bound_by_finite_differences(steps, tau, theta, sigma):
    """The Cramer-Rao bound of (tau, theta) from the whole Jacobian of every step's angle in
    all parameters (per step the initial angle and gain, then tau and theta), by central
    differences of `step_response`: an independent derivation of `lag_standard_errors`."""
    n, h = len(steps), 1e-6
    blocks = []
    for i, (t, K, u, t_close) in enumerate(steps):
        def y(tau_, theta_):
            return step_response(t, 1.0, tau_, u, theta_, t_close)
        J = np.zeros((t.size, 2 * n + 2))
        J[:, 2 * i] = 1.0
        J[:, 2 * i + 1] = y(tau, theta)
        J[:, -2] = K * (y(tau + h, theta) - y(tau - h, theta)) / (2 * h)
        J[:, -1] = K * (y(tau, theta + h) - y(tau, theta - h)) / (2 * h)
        blocks.append(J)
    J = np.vstack(blocks)
    cov = np.linalg.inv(J.T @ J) * sigma ** 2
    return math.sqrt(cov[-2, -2]), math.sqrt(cov[-1, -1])


BOUND_STEPS = [(np.arange(-50, 450) * TS, 0.1, 0.8, 2.5),
               (np.arange(-50, 450) * TS, 0.12, -0.8, 2.5),
               (np.arange(-50, 500) * TS, 0.1, 0.4, 3.0)]


def test_lag_standard_errors_is_the_cramer_rao_bound():
    got = lag_standard_errors(BOUND_STEPS, 0.3, 0.12, 0.004)
    np.testing.assert_allclose(got, _bound_by_finite_differences(BOUND_STEPS, 0.3, 0.12, 0.004),
                               rtol=1e-6)
    # twice the steps: the errors fall by sqrt(2); twice the noise doubles them
    np.testing.assert_allclose(lag_standard_errors(BOUND_STEPS * 2, 0.3, 0.12, 0.004),
                               np.array(got) / math.sqrt(2.0), rtol=1e-9)
    np.testing.assert_allclose(lag_standard_errors(BOUND_STEPS, 0.3, 0.12, 0.008),
                               2.0 * np.array(got), rtol=1e-9)
    with pytest.raises(ValueError):
        lag_standard_errors(BOUND_STEPS, 0.0, 0.12, 0.004)


def test_lag_standard_errors_predicts_the_spread_of_the_fit():
    """Over noise seeds, the fitted delay and lag scatter as the bound says (within the
    precision of a 30-seed spread, about 13 %, and what the rates' selection adds)."""
    tau, theta, sigma = 0.3, 0.12, 0.004
    rng = np.random.default_rng(5)
    fits = []
    for _ in range(30):
        steps = [(t, 0.3 + step_response(t, K, tau, u, theta, t_close)
                  + rng.normal(0.0, sigma, t.size), u, t_close)
                 for t, K, u, t_close in BOUND_STEPS]
        f = fit_steps(steps, Ts=TS).fits[0]
        fits.append((f.tau, f.theta))
    spread = np.std(np.array(fits), axis=0, ddof=1)
    bound = np.array(lag_standard_errors(BOUND_STEPS, tau, theta, sigma))
    assert np.all(spread > 0.7 * bound) and np.all(spread < 1.4 * bound), (spread, bound)


# ------------------------------------------------------------------ square waves with the steps
WAVE_GAINS = (0.1, 0.13)            # the plant's gain while the input is positive / negative


def square_wave(half=0.8, periods=25, amplitude=0.8):
    """Sample times and the held input of a square wave from rest: ``+a`` for `half` s, ``-a``
    for `half` s, ..., then a zero-input coast of 2 s."""
    t = np.arange(-50, int(round((2 * half * periods + 2.0) / TS))) * TS
    phase = np.floor(t / half + 1e-9)
    u = np.where(phase % 2 == 0, amplitude, -amplitude)
    u[(t < 0.0) | (t >= 2 * half * periods - 1e-9)] = 0.0
    return t, u


def wave_angle(t, u, tau, theta, gains=WAVE_GAINS):
    """The wave's angle change, summed from `step_response` at each switch of each side (not
    through `lag_response`)."""
    out = np.zeros(t.size)
    for K, side in zip(gains, (np.maximum(u, 0.0), np.minimum(u, 0.0))):
        du = np.diff(side, prepend=0.0)
        for k in np.flatnonzero(du):
            out += step_response(t - t[k], K, tau, du[k], theta)
    return out


def _wave_bound_by_finite_differences(steps, wave, tau, theta, sigma):
    """`_bound_by_finite_differences` with one square wave added (its initial angle and both
    gains free)."""
    t_w, u_w = wave
    n, h = len(steps), 1e-6
    p = 2 * n + 3 + 2
    blocks = []
    for i, (t, K, u, t_close) in enumerate(steps):
        def y(tau_, theta_):
            return step_response(t, 1.0, tau_, u, theta_, t_close)
        J = np.zeros((t.size, p))
        J[:, 2 * i] = 1.0
        J[:, 2 * i + 1] = y(tau, theta)
        J[:, -2] = K * (y(tau + h, theta) - y(tau - h, theta)) / (2 * h)
        J[:, -1] = K * (y(tau, theta + h) - y(tau, theta - h)) / (2 * h)
        blocks.append(J)
    J = np.zeros((t_w.size, p))
    J[:, 2 * n] = 1.0
    J[:, 2 * n + 1] = wave_angle(t_w, u_w, tau, theta, (1.0, 0.0))
    J[:, 2 * n + 2] = wave_angle(t_w, u_w, tau, theta, (0.0, 1.0))
    J[:, -2] = (wave_angle(t_w, u_w, tau + h, theta) - wave_angle(t_w, u_w, tau - h, theta)) \
        / (2 * h)
    J[:, -1] = (wave_angle(t_w, u_w, tau, theta + h) - wave_angle(t_w, u_w, tau, theta - h)) \
        / (2 * h)
    blocks.append(J)
    J = np.vstack(blocks)
    cov = np.linalg.inv(J.T @ J) * sigma ** 2
    return math.sqrt(cov[-2, -2]), math.sqrt(cov[-1, -1])


def test_lag_standard_errors_with_a_wave_is_the_cramer_rao_bound():
    t, u = square_wave(periods=8)
    got = lag_standard_errors(BOUND_STEPS, 0.3, 0.12, 0.004, waves=[(t, u, *WAVE_GAINS)])
    np.testing.assert_allclose(
        got, _wave_bound_by_finite_differences(BOUND_STEPS, (t, u), 0.3, 0.12, 0.004),
        rtol=1e-5)
    alone = lag_standard_errors(BOUND_STEPS, 0.3, 0.12, 0.004)
    assert got[0] < 0.5 * alone[0] and got[1] < 0.5 * alone[1], (got, alone)


def noisy_wave_data(seed, tau=0.3, theta=0.12, sigma=0.004, periods=25):
    rng = np.random.default_rng(seed)
    steps = [(t, 0.3 + step_response(t, K, tau, u, theta, t_close)
              + rng.normal(0.0, sigma, t.size), u, t_close)
             for t, K, u, t_close in BOUND_STEPS]
    t, u = square_wave(periods=periods)
    wave = (t, -0.1 + wave_angle(t, u, tau, theta) + rng.normal(0.0, sigma, t.size), u)
    return steps, wave


def test_a_wave_fitted_with_the_steps_narrows_the_lag_and_the_delay():
    steps, wave = noisy_wave_data(11)
    alone = fit_steps(steps, Ts=TS)
    joint = fit_steps(steps, waves=[wave], Ts=TS)
    f, f0 = joint.fits[0], alone.fits[0]
    assert "square wave" in joint.wave_note and not alone.wave_note
    assert f.tau_se < 0.5 * f0.tau_se and f.theta_se < 0.5 * f0.theta_se
    assert abs(f.tau - 0.3) < 3 * f.tau_se and abs(f.theta - 0.12) < 3 * f.theta_se
    (w,) = joint.waves
    assert abs(w.K_pos - WAVE_GAINS[0]) < 3 * w.K_pos_se
    assert abs(w.K_neg - WAVE_GAINS[1]) < 3 * w.K_neg_se
    assert w.n_switches == 51 and w.n_samples == wave[0].size
    for fit, (_, K, _, _) in zip(joint.fits, BOUND_STEPS):
        assert abs(fit.K - K) < 3 * fit.K_se
    assert joint.cov.shape == (len(steps) + 2,) * 2


def test_the_joint_fit_scatters_as_its_bound_says():
    """Over noise seeds the lag and delay of the steps with a wave scatter as
    `lag_standard_errors` with the wave predicts (30 seeds: about 13 % precision)."""
    fits = []
    for seed in range(30):
        steps, wave = noisy_wave_data(100 + seed, periods=10)
        f = fit_steps(steps, waves=[wave], Ts=TS).fits[0]
        fits.append((f.tau, f.theta))
    spread = np.std(np.array(fits), axis=0, ddof=1)
    t, u = square_wave(periods=10)
    bound = np.array(lag_standard_errors(BOUND_STEPS, 0.3, 0.12, 0.004,
                                         waves=[(t, u, *WAVE_GAINS)]))
    assert np.all(spread > 0.7 * bound) and np.all(spread < 1.4 * bound), (spread, bound)


@pytest.mark.parametrize("spoil, why", [
    (lambda w: (w[0], np.where(w[0] > 3.0, np.nan, w[1]), w[2]), "non-finite"),
    (lambda w: (w[0][:10], w[1][:10], w[2][:10]), "at least"),
    (lambda w: (w[0][::-1], w[1], w[2]), "not increasing"),
    (lambda w: (w[0], w[1]), "not (t, y, u)"),
    (lambda w: (w[0], w[1], 0.0 * w[2]), "never leaves zero")])
def test_an_unusable_wave_leaves_the_steps_fit_with_the_reason(spoil, why):
    steps, wave = noisy_wave_data(12, periods=4)
    alone = fit_steps(steps, Ts=TS)
    kept = fit_steps(steps, waves=[spoil(wave)], Ts=TS)
    assert kept.fits == alone.fits and not kept.waves
    assert why in kept.wave_note and "the steps' fit alone" in kept.wave_note

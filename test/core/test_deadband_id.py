"""Tests of the ramp identification of the deadband half-width (thesis 3.4.2, Appendix B)."""

import math

import numpy as np
import pytest

from steertune_ros.core.deadband_id import (
    DeadbandFit,
    DeadbandIdentificationError,
    identify_flow_line,
    apos_objective,
    identify_apos,
    identify_avel,
    identify_deadband,
    identify_threshold,
    lagged_apos_sse,
    apos_fitted,
)

ALPHA = 0.002  # ramp slope [1/s] of thesis Section 3.4.2.1
TS = 0.01


def ramp_response(u, d, K=1.0, tau=0.1, alpha=ALPHA, v_max=1.0):
    """Exact response (B.1) to u_valve = alpha t, in valve units past the deadband.

    The deadband (3.3) scales the input past the edge by 1 / (V_max - d), so the LTI core sees
    a ramp of slope alpha / (V_max - d) starting at t_d = d / alpha.
    """
    a = alpha / (v_max - d)
    x = np.clip((u - d) / alpha, 0.0, None)  # t - t_d
    return K * a / 2 * x**2 - K * a * tau * x + K * a * tau**2 * (1.0 - np.exp(-x / tau))


def make_ramp(n, d=0.5, u0=0.0, u1=1.0, sigma=0.01, seed=0, tau=0.1, v_max=1.0, offset=0.0):
    u = np.linspace(u0, u1, n)
    y = ramp_response(u, d, tau=tau, v_max=v_max) + offset
    return u, y + sigma * np.random.default_rng(seed).standard_normal(n)


def naive_rmse(u, y, ks):
    """Reference (B.2): one np.linalg.lstsq per candidate on [1, s H_k, s^2 H_k].

    Columns are scaled to unit maximum first, so lstsq's default rcond does not mistake the
    tiny s^2 column of a short right window for rank deficiency.
    """
    n = u.size
    out = []
    for k in ks:
        s = u - u[k]
        h = np.arange(n) > k
        X = np.column_stack((np.ones(n), s * h, s * s * h))
        scale = np.abs(X).max(axis=0)
        X /= np.where(scale > 0, scale, 1.0)
        beta, *_ = np.linalg.lstsq(X, y, rcond=None)
        r = y - X @ beta
        out.append(np.sqrt(r @ r / n))
    return np.array(out)


def naive_coeffs(u, y, k):
    n = u.size
    s = u - u[k]
    h = np.arange(n) > k
    X = np.column_stack((np.ones(n), s * h, s * s * h))
    return np.linalg.lstsq(X, y, rcond=None)[0]


def sorted_pair(u, y):
    order = np.argsort(u, kind="stable")
    return u[order], y[order]


# ----------------------------------------------------------------------------- fast == naive


@pytest.mark.parametrize("n", [50, 200, 1000, 2000])
@pytest.mark.parametrize("sigma", [0.001, 0.01, 0.1])
@pytest.mark.parametrize("seed", [0, 1])
def test_fast_objective_equals_naive_lstsq(n, sigma, seed):
    # a faster ramp for small n so the breakpoint sits inside the data
    u, y = make_ramp(n, sigma=sigma, seed=seed, tau=0.05)
    k, rmse = apos_objective(u, y)
    np.testing.assert_array_equal(k, np.arange(9, n - 10))
    ref = naive_rmse(u, y, k)
    np.testing.assert_allclose(rmse, ref, rtol=1e-8)
    assert np.argmin(rmse) == np.argmin(ref)
    fit = identify_apos(u, y) if sigma < 0.1 or n >= 1000 else None
    if fit is not None:
        assert fit.index == k[np.argmin(ref)]
        np.testing.assert_allclose(fit.rmse, ref.min(), rtol=1e-8)
        np.testing.assert_allclose(fit.coeffs, naive_coeffs(u, y, fit.index), rtol=1e-6, atol=1e-9)


def _check_against_naive_subset(u, y, min_segment=10, n_sub=150, window=40):
    """Naive reference on spread-out candidates plus every candidate near the fast minimum."""
    us, ys = sorted_pair(u, y)
    k, rmse = apos_objective(u, y, min_segment=min_segment)
    best = int(np.argmin(rmse))
    pick = np.unique(
        np.concatenate(
            (
                np.linspace(0, k.size - 1, n_sub).astype(int),
                np.clip(best + np.arange(-window, window + 1), 0, k.size - 1),
            )
        )
    )
    ref = naive_rmse(us, ys, k[pick])
    np.testing.assert_allclose(rmse[pick], ref, rtol=1e-8)
    assert pick[np.argmin(ref)] == best
    return k, rmse


@pytest.mark.parametrize("sigma", [1e-6, 0.001, 0.1])
def test_fast_objective_large_n(sigma):
    # thesis setup (a): a 62 rad angle swing against 1e-6 rad noise stresses the conditioning
    u, y = make_ramp(20_000, sigma=sigma, seed=4, tau=0.5)
    _check_against_naive_subset(u, y)


@pytest.mark.parametrize("step", [1 / 200, 1 / 50])
def test_fast_objective_with_repeated_inputs(step):
    # quantised current: runs of equal u, right windows with one or two distinct values at the end
    u, y = make_ramp(2000, sigma=0.001, seed=2, tau=0.05)
    uq = np.round(u / step) * step
    k, rmse = apos_objective(uq, y)
    ref = naive_rmse(uq, y, k)
    np.testing.assert_allclose(rmse, ref, rtol=1e-8)
    assert np.argmin(rmse) == np.argmin(ref)


def test_fast_objective_nearly_repeated_top_input():
    # three distinct inputs in the last right windows, two of them 1e-13 apart
    u, y = make_ramp(2000, sigma=0.001, seed=2, tau=0.05)
    uq = np.round(u * 50) / 50
    uq[-1] += 1e-13
    k, rmse = apos_objective(uq, y)
    ref = naive_rmse(uq, y, k)
    np.testing.assert_allclose(rmse, ref, rtol=1e-8)
    assert np.argmin(rmse) == np.argmin(ref)


def test_fast_objective_ties_across_blocks():
    u, y = make_ramp(9000, sigma=0.01, seed=5, tau=0.2)
    uq = np.round(u * 400) / 400  # ~22 samples per value, groups straddle the 4096 blocks
    _check_against_naive_subset(uq, y)


def test_fast_objective_valve_units_offsets_and_unsorted():
    # mA axis starting at 220 of 550 mA, angle offset, jittered (non-monotone) current
    rng = np.random.default_rng(7)
    u, y = make_ramp(3000, d=298.5, u0=220.0, u1=330.0, sigma=0.002, v_max=550.0, offset=0.3)
    u_jit = u + rng.normal(0.0, 0.05, u.size)
    assert np.any(np.diff(u_jit) < 0)
    _check_against_naive_subset(u_jit, y)


@pytest.mark.parametrize("min_segment", [3, 25])
def test_fast_objective_min_segment(min_segment):
    u, y = make_ramp(300, sigma=0.01, tau=0.05)
    k, rmse = apos_objective(u, y, min_segment=min_segment)
    assert k[0] == min_segment - 1 and k[-1] == u.size - 1 - min_segment
    np.testing.assert_allclose(rmse, naive_rmse(u, y, k), rtol=1e-8)


def test_noise_free_closed_form():
    u, y = make_ramp(4000, sigma=0.0, tau=0.01)
    k, rmse = apos_objective(u, y)
    np.testing.assert_allclose(rmse, naive_rmse(u, y, k), rtol=1e-6, atol=1e-13)


# ----------------------------------------------------------------------------- recovery (B.1 data)


@pytest.mark.parametrize("tau", [0.01, 0.1, 0.5])
@pytest.mark.parametrize("sigma", [0.001, 0.01, 0.1])
def test_apos_recovers_d_thesis_setup(tau, sigma):
    # ramp over the whole input range at alpha = 0.002 / s and Ts = 0.01 s (50 001 samples)
    n = int(round(1.0 / (ALPHA * TS))) + 1
    u, y = make_ramp(n, sigma=sigma, seed=11, tau=tau)
    fit = identify_apos(u, y)
    assert isinstance(fit, DeadbandFit)
    assert fit.method == "apos" and fit.direction == 1 and fit.n_samples == n
    # the lag tau shifts the breakpoint by about alpha * tau (thesis Table 3.1 bias)
    assert abs(fit.d_hat - 0.5) <= ALPHA * tau + 0.003
    assert fit.d_hat == u[fit.index]
    np.testing.assert_allclose(fit.rmse, sigma, rtol=0.1)
    # the active quadratic: a2 ~ K alpha_lti / (2 alpha^2) with alpha_lti = alpha / (1 - d)
    np.testing.assert_allclose(fit.coeffs[2], 1.0 * (ALPHA / 0.5) / (2 * ALPHA**2), rtol=0.05)


def test_apos_negative_direction():
    u, y = make_ramp(5000, sigma=0.01, seed=3, tau=0.05)
    pos = identify_apos(u, y)
    neg = identify_apos(-u, -y)
    assert neg.direction == -1 and pos.direction == 1
    assert neg.index == pos.index
    assert neg.d_hat == pos.d_hat > 0
    # the sign of the angle response does not matter
    flipped = identify_apos(-u, y)
    assert flipped.d_hat == pos.d_hat


def test_apos_nonzero_start_current_and_offset():
    # vehicle-like: 220 mA start, d = 298.5 mA of 550 mA, stop near 330 mA, angle offset
    d = 298.5
    u, y = make_ramp(6000, d=d, u0=220.0, u1=330.0, sigma=0.002, tau=0.3, v_max=550.0)
    fit = identify_apos(u, y)
    assert abs(fit.d_hat - d) < 1.0
    shifted = identify_apos(u, y + 0.37)
    assert shifted.index == fit.index
    np.testing.assert_allclose(shifted.coeffs[0], fit.coeffs[0] + 0.37, rtol=1e-9)
    np.testing.assert_allclose(shifted.rmse, fit.rmse, rtol=1e-8)


def test_apos_accepts_unsorted_time_order():
    u, y = make_ramp(3000, sigma=0.01, seed=8, tau=0.05)
    perm = np.random.default_rng(0).permutation(u.size)
    assert identify_apos(u[perm], y[perm]).d_hat == identify_apos(u, y).d_hat


def test_avel_recovers_d():
    n = int(round(1.0 / (ALPHA * TS))) + 1
    u, y = make_ramp(n, sigma=0.001, seed=12, tau=0.1)
    fit = identify_avel(u, y, TS)
    assert fit.method == "avel" and len(fit.coeffs) == 2
    assert abs(fit.d_hat - 0.5) < 0.003
    # velocity slope past the breakpoint: K alpha_lti per unit time = K / (1 - d) per unit of u
    np.testing.assert_allclose(fit.coeffs[1], 1.0 / 0.5, rtol=0.05)
    neg = identify_avel(-u, -y, TS)
    assert neg.direction == -1 and neg.d_hat == fit.d_hat


def test_threshold_recovers_d():
    n = int(round(1.0 / (ALPHA * TS))) + 1
    u, y = make_ramp(n, sigma=0.001, seed=13, tau=0.01)
    fit = identify_threshold(u, y, n_consecutive=3)
    assert fit.method == "threshold" and np.isnan(fit.rmse) and fit.coeffs == ()
    # late by the time to leave a 4 sigma band: 0.004 = (alpha_lti / 2) x^2, x = t - t_d
    x = np.sqrt(2 * 4 * 0.001 / (ALPHA / 0.5))
    assert 0.5 < fit.d_hat < 0.5 + 2.5 * ALPHA * x


def test_threshold_noise_free_triggers_right_past_d():
    u, y = make_ramp(20_001, sigma=0.0, tau=0.01)
    y[:200] += np.random.default_rng(1).normal(0.0, 1e-9, 200)  # a tiny baseline band
    fit = identify_threshold(u, y)
    assert 0.5 < fit.d_hat < 0.5 + 0.002


def test_dispatch():
    u, y = make_ramp(3000, sigma=0.01, seed=9, tau=0.05)
    assert identify_deadband(u, y) == identify_apos(u, y)
    assert identify_deadband(u, y, method="avel", dt=TS) == identify_avel(u, y, TS)
    assert identify_deadband(u, y, method="threshold", n_base=100) == identify_threshold(
        u, y, n_base=100
    )


# ----------------------------------------------------------------------------- errors


@pytest.mark.parametrize("seed", range(5))
def test_no_motion_raises(seed):
    rng = np.random.default_rng(seed)
    u = np.linspace(0.0, 0.4, 5000)
    y = 0.2 + 0.01 * rng.standard_normal(u.size)
    with pytest.raises(DeadbandIdentificationError, match="no motion"):
        identify_apos(u, y)
    with pytest.raises(DeadbandIdentificationError, match="no motion"):
        identify_avel(u, y, TS)


def test_constant_angle_raises():
    u = np.linspace(0.0, 0.4, 500)
    with pytest.raises(DeadbandIdentificationError, match="no motion"):
        identify_apos(u, np.full(u.size, 0.1))
    with pytest.raises(DeadbandIdentificationError, match="no motion"):
        identify_threshold(u, np.full(u.size, 0.1) + np.r_[1e-3, -1e-3, np.zeros(u.size - 2)])


def test_small_motion_is_detected():
    # a rise of only ~0.05 rad over the last 5 s of the ramp against 0.01 rad noise
    u = np.arange(25_501) * ALPHA * TS
    y0 = ramp_response(u, 0.5, tau=0.1)
    assert y0[-1] < 0.06
    y = y0 + 0.01 * np.random.default_rng(0).standard_normal(u.size)
    assert abs(identify_apos(u, y).d_hat - 0.5) < 0.005


@pytest.mark.parametrize("fn", ["apos", "avel"])
def test_ramp_starting_past_deadband_raises(fn):
    u, y = make_ramp(20_000, u0=0.55, u1=1.0, sigma=0.001, tau=0.05)
    kw = {"dt": TS} if fn == "avel" else {}
    with pytest.raises(DeadbandIdentificationError, match="first admissible"):
        identify_deadband(u, y, method=fn, **kw)


def test_threshold_ramp_starting_past_deadband_raises():
    u, y = make_ramp(20_000, u0=0.55, u1=1.0, sigma=0.001, tau=0.05)
    y[200:] += 1.0  # the angle leaves the band right after the baseline
    with pytest.raises(DeadbandIdentificationError, match="first sample after the baseline"):
        identify_threshold(u, y)


@pytest.mark.parametrize(
    "u, y, match",
    [
        (np.linspace(0, 1, 100), np.zeros(99), "same length"),
        (np.zeros((10, 10)), np.zeros((10, 10)), "1-D"),
        (np.linspace(0, 1, 5), np.zeros(5), "too few"),
        (np.linspace(0, 1, 11), np.zeros(11), "too few"),
        (np.r_[np.linspace(0, 1, 99), np.nan], np.zeros(100), "NaN"),
        (np.linspace(0, 1, 100), np.r_[np.zeros(99), np.inf], "NaN or inf"),
        (np.full(100, 0.3), np.zeros(100), "constant"),
        (["a"] * 100, np.zeros(100), "numeric"),
    ],
)
def test_invalid_input(u, y, match):
    for method, kw in (("apos", {}), ("avel", {"dt": TS}), ("threshold", {"n_base": 10})):
        with pytest.raises(DeadbandIdentificationError, match=match):
            identify_deadband(u, y, method=method, **kw)


@pytest.mark.parametrize("min_segment", [2, 0, 3.5, True, "10"])
def test_invalid_min_segment(min_segment):
    u, y = make_ramp(500, tau=0.05)
    with pytest.raises(DeadbandIdentificationError, match="min_segment"):
        identify_apos(u, y, min_segment=min_segment)


@pytest.mark.parametrize(
    "kw, match",
    [
        ({"dt": 0.0}, "dt"),
        ({"dt": float("nan")}, "dt"),
        ({"dt": TS, "cutoff_hz": 50.0}, "Nyquist"),
        ({"dt": TS, "cutoff_hz": -1.0}, "cutoff_hz"),
        ({"dt": TS, "order": 0}, "order"),
    ],
)
def test_invalid_avel_arguments(kw, match):
    u, y = make_ramp(500, tau=0.05)
    with pytest.raises(DeadbandIdentificationError, match=match):
        identify_avel(u, y, **kw)


def test_invalid_threshold_arguments():
    u, y = make_ramp(500, tau=0.05)
    with pytest.raises(DeadbandIdentificationError, match="too few"):
        identify_threshold(u, y, n_base=600)
    with pytest.raises(DeadbandIdentificationError, match="n_base"):
        identify_threshold(u, y, n_base=1)
    with pytest.raises(DeadbandIdentificationError, match="k_sigma"):
        identify_threshold(u, y, k_sigma=0.0)
    with pytest.raises(DeadbandIdentificationError, match="n_consecutive"):
        identify_threshold(u, y, n_consecutive=0)


def test_dispatch_errors():
    u, y = make_ramp(500, tau=0.05)
    with pytest.raises(DeadbandIdentificationError, match="unknown method"):
        identify_deadband(u, y, method="magic")
    with pytest.raises(DeadbandIdentificationError, match="bad arguments"):
        identify_deadband(u, y, method="avel")
    with pytest.raises(DeadbandIdentificationError, match="bad arguments"):
        identify_deadband(u, y, method="apos", cutoff_hz=1.0)
    assert issubclass(DeadbandIdentificationError, ValueError)


# ------------------------------------------------------------------- flow line from step rates
def flow_rates(v, K=0.145, d=0.54):
    """Steady rates of the deadband model (3.3): K (v - d) / (1 - d)."""
    return K * (np.asarray(v, float) - d) / (1.0 - d)


@pytest.mark.parametrize("v", [[0.632, 0.908], [0.6, 0.75, 0.9, 0.9], [0.55, 1.0]])
def test_flow_line_exact_on_noise_free_rates(v):
    fit = identify_flow_line(v, flow_rates(v), [1e-4] * len(v))
    assert fit.d_hat == pytest.approx(0.54, abs=1e-12)
    assert fit.K == pytest.approx(0.145, rel=1e-12)
    assert fit.n_levels == len(set(v))


def test_flow_line_two_points_is_the_closed_form_root():
    """Independent derivation: through two points the root is (r2 v1 - r1 v2) / (r2 - r1)."""
    rng = np.random.default_rng(3)
    for _ in range(50):
        v = np.sort(rng.uniform(0.3, 1.0, 2))
        if v[1] - v[0] < 0.05:
            continue
        d = rng.uniform(0.0, v[0] - 0.01)
        r = flow_rates(v, K=rng.uniform(0.05, 2.0), d=d) * (1 + 0.01 * rng.standard_normal(2))
        if r[1] <= r[0] or r[0] <= 0:
            continue
        fit = identify_flow_line(v, r, [0.01, 0.02])
        assert fit.d_hat == pytest.approx((r[1] * v[0] - r[0] * v[1]) / (r[1] - r[0]), rel=1e-9)
        # K is the line's value at v = 1
        assert fit.K == pytest.approx(r[0] + (r[1] - r[0]) * (1 - v[0]) / (v[1] - v[0]),
                                      rel=1e-9)


def test_flow_line_standard_errors_match_monte_carlo():
    v = np.array([0.632, 0.632, 0.632, 0.816])
    se = np.array([3.4e-4, 3.3e-4, 3.1e-4, 1.8e-4])
    rng = np.random.default_rng(11)
    fits = [identify_flow_line(v, flow_rates(v) + se * rng.standard_normal(4), se)
            for _ in range(4000)]
    d = np.array([f.d_hat for f in fits])
    K = np.array([f.K for f in fits])
    assert np.std(d) == pytest.approx(np.median([f.d_se for f in fits]), rel=0.08)
    assert np.std(K) == pytest.approx(np.median([f.K_se for f in fits]), rel=0.08)
    assert abs(np.mean(d) - 0.54) < 3 * np.std(d) / np.sqrt(d.size) + 1e-4


@pytest.mark.parametrize("v, r, se, match", [
    ([0.7, 0.7], [0.05, 0.05], [1e-3, 1e-3], "two or more valve currents"),
    ([0.6, 0.8], [0.05], [1e-3, 1e-3], "differ in length"),
    ([0.6, 0.8], [0.05, np.nan], [1e-3, 1e-3], "finite"),
    ([0.6, 0.8], [0.05, 0.1], [1e-3, 0.0], "positive"),
    ([0.6, 1.2], [0.05, 0.1], [1e-3, 1e-3], "positive"),
    ([0.6, 0.8], [0.1, 0.05], [1e-3, 1e-3], "does not rise"),
    ([0.6, 0.8], [0.1, 0.11], [1e-3, 1e-3], "would start at a current of -1.4"),
    (["a", 0.8], [0.1, 0.11], [1e-3, 1e-3], "numeric"),
])
def test_flow_line_rejects_bad_input(v, r, se, match):
    with pytest.raises(DeadbandIdentificationError, match=match):
        identify_flow_line(v, r, se)


def test_profile_standard_error_matches_the_spread_over_noise_seeds():
    """The A-pos profile standard error against an independent measure: the spread of the
    estimate over 16 noise realisations of the same ramp."""
    from steertune_ros.core.plant import PlantConfig, SteeringPlant

    cfg = PlantConfig(K=0.08, tau=0.1, d_pos=0.5, d_neg=0.5, noise_sigma=0.006)
    u = 0.3 + 0.015 * np.arange(3000) * cfg.Ts
    estimates, ses = [], []
    for seed in range(16):
        plant = SteeringPlant(cfg)
        plant.reset(seed=seed)
        y = plant.simulate(u)
        fit = identify_apos(u[:-10], y[10:])          # the lag taken out, as the pipeline does
        estimates.append(fit.d_hat)
        ses.append(fit.d_se)
    spread = float(np.std(estimates, ddof=1))
    assert 0.5 * spread <= float(np.median(ses)) <= 2.0 * spread
    assert all(np.isfinite(ses)) and min(ses) > 0


# ------------------------------------------------------------------------------ A-pos with lag
LAG_SLOPE = 0.015  # the default ramp slope [1/s]


def lagged_ramp(tau, d=0.3, u0=0.1, u1=0.45, sigma=0.0, seed=0):
    """A ramp u = u0 + LAG_SLOPE t sampled at TS and its exact lagged response (B.1)."""
    u = np.arange(u0, u1, LAG_SLOPE * TS)
    y = ramp_response(u, d, tau=tau, alpha=LAG_SLOPE)
    return u, y + sigma * np.random.default_rng(seed).standard_normal(u.size)


def closed_form_lagged_sse(u, y, d, tau):
    """SSE of [1, L[s], L[s^2], free start] with L of the continuous lag in closed form, for
    a linear ramp: s = alpha x, x = (t - t_d)_+, L[x] = x - tau (1 - e^{-x/tau}),
    L[x^2] = x^2 - 2 tau x + 2 tau^2 (1 - e^{-x/tau}); the lag's free initial state adds the
    angle 1 - e^{-t/tau} from the first sample."""
    x = np.clip((u - d) / LAG_SLOPE, 0.0, None)
    e = 1.0 - np.exp(-x / tau)
    t = np.arange(u.size) * TS
    X = np.column_stack((np.ones(u.size), x - tau * e, x * x - 2 * tau * x + 2 * tau**2 * e,
                         1.0 - np.exp(-t / tau)))
    r = y - X @ np.linalg.lstsq(X, y, rcond=None)[0]
    return float(r @ r)


@pytest.mark.parametrize("tau", [0.05, 0.4, 1.4])
def test_lagged_objective_equals_closed_form_continuous_lag(tau):
    u, y = lagged_ramp(tau, sigma=0.002, seed=3)
    d = u[np.linspace(50, u.size - 200, 25).astype(int)]
    fast = lagged_apos_sse(u, y, d, tau / TS)
    ref = np.array([closed_form_lagged_sse(u, y, di, tau) for di in d])
    # the sampled lag is the bilinear map of the continuous one: equal to O((Ts / tau)^2)
    np.testing.assert_allclose(fast, ref, rtol=2e-3 * (0.05 / tau) ** 2 + 1e-4)


@pytest.mark.parametrize("tau", [0.4, 0.9, 1.4])
def test_lagged_apos_removes_the_lag_bias(tau):
    # the ramp turns down a few seconds past the onset, as the experiment's does
    u, y = lagged_ramp(tau, u1=0.3 + LAG_SLOPE * (3.0 + tau))
    shift = int(round(tau / TS))
    # the bare hinge, even on the command shifted by the lag, sits a fraction of
    # slope * tau below the breakpoint
    bare = identify_apos(u[:-shift], y[shift:]).d_hat - 0.3
    assert bare < -0.15 * LAG_SLOPE * tau
    fit = identify_apos(u, y, lag=tau / TS)
    assert abs(fit.d_hat - 0.3) <= 2 * LAG_SLOPE * TS
    assert fit.method == "apos" and fit.coeffs[2] > 0


def test_lagged_apos_is_unbiased_over_noise_seeds_and_its_se_covers_the_spread():
    tau = 1.2
    d_hat, se = [], []
    for seed in range(12):
        u, y = lagged_ramp(tau, sigma=0.003, seed=seed)
        fit = identify_apos(u, y, lag=tau / TS)
        d_hat.append(fit.d_hat)
        se.append(fit.d_se)
    d_hat = np.array(d_hat)
    assert abs(d_hat.mean() - 0.3) <= 3 * d_hat.std(ddof=1) / np.sqrt(d_hat.size) + 1e-3
    assert np.median(se) >= 0.5 * d_hat.std(ddof=1)


def test_lagged_apos_negative_direction():
    tau = 0.8
    u, y = lagged_ramp(tau)
    neg = identify_apos(-u, -y, lag=tau / TS)
    assert neg.direction == -1 and neg.d_hat == identify_apos(u, y, lag=tau / TS).d_hat


def test_lagged_apos_below_a_sample_is_the_thesis_apos():
    u, y = lagged_ramp(0.05, sigma=0.001)
    assert identify_apos(u, y, lag=0.5) == identify_apos(u, y)


@pytest.mark.parametrize("lag, match", [(-1.0, "lag"), (math.nan, "lag"), ("x", "lag")])
def test_lagged_apos_rejects_bad_lag(lag, match):
    u, y = lagged_ramp(0.4)
    with pytest.raises(DeadbandIdentificationError, match=match):
        identify_apos(u, y, lag=lag)


def test_lagged_apos_takes_motion_left_from_before_the_ramp():
    # the settle before the ramp ended while the lag still decayed: the angle creeps on
    tau = 1.2
    u, y = lagged_ramp(tau, u1=0.3 + LAG_SLOPE * (3.0 + tau))
    creep = 0.02 * (1.0 - np.exp(-np.arange(u.size) * TS / tau))
    fit = identify_apos(u, y + creep, lag=tau / TS)
    assert abs(fit.d_hat - 0.3) <= 2 * LAG_SLOPE * TS


def test_lagged_apos_motion_left_from_before_is_not_motion_of_the_ramp():
    tau = 1.2
    u = np.arange(0.0, 0.2, LAG_SLOPE * TS)
    creep = 0.05 * (1.0 - np.exp(-np.arange(u.size) * TS / tau))
    y = creep + 0.002 * np.random.default_rng(1).standard_normal(u.size)
    with pytest.raises(DeadbandIdentificationError, match="no motion"):
        identify_apos(u, y, lag=tau / TS)


def test_lagged_apos_on_a_long_ramp_finds_the_minimum_over_every_candidate():
    # more candidates than the first grid holds: grid, then every candidate around its best
    tau = 0.6
    u, y = lagged_ramp(tau, u1=0.8, sigma=0.003, seed=5)
    assert u.size - 19 > 2 * 1024
    fit = identify_apos(u, y, lag=tau / TS)
    every = lagged_apos_sse(u, y, u[9:u.size - 10], tau / TS)
    assert fit.index == 9 + int(np.argmin(every))


def test_apos_fitted_is_the_hinge_at_the_fit():
    u, y = make_ramp(2000, sigma=0.01, seed=2)
    fit = identify_apos(u, y)
    fitted = apos_fitted(u, y, fit.d_hat)
    # the tied hinge at the fit's breakpoint: its residual is the fit's RMSE
    assert np.sqrt(np.mean((y - fitted) ** 2)) == pytest.approx(fit.rmse, rel=1e-9)
    # mirrored for a ramp to the left
    np.testing.assert_allclose(apos_fitted(-u, -y, fit.d_hat), -fitted, atol=1e-12)


def test_apos_fitted_with_lag_follows_the_lagged_response():
    tau = 1.0
    u, y = lagged_ramp(tau, u1=0.3 + LAG_SLOPE * (3.0 + tau), sigma=0.002, seed=4)
    fit = identify_apos(u, y, lag=tau / TS)
    fitted = apos_fitted(u, y, fit.d_hat, lag=tau / TS)
    assert np.sqrt(np.mean((y - fitted) ** 2)) == pytest.approx(fit.rmse, rel=1e-9)
    noise_free = ramp_response(u, 0.3, tau=tau, alpha=LAG_SLOPE)
    assert np.max(np.abs(fitted - noise_free)) < 0.002

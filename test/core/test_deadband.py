"""Tests of the deadband model and its inverses (thesis eqs. 3.3-3.5) and the hysteresis inverse."""

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from steertune_ros.core.deadband import (Deadband, DeadbandError, HysteresisInverse, direction_gain,
                                         direction_gain_limits)

EPS = np.finfo(float).eps
PROPS = settings(max_examples=60, derandomize=True, deadline=None)


# ----------------------------------------------------------------------------- model (3.3)


@pytest.mark.parametrize(
    "band, u_valve, expected",
    [
        # symmetric, normalised (thesis Table 3.1 setup): (u - 0.5) / 0.5 past the edge
        (Deadband.symmetric(0.5, 1.0), 0.75, 0.5),
        (Deadband.symmetric(0.5, 1.0), -0.75, -0.5),
        (Deadband.symmetric(0.5, 1.0), 0.5, 0.0),
        (Deadband.symmetric(0.5, 1.0), -0.5, 0.0),
        (Deadband.symmetric(0.5, 1.0), 0.2, 0.0),
        (Deadband.symmetric(0.5, 1.0), 1.0, 1.0),
        (Deadband.symmetric(0.5, 1.0), -1.0, -1.0),
        # asymmetric in mA-like units: (1.15 - 0.3) / 1.7 and (-1.05 + 0.1) / 1.9
        (Deadband(0.3, 0.1, 2.0), 1.15, 0.5),
        (Deadband(0.3, 0.1, 2.0), -1.05, -0.5),
        (Deadband(0.3, 0.1, 2.0), -0.2, -0.1 / 1.9),
        (Deadband(0.3, 0.1, 2.0), 0.2, 0.0),
        (Deadband(0.3, 0.1, 2.0), -0.1, 0.0),
        # the vehicle of thesis Section 4.2: 298.5 of 550 mA
        (Deadband.symmetric(298.5, 550.0), 550.0, 1.0),
        (Deadband.symmetric(298.5, 550.0), 424.25, 0.5),
    ],
)
def test_model_hand_values(band, u_valve, expected):
    np.testing.assert_allclose(band.model(u_valve), expected, rtol=1e-14, atol=1e-15)


def test_model_scalar_and_array_types():
    band = Deadband.symmetric(0.5, 1.0)
    assert type(band.model(0.7)) is float
    assert type(band.model(np.float32(0.7))) is float
    out = band.model([[0.0, 0.75], [-0.75, 1.0]])
    assert isinstance(out, np.ndarray) and out.shape == (2, 2)
    np.testing.assert_allclose(out, [[0.0, 0.5], [-0.5, 1.0]])


def test_model_is_not_clipped_beyond_vmax():
    # The deadband block extrapolates; clipping the current is the valve's job.
    np.testing.assert_allclose(Deadband.symmetric(0.5, 1.0).model(1.5), 2.0)


# ----------------------------------------------------------------------------- ideal inverse (3.4)


@pytest.mark.parametrize(
    "band", [Deadband.symmetric(0.25, 1.0), Deadband(0.25, 0.5, 1.0), Deadband(2.0, 1.0, 4.0)]
)
def test_ideal_inverse_cancels_exactly_on_dyadic_grid(band):
    # With dyadic d, v_max and u every operation is exact, so the cancellation is bit-exact.
    u = np.arange(-64, 65) / 64.0
    u = u[u != 0.0]
    np.testing.assert_array_equal(band.model(band.ideal_inverse(u)), u)


@pytest.mark.parametrize(
    "band",
    [Deadband.symmetric(0.5, 1.0), Deadband(0.3, 0.1, 2.0), Deadband(298.5, 250.0, 550.0)],
)
def test_ideal_inverse_cancels_to_rounding(band):
    u = np.random.default_rng(0).uniform(-1.0, 1.0, 2000)
    # Rounding of u (V - d) + d - d is bounded by a few eps of v_max, divided by V - d.
    atol = 8 * EPS * band.v_max / (band.v_max - max(band.d_pos, band.d_neg))
    np.testing.assert_allclose(band.model(band.ideal_inverse(u)), u, rtol=4 * EPS, atol=atol)


def test_ideal_inverse_values():
    band = Deadband(0.3, 0.1, 2.0)
    assert band.ideal_inverse(0.0) == 0.0
    np.testing.assert_allclose(band.ideal_inverse(1.0), 2.0)
    np.testing.assert_allclose(band.ideal_inverse(-1.0), -2.0)
    np.testing.assert_allclose(band.ideal_inverse(0.5), 0.5 * 1.7 + 0.3)
    np.testing.assert_allclose(band.ideal_inverse(-0.5), -0.5 * 1.9 - 0.1)
    # the jump over the deadband at zero
    np.testing.assert_allclose(band.ideal_inverse(1e-12), 0.3, atol=1e-11)
    np.testing.assert_allclose(band.ideal_inverse(-1e-12), -0.1, atol=1e-11)


def test_inverses_clip_the_command():
    band = Deadband.symmetric(0.5, 1.0)
    for inv in (band.ideal_inverse, band.practical_inverse):
        assert inv(1.5) == 1.0
        assert inv(-3.0) == -1.0
        np.testing.assert_array_equal(inv(np.array([2.0, -2.0])), [1.0, -1.0])


# ------------------------------------------------------------------ practical inverse (3.5)


@pytest.mark.parametrize(
    "u, expected",
    [
        # d = 0.5, V = 1, g = 0.1: slope d/g = 5 in the window, (V - d)/(1 - g) = 5/9 outside
        (0.0, 0.0),
        (0.05, 0.25),
        (0.1, 0.5),
        (0.55, 0.5 + 0.45 * 0.5 / 0.9),
        (1.0, 1.0),
        (-0.05, -0.25),
        (-0.1, -0.5),
        (-0.55, -0.75),
        (-1.0, -1.0),
    ],
)
def test_practical_inverse_hand_values(u, expected):
    np.testing.assert_allclose(
        Deadband.symmetric(0.5, 1.0).practical_inverse(u, 0.1), expected, rtol=1e-14, atol=1e-15
    )


def test_practical_inverse_asymmetric_window_slopes():
    band = Deadband(0.3, 0.1, 2.0)
    g = 0.2
    np.testing.assert_allclose(band.practical_inverse(0.1, g), 0.3 / 0.2 * 0.1)
    np.testing.assert_allclose(band.practical_inverse(-0.1, g), 0.1 / 0.2 * -0.1)
    np.testing.assert_allclose(band.practical_inverse(0.2, g), 0.3)
    np.testing.assert_allclose(band.practical_inverse(-0.2, g), -0.1)


@pytest.mark.parametrize("band", [Deadband.symmetric(0.5, 1.0), Deadband(300.0, 120.0, 550.0)])
@pytest.mark.parametrize("g", [0.05, 0.1, 0.4])
def test_practical_inverse_continuous_at_window_edges_and_zero(band, g):
    h = 1e-9
    d_min = min(band.d_pos, band.d_neg)
    slope = max(band.d_pos / g, band.d_neg / g, (band.v_max - d_min) / (1 - g))
    for x in (-g, 0.0, g):
        left, right = band.practical_inverse(np.array([x - h, x + h]), g)
        assert abs(right - left) <= 2 * h * slope + 16 * EPS * band.v_max
    np.testing.assert_allclose(band.practical_inverse(g, g), band.d_pos, rtol=1e-14)
    np.testing.assert_allclose(band.practical_inverse(-g, g), -band.d_neg, rtol=1e-14)


@pytest.mark.parametrize("band", [Deadband.symmetric(0.5, 1.0), Deadband(300.0, 120.0, 550.0)])
def test_practical_inverse_monotone_on_grid(band):
    u = np.linspace(-1.2, 1.2, 200_001)
    assert np.all(np.diff(band.practical_inverse(u, 0.1)) >= -4 * EPS * band.v_max)


@pytest.mark.parametrize("band", [Deadband.symmetric(0.5, 1.0), Deadband(0.3, 0.1, 2.0)])
@pytest.mark.parametrize("g", [0.05, 0.1, 0.3])
def test_residual_deadband_of_practical_inverse(band, g):
    # Composing (3.5) with (3.3): outside the window u_LTI = sgn(u)(|u| - g)/(1 - g), inside 0.
    u = np.linspace(-1.0, 1.0, 4001)
    u_lti = band.model(band.practical_inverse(u, g))
    outside = np.abs(u) > g
    np.testing.assert_allclose(
        u_lti[outside], np.sign(u[outside]) * (np.abs(u[outside]) - g) / (1 - g), atol=1e-12
    )
    np.testing.assert_array_equal(u_lti[~outside], 0.0)


def test_practical_inverse_tends_to_ideal_inverse_as_g_shrinks():
    band = Deadband(0.3, 0.1, 2.0)
    u = np.array([-0.9, -0.4, 0.2, 0.7])
    for g in (1e-3, 1e-6):
        err = np.max(np.abs(band.practical_inverse(u, g) - band.ideal_inverse(u)))
        # (3.5) - (3.4) = -g (V - d)(1 - u)/(1 - g) on the positive side: O(g)
        assert err <= 2.0 * g * band.v_max


@pytest.mark.parametrize("d, v_max", [(0.5, 1.0), (298.5, 550.0), (0.05, 1.0)])
def test_g_equal_d_over_vmax_gives_no_compensation(d, v_max):
    band = Deadband.symmetric(d, v_max)
    u = np.linspace(-1.0, 1.0, 1001)
    np.testing.assert_allclose(band.practical_inverse(u, d / v_max), v_max * u, atol=1e-12 * v_max)


# ----------------------------------------------------------------------------- properties

bands = st.builds(
    lambda v, fp, fn: Deadband(fp * v, fn * v, v),
    st.floats(0.5, 1000.0),
    st.floats(0.0, 0.95),
    st.floats(0.0, 0.95),
)
gs = st.floats(0.01, 0.9)
commands = st.floats(-1.0, 1.0)


@PROPS
@given(band=bands, g=gs, u=commands, h=st.floats(1e-12, 1e-3))
def test_property_practical_inverse_continuous(band, g, u, h):
    lip = max(band.d_pos, band.d_neg) / g + band.v_max / (1 - g)
    y = band.practical_inverse(np.array([u, min(u + h, 1.0)]), g)
    assert abs(y[1] - y[0]) <= lip * h + 16 * EPS * band.v_max


@PROPS
@given(band=bands, g=gs, u1=commands, u2=commands)
def test_property_practical_inverse_monotone(band, g, u1, u2):
    lo, hi = sorted((u1, u2))
    assert band.practical_inverse(lo, g) <= band.practical_inverse(hi, g) + 4 * EPS * band.v_max


@PROPS
@given(band=bands, g=gs, u=commands)
@example(band=Deadband(0.4375 * 1.90234375, 0.0, 1.90234375), g=0.0859375, u=0.0859375)
def test_property_exact_inverse_outside_window(band, g, u):
    u_lti = band.model(band.practical_inverse(u, g))
    if abs(u) > g:
        expected = math.copysign((abs(u) - g) / (1 - g), u)
        tol = 32 * EPS * band.v_max / (band.v_max - max(band.d_pos, band.d_neg)) / (1 - g)
        assert abs(u_lti - expected) <= tol + 8 * EPS
    else:
        assert u_lti == 0.0


@PROPS
@given(band=bands, u=commands)
def test_property_ideal_inverse_cancels(band, u):
    if u != 0.0:
        tol = 8 * EPS * band.v_max / (band.v_max - max(band.d_pos, band.d_neg))
        assert abs(band.model(band.ideal_inverse(u)) - u) <= tol + 4 * EPS * abs(u)


@PROPS
@given(v=st.floats(0.5, 1000.0), f=st.floats(0.0, 0.95), g=gs, u=commands)
def test_property_odd_symmetry_when_symmetric(v, f, g, u):
    band = Deadband.symmetric(f * v, v)
    assert band.practical_inverse(-u, g) == -band.practical_inverse(u, g)
    assert band.ideal_inverse(-u) == -band.ideal_inverse(u)
    assert band.model(-u * v) == -band.model(u * v)


@PROPS
@given(band=bands, g=gs, u=st.floats(-5.0, 5.0))
def test_property_current_within_limits(band, g, u):
    for y in (band.practical_inverse(u, g), band.ideal_inverse(u)):
        assert -band.v_max <= y <= band.v_max


# ------------------------------------------------------------------ construction and errors


def test_normalised():
    band = Deadband(298.5, 250.0, 550.0)
    n = band.normalised()
    assert n.v_max == 1.0
    np.testing.assert_allclose([n.d_pos, n.d_neg], [298.5 / 550.0, 250.0 / 550.0])
    u = np.linspace(-550.0, 550.0, 101)
    np.testing.assert_allclose(n.model(u / 550.0), band.model(u), atol=1e-14)
    c = np.linspace(-1.0, 1.0, 101)
    np.testing.assert_allclose(
        550.0 * n.practical_inverse(c), band.practical_inverse(c), atol=1e-11
    )


def test_symmetric_and_frozen():
    band = Deadband.symmetric(0.5, 1.0)
    assert band == Deadband(0.5, 0.5, 1.0)
    assert isinstance(band.d_pos, float)
    with pytest.raises(AttributeError):
        band.d_pos = 0.1


@pytest.mark.parametrize(
    "args",
    [
        (0.5, 0.5, 0.0),
        (0.5, 0.5, -1.0),
        (1.0, 0.5, 1.0),
        (0.5, 1.0, 1.0),
        (-0.1, 0.5, 1.0),
        (0.5, -0.1, 1.0),
        (float("nan"), 0.5, 1.0),
        (0.5, 0.5, float("inf")),
        (True, 0.5, 1.0),
        ("0.5", 0.5, 1.0),
        (None, 0.5, 1.0),
    ],
)
def test_invalid_deadband(args):
    with pytest.raises(DeadbandError):
        Deadband(*args)


def test_error_is_value_error():
    assert issubclass(DeadbandError, ValueError)


@pytest.mark.parametrize(
    "bad", [float("nan"), float("inf"), -float("inf"), [0.1, float("nan")], "x"]
)
def test_invalid_signal(bad):
    band = Deadband.symmetric(0.5, 1.0)
    for fn in (band.model, band.ideal_inverse, band.practical_inverse):
        with pytest.raises(DeadbandError):
            fn(bad)


@pytest.mark.parametrize("g", [0.0, 1.0, -0.1, 1.5, float("nan"), "0.1", True])
def test_invalid_g(g):
    with pytest.raises(DeadbandError, match="g"):
        Deadband.symmetric(0.5, 1.0).practical_inverse(0.3, g)


# ----------------------------------------------------------------------------- hysteresis inverse


def _commands():
    t = np.arange(0.0, 20.0, 0.01)
    u = 0.8 * np.sin(2 * np.pi * 0.2 * t) * np.sin(2 * np.pi * 0.05 * t)
    u = np.concatenate((u, [0.0, 0.0, 0.3, 0.3, 0.3, -0.3, 1.4, -2.0]))
    return np.concatenate((u, np.random.default_rng(3).uniform(-1.0, 1.0, 500)))


@pytest.mark.parametrize("band", [Deadband.symmetric(0.5, 1.0), Deadband(300.0, 120.0, 550.0)])
def test_hysteresis_with_equal_bands_is_practical_inverse(band):
    comp = HysteresisInverse(band, band, g=0.1)
    u = _commands()
    out = np.array([comp(x) for x in u])
    np.testing.assert_array_equal(out, band.practical_inverse(u, 0.1))


def test_hysteresis_direction_logic():
    start = Deadband(0.6, 0.5, 1.0)
    stop = Deadband(0.3, 0.2, 1.0)
    g = 0.1
    comp = HysteresisInverse(start, stop, g)
    seq = [
        (0.0, start),  # at rest
        (0.2, start),  # growing
        (0.5, start),  # growing
        (0.4, stop),  # shrinking in the same sign
        (0.4, stop),  # held: keep the previous choice
        (0.05, stop),  # shrinking into the window
        (0.45, start),  # growing again
        (0.45, start),  # held
        (-0.2, start),  # sign change: at rest
        (-0.6, start),  # growing
        (-0.1, stop),  # shrinking
        (0.0, start),  # zero: at rest
        (-0.3, start),
    ]
    for u, band in seq:
        assert comp(u) == band.practical_inverse(u, g), (u, band)
    comp.reset()
    assert comp(0.3) == start.practical_inverse(0.3, g)
    assert comp(0.2) == stop.practical_inverse(0.2, g)
    comp.reset()
    assert comp(0.2) == start.practical_inverse(0.2, g)


def test_hysteresis_releases_at_lower_current():
    start, stop = Deadband.symmetric(0.6, 1.0), Deadband.symmetric(0.3, 1.0)
    comp = HysteresisInverse(start, stop)
    up = [comp(x) for x in np.linspace(0.0, 0.5, 51)]
    down = [comp(x) for x in np.linspace(0.5, 0.0, 51)[1:]]
    # on the way down the current at each command is the stop map's, below the start map's
    np.testing.assert_array_equal(down, stop.practical_inverse(np.linspace(0.5, 0.0, 51)[1:]))
    assert max(down) < max(up)
    assert all(np.diff(up) >= 0) and all(np.diff(down) <= 0)


@pytest.mark.parametrize(
    "start, stop, g",
    [
        (Deadband.symmetric(0.5, 1.0), Deadband.symmetric(0.6, 1.0), 0.1),
        (Deadband(0.5, 0.2, 1.0), Deadband(0.4, 0.3, 1.0), 0.1),
        (Deadband.symmetric(0.5, 1.0), Deadband.symmetric(0.3, 2.0), 0.1),
        (Deadband.symmetric(0.5, 1.0), Deadband.symmetric(0.3, 1.0), 0.0),
        (Deadband.symmetric(0.5, 1.0), (0.3, 0.3, 1.0), 0.1),
    ],
)
def test_hysteresis_invalid(start, stop, g):
    with pytest.raises(DeadbandError):
        HysteresisInverse(start, stop, g)


def test_hysteresis_invalid_sample():
    comp = HysteresisInverse(Deadband.symmetric(0.5, 1.0), Deadband.symmetric(0.3, 1.0))
    with pytest.raises(DeadbandError):
        comp(float("nan"))
    with pytest.raises(DeadbandError):
        comp(np.array([0.1, 0.2]))
    assert comp(2.0) == 1.0  # clipped like practical_inverse


@given(st.floats(-2.0, 2.0), st.floats(0.25, 4.0), st.floats(0.25, 4.0))
def test_direction_gain_scales_each_side_and_clips(u, s_pos, s_neg):
    expected = min(1.0, max(-1.0, u * (s_pos if u > 0 else s_neg)))
    assert direction_gain(u, s_pos, s_neg) == pytest.approx(expected, abs=1e-15)
    np.testing.assert_allclose(direction_gain(np.array([u, -u]), s_pos, s_neg),
                               [direction_gain(u, s_pos, s_neg),
                                direction_gain(-u, s_pos, s_neg)])


def test_direction_gain_rejects_non_finite():
    with pytest.raises(DeadbandError):
        direction_gain(float("nan"), 1.0, 1.0)


@pytest.mark.parametrize("scales", [(1.0, 1.0), (1.25, 0.8), (0.7, 1.6), (1.0 / 0.9, 0.9)])
def test_direction_gain_limits_are_where_the_scaled_command_reaches_the_full_valve(scales):
    u_min, u_max = direction_gain_limits(*scales)
    assert -1.0 <= u_min < 0.0 < u_max <= 1.0
    # the side scaled up reaches the full valve there; the one scaled down its scaled range
    assert direction_gain(u_max, *scales) == pytest.approx(min(1.0, scales[0]), abs=1e-15)
    assert direction_gain(u_min, *scales) == pytest.approx(-min(1.0, scales[1]), abs=1e-15)
    inside = np.linspace(u_min, u_max, 101)
    np.testing.assert_allclose(direction_gain(inside, *scales),
                               inside * np.where(inside > 0, scales[0], scales[1]), atol=1e-15)
    # a side scaled down keeps the whole command range
    assert (u_min == -1.0) == (scales[1] <= 1.0) and (u_max == 1.0) == (scales[0] <= 1.0)

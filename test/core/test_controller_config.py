"""`controller_config`: the controller node's parameter values to the ADRC and compensator it
runs, checked against the pieces built by hand (thesis (3.5) and the hysteresis inverse)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from steertune_ros.core.adrc import AdrcError, AdrcParams, ErrorAdrc
from steertune_ros.core.controller_config import (G_MIN, ScaledInverse, adrc_params,
                                                  compensator, controller_from_parameters,
                                                  tunings_of)
from steertune_ros.core.deadband import Deadband, DeadbandError, HysteresisInverse, direction_gain
from steertune_ros.core.plant import PlantConfig, SteeringPlant
from steertune_ros.core.reference import sine_sweep
from steertune_ros.core.simulate import batch_closed_loop, simulate_closed_loop

TUNED = {"order": 1, "b0": 0.29, "omega_cl": 7.05, "k_eso": 2.5, "half_gain": True,
         "input_delay": 16, "deadband_pos": 0.55, "deadband_neg": 0.5, "deadband_stop_pos": 0.5,
         "deadband_stop_neg": 0.45, "g": 0.1, "gain_scale_pos": 1.0, "gain_scale_neg": 1.0}
U = np.linspace(-1.0, 1.0, 401)


def _run(inverse, u):
    return np.array([inverse(x) for x in u])


def test_adrc_parameters_with_the_unset_ones_as_adrc_params_defaults():
    assert adrc_params(TUNED) == AdrcParams(order=1, b0=0.29, omega_cl=7.05, k_eso=2.5,
                                            half_gain=True, input_delay=16)
    p = adrc_params({**TUNED, "Ts": 0.005, "u_min": -0.8, "u_max": 0.9})
    assert (p.Ts, p.u_min, p.u_max) == (0.005, -0.8, 0.9)
    with pytest.raises(AdrcError):
        adrc_params({**TUNED, "b0": -1.0})


@pytest.mark.parametrize("scales, limits, expected", [
    ((1.0, 1.0), (-1.0, 1.0), (-1.0, 1.0)),
    ((1.25, 0.8), (-1.0, 1.0), (-1.0, 0.8)),       # the weaker positive side scaled up
    ((0.8, 2.0), (-0.7, 1.0), (-0.5, 1.0)),        # the scaled side is tighter than the user
    ((0.8, 2.0), (-0.3, 0.9), (-0.3, 0.9)),        # the user's limits are tighter
])
def test_the_output_is_limited_by_the_user_and_where_a_scaled_side_opens_the_valve(
        scales, limits, expected):
    values = {**TUNED, "gain_scale_pos": scales[0], "gain_scale_neg": scales[1],
              "u_min": limits[0], "u_max": limits[1]}
    p = adrc_params(values)
    assert (p.u_min, p.u_max) == expected
    t = tunings_of(values)
    assert (t.u_min, t.u_max) == expected
    # at the limit the scaled command is the full valve at most, and reaches it where it binds
    for u, limit in ((p.u_min, limits[0]), (p.u_max, limits[1])):
        scaled = float(direction_gain(u, *scales))
        assert abs(scaled) <= 1.0
        assert abs(scaled) == 1.0 or u == limit


@given(scale_pos=st.floats(0.25, 4.0), scale_neg=st.floats(0.25, 4.0),
       u_min=st.floats(-1.0, -0.01), u_max=st.floats(0.01, 1.0))
def test_no_command_in_range_is_clipped_by_the_scaling_and_the_range_is_the_widest(
        scale_pos, scale_neg, u_min, u_max):
    """Inside the controller's limits the scaled command never passes the full valve (so the
    valve saturates only where the controller knows it does), and each limit is the user's or
    the full valve's: no authority is taken that neither asks for."""
    p = adrc_params({**TUNED, "gain_scale_pos": scale_pos, "gain_scale_neg": scale_neg,
                     "u_min": u_min, "u_max": u_max})
    assert u_min <= p.u_min < 0.0 < p.u_max <= u_max
    assert p.u_max * scale_pos <= 1.0 + 1e-12 and -p.u_min * scale_neg <= 1.0 + 1e-12
    assert p.u_max == u_max or p.u_max * scale_pos == pytest.approx(1.0)
    assert p.u_min == u_min or -p.u_min * scale_neg == pytest.approx(1.0)


def test_the_compensator_is_the_hysteresis_inverse_of_start_and_stop():
    expected = HysteresisInverse(Deadband(0.55, 0.5, 1.0), Deadband(0.5, 0.45, 1.0), 0.1)
    sweep = np.concatenate([U, U[::-1], U])         # up, down, up: both branches of each side
    np.testing.assert_array_equal(_run(compensator(TUNED), sweep), _run(expected, sweep))


def test_no_stop_half_width_or_no_hysteresis_compensation_is_the_practical_inverse():
    start = Deadband(0.55, 0.5, 1.0)
    expected = [float(start.practical_inverse(u, 0.1)) for u in U]
    plain = compensator({**TUNED, "hysteresis_compensation": False})
    np.testing.assert_array_equal(_run(plain, U), expected)
    same_stop = compensator({**TUNED, "deadband_stop_pos": 0.0, "deadband_stop_neg": 0.0})
    np.testing.assert_array_equal(_run(same_stop, U), expected)


def test_the_window_narrows_to_a_small_deadband_and_never_below_g_min():
    """(3.5) with g wider than d would add a deadband of its own: the window is min(g, d)."""
    narrow = compensator({**TUNED, "deadband_pos": 0.04, "deadband_neg": 0.06,
                          "deadband_stop_pos": 0.0, "deadband_stop_neg": 0.0})
    start = Deadband(0.04, 0.06, 1.0)
    np.testing.assert_array_equal(_run(narrow, U), [float(start.practical_inverse(u, 0.04))
                                                    for u in U])
    zero = compensator({**TUNED, "deadband_pos": 0.0, "deadband_neg": 0.0,
                        "deadband_stop_pos": 0.0, "deadband_stop_neg": 0.0})
    none = Deadband(0.0, 0.0, 1.0)
    np.testing.assert_array_equal(_run(zero, U), [float(none.practical_inverse(u, G_MIN))
                                                  for u in U])


def test_direction_gains_scale_the_command_before_the_inverse():
    scaled = compensator({**TUNED, "gain_scale_pos": 1.2, "gain_scale_neg": 0.9})
    assert isinstance(scaled, ScaledInverse)
    inner = HysteresisInverse(Deadband(0.55, 0.5, 1.0), Deadband(0.5, 0.45, 1.0), 0.1)
    np.testing.assert_array_equal(_run(scaled, U),
                                  _run(inner, [direction_gain(u, 1.2, 0.9) for u in U]))
    scaled.reset()                                   # resets the inner inverse's memory


def test_both_together_and_a_bad_half_width_is_refused():
    params, comp = controller_from_parameters(TUNED)
    assert params == adrc_params(TUNED) and callable(comp)
    with pytest.raises(DeadbandError):
        compensator({**TUNED, "deadband_pos": -0.1})


@pytest.mark.parametrize("change", [
    {},                                                         # hysteresis inverse
    {"hysteresis_compensation": False},                         # practical inverse
    {"deadband_pos": 0.04, "deadband_neg": 0.06, "deadband_stop_pos": 0.03,
     "deadband_stop_neg": 0.0},                                 # the window narrowed
    {"gain_scale_pos": 1.15, "gain_scale_neg": 0.9, "order": 2, "omega_cl": 3.0},
])
def test_tunings_of_is_the_controller_the_node_runs(change):
    """A batch column of `tunings_of` equals the closed loop of the node's own controller and
    compensator (`controller_from_parameters`), sample for sample."""
    values = {**TUNED, **change}
    plant = PlantConfig(K=0.145, tau=0.118, delay=0.17, d_pos=values["deadband_pos"],
                        d_neg=values["deadband_neg"], noise_sigma=0.002, seed=3)
    r = sine_sweep(plant.Ts, duration=30.0)[1]
    params, inverse = controller_from_parameters(values)
    alone = simulate_closed_loop(SteeringPlant(plant), ErrorAdrc(params), r, compensator=inverse)
    column = batch_closed_loop(plant, tunings_of(values), r, return_signals=True)
    for name in ("u_comp", "u_valve", "angle"):
        np.testing.assert_array_equal(column[name][:, 0], getattr(alone, name), err_msg=name)
    assert np.ptp(alone.u_valve) > 0.5

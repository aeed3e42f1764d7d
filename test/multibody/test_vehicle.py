"""The multibody vehicle behind the simulated-plant interface: Table A.3's scalings, the
recirculation zone as the only deadband, the Chapter-4 options, determinism, and V0's
calibration against thesis Table 3.3."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import yaml
from numpy.random import PCG64, Generator

from steertune_ros.config_paths import config_file
from steertune_ros.core.controller_config import controller_from_parameters
from steertune_ros.core.reference import SineSweep, sine_sweep
from steertune_ros.core.tuning_search import SearchConfig

from steertune_ros.core.adrc import AdrcParams, ErrorAdrc
from steertune_ros.core.pipeline import identify_offline
from steertune_ros.core.simulate import simulate_closed_loop
from steertune_ros.multibody.hydraulics import HydraulicParameters
from steertune_ros.multibody.mechanics import GEOMETRIES, MechanicsParameters
from steertune_ros.multibody.vehicle import (
    TABLE_3_3, TABLE_A3, MultibodyConfig, MultibodyError, MultibodyVehicle)

OVERLAP = HydraulicParameters().overlap


def run(u, **config) -> np.ndarray:
    """True articulation angle after each sample of the commands `u` from rest."""
    vehicle = MultibodyVehicle(MultibodyConfig(**config))
    out = np.empty(len(u))
    for k, uk in enumerate(u):
        vehicle.step(uk)
        out[k] = vehicle.angle
    return out


@pytest.mark.parametrize("vid", list(TABLE_A3))
def test_each_vehicle_scales_table_a1_by_its_row(vid):
    row, config = TABLE_A3[vid], MultibodyConfig(vehicle=vid)
    base_m, base_h = MechanicsParameters(), HydraulicParameters()
    m, h = config.mechanics(), config.hydraulics()
    assert m.front_mass == pytest.approx(row.mass * base_m.front_mass)
    assert m.rear_mass == pytest.approx(row.mass * base_m.rear_mass)
    for mu in ("mu_x", "mu_y", "mu_rot"):
        assert getattr(m, mu) == pytest.approx(row.friction * getattr(base_m, mu))
    assert (m.front_length, m.rear_length, m.articulation_gap) == GEOMETRIES[row.geometry]
    assert h.bore == pytest.approx(row.bore * base_h.bore)
    assert h.valve_nominal_flow == pytest.approx(row.valve_flow * base_h.valve_nominal_flow)
    assert h.pump_flow == base_h.pump_flow and h.rod == base_h.rod


def test_the_mismatch_scalings_multiply_the_row():
    m = MultibodyConfig(vehicle="V1", mass=0.8, friction=1.2).mechanics()
    assert m.front_mass == pytest.approx(1.2 * 0.8 * MechanicsParameters().front_mass)
    assert m.mu_y == pytest.approx(1.2 * MechanicsParameters().mu_y)


@pytest.mark.parametrize("data, says", [
    ({"vehicle": "V9"}, "vehicle must be one of"),
    ({"vehicle": ["V0"]}, "vehicle must be one of"),
    ({"vehicle": "V0", "K": 0.1}, "unknown multibody vehicle keys ['K']"),
    ({"vehicle": "V0", "mass": 0.0}, "mass must be > 0"),
    ({"vehicle": "V0", "delay": -0.1}, "delay must be >= 0"),
    ({"vehicle": "V0", "delay": "long"}, "delay must be a real number"),
    ({"vehicle": "V0", "solenoid_start": 0.5, "solenoid_stop": 0.6}, "solenoid_stop must be"),
    ({"vehicle": "V0", "Ts": 0.0105}, "whole multiple of dt"),
    ({"vehicle": "V0", "seed": -1}, "seed must be a non-negative int"),
])
def test_a_bad_config_is_refused_in_one_line(data, says):
    with pytest.raises(MultibodyError) as refused:
        MultibodyConfig.from_dict(data)
    assert says in str(refused.value) and "\n" not in str(refused.value)


def test_a_config_round_trips_through_a_mapping():
    config = MultibodyConfig(vehicle="V7", delay=0.17, solenoid_start=0.5, noise_sigma=0.002)
    assert MultibodyConfig.from_dict(config.to_dict()) == config


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_the_recirculation_zone_is_the_deadband_on_each_side(sign):
    # The spool overshoots a step by 5 % at its damping of 0.7: 0.9 of the overlap stays inside.
    inside = run(np.full(200, sign * 0.9 * OVERLAP))
    assert np.all(inside == 0.0), "no motion below the overlap"
    outside = run(np.full(200, sign * (OVERLAP + 0.1)))
    assert sign * outside[-1] > 0.01 and np.all(sign * np.diff(outside[100:]) > 0.0)


def test_the_transport_delay_shifts_the_response_by_whole_samples():
    u = np.r_[np.full(30, 0.8), np.full(60, -0.6), np.zeros(60)]
    plain = run(np.r_[u, np.zeros(17)])
    delayed = run(np.r_[u, np.zeros(17)], delay=0.17)
    assert np.all(delayed[:17] == 0.0)
    np.testing.assert_array_equal(delayed[17:], plain[:-17])


def test_the_solenoid_threshold_has_a_start_and_a_lower_stop():
    vehicle = MultibodyVehicle(MultibodyConfig(solenoid_start=0.54, solenoid_stop=0.50))
    assert max(vehicle.step(0.53) for _ in range(100)) == 0.0 == vehicle.angle
    for _ in range(100):
        vehicle.step(0.56)
    assert vehicle.spool_command == 0.56 and vehicle.rate > 0.0
    vehicle.step(0.52)
    assert vehicle.spool_command == 0.52, "stays energised down to the stop threshold"
    vehicle.step(0.49)
    assert vehicle.spool_command == 0.0
    for _ in range(100):
        vehicle.step(0.49)
    assert abs(vehicle.rate) < 1e-3, "below the stop current the vehicle comes to rest"


def test_full_command_ends_at_the_mechanical_stop_inside_the_stroke():
    angle = run(np.full(800, 1.0))
    limit = MechanicsParameters().gamma_limit
    assert angle.max() == pytest.approx(limit, abs=0.01)
    back = run(np.full(800, -1.0))
    assert back.min() == pytest.approx(-limit, abs=0.01)


def test_repeat_runs_are_bit_identical_and_simulate_equals_step():
    u = np.sin(np.linspace(0.0, 6.0, 150))
    config = MultibodyConfig(vehicle="V6", noise_sigma=0.002, seed=3)
    a, b = MultibodyVehicle(config), MultibodyVehicle(config)
    stepped = np.array([a.step(uk) for uk in u])
    np.testing.assert_array_equal(stepped, b.simulate(u))
    a.reset()
    np.testing.assert_array_equal(a.simulate(u), stepped)


def test_the_noise_is_the_seeded_stream_of_the_synthetic_plants():
    vehicle = MultibodyVehicle(MultibodyConfig(noise_sigma=0.01, seed=5))
    draws = Generator(PCG64(5)).standard_normal(4)
    got = [vehicle.measure() for _ in range(4)]
    np.testing.assert_allclose(got, 0.01 * draws, rtol=0, atol=1e-15)


def test_mechanics_on_another_physics_step_than_the_config_are_refused():
    with pytest.raises(MultibodyError, match="timestep"):
        MultibodyVehicle(MultibodyConfig(), mechanics=MechanicsParameters(timestep=0.0005))


def test_an_angle_outside_the_stops_or_a_bad_command_is_refused():
    vehicle = MultibodyVehicle(MultibodyConfig())
    with pytest.raises(MultibodyError, match="outside the mechanical stops"):
        vehicle.reset(angle0=1.0)
    with pytest.raises(MultibodyError, match="u_valve"):
        vehicle.step(float("nan"))


def test_a_closed_loop_runs_on_it_like_on_a_synthetic_plant():
    r = np.r_[np.zeros(20), np.full(280, 0.1)]
    vehicle = MultibodyVehicle(MultibodyConfig())
    adrc = ErrorAdrc(AdrcParams(order=1, b0=0.15, omega_cl=2.0, k_eso=5.0))
    comp = lambda u: 0.0 if u == 0 else float(np.sign(u)) * (0.387 + 0.613 * abs(u))  # noqa
    res = simulate_closed_loop(vehicle, adrc, r, compensator=comp)
    assert res.angle[-1] == pytest.approx(0.1, abs=0.01)


@pytest.mark.slow
def test_v0_reproduces_table_3_3_within_ten_percent():
    """The calibration: the thesis pipeline on V0 gives Table 3.3's d, K and tau."""
    d, K, tau = TABLE_3_3["V0"][:3]
    for seed in (0, 1):
        vehicle = MultibodyVehicle(MultibodyConfig(vehicle="V0", noise_sigma=0.002))
        report = identify_offline(vehicle, rule="thesis", fit_delay=False, seed=seed)
        start = report.deadband.start
        assert start.d_pos == pytest.approx(d, rel=0.1) and start.d_neg == pytest.approx(d,
                                                                                         rel=0.1)
        assert report.plant.K == pytest.approx(K, rel=0.1)
        assert report.plant.tau == pytest.approx(tau, rel=0.1)


@pytest.mark.slow
def test_on_the_chapter_4_vehicle_the_thesis_rule_fails_and_ours_tracks():
    """V0 with the real vehicle's delay and start/stop hysteresis: the thesis pipeline's loop
    chatters and saturates (thesis Chapter 4); ours meets HFR <= 0.01 with better tracking."""
    data = yaml.safe_load(config_file("vehicles/v0_chapter4.yaml").read_text())
    config = MultibodyConfig.from_dict(data["plant"])
    _, r = sine_sweep(config.Ts, duration=200.0)
    metrics = {}
    for name, how in (("thesis", dict(rule="thesis", fit_delay=False)),
                      ("ours", dict(search=SearchConfig()))):
        report = identify_offline(MultibodyVehicle(config), seed=0, **how)
        adrc, comp = controller_from_parameters(report.controller_parameters())
        vehicle = MultibodyVehicle(dataclasses.replace(config, seed=1))
        metrics[name] = simulate_closed_loop(vehicle, ErrorAdrc(adrc), r,
                                             compensator=comp).metrics(SineSweep().f_ref_max)
    thesis, ours = metrics["thesis"], metrics["ours"]
    assert thesis["hfr"] > 0.1 and thesis["saturation_fraction"] > 0.1, thesis
    assert ours["hfr"] <= 0.01 and ours["saturation_fraction"] < 0.02, ours
    assert ours["nrmse"] < 0.5 * thesis["nrmse"]


def test_the_vehicle_parameters_are_the_modules_defaults():
    config = MultibodyConfig()
    assert config.mechanics() == dataclasses.replace(MechanicsParameters(), timestep=config.dt)
    assert config.hydraulics() == HydraulicParameters()

"""Tests for steertune_ros.multibody.hydraulics (the steering circuit of thesis A.4)."""

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from steertune_ros.multibody import hydraulics
from steertune_ros.multibody.hydraulics import (
    FLOW_NAMES,
    HydraulicCircuit,
    HydraulicParameters,
    HydraulicsError,
    edge_flow,
)

DT = 1e-3
R = 0.25            # lever of the test linkage [m]: x_right = R theta, x_left = -R theta
LPM = 1e-3 / 60.0
A_CAP = math.pi * 0.063 ** 2 / 4.0                  # hand formula, 63 mm bore
A_ROD = math.pi * (0.063 ** 2 - 0.036 ** 2) / 4.0   # annulus of the 36 mm rod
DEFAULT = HydraulicParameters()


def run_linkage(circuit, commands, *, inertia=50.0, damping=200.0, torque=0.0):
    """Step `circuit` against a mirrored linkage: J theta'' = R (F_R - F_L) - c theta' + T.

    Returns the angle and rate after each step.
    """
    theta = omega = 0.0
    out = np.empty((len(commands), 2))
    for k, u in enumerate(commands):
        f = circuit.step(u, (-R * theta, R * theta), (-R * omega, R * omega))
        omega += DT * (R * (f[1] - f[0]) - damping * omega + torque) / inertia
        theta += DT * omega
        out[k] = theta, omega
    return out


def held(circuit, commands):
    """Step `circuit` with both pistons held at mid-stroke; pressures after each step."""
    out = np.empty((len(commands), 3))
    for k, u in enumerate(commands):
        circuit.step(u, (0.0, 0.0), (0.0, 0.0))
        out[k] = circuit.pressures
    return out


def laminar_edge_drop(q, opening, p=DEFAULT):
    """Drop over a metering edge (laminar branch) and its line passing a small flow `q`."""
    g = p.valve_nominal_flow / math.sqrt(p.rated_pressure_drop) * opening
    return q * (math.sqrt(p.laminar_pressure) / g + p.line_laminar_resistance
                + p.line_turbulent_resistance * q)


def check_balance(circuit, rtol=1e-9):
    """Each node's and the total volume balance closes to `rtol` of the pumped volume."""
    v = circuit.volumes
    pumped = v.pump
    assert pumped > 0.0
    res_p = (v.pump - v.relief - v.centre - v.p_to_a - v.p_to_b + v.cavitation_p
             - v.compression_p)
    res_a = (v.p_to_a - v.a_to_tank - v.leak_right + v.leak_left + v.cavitation_a
             - v.compression_a - v.displacement_a)
    res_b = (v.p_to_b - v.b_to_tank + v.leak_right - v.leak_left + v.cavitation_b
             - v.compression_b - v.displacement_b)
    total = (v.pump + v.cavitation_p + v.cavitation_a + v.cavitation_b
             - v.relief - v.centre - v.a_to_tank - v.b_to_tank
             - v.compression_p - v.compression_a - v.compression_b
             - v.displacement_a - v.displacement_b)
    for res in (res_p, res_a, res_b, total):
        assert abs(res) <= rtol * pumped
    np.testing.assert_allclose(v.node_residuals(), (res_p, res_a, res_b), rtol=0, atol=1e-22)
    return v


# ------------------------------------------------------------------ parameters

def test_defaults_are_the_thesis_values_in_si():
    p = DEFAULT
    assert p.pump_flow == pytest.approx(15 * LPM, rel=1e-15)
    assert p.valve_nominal_flow == pytest.approx(15 * LPM, rel=1e-15)
    assert p.bore == 0.063 and p.rod == 0.036
    assert p.cap_area == pytest.approx(A_CAP, rel=1e-15)
    assert p.rod_area == pytest.approx(A_ROD, rel=1e-15)
    assert p.neutral_pressure == pytest.approx(5e5, rel=1e-12)     # Q_p = Q_nom over the centre


def test_scaled_is_the_table_a3_axes():
    s = DEFAULT.scaled(bore=0.8, valve_flow=1.2)
    assert s.bore == pytest.approx(0.8 * 0.063) and s.rod == DEFAULT.rod    # the rod stays
    assert s.cap_area == pytest.approx(0.64 * A_CAP)
    assert s.rod_area == pytest.approx(math.pi * ((0.8 * 0.063) ** 2 - 0.036 ** 2) / 4.0)
    assert s.rod_area < 0.64 * A_ROD                  # the annulus shrinks faster than the cap
    assert s.valve_nominal_flow == pytest.approx(1.2 * 15 * LPM)
    assert s.neutral_pressure == pytest.approx(5e5 / 1.2 ** 2)
    assert s.pump_flow == DEFAULT.pump_flow and s.overlap == DEFAULT.overlap
    assert DEFAULT.scaled() == DEFAULT
    with pytest.raises(HydraulicsError, match="bore"):
        DEFAULT.scaled(bore=0.0)


def test_scaled_bore_keeps_the_rod_and_scales_the_cap_area():
    s = DEFAULT.scaled(bore=0.8)
    assert s.rod == DEFAULT.rod
    assert s.cap_area == pytest.approx(0.64 * DEFAULT.cap_area, rel=1e-12)
    assert s.rod_area == pytest.approx(
        math.pi * ((0.8 * DEFAULT.bore) ** 2 - DEFAULT.rod ** 2) / 4.0, rel=1e-12)
    assert dataclasses.replace(s, bore=DEFAULT.bore) == DEFAULT      # nothing else changes


@pytest.mark.parametrize("changes, word", [
    (dict(bore=-0.063), "bore"),
    (dict(rod=0.063), "rod"),
    (dict(pump_flow=0.0), "pump_flow"),
    (dict(bulk_modulus=float("nan")), "bulk_modulus"),
    (dict(stroke="long"), "stroke"),
    (dict(leakage=-1e-14), "leakage"),
    (dict(overlap=1.0), "overlap"),
    (dict(overlap=-0.1), "overlap"),
    (dict(centre_close=0.3), "centre_close"),
    (dict(centre_close=1.2), "centre_close"),
    (dict(laminar_pressure=6e5), "laminar_pressure"),
    (dict(vapour_pressure=-2e5), "vapour_pressure"),
    (dict(relief_pressure=4e5), "relief_pressure"),
    (dict(precharge_pressure=-1e5), "precharge_pressure"),
    (dict(spool_damping=0.0), "spool_damping"),
])
def test_invalid_parameters_are_rejected(changes, word):
    with pytest.raises(HydraulicsError, match=word):
        dataclasses.replace(DEFAULT, **changes)


def test_invalid_circuit_arguments_are_rejected():
    with pytest.raises(HydraulicsError, match="dt"):
        HydraulicCircuit(DEFAULT, dt=0.0)
    with pytest.raises(HydraulicsError, match="params"):
        HydraulicCircuit({"bore": 0.063})
    with pytest.raises(HydraulicsError, match="substeps"):
        HydraulicCircuit(DEFAULT, substeps=2)
    with pytest.raises(HydraulicsError, match="substeps"):
        HydraulicCircuit(DEFAULT, substeps=40.0)
    c = HydraulicCircuit()
    with pytest.raises(HydraulicsError, match="finite"):
        c.step(float("nan"), (0.0, 0.0), (0.0, 0.0))
    with pytest.raises(HydraulicsError, match="finite"):
        c.step(0.0, (0.0, 0.0), (0.0, float("inf")))
    half = DEFAULT.stroke / 2.0                      # |x| <= stroke/2 about mid-stroke
    with pytest.raises(HydraulicsError, match="stroke"):
        c.step(0.0, (0.0, 1.001 * half), (0.0, 0.0))
    with pytest.raises(HydraulicsError, match="stroke"):
        c.step(0.0, (-1.001 * half, 0.0), (0.0, 0.0))
    with pytest.raises(HydraulicsError, match="two numbers"):
        c.step(0.0, (0.0, 0.0, 0.0), (0.0, 0.0))
    with pytest.raises(HydraulicsError, match="two numbers"):
        c.step("open", (0.0, 0.0), (0.0, 0.0))
    HydraulicCircuit().step(0.0, (-half, half), (0.0, 0.0))   # the stroke ends are allowed


# ------------------------------------------------------------------ orifice and line law

def test_edge_flow_is_the_square_root_law_with_a_continuous_laminar_core():
    k = DEFAULT.valve_nominal_flow / math.sqrt(DEFAULT.rated_pressure_drop)
    p_tr = DEFAULT.laminar_pressure
    sq = math.sqrt(p_tr)
    assert edge_flow(5e5, k, 0.0, 0.0, p_tr, sq) == pytest.approx(15 * LPM, rel=1e-14)
    assert edge_flow(2e5, 0.5 * k, 0.0, 0.0, p_tr, sq) == pytest.approx(
        0.5 * 15 * LPM * math.sqrt(0.4), rel=1e-14)
    assert edge_flow(-2e5, k, 0.0, 0.0, p_tr, sq) == -edge_flow(2e5, k, 0.0, 0.0, p_tr, sq)
    assert edge_flow(0.5 * p_tr, k, 0.0, 0.0, p_tr, sq) == pytest.approx(0.5 * k * sq)
    assert edge_flow(1e9, 0.0, 1e8, 1e11, p_tr, sq) == 0.0
    rl, rt = DEFAULT.line_laminar_resistance, DEFAULT.line_turbulent_resistance
    for dp in (1e3, p_tr, 3e4, 5e5, 2e7):            # laminar and turbulent orifice branches
        q = edge_flow(dp, 0.7 * k, rl, rt, p_tr, sq)
        g = 0.7 * k
        orifice = (q / g) ** 2 if q >= g * sq else q * sq / g
        assert orifice + rl * q + rt * q * q == pytest.approx(dp, rel=1e-12)
    q_tr = 0.7 * k * sq                              # continuous across the transition
    dp_tr = p_tr + rl * q_tr + rt * q_tr ** 2
    below = edge_flow(dp_tr * (1 - 1e-12), 0.7 * k, rl, rt, p_tr, sq)
    above = edge_flow(dp_tr * (1 + 1e-12), 0.7 * k, rl, rt, p_tr, sq)
    assert below == pytest.approx(q_tr, rel=1e-10) and above == pytest.approx(q_tr, rel=1e-10)


# ------------------------------------------------------------------ spool

@pytest.mark.parametrize("u", [0.5, -0.8])
def test_spool_step_response_is_the_closed_form(u):
    c = HydraulicCircuit()
    w, z = DEFAULT.spool_bandwidth, DEFAULT.spool_damping
    wd = w * math.sqrt(1 - z * z)
    for k in range(1, 601):
        c.step(u, (0.0, 0.0), (0.0, 0.0))
        t = k * DT
        e = math.exp(-z * w * t)
        s = u * (1 - e * (math.cos(wd * t) + z / math.sqrt(1 - z * z) * math.sin(wd * t)))
        sv = u * e * w / math.sqrt(1 - z * z) * math.sin(wd * t)
        assert c.spool == pytest.approx(s, abs=1e-12)
        assert c.spool_velocity == pytest.approx(sv, abs=1e-10)


@pytest.mark.parametrize("u", [1.0, -1.0, 3.0])
def test_spool_stops_at_the_end_of_its_travel(u):
    c = HydraulicCircuit()
    spool = []
    for _ in range(400):
        c.step(u, (0.0, 0.0), (0.0, 0.0))
        spool.append(c.spool)
    spool = np.array(spool) * math.copysign(1.0, u)
    assert spool.max() == 1.0 and np.all(spool <= 1.0)
    assert spool[-1] == 1.0 and c.spool_velocity == 0.0


# ------------------------------------------------------------------ volume balance

def test_volume_balance_with_varying_command_and_prescribed_motion():
    """Pumped = relief + tank return + compression + displacement (+ cavitation), per node and
    in total; the run pressurises to the relief and cavitates a chamber on the way."""
    c = HydraulicCircuit()
    t = np.arange(6000) * DT
    command = np.clip(1.3 * np.sin(2 * np.pi * 0.4 * t), -1.0, 1.0)
    command[2500:3500] = 0.0                                    # ports blocked ...
    theta_rate = 0.12 * np.cos(2 * np.pi * 0.25 * t)           # ... while the pistons move
    theta_rate[1200:1800] = 0.0                                 # pistons held at full command
    theta = 0.0
    dx_l = dx_r = 0.0
    p_seen = []
    for u, om in zip(command, theta_rate):
        c.step(u, (-R * theta, R * theta), (-R * om, R * om))
        theta += DT * om
        dx_l -= R * om * DT
        dx_r += R * om * DT
        p_seen.append(c.pressures)
    p_seen = np.array(p_seen)
    v = check_balance(c)
    assert v.relief > 0.0 and v.cavitation_a + v.cavitation_b > 0.0
    assert p_seen.min() == DEFAULT.vapour_pressure
    assert p_seen[:, 0].max() > DEFAULT.relief_pressure
    np.testing.assert_allclose(v.displacement_a, A_CAP * dx_r - A_ROD * dx_l, rtol=1e-9)
    np.testing.assert_allclose(v.displacement_b, A_CAP * dx_l - A_ROD * dx_r, rtol=1e-9)
    assert v.pump == pytest.approx(6.0 * DEFAULT.pump_flow, rel=1e-12)
    assert v.leak_left == pytest.approx(-v.leak_right, rel=1e-12)    # mirrored seals


@settings(max_examples=12)
@given(st.floats(0.8, 1.2), st.floats(0.8, 1.2),
       st.lists(st.floats(-1.2, 1.2), min_size=5, max_size=5),
       st.lists(st.floats(-0.2, 0.2), min_size=5, max_size=5))
def test_volume_balance_holds_for_any_scaling_and_commands(bore, flow, commands, rates):
    c = HydraulicCircuit(DEFAULT.scaled(bore=bore, valve_flow=flow))
    theta = 0.0
    for u, om in zip(commands, rates):
        for _ in range(200):
            c.step(u, (-R * theta, R * theta), (-R * om, R * om))
            theta += DT * om
    check_balance(c)


# ------------------------------------------------------------------ static checks

def test_held_pistons_pressurise_to_the_centre_balance_then_to_the_relief():
    p = DEFAULT
    c = HydraulicCircuit()
    u = p.overlap + 0.05                          # just past the overlap: A fed from P
    pr = held(c, [u] * 2000)
    p_p, p_a, p_b = pr[-1]
    leak = 2.0 * p.leakage * (p_a - p_b)                    # A -> B over both seals
    a_centre = 1.0 - u / p.centre_close
    centre_q = p.valve_nominal_flow * a_centre
    centre_drop = p.centre_pressure_drop * ((p.pump_flow - leak) / centre_q) ** 2
    assert p_p == pytest.approx(centre_drop, rel=1e-6)      # the rest over the centre
    edge_drop = laminar_edge_drop(leak, (u - p.overlap) / (1 - p.overlap))
    assert p_p - p_a == pytest.approx(edge_drop, rel=1e-4)  # stalled: P -> A passes the leak
    assert p_b == pytest.approx(edge_drop, rel=1e-4)        # and B -> T drains it
    assert pr[:, 1].max() < 1.05 * p_p                       # the spool overshoot only
    assert c.flows.p_to_a == pytest.approx(c.flows.leak_right - c.flows.leak_left, rel=1e-6)
    pr = held(c, [1.0] * 1500)                    # centre closed: pressure up to the relief
    p_p, p_a, p_b = pr[-1]
    leak = 2.0 * p.leakage * (p_a - p_b)
    relief = p.relief_pressure + p.relief_override * (p.pump_flow - leak) / p.pump_flow
    assert p_p == pytest.approx(relief, rel=1e-9)
    assert p_p - p_a == pytest.approx(laminar_edge_drop(leak, 1.0), rel=1e-4)
    assert c.flows.relief == pytest.approx(p.pump_flow - leak, rel=1e-6)
    assert c.flows.centre == 0.0
    f_left, f_right = c.forces
    assert f_right == pytest.approx(p_a * A_CAP - p_b * A_ROD, rel=1e-12)
    assert f_left == pytest.approx(p_b * A_CAP - p_a * A_ROD, rel=1e-12)
    assert f_right > 5e4 and f_left < -3.5e4            # A extends right, retracts left


def test_closed_ports_hold_the_pressures_and_the_seals_equalise_them():
    sealed = dataclasses.replace(DEFAULT, leakage=0.0)
    feed = sealed.overlap + 0.5 * (sealed.centre_close - sealed.overlap)   # P -> A open
    inside = 0.5 * sealed.overlap                                          # ports blocked
    c = HydraulicCircuit(sealed)
    held(c, [feed] * 1000 + [0.0] * 500)           # pressurise A, then block the ports
    before = c.pressures
    after = held(c, [inside] * 2000)               # inside the overlap
    assert np.all(after[:, 1:] == before[1:])      # no flow: A and B exactly constant
    assert before[1] > 1e6 and abs(before[2]) < 10.0
    leaky = dataclasses.replace(DEFAULT, leakage=1e-12)
    c = HydraulicCircuit(leaky)
    held(c, [feed] * 1000 + [0.0] * 500)
    p0 = c.pressures
    half = sealed.stroke / 2.0                     # pistons held at mid-stroke
    v_a = v_b = sealed.line_volume + 2 * sealed.dead_volume + (A_CAP + A_ROD) * half
    rate = 2.0 * 1e-12 * sealed.bulk_modulus * (1.0 / v_a + 1.0 / v_b)
    h = DT / c.substeps
    pr = held(c, [0.0] * 1000)
    n = np.arange(1, 1001) * c.substeps
    diff = (p0[1] - p0[2]) * (1.0 - rate * h) ** n         # the discrete map, exactly
    np.testing.assert_allclose(pr[:, 1] - pr[:, 2], diff, rtol=1e-9)
    np.testing.assert_allclose(pr[:, 1] - pr[:, 2], (p0[1] - p0[2]) * np.exp(-rate * n * h),
                               rtol=1e-3)                   # the continuous decay
    np.testing.assert_allclose(pr[:, 1] + pr[:, 2], p0[1] + p0[2], rtol=1e-12)


def test_an_external_torque_is_held_by_the_hand_formula_pressure_difference():
    """Ports blocked, a torque T on the linkage: the trapped oil settles where
    R (F_R - F_L) = -T, i.e. p_A - p_B = -T / (R (A_cap + A_rod))."""
    params = dataclasses.replace(DEFAULT, leakage=0.0, precharge_pressure=5e6)
    c = HydraulicCircuit(params)
    torque = 5e3
    out = run_linkage(c, [0.0] * 500, damping=1.6e4, torque=torque)
    f_left, f_right = c.forces
    assert R * (f_right - f_left) == pytest.approx(-torque, rel=1e-6)
    p_p, p_a, p_b = c.pressures
    assert p_a - p_b == pytest.approx(-torque / (R * (A_CAP + A_ROD)), rel=1e-6)
    assert f_right == pytest.approx(p_a * A_CAP - p_b * A_ROD, rel=1e-12)
    v0 = params.line_volume + 2 * params.dead_volume + (A_CAP + A_ROD) * params.stroke / 2.0
    stiffness = R ** 2 * (A_CAP + A_ROD) ** 2 * params.bulk_modulus * 2.0 / v0
    assert out[-1, 0] == pytest.approx(torque / stiffness, rel=1e-2)
    assert abs(out[-1, 1]) < 1e-6


def test_at_rest_the_circuit_stays_at_rest():
    c = HydraulicCircuit()
    f0 = c.forces
    assert f0[0] == f0[1] == pytest.approx(1e5 * (A_CAP - A_ROD), rel=1e-12)
    out = run_linkage(c, [0.0] * 1000)
    assert np.all(out == 0.0)
    np.testing.assert_allclose(c.pressures, (5e5, 1e5, 1e5), rtol=1e-12)
    assert c.flows.centre == pytest.approx(DEFAULT.pump_flow, rel=1e-12)


# ------------------------------------------------------------------ deadband and flow

@pytest.mark.parametrize("fraction", [0.5, 0.95, -0.5, -0.95, 0.0])
def test_the_recirculation_zone_is_the_deadband(fraction):
    c = HydraulicCircuit()
    u = fraction * DEFAULT.overlap
    out = run_linkage(c, [u] * 1500)
    assert abs(c.spool) <= DEFAULT.overlap
    v = c.volumes
    assert v.p_to_a == v.p_to_b == v.a_to_tank == v.b_to_tank == 0.0    # ports blocked
    assert np.all(out == 0.0)
    np.testing.assert_array_equal(c.pressures[1:], (1e5, 1e5))
    f = c.flows
    assert f.centre == pytest.approx(f.pump, rel=1e-9) and f.relief == 0.0
    a_centre = 1.0 - abs(u) / DEFAULT.centre_close
    assert c.pressures[0] == pytest.approx(5e5 / a_centre ** 2, rel=1e-9)
    check_balance(c)


def transition(fraction, p=DEFAULT):
    """The spool position `fraction` of the way from the overlap to where the centre closes."""
    return p.overlap + fraction * (p.centre_close - p.overlap)


@pytest.mark.parametrize("fraction", [1 / 9, 1 / 3, 5 / 9, 7 / 9])
def test_past_the_overlap_the_flow_goes_to_the_cylinders_by_the_sign_of_s(fraction):
    u = transition(fraction)
    assert DEFAULT.overlap < u < DEFAULT.centre_close       # edges open, centre still open
    flows = []
    for sign in (1.0, -1.0):
        c = HydraulicCircuit()
        out = run_linkage(c, [sign * u] * 1500)
        f = c.flows
        fed, drained = (f.p_to_a, f.b_to_tank) if sign > 0 else (f.p_to_b, f.a_to_tank)
        assert (f.p_to_b, f.a_to_tank) == (0.0, 0.0) if sign > 0 else (f.p_to_a, f.b_to_tank)
        assert 0.0 < fed < f.pump and fed == pytest.approx(drained, rel=1e-6)
        assert fed + f.centre == pytest.approx(f.pump, rel=1e-6)       # the pump flow divides
        assert math.copysign(1.0, out[-1, 1]) == sign                   # moves the way of s
        assert out[-1, 1] == pytest.approx(sign * fed / (R * (A_CAP + A_ROD)), rel=1e-4)
        flows.append(fed)
        check_balance(c)
    assert flows[0] == pytest.approx(flows[1], rel=1e-9)                # mirror sides


def test_the_cylinder_flow_grows_with_the_spool_beyond_the_overlap():
    fed = []
    for fraction in (1 / 45, 1 / 9, 1 / 3, 5 / 9, 7 / 9, 44 / 45):
        u = transition(fraction)
        c = HydraulicCircuit()
        run_linkage(c, [u] * 1500)
        fed.append(c.flows.p_to_a)
    assert np.all(np.diff(fed) > 0.0) and 0.0 < fed[0] < 0.03 * DEFAULT.pump_flow


@pytest.mark.parametrize("u, params", [
    (1.0, DEFAULT),
    (-1.0, DEFAULT),
    (0.9, dataclasses.replace(DEFAULT, centre_close=0.8)),   # past s_c short of full command
])
def test_full_command_is_pump_limited(u, params):
    assert abs(u) >= params.centre_close                      # the centre path is closed
    c = HydraulicCircuit(params)
    out = run_linkage(c, [u] * 1500)
    f = c.flows
    fed = f.p_to_a if u > 0 else f.p_to_b
    assert f.centre == 0.0 and f.relief == 0.0
    assert fed == pytest.approx(f.pump, rel=1e-9)
    seals = abs(f.leak_right - f.leak_left)                   # A <-> B past both pistons
    assert 0.0 < seals < 1e-5 * f.pump
    rate = math.copysign((params.pump_flow - seals) / (R * (A_CAP + A_ROD)), u)
    assert out[-1, 1] == pytest.approx(rate, rel=1e-9)
    scaled = HydraulicCircuit(params.scaled(bore=0.8, valve_flow=1.2))
    out = run_linkage(scaled, [u] * 1500)
    f = scaled.flows
    assert (f.p_to_a if u > 0 else f.p_to_b) == pytest.approx(f.pump, rel=1e-9)
    seals = abs(f.leak_right - f.leak_left)
    assert 0.0 < seals < 1e-5 * f.pump
    a_cap = math.pi * (0.8 * 0.063) ** 2 / 4.0               # the bore scales, the rod stays
    a_rod = math.pi * ((0.8 * 0.063) ** 2 - 0.036 ** 2) / 4.0
    rate_scaled = math.copysign((params.pump_flow - seals) / (R * (a_cap + a_rod)), u)
    assert out[-1, 1] == pytest.approx(rate_scaled, rel=1e-9)   # the piston areas set the rate
    assert abs(rate_scaled) > abs(rate) / 0.64                  # the annulus shrinks faster


# ------------------------------------------------------------------ integration

def test_the_default_substep_is_the_stability_bound():
    c = HydraulicCircuit()
    assert c.substeps == math.ceil(DT / c.stiffest_time_constant)
    assert c.substeps == 17
    assert HydraulicCircuit(dt=2e-3).substeps == 33


def test_finer_substeps_change_a_transient_little():
    commands = [0.0] * 20 + [1.0] * 150 + [-0.5] * 150 + [0.45] * 150
    coarse, fine = HydraulicCircuit(), HydraulicCircuit(substeps=17 * 16)
    a = run_linkage(coarse, commands)
    b = run_linkage(fine, commands)
    for col in range(2):
        np.testing.assert_allclose(a[:, col], b[:, col], rtol=0,
                                   atol=2e-3 * np.abs(b[:, col]).max())
    np.testing.assert_allclose(coarse.pressures, fine.pressures, rtol=2e-3)


def test_reset_and_determinism():
    commands = list(np.clip(np.sin(np.arange(800) * 0.01) * 1.3, -1, 1))
    a, b = HydraulicCircuit(), HydraulicCircuit()
    ra = run_linkage(a, commands)
    rb = run_linkage(b, commands)
    np.testing.assert_array_equal(ra, rb)
    assert a.volumes == b.volumes and a.flows == b.flows
    np.testing.assert_array_equal(a.pressures, b.pressures)
    a.reset()
    assert a.spool == 0.0 and a.spool_velocity == 0.0
    np.testing.assert_array_equal(a.pressures, (DEFAULT.neutral_pressure, 1e5, 1e5))
    assert all(x == 0.0 for x in a.volumes) and all(x == 0.0 for x in a.flows)
    assert a.flows._fields == FLOW_NAMES
    np.testing.assert_array_equal(run_linkage(a, commands), ra)
    assert a.volumes == b.volumes


@pytest.mark.skipif(not hydraulics.COMPILED, reason="numba is not installed")
def test_the_plain_python_kernel_equals_the_compiled_one():
    """Without numba the same kernel runs uncompiled, step for step the same numbers."""
    compiled, plain = HydraulicCircuit(), HydraulicCircuit()
    plain._advance = hydraulics._advance            # what the class does without numba
    rng = np.random.default_rng(7)
    for _ in range(300):
        u, x, v = rng.uniform(-1.2, 1.2), rng.uniform(-0.1, 0.1), rng.uniform(-0.2, 0.2)
        f_compiled = compiled.step(u, (-x, x), (-v, v))
        np.testing.assert_array_equal(plain.step(u, (-x, x), (-v, v)), f_compiled)
    np.testing.assert_array_equal(plain.pressures, compiled.pressures)
    assert plain.volumes == compiled.volumes and plain.spool == compiled.spool

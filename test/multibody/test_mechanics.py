"""Tests for steertune_ros.multibody.mechanics (MuJoCo model of thesis Appendix A.3)."""

import dataclasses
import math

import mujoco
import numpy as np
import pytest

from steertune_ros.multibody.hydraulics import HydraulicParameters
from steertune_ros.multibody.mechanics import (
    GEOMETRIES,
    SIDES,
    Mechanics,
    MechanicsError,
    MechanicsParameters,
    build_mjcf,
    cylinder_leverage,
    cylinder_length,
    leverage_peak_gamma,
)

P = MechanicsParameters()
GAMMAS = np.linspace(-P.gamma_limit, P.gamma_limit, 57)

# Mounts that satisfy fx (fx + rx) = fy (ry - fy) exactly (0.1 * 1.0 = 0.25 * 0.4): each cylinder
# is at right angles to the joint-to-front-mount radius at gamma = 0, so its leverage peaks at
# exactly 0 (thesis Figure A.2). The defaults satisfy it only to their rounding.
PERPENDICULAR = dict(rear_mount_x=0.9, rear_mount_y=0.65, front_mount_x=0.1, front_mount_y=0.25)

# Mounts whose cylinders are not perpendicular to the front radius at gamma = 0: the right
# cylinder's leverage then peaks near -0.64 rad (the contrast case of Figure A.2's shape).
OFF_PEAK = dict(rear_mount_x=0.6, rear_mount_y=0.6, front_mount_x=0.3, front_mount_y=0.2)

# A stop impact at articulation rate w overshoots by about 0.45 w (2 timestep) (the soft limit's
# time constant); the 1e5 N swing below hits at ~10 rad/s, far beyond any hydraulic rate, and
# overshoots by 0.009 rad.
STOP_OVERSHOOT_TOL = 0.015
# Static penetration under 1e5 N at the stop (impedance 0.99, time constant 2 ms).
STOP_STATIC_TOL = 1e-4


@pytest.fixture(scope="module")
def mech():
    return Mechanics(P)


def at_gamma(mech, gamma):
    mech.set_state([0.0, 0.0, 0.0, gamma], [0.0, 0.0, 0.0, 0.0])
    return mech


def hand_body_velocities(params, qpos, qvel):
    """``(vx, vy, w)`` of the rear and the front centre of mass in their own frames."""
    _, _, phi, gamma = qpos
    xd, yd, phid, gammad = qvel
    c, s = math.cos(phi), math.sin(phi)
    rear = (c * xd + s * yd, -s * xd + c * yd, phid)
    psi = phi + gamma
    cp, sp = math.cos(psi), math.sin(psi)
    joint_x = 0.5 * params.rear_length + params.articulation_gap
    a = 0.5 * params.front_length
    vx = cp * xd + sp * yd + joint_x * phid * math.sin(gamma)
    vy = -sp * xd + cp * yd + joint_x * phid * math.cos(gamma) + (phid + gammad) * a
    front = (vx, vy, phid + gammad)
    return rear, front


def closed_form_friction(params, gamma, vel, mass):
    vx, vy, w = vel
    mg = mass * params.g * math.cos(gamma)
    return np.array([-params.mu_x * mg * math.tanh(vx / params.v0),
                     -params.mu_y * mg * math.tanh(vy / params.v0),
                     -params.mu_rot * mg * params.r_eff * math.tanh(w / params.w0)])


# --------------------------------------------------------------------------- parameters


def test_defaults_are_the_thesis_values():
    assert (P.front_mass, P.rear_mass) == (2700.0, 1600.0)
    assert (P.front_length, P.rear_length, P.articulation_gap) == GEOMETRIES["nominal"]
    assert (P.mu_x, P.mu_y, P.mu_rot) == (0.15, 0.20, 0.10)
    assert (P.gamma_limit, P.timestep, P.g) == (0.7, 0.001, 9.81)


def test_geometries_are_table_a2():
    assert GEOMETRIES == {"short-sym": (2.0, 2.0, 0.4), "nominal": (2.5, 2.5, 0.5),
                          "long-front": (3.0, 2.5, 0.6)}
    for name, (front, rear, gap) in GEOMETRIES.items():
        q = P.with_geometry(name)
        assert (q.front_length, q.rear_length, q.articulation_gap) == (front, rear, gap)
        assert dataclasses.replace(q, front_length=P.front_length, rear_length=P.rear_length,
                                   articulation_gap=P.articulation_gap) == P


def test_scaled_scales_masses_and_friction_only():
    q = P.scaled(mass=1.2, friction=0.8)
    assert q.front_mass == P.front_mass * 1.2 and q.rear_mass == P.rear_mass * 1.2
    assert (q.mu_x, q.mu_y, q.mu_rot) == (P.mu_x * 0.8, P.mu_y * 0.8, P.mu_rot * 0.8)
    assert dataclasses.replace(q, front_mass=P.front_mass, rear_mass=P.rear_mass, mu_x=P.mu_x,
                               mu_y=P.mu_y, mu_rot=P.mu_rot) == P
    assert P.scaled() == P


@pytest.mark.parametrize("geometry", sorted(GEOMETRIES))
@pytest.mark.parametrize("mass", [0.8, 1.0, 1.2])
@pytest.mark.parametrize("friction", [0.8, 1.0, 1.2])
def test_explicit_friction_update_is_stable_for_table_a3(geometry, mass, friction):
    q = P.with_geometry(geometry).scaled(mass, friction)
    assert q.timestep * q.friction_rate() < 0.3


@pytest.mark.parametrize("kwargs, match", [
    ({"front_mass": -2700.0}, "front_mass must be > 0"),
    ({"rear_mass": 0.0}, "rear_mass must be > 0"),
    ({"rear_length": float("nan")}, "rear_length must be finite"),
    ({"body_width": "wide"}, "body_width must be a real number"),
    ({"articulation_gap": -0.1}, "articulation_gap must be >= 0"),
    ({"mu_y": -0.2}, "mu_y must be >= 0"),
    ({"v0": 0.0}, "v0 must be > 0"),
    ({"timestep": -0.001}, "timestep must be > 0"),
    ({"gamma_limit": 0.0}, r"gamma_limit must be in \(0, pi/2\)"),
    ({"gamma_limit": -0.3}, r"gamma_limit must be in \(0, pi/2\)"),
    ({"gamma_limit": math.pi / 2}, r"gamma_limit must be in \(0, pi/2\)"),
    ({"rear_mount_y": 0.2}, "rear_mount_y=0.2 must exceed front_mount_y=0.2"),
    ({"rear_mount_y": 0.1}, "converging V"),
    ({"front_mount_x": 0.0}, "front_mount_x must be > 0"),
    ({"rear_mount_x": 0.6, "rear_mount_y": 0.3, "front_mount_x": 1.0, "front_mount_y": 0.1},
     r"leverage changes sign before the stop gamma=\+0.7"),
    ({"v0": 1e-4}, "friction regularisation too sharp"),
    ({"w0": 5e-4}, "friction regularisation too sharp"),
])
def test_bad_parameters_raise(kwargs, match):
    with pytest.raises(MechanicsError, match=match):
        MechanicsParameters(**kwargs)


def test_errors_are_value_errors_with_one_line_messages():
    with pytest.raises(ValueError) as info:
        MechanicsParameters(rear_mount_y=0.1)
    assert "\n" not in str(info.value)


def test_bad_scaling_and_geometry_name_raise():
    with pytest.raises(MechanicsError, match="mass must be > 0"):
        P.scaled(mass=0.0)
    with pytest.raises(MechanicsError, match="friction must be >= 0"):
        P.scaled(friction=-1.0)
    with pytest.raises(MechanicsError, match="unknown geometry 'huge'"):
        P.with_geometry("huge")
    with pytest.raises(MechanicsError, match="side must be 'left' or 'right'"):
        cylinder_length(0.0, P, "middle")
    with pytest.raises(MechanicsError, match="params must be MechanicsParameters"):
        cylinder_leverage(0.0, {"rear_mount_x": 0.6}, "left")


# ------------------------------------------------------------------------------ model


def test_mjcf_options(mech):
    m = mech.model
    assert mech.xml == build_mjcf(P)
    assert m.opt.timestep == P.timestep
    assert np.all(m.opt.gravity == 0.0)
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_EULER
    assert m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT
    assert np.all(m.geom_contype == 0) and np.all(m.geom_conaffinity == 0)
    assert (m.nq, m.nv, m.nu, m.ntendon) == (4, 4, 2, 2)
    art = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "articulation")
    assert m.jnt_limited[art] and np.array_equal(m.jnt_range[art], [-0.7, 0.7])
    assert np.array_equal(m.jnt_solref[art], [2 * P.timestep, 1.0])
    assert not np.any(m.jnt_limited[:art])
    assert np.all(m.actuator_trntype == mujoco.mjtTrn.mjTRN_TENDON)
    assert np.all(m.actuator_gear[:, 0] == 1.0)
    assert not np.any(m.actuator_ctrllimited) and not np.any(m.actuator_forcelimited)


@pytest.mark.parametrize("geometry", sorted(GEOMETRIES))
def test_masses_and_inertias_are_homogeneous_boxes(geometry):
    q = P.with_geometry(geometry).scaled(mass=1.2)
    m = Mechanics(q).model
    w, h = q.body_width, q.body_height
    for name, mass, ln in (("rear", q.rear_mass, q.rear_length),
                           ("front", q.front_mass, q.front_length)):
        b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name)
        assert m.body_mass[b] == pytest.approx(mass, rel=1e-14)
        expected = mass / 12.0 * np.array([w**2 + h**2, ln**2 + h**2, ln**2 + w**2])
        np.testing.assert_allclose(m.body_inertia[b], expected, rtol=1e-14)
        np.testing.assert_array_equal(m.body_iquat[b], [1.0, 0.0, 0.0, 0.0])


@pytest.mark.parametrize("geometry", sorted(GEOMETRIES))
def test_body_layout_around_the_joint(geometry):
    q = P.with_geometry(geometry)
    me = Mechanics(q)
    m, d = me.model, me.data
    joint = d.xanchor[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "articulation")]
    np.testing.assert_allclose(joint, [0.5 * q.rear_length + q.articulation_gap, 0, 0])
    rear_box = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "rear_box")
    front_box = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "front_box")
    rear_face = d.geom_xpos[rear_box][0] + m.geom_size[rear_box][0]
    front_face = d.geom_xpos[front_box][0] - m.geom_size[front_box][0]
    assert joint[0] - rear_face == pytest.approx(q.articulation_gap, abs=1e-15)
    assert front_face == pytest.approx(joint[0], abs=1e-15)
    front = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "front")
    assert d.xipos[front][0] - joint[0] == pytest.approx(0.5 * q.front_length, abs=1e-15)
    for site, expected in (("rear_left", (-q.rear_mount_x, q.rear_mount_y)),
                           ("rear_right", (-q.rear_mount_x, -q.rear_mount_y)),
                           ("front_left", (q.front_mount_x, q.front_mount_y)),
                           ("front_right", (q.front_mount_x, -q.front_mount_y))):
        sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, site)
        np.testing.assert_allclose(d.site_xpos[sid][:2] - joint[:2], expected, atol=1e-15)


# ------------------------------------------------------------------ cylinder geometry


@pytest.mark.parametrize("geometry", sorted(GEOMETRIES))
def test_tendon_lengths_and_moments_match_the_hand_formulas(geometry):
    q = P.with_geometry(geometry)
    me = Mechanics(q)
    for g in GAMMAS:
        at_gamma(me, g)
        hand_l = [cylinder_length(g, q, s) for s in SIDES]
        hand_d = [cylinder_leverage(g, q, s) for s in SIDES]
        np.testing.assert_allclose(me.cylinder_lengths(), hand_l, rtol=0, atol=1e-9)
        np.testing.assert_allclose(me.moment_arms(), hand_d, rtol=0, atol=1e-9)


def test_mounts_do_not_move_with_the_body_lengths():
    for name in GEOMETRIES:
        q = P.with_geometry(name)
        for s in SIDES:
            np.testing.assert_array_equal(cylinder_length(GAMMAS, q, s),
                                          cylinder_length(GAMMAS, P, s))


@pytest.mark.parametrize("side", SIDES)
@pytest.mark.parametrize("params", [P, MechanicsParameters(**OFF_PEAK)])
def test_hand_derivative_matches_central_difference(side, params):
    h = 1e-5
    fd = (cylinder_length(GAMMAS + h, params, side)
          - cylinder_length(GAMMAS - h, params, side)) / (2 * h)
    np.testing.assert_allclose(cylinder_leverage(GAMMAS, params, side), fd, rtol=0, atol=1e-9)


def check_leverage_peaks_near_zero(params, peak_tol):
    """Leverage > 0, rising to gamma = 0 and falling to both stops (hand formula and MuJoCo);
    the closed-form peak within `peak_tol` of 0; at the stops still over half the peak."""
    right = cylinder_leverage(GAMMAS, params, "right")
    left = cylinder_leverage(GAMMAS, params, "left")
    mid = len(GAMMAS) // 2
    assert GAMMAS[mid] == 0.0
    for arm in (right, -left):
        assert np.all(arm > 0.0)
        assert np.all(np.diff(arm[:mid + 1]) > 0.0)
        assert np.all(np.diff(arm[mid:]) < 0.0)
    peak = leverage_peak_gamma(params, "right")
    assert peak == pytest.approx(0.0, abs=peak_tol)
    assert leverage_peak_gamma(params, "left") == pytest.approx(-peak, abs=1e-15)
    me = Mechanics(params)
    mujoco_arms = np.array([at_gamma(me, g).moment_arms() for g in GAMMAS])
    assert np.argmax(mujoco_arms[:, 1]) == mid and np.argmin(mujoco_arms[:, 0]) == mid
    arm_0 = right[mid]
    for g in (-params.gamma_limit, params.gamma_limit):
        arms = at_gamma(me, g).moment_arms()
        assert arms[1] > 0.5 * arm_0 and arms[0] < -0.5 * arm_0


def test_leverage_peaks_at_zero_and_falls_toward_both_stops():
    q = MechanicsParameters(**PERPENDICULAR)
    fx, fy, rx, ry = q.front_mount_x, q.front_mount_y, q.rear_mount_x, q.rear_mount_y
    assert fx * (fx + rx) == pytest.approx(fy * (ry - fy), rel=1e-15)   # right-angle condition
    check_leverage_peaks_near_zero(q, peak_tol=1e-12)


def test_default_mounts_peak_within_a_milliradian_of_zero():
    check_leverage_peaks_near_zero(P, peak_tol=1e-3)


def test_default_linkage_stays_within_the_default_cylinder_stroke(mech):
    """Extension x = L - L(0) (0 at mid-stroke) within +-stroke/2 of HydraulicParameters at
    both stops, by the hand formula and by MuJoCo's tendons (the circuit rejects |x| >
    stroke/2)."""
    half = HydraulicParameters().stroke / 2.0
    for side_index, side in enumerate(SIDES):
        neutral = cylinder_length(0.0, P, side)
        for g in (-P.gamma_limit, P.gamma_limit):
            x = cylinder_length(g, P, side) - neutral
            assert 0.0 < abs(x) < half
            x_mujoco = at_gamma(mech, g).cylinder_lengths()[side_index] - mech.neutral_lengths[
                side_index]
            assert x_mujoco == pytest.approx(x, abs=1e-9)
    mech.reset()


@pytest.mark.parametrize("params", [P, MechanicsParameters(**OFF_PEAK)])
def test_leverage_peak_gamma_matches_a_fine_grid(params):
    grid = np.linspace(-1.2, 1.2, 240001)
    for side in SIDES:
        arm = np.abs(cylinder_leverage(grid, params, side))
        assert leverage_peak_gamma(params, side) == pytest.approx(grid[np.argmax(arm)], abs=2e-5)
    assert leverage_peak_gamma(MechanicsParameters(**OFF_PEAK)) < -0.5


def test_left_and_right_are_mirror_images(mech):
    np.testing.assert_array_equal(cylinder_length(GAMMAS, P, "left"),
                                  cylinder_length(-GAMMAS, P, "right"))
    np.testing.assert_allclose(cylinder_leverage(GAMMAS, P, "left"),
                               -cylinder_leverage(-GAMMAS, P, "right"), rtol=0, atol=1e-15)
    for g in GAMMAS[::7]:
        plus = at_gamma(mech, g).cylinder_lengths()
        minus = at_gamma(mech, -g).cylinder_lengths()
        assert plus[0] == pytest.approx(minus[1], abs=1e-12)


def test_neutral_lengths(mech):
    expected = [cylinder_length(0.0, P, s) for s in SIDES]
    np.testing.assert_allclose(mech.neutral_lengths, expected, rtol=0, atol=1e-12)
    assert mech.neutral_lengths[0] == mech.neutral_lengths[1]
    with pytest.raises(ValueError):
        mech.neutral_lengths[0] = 1.0


# ----------------------------------------------------------------------------- signs


def test_push_right_pull_left_raises_gamma():
    me = Mechanics(P)
    for _ in range(200):
        me.step([-2.0e4, 2.0e4])
    assert me.gamma > 0.01 and me.gamma_rate > 0.0
    rates = me.cylinder_velocities()
    assert rates[1] > 0.0 and rates[0] < 0.0
    assert me.cylinder_lengths()[1] > me.neutral_lengths[1]
    assert me.cylinder_lengths()[0] < me.neutral_lengths[0]


def test_positive_control_extends_the_cylinder():
    """``qfrc_actuator`` after a step is the force over that step, at the pre-step moment arm."""
    me = Mechanics(P)
    arms = me.moment_arms()
    me.step([0.0, 1.0e4])
    assert me.gamma > 0.0
    assert me.data.qfrc_actuator[3] == pytest.approx(1.0e4 * arms[1], rel=1e-12)
    me.reset()
    me.step([1.0e4, 0.0])
    assert me.gamma < 0.0
    assert me.data.qfrc_actuator[3] == pytest.approx(1.0e4 * arms[0], rel=1e-12)


def test_right_cylinder_lengthens_with_gamma(mech):
    lengths = np.array([at_gamma(mech, g).cylinder_lengths() for g in GAMMAS])
    assert np.all(np.diff(lengths[:, 1]) > 0.0) and np.all(np.diff(lengths[:, 0]) < 0.0)


def test_cylinder_velocity_is_moment_arm_times_gamma_rate(mech):
    mech.set_state([0.3, -0.2, 0.4, 0.25], [0.5, -0.3, 0.2, -0.7])
    np.testing.assert_allclose(mech.cylinder_velocities(), mech.moment_arms() * -0.7,
                               rtol=1e-12, atol=0)
    mech.reset()


# -------------------------------------------------------------------------- friction


@pytest.mark.parametrize("qpos, qvel", [
    ([0.0, 0.0, 0.0, 0.0], [0.004, -0.002, 0.003, 0.0]),
    ([1.0, -2.0, 0.4, 0.3], [0.5, 0.2, -0.1, 0.05]),
    ([-0.5, 0.7, -2.0, -0.6], [-0.01, 0.003, 0.02, -0.03]),
    ([0.0, 0.0, 1.0, 0.7], [0.0, 0.0, 0.0, 0.004]),
])
def test_friction_equals_the_closed_form(mech, qpos, qvel):
    mech.set_state(qpos, qvel)
    rear_v, front_v = hand_body_velocities(P, qpos, qvel)
    gamma = qpos[3]
    expected = np.array([closed_form_friction(P, gamma, rear_v, P.rear_mass),
                         closed_form_friction(P, gamma, front_v, P.front_mass)])
    body = mech.friction_forces()
    np.testing.assert_allclose(body, expected, rtol=1e-9, atol=1e-9)
    world = mech.friction_forces("world")
    for row, heading in ((0, qpos[2]), (1, qpos[2] + gamma)):
        c, s = math.cos(heading), math.sin(heading)
        np.testing.assert_allclose(world[row, :2], [c * body[row, 0] - s * body[row, 1],
                                                    s * body[row, 0] + c * body[row, 1]],
                                   rtol=0, atol=1e-9)
        assert world[row, 2] == body[row, 2]
    mech.step([0.0, 0.0])
    xfrc = mech.data.xfrc_applied
    bodies = [mujoco.mj_name2id(mech.model, mujoco.mjtObj.mjOBJ_BODY, n) for n in ("rear", "front")]
    for row, body_id in enumerate(bodies):
        np.testing.assert_array_equal(xfrc[body_id], [world[row, 0], world[row, 1], 0.0,
                                                      0.0, 0.0, world[row, 2]])
    mech.reset()


def test_friction_force_along_the_body_axes_is_minus_mu_m_g_cos_gamma_tanh(mech):
    gamma, v = 0.45, 0.3
    mech.set_state([0.0, 0.0, 0.8, gamma], [v * math.cos(0.8), v * math.sin(0.8), 0.0, 0.0])
    rear = mech.friction_forces()[0]
    assert rear[0] == pytest.approx(
        -P.mu_x * P.rear_mass * P.g * math.cos(gamma) * math.tanh(v / P.v0), rel=1e-12)
    assert abs(rear[1]) < 1e-9 and abs(rear[2]) < 1e-9
    mech.set_state([0.0, 0.0, 0.0, gamma], [0.0, 0.0, 0.02, -0.02])
    front = mech.friction_forces()[1]
    assert abs(front[2]) < 1e-9
    rear = mech.friction_forces()[0]
    assert rear[2] == pytest.approx(-P.mu_rot * P.rear_mass * P.g * P.r_eff * math.cos(gamma)
                                    * math.tanh(0.02 / P.w0), rel=1e-12)
    mech.reset()


@pytest.mark.parametrize("direction, mu", [("x", P.mu_x), ("y", P.mu_y)])
def test_dragged_straight_vehicle_decelerates_uniformly(direction, mu):
    """Straight vehicle sliding along or across its axis: friction ~ mass, applied at each centre
    of mass, so both bodies decelerate alike, nothing turns, and the rate is mu g tanh(v/v0)."""
    me = Mechanics(P)
    v, phi = 0.004, 0.6
    c, s = math.cos(phi), math.sin(phi)
    vel = (v * c, v * s) if direction == "x" else (-v * s, v * c)
    me.set_state([0.0, 0.0, phi, 0.0], [vel[0], vel[1], 0.0, 0.0])
    me.step([0.0, 0.0])
    dv = P.timestep * mu * P.g * math.tanh(v / P.v0)
    speed = math.hypot(me.data.qvel[0], me.data.qvel[1])
    assert speed == pytest.approx(v - dv, abs=1e-13)
    assert abs(me.data.qvel[2]) < 1e-13 and abs(me.data.qvel[3]) < 1e-13
    assert me.data.qvel[0] * vel[1] - me.data.qvel[1] * vel[0] == pytest.approx(0.0, abs=1e-16)


def test_friction_brings_a_sliding_vehicle_to_rest_without_overshoot():
    me = Mechanics(P)
    me.set_state([0.0, 0.0, 0.0, 0.2], [0.3, 0.1, 0.05, -0.1])
    for _ in range(3000):
        me.step([0.0, 0.0])
    assert np.max(np.abs(me.data.qvel)) < 1e-6


# ---------------------------------------------------------------------- stops, replay


def test_mechanical_stop_holds_under_a_large_constant_torque():
    me = Mechanics(P)
    me.reset(-P.gamma_limit)
    force = 1.0e5
    gammas = []
    for _ in range(3000):
        me.step([-force, force])
        gammas.append(me.gamma)
    gammas = np.array(gammas)
    assert gammas.max() <= P.gamma_limit + STOP_OVERSHOOT_TOL
    assert abs(gammas[-1] - P.gamma_limit) < STOP_STATIC_TOL
    assert np.all(np.abs(gammas[-500:] - P.gamma_limit) < STOP_STATIC_TOL)
    me.reset(P.gamma_limit)
    for _ in range(3000):
        me.step([force, -force])
    assert abs(me.gamma + P.gamma_limit) < STOP_STATIC_TOL


def _trajectory(me, n=1500):
    out = np.empty((n, 8))
    for k in range(n):
        f = 3.0e4 * math.sin(2 * math.pi * 0.7 * k * P.timestep)
        me.step([-f, f + 1.0e3])
        out[k, :4] = me.data.qpos
        out[k, 4:] = me.data.qvel
    return out


def test_trajectories_are_bit_identical():
    a = _trajectory(Mechanics(P))
    b_mech = Mechanics(P)
    b = _trajectory(b_mech)
    assert np.array_equal(a, b)
    b_mech.reset()
    assert np.array_equal(_trajectory(b_mech), a)
    assert np.max(np.abs(a[:, 3])) > 0.1


@pytest.mark.parametrize("gamma0", [0.0, 0.3, -0.55, P.gamma_limit, -P.gamma_limit])
def test_no_creep_from_rest(gamma0):
    me = Mechanics(P)
    me.reset(gamma0)
    for _ in range(1000):
        me.step([0.0, 0.0])
    np.testing.assert_array_equal(me.data.qpos, [0.0, 0.0, 0.0, gamma0])
    np.testing.assert_array_equal(me.data.qvel, np.zeros(4))
    assert np.all(me.friction_forces() == 0.0)
    assert me.time == pytest.approx(1.0, abs=1e-12)


# ---------------------------------------------------------------------------- API


def test_state_accessors(mech):
    mech.set_state([1.0, 2.0, 0.3, -0.4], [0.1, 0.2, 0.3, 0.5])
    assert mech.gamma == -0.4 and mech.gamma_rate == 0.5
    np.testing.assert_array_equal(mech.rear_pose, [1.0, 2.0, 0.3])
    mech.reset(0.2)
    assert mech.gamma == 0.2 and mech.gamma_rate == 0.0 and mech.time == 0.0
    np.testing.assert_array_equal(mech.rear_pose, [0.0, 0.0, 0.0])
    mech.reset()


def test_bad_inputs_raise(mech):
    mech.reset()
    with pytest.raises(MechanicsError, match="gamma0 must be <= 0.7"):
        mech.reset(0.71)
    with pytest.raises(MechanicsError, match="gamma must be >= -0.7"):
        mech.set_state([0, 0, 0, -0.8], [0, 0, 0, 0])
    with pytest.raises(MechanicsError, match=r"qvel must have shape \(4,\)"):
        mech.set_state([0, 0, 0, 0], [0, 0, 0])
    with pytest.raises(MechanicsError, match="cylinder_forces must be two numbers"):
        mech.step([1.0])
    with pytest.raises(MechanicsError, match="cylinder forces must be finite"):
        mech.step([1.0, float("nan")])
    with pytest.raises(MechanicsError, match="frame must be 'body' or 'world'"):
        mech.friction_forces("rear")
    with pytest.raises(MechanicsError, match="params must be MechanicsParameters"):
        Mechanics({"front_mass": 2700.0})
    assert mech.time == 0.0

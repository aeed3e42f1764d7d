"""Rigid-body mechanics of the planar articulated tracked vehicle (thesis Appendix A.3) in MuJoCo.

Two homogeneous boxes move in the horizontal plane: the rear body on a planar joint (slide x,
slide y, hinge z: thesis A.3.3), the front body on a hinge z at the articulation point with
mechanical stops at ``+-gamma_limit``. The two steering cylinders are spatial tendons between
mounting sites in the converging V of thesis A.4.2, each driven by a force actuator whose control
is the cylinder force. The ground friction (A.1)-(A.3) is computed here from each body's
velocity in its own frame and applied at its centre of mass through ``mjData.xfrc_applied``.

Frames and signs::

    x: forward (rear body -> front body at gamma = 0), y: left, z: up.
    generalised coordinates  qpos = [x, y, phi, gamma]  (rear centre of mass, rear heading,
                                                         articulation angle)

    top view at gamma = 0, x measured from the articulation joint J:

    x:  -(gap + rear_length)     -gap       0 = J              front_length
         |------ rear body ------|   gap    |------ front body ------|

    left cylinder:   (-rear_mount_x, +rear_mount_y) -> (front_mount_x, +front_mount_y)
    right cylinder:  (-rear_mount_x, -rear_mount_y) -> (front_mount_x, -front_mount_y)

    rear_mount_y > front_mount_y (the converging V); the front mounts turn with the front body.

``gamma > 0`` is the front body rotated counter-clockwise about +z relative to the rear body
(the vehicle turning left). A cylinder force is positive when it extends the cylinder (pushes its
two mounts apart). Its articulation torque is ``F * dL/dgamma``; ``dL/dgamma > 0`` for the right
cylinder and ``< 0`` for the left one, so pushing on the right and pulling on the left raises
``gamma``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Sequence

import mujoco
import numpy as np

from ..core.checks import real_number

__all__ = [
    "MechanicsError",
    "GEOMETRIES",
    "SIDES",
    "FRICTION_STEP_LIMIT",
    "MechanicsParameters",
    "cylinder_length",
    "cylinder_leverage",
    "leverage_peak_gamma",
    "build_mjcf",
    "Mechanics",
]


class MechanicsError(ValueError):
    """Invalid mechanics parameters, state or input, or a diverged MuJoCo simulation."""


GEOMETRIES: dict[str, tuple[float, float, float]] = {
    "short-sym": (2.0, 2.0, 0.4),
    "nominal": (2.5, 2.5, 0.5),
    "long-front": (3.0, 2.5, 0.6),
}
"""Thesis Table A.2: ``name -> (front_length, rear_length, articulation_gap)`` [m]."""

SIDES: tuple[str, str] = ("left", "right")
"""Cylinder order of every two-element array of this module: ``[left, right]``."""

_SIGN = {"left": 1.0, "right": -1.0}

FRICTION_STEP_LIMIT = 1.0
"""Upper bound of ``timestep * (friction damping / inertia)`` that the parameters accept.

Near rest the tanh law is a linear damper ``mu m g / v0``; an explicit update of that damper
decays monotonically while ``dt * mu g / v0 < 1`` and is stable up to 2. The bound is checked
for both bodies and all three directions (the yaw one divided by the body's yaw inertia).
"""


def _finite(name: str, value: Any, **bounds: Any) -> float:
    return real_number(name, value, MechanicsError, **bounds)


def _yaw_inertia(mass: float, length: float, width: float) -> float:
    return mass * (length * length + width * width) / 12.0


@dataclass(frozen=True)
class MechanicsParameters:
    """Parameters of the planar articulated vehicle.

    Parameters
    ----------
    front_mass, rear_mass : float
        Body masses [kg], > 0 (thesis Table A.1: 2700 and 1600).
    front_length, rear_length : float
        Body lengths along their longitudinal axes [m], > 0 (Table A.2 "nominal": 2.5, 2.5).
    articulation_gap : float
        Distance from the rear body's front face to the articulation joint [m], >= 0 (Table A.2
        "nominal": 0.5). The front body's rear face is at the joint.
    body_width : float
        Width of both bodies [m], > 0. Not in the thesis; 1.8 m, the width of a tracked carrier
        of about 4.3 t. It sets the yaw inertia ``m (l^2 + w^2) / 12`` of the homogeneous boxes
        (A.3.2).
    body_height : float
        Height of both bodies [m], > 0. Not in the thesis; 1.0 m. It enters only the roll and
        pitch inertias, which the planar motion never excites.
    mu_x, mu_y, mu_rot : float
        Longitudinal, lateral and rotational ground friction coefficients [-], >= 0 (Table A.1:
        0.15, 0.20, 0.10).
    r_eff : float
        Lever arm of the yaw friction torque (A.3) [m], >= 0. Not in the thesis; 0.83 m is the
        mean distance from the centre of a uniformly loaded 2.5 m x 1.8 m footprint, the arm at
        which a pad spinning about its centre feels ``mu m g r_eff`` of friction torque. One
        value for both bodies and all geometries, as the thesis has one symbol (the 2.0 m and
        3.0 m footprints would give 0.73 m and 0.94 m).
    v0, w0 : float
        tanh regularisation speeds of (A.1)-(A.2) [m/s] and (A.3) [rad/s], > 0. Not in the
        thesis; 0.01 m/s and 0.01 rad/s: small against the steering motion (articulation rates
        of 0.1-0.3 rad/s move the bodies at some 0.1-0.4 m/s), so friction is within 0.5 % of
        Coulomb above 0.03 m/s or rad/s, while the explicit friction update at the 1 ms step
        keeps ``dt * mu g / v0 = 0.20`` (lateral) and ``dt * mu_rot m g r_eff / (w0 I) =
        0.10`` (yaw, nominal) well inside the stable ``< 2`` (see `FRICTION_STEP_LIMIT`).
    g : float
        Gravitational acceleration [m/s^2], > 0, used only in the friction law (MuJoCo's gravity
        is off: the motion is planar).
    gamma_limit : float
        Mechanical stops of the articulation angle, ``+-gamma_limit`` [rad], in ``(0, pi/2)``
        (``cos(gamma)`` in (A.1)-(A.3) stays positive).
    rear_mount_x, rear_mount_y : float
        Rear cylinder mounts on the rear body at ``(-rear_mount_x, +-rear_mount_y)`` relative to
        the articulation joint [m], > 0.
    front_mount_x, front_mount_y : float
        Front cylinder mounts on the front body at ``(+front_mount_x, +-front_mount_y)`` in the
        front body's frame at the joint [m], > 0, ``front_mount_y < rear_mount_y`` (the
        converging V of A.4.2). The defaults (0.9, 0.642, 0.1, 0.267) satisfy
        ``fx (fx + rx) = fy (ry - fy)`` (to 4e-4 rad of the peak): each cylinder is at right
        angles to the joint-to-front-mount radius at ``gamma = 0``, so its moment arm (0.285 m)
        peaks there and falls toward both stops (0.203 and 0.228 m; thesis Figure A.2, see
        `leverage_peak_gamma`); a cylinder's length changes by -0.181 / +0.185 m between the
        stops. The thesis gives no mount points: the moment arm is calibrated once (with the
        valve's overlap and the spool's bandwidth, docs/multibody.md) so that V0's
        identified gain is Table 3.3's 0.148 rad/s; the lateral mounts follow from the
        right-angle condition.
        stops. Both cylinders' leverage must keep its sign up to both stops.
    timestep : float
        MuJoCo time step [s], > 0.
    """

    front_mass: float = 2700.0
    rear_mass: float = 1600.0
    front_length: float = 2.5
    rear_length: float = 2.5
    articulation_gap: float = 0.5
    body_width: float = 1.8
    body_height: float = 1.0
    mu_x: float = 0.15
    mu_y: float = 0.20
    mu_rot: float = 0.10
    r_eff: float = 0.83
    v0: float = 0.01
    w0: float = 0.01
    g: float = 9.81
    gamma_limit: float = 0.7
    rear_mount_x: float = 0.9
    rear_mount_y: float = 0.642
    front_mount_x: float = 0.1
    front_mount_y: float = 0.267
    timestep: float = 0.001

    def __post_init__(self) -> None:
        positive = ("front_mass", "rear_mass", "front_length", "rear_length", "body_width",
                    "body_height", "v0", "w0", "g", "rear_mount_x", "rear_mount_y",
                    "front_mount_x", "front_mount_y", "timestep")
        non_negative = ("articulation_gap", "mu_x", "mu_y", "mu_rot", "r_eff")
        for field in dataclasses.fields(self):
            name = field.name
            if name in positive:
                value = _finite(name, getattr(self, name), lo=0.0, lo_open=True)
            elif name in non_negative:
                value = _finite(name, getattr(self, name), lo=0.0)
            else:
                value = _finite(name, getattr(self, name))
            object.__setattr__(self, name, value)
        if not 0.0 < self.gamma_limit < 0.5 * math.pi:
            raise MechanicsError(f"gamma_limit must be in (0, pi/2), got {self.gamma_limit}")
        if not self.rear_mount_y > self.front_mount_y:
            raise MechanicsError(
                f"rear_mount_y={self.rear_mount_y} must exceed front_mount_y="
                f"{self.front_mount_y} (converging V: rear mounts spaced wider than front)")
        for gamma in (-self.gamma_limit, self.gamma_limit):
            cross = _right_cross(gamma, self)
            if not cross > 0.0:
                raise MechanicsError(
                    f"cylinder leverage changes sign before the stop gamma={gamma:+g} rad "
                    f"(right r x p = {cross:.3g} m^2 <= 0): move the mounts")
        worst = self.timestep * self.friction_rate()
        if worst >= FRICTION_STEP_LIMIT:
            raise MechanicsError(
                f"friction regularisation too sharp for timestep={self.timestep}: "
                f"dt * damping/inertia = {worst:.3g} >= {FRICTION_STEP_LIMIT}; raise v0 or w0")

    def friction_rate(self) -> float:
        """Largest linearised friction damping over inertia near rest [1/s].

        ``max(mu_x, mu_y) g / v0`` for translation and ``mu_rot m g r_eff / (w0 I_z)`` for yaw
        of either body; it bounds the eigenvalues of the coupled system's damping over its
        mass matrix, so ``timestep * friction_rate() < 2`` makes the explicit update stable.
        """
        trans = max(self.mu_x, self.mu_y) * self.g / self.v0
        yaw = max(
            self.mu_rot * m * self.g * self.r_eff / (self.w0 * _yaw_inertia(m, ln, self.body_width))
            for m, ln in ((self.rear_mass, self.rear_length), (self.front_mass, self.front_length))
        )
        return max(trans, yaw)

    def scaled(self, mass: float = 1.0, friction: float = 1.0) -> "MechanicsParameters":
        """Return a copy with both masses times `mass` and ``mu_x, mu_y, mu_rot`` times `friction`.

        The multiplicative axes of thesis Table A.3 and the +-M / +-F mismatch of Section 3.7.
        """
        mass = _finite("mass", mass, lo=0.0, lo_open=True)
        friction = _finite("friction", friction, lo=0.0)
        return dataclasses.replace(
            self, front_mass=self.front_mass * mass, rear_mass=self.rear_mass * mass,
            mu_x=self.mu_x * friction, mu_y=self.mu_y * friction, mu_rot=self.mu_rot * friction)

    def with_geometry(self, name: str) -> "MechanicsParameters":
        """Return a copy with the body lengths and articulation gap of `GEOMETRIES` ``[name]``."""
        if name not in GEOMETRIES:
            raise MechanicsError(f"unknown geometry {name!r}; valid names are {sorted(GEOMETRIES)}")
        front, rear, gap = GEOMETRIES[name]
        return dataclasses.replace(self, front_length=front, rear_length=rear,
                                   articulation_gap=gap)


def _side_sign(side: str) -> float:
    try:
        return _SIGN[side]
    except (KeyError, TypeError):
        raise MechanicsError(f"side must be 'left' or 'right', got {side!r}") from None


def _right_cross(gamma: float, p: MechanicsParameters) -> float:
    """``r x p(gamma)`` of the right cylinder (its ``L dL/dgamma``), no division."""
    c, s = math.cos(gamma), math.sin(gamma)
    rx, ry, fx, fy = p.rear_mount_x, p.rear_mount_y, p.front_mount_x, p.front_mount_y
    return -(rx * fx - ry * fy) * s + (rx * fy + ry * fx) * c


def _mount_vectors(gamma, params: MechanicsParameters, side: str):
    if not isinstance(params, MechanicsParameters):
        raise MechanicsError(f"params must be MechanicsParameters, got {type(params).__name__}")
    sign = _side_sign(side)
    g = np.asarray(gamma, dtype=float)
    c, s = np.cos(g), np.sin(g)
    fx, fy = params.front_mount_x, sign * params.front_mount_y
    rx, ry = -params.rear_mount_x, sign * params.rear_mount_y
    px = fx * c - fy * s
    py = fx * s + fy * c
    return rx, ry, px, py


def cylinder_length(gamma, params: MechanicsParameters, side: str):
    """Pin-to-pin length of one cylinder at articulation angle `gamma` [m].

    With the joint at the origin of the rear body's frame, the rear mount is
    ``r = (-rear_mount_x, +-rear_mount_y)`` and the front mount is ``p = R(gamma) f`` with
    ``f = (front_mount_x, +-front_mount_y)`` (``+`` left, ``-`` right) and ``R`` the
    counter-clockwise rotation; the length is ``|p - r|``.

    Parameters
    ----------
    gamma : float or array_like
        Articulation angle(s) [rad].
    params : MechanicsParameters
    side : {"left", "right"}

    Returns
    -------
    float or ndarray
        Length(s), same shape as `gamma`.
    """
    rx, ry, px, py = _mount_vectors(gamma, params, side)
    return np.hypot(px - rx, py - ry)


def cylinder_leverage(gamma, params: MechanicsParameters, side: str):
    """``dL/dgamma`` of one cylinder at articulation angle `gamma` [m/rad], derived by hand.

    ``dp/dgamma = z x p``, and ``(p - r) . (z x p) = -r . (z x p) = r x p``, so

    .. math::

        \\frac{dL}{d\\gamma} = \\frac{r \\times p}{L}
        = \\frac{-(r_x f_x - r_y f_y)\\sin\\gamma \\mp (r_x f_y + r_y f_x)\\cos\\gamma}{L}

    with the mount magnitudes ``r_x, r_y, f_x, f_y`` of `cylinder_length`, ``-`` for the left
    and ``+`` for the right cylinder. A cylinder force ``F`` (extension-positive) puts the torque
    ``F dL/dgamma`` on the articulation; ``|dL/dgamma|`` is the cylinder's moment arm about the
    joint. The left cylinder is the mirror image: ``L_left(g) = L_right(-g)`` and
    ``dL_left/dgamma (g) = -dL_right/dgamma (-g)``.

    Parameters
    ----------
    gamma : float or array_like
        Articulation angle(s) [rad].
    params : MechanicsParameters
    side : {"left", "right"}

    Returns
    -------
    float or ndarray
        ``dL/dgamma``, same shape as `gamma`.
    """
    rx, ry, px, py = _mount_vectors(gamma, params, side)
    return (rx * py - ry * px) / np.hypot(px - rx, py - ry)


def leverage_peak_gamma(params: MechanicsParameters, side: str = "right") -> float:
    """Articulation angle at which one cylinder's moment arm ``|dL/dgamma|`` is largest [rad].

    The moment arm is ``|r| |p| sin(theta) / L`` with ``theta`` the angle from ``r`` to ``p``
    and ``L^2 = |r|^2 + |p|^2 - 2 |r| |p| cos(theta)``; it rises to its maximum at
    ``cos(theta*) = min(|r|, |p|) / max(|r|, |p|)`` (the cylinder perpendicular to the shorter
    radius) and falls on both sides. Zero means the thesis Figure A.2 shape: the leverage peaks
    at ``gamma = 0``. The left cylinder's peak is the negative of the right one's.
    """
    sign = _side_sign(side)
    a = math.hypot(params.rear_mount_x, params.rear_mount_y)
    b = math.hypot(params.front_mount_x, params.front_mount_y)
    theta_star = math.acos(min(a, b) / max(a, b))
    theta_0 = (math.atan2(-params.front_mount_y, params.front_mount_x)
               - math.atan2(-params.rear_mount_y, -params.rear_mount_x))
    peak_right = theta_star - theta_0
    return peak_right if sign < 0.0 else -peak_right


def _f(x: float) -> str:
    return repr(float(x))


def _vec(*xs: float) -> str:
    return " ".join(_f(x) for x in xs)


def build_mjcf(params: MechanicsParameters) -> str:
    """MJCF of the vehicle for `params`.

    * World with gravity off, contacts disabled (both geoms also have contype = conaffinity = 0)
      and the ``Euler`` integrator (MuJoCo's semi-implicit Euler). The model has no joint
      damping, no passive springs and no velocity-dependent actuators, the forces an implicit
      integrator treats implicitly, and the one velocity-stiff force, the ground friction, comes
      from outside through ``xfrc_applied``, which no MuJoCo integrator differentiates; its
      stability is set by `MechanicsParameters.v0` / ``w0``. Euler also supports the
      ``mj_step1`` / ``mj_step2`` split that `Mechanics.step` uses.
    * Rear body (frame at its centre of mass, heading +x) on slide x, slide y, hinge z, in this
      order so the slides stay along the world axes (A.3.3).
    * Front body, child of the rear body, frame at the articulation joint, on a hinge z limited
      to ``+-gamma_limit``. The stop is a MuJoCo soft limit with ``solreflimit = (2 timestep,
      1)``: the shortest time constant MuJoCo's refsafe accepts (it would raise anything
      shorter to ``2 timestep``), critically damped; ``solimplimit = (0.95, 0.99, 0.001)``
      hardens the impedance to 0.99 within 1 mrad of penetration. An impact at articulation
      rate ``w`` overshoots the stop by about ``0.45 w (2 timestep)`` (under 0.5 mrad at
      hydraulic rates below 0.5 rad/s); 1e5 N of cylinder force held at the stop presses it
      in by about 1e-5 rad.
    * Inertias given explicitly (``<inertial>``, ``inertiafromgeom="false"``) for uniform boxes,
      ``m (w^2 + h^2) / 12, m (l^2 + h^2) / 12, m (l^2 + w^2) / 12`` about the body's own axes,
      centred in the box, so the inertial frame is the body-aligned frame (``ximat = xmat``).
      The box geoms only draw the bodies.
    * Cylinders: spatial tendons ``left_cylinder`` (rear site y > 0 to front site y > 0) and
      ``right_cylinder`` (y < 0), each with a ``motor`` of gear 1 and unlimited control: the
      control is the cylinder force [N], positive extending.
    """
    if not isinstance(params, MechanicsParameters):
        raise MechanicsError(f"params must be MechanicsParameters, got {type(params).__name__}")
    p = params
    lr, lf, w, h = p.rear_length, p.front_length, p.body_width, p.body_height
    joint_x = 0.5 * lr + p.articulation_gap
    rear_site_x = joint_x - p.rear_mount_x

    def inertia(m: float, ln: float) -> str:
        return _vec(m * (w * w + h * h) / 12.0, m * (ln * ln + h * h) / 12.0,
                    _yaw_inertia(m, ln, w))

    dt = p.timestep
    return f"""<mujoco model="steertune_articulated_vehicle">
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
  <option timestep="{_f(dt)}" gravity="0 0 0" integrator="Euler">
    <flag contact="disable"/>
  </option>
  <worldbody>
    <body name="rear" pos="0 0 0">
      <joint name="rear_x" type="slide" axis="1 0 0"/>
      <joint name="rear_y" type="slide" axis="0 1 0"/>
      <joint name="rear_yaw" type="hinge" axis="0 0 1"/>
      <inertial pos="0 0 0" mass="{_f(p.rear_mass)}" diaginertia="{inertia(p.rear_mass, lr)}"/>
      <geom name="rear_box" type="box" size="{_vec(lr / 2, w / 2, h / 2)}"
            contype="0" conaffinity="0"/>
      <site name="rear_left" pos="{_vec(rear_site_x, p.rear_mount_y, 0.0)}"/>
      <site name="rear_right" pos="{_vec(rear_site_x, -p.rear_mount_y, 0.0)}"/>
      <body name="front" pos="{_vec(joint_x, 0.0, 0.0)}">
        <joint name="articulation" type="hinge" axis="0 0 1" limited="true"
               range="{_vec(-p.gamma_limit, p.gamma_limit)}"
               solreflimit="{_vec(2.0 * dt, 1.0)}" solimplimit="0.95 0.99 0.001"/>
        <inertial pos="{_vec(lf / 2, 0.0, 0.0)}" mass="{_f(p.front_mass)}"
                  diaginertia="{inertia(p.front_mass, lf)}"/>
        <geom name="front_box" type="box" pos="{_vec(lf / 2, 0.0, 0.0)}"
              size="{_vec(lf / 2, w / 2, h / 2)}" contype="0" conaffinity="0"/>
        <site name="front_left" pos="{_vec(p.front_mount_x, p.front_mount_y, 0.0)}"/>
        <site name="front_right" pos="{_vec(p.front_mount_x, -p.front_mount_y, 0.0)}"/>
      </body>
    </body>
  </worldbody>
  <tendon>
    <spatial name="left_cylinder">
      <site site="rear_left"/>
      <site site="front_left"/>
    </spatial>
    <spatial name="right_cylinder">
      <site site="rear_right"/>
      <site site="front_right"/>
    </spatial>
  </tendon>
  <actuator>
    <motor name="left_cylinder" tendon="left_cylinder" gear="1" ctrllimited="false"/>
    <motor name="right_cylinder" tendon="right_cylinder" gear="1" ctrllimited="false"/>
  </actuator>
</mujoco>
"""


_GAMMA = 3
"""Index of the articulation angle in ``qpos`` and ``qvel``."""


class Mechanics:
    """The vehicle's rigid-body dynamics, stepped with cylinder forces.

    ``qpos`` and ``qvel`` are ordered ``[x, y, phi, gamma]``. After construction, `reset`,
    `set_state` and every `step`, MuJoCo's position- and velocity-dependent quantities (body
    poses and velocities, tendon lengths, velocities and Jacobians) belong to the current state.

    Parameters
    ----------
    params : MechanicsParameters

    Attributes
    ----------
    params : MechanicsParameters
    xml : str
        The MJCF the model was built from (`build_mjcf`).
    model : mujoco.MjModel
    data : mujoco.MjData
    neutral_lengths : ndarray, shape (2,)
        ``[left, right]`` cylinder lengths at ``gamma = 0`` [m] (read-only).
    """

    def __init__(self, params: MechanicsParameters) -> None:
        if not isinstance(params, MechanicsParameters):
            raise MechanicsError(
                f"params must be MechanicsParameters, got {type(params).__name__}")
        self.params = params
        self.xml = build_mjcf(params)
        m = self.model = mujoco.MjModel.from_xml_string(self.xml)
        d = self.data = mujoco.MjData(m)
        body = mujoco.mjtObj.mjOBJ_BODY
        self._rear = mujoco.mj_name2id(m, body, "rear")
        self._front = mujoco.mj_name2id(m, body, "front")
        self._tendons = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_TENDON, f"{s}_cylinder")
                         for s in SIDES]
        self._act_left, self._act_right = (
            mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, f"{s}_cylinder") for s in SIDES)
        art = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "articulation")
        self._gamma_qpos = int(m.jnt_qposadr[art])
        self._gamma_dof = int(m.jnt_dofadr[art])
        if self._gamma_qpos != _GAMMA or self._gamma_dof != _GAMMA:
            raise MechanicsError("articulation joint is not coordinate 3 of the model")
        self._ten_j_index = []
        for t in self._tendons:
            adr, nnz = int(m.ten_J_rowadr[t]), int(m.ten_J_rownnz[t])
            cols = list(m.ten_J_colind[adr:adr + nnz])
            if self._gamma_dof not in cols:
                raise MechanicsError("a cylinder tendon does not depend on the articulation")
            self._ten_j_index.append(adr + cols.index(self._gamma_dof))
        self._body_kind = body
        self._res_rear = np.zeros(6)
        self._res_front = np.zeros(6)
        self._qpos = d.qpos
        self._qvel = d.qvel
        self._xfrc = d.xfrc_applied
        self._ctrl = d.ctrl
        p = params
        self._coef = (p.mu_x * p.rear_mass * p.g, p.mu_y * p.rear_mass * p.g,
                      p.mu_rot * p.rear_mass * p.g * p.r_eff,
                      p.mu_x * p.front_mass * p.g, p.mu_y * p.front_mass * p.g,
                      p.mu_rot * p.front_mass * p.g * p.r_eff)
        self._inv_v0 = 1.0 / p.v0
        self._inv_w0 = 1.0 / p.w0
        self.reset(0.0)
        lengths = self.cylinder_lengths()
        lengths.setflags(write=False)
        self.neutral_lengths = lengths

    # ----------------------------------------------------------------- state

    def reset(self, gamma0: float = 0.0) -> None:
        """Both bodies at rest, rear centre of mass at the origin heading +x, ``gamma = gamma0``.

        `gamma0` [rad] must lie within the stops ``[-gamma_limit, gamma_limit]``. Controls and
        applied forces are zeroed and the time is 0.
        """
        gamma0 = self._check_gamma("gamma0", gamma0)
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        d.qpos[self._gamma_qpos] = gamma0
        mujoco.mj_forward(m, d)

    def set_state(self, qpos: Sequence[float], qvel: Sequence[float]) -> None:
        """Set ``qpos = [x, y, phi, gamma]`` and ``qvel = [xdot, ydot, phidot, gammadot]``.

        ``x, y`` [m] locate the rear centre of mass, ``phi`` [rad] is the rear heading, `gamma`
        must lie within the stops. Time, controls and applied forces are left as they are.
        """
        q = self._vector("qpos", qpos, 4)
        v = self._vector("qvel", qvel, 4)
        self._check_gamma("gamma", q[_GAMMA])
        self.data.qpos[:] = q
        self.data.qvel[:] = v
        mujoco.mj_forward(self.model, self.data)

    @property
    def gamma(self) -> float:
        """Articulation angle [rad], > 0 with the front body counter-clockwise of the rear."""
        return float(self._qpos[_GAMMA])

    @property
    def gamma_rate(self) -> float:
        """Articulation rate ``d gamma / dt`` [rad/s]."""
        return float(self._qvel[_GAMMA])

    @property
    def time(self) -> float:
        """Simulated time [s]."""
        return float(self.data.time)

    @property
    def rear_pose(self) -> np.ndarray:
        """``[x, y, phi]``: rear centre of mass [m] and rear heading [rad]."""
        return np.array(self._qpos[:3])

    # ------------------------------------------------------------- cylinders

    def cylinder_lengths(self) -> np.ndarray:
        """``[left, right]`` cylinder lengths (MuJoCo tendon lengths) [m]."""
        return np.array(self.data.ten_length[self._tendons])

    def cylinder_velocities(self) -> np.ndarray:
        """``[left, right]`` cylinder extension rates [m/s], > 0 lengthening."""
        return np.array(self.data.ten_velocity[self._tendons])

    def moment_arms(self) -> np.ndarray:
        """``[left, right]`` ``dL/dgamma`` at the current state [m/rad], from MuJoCo's ``ten_J``.

        The articulation column of the tendon Jacobian. A force vector ``F`` (extension-positive)
        puts ``F @ moment_arms()`` [N m] of torque on the articulation; the right entry is > 0
        and the left one < 0 (see `cylinder_leverage`).
        """
        ten_j = self.data.ten_J
        return np.array([ten_j[i] for i in self._ten_j_index])

    # -------------------------------------------------------------- friction

    def _friction(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """Friction (A.1)-(A.3) of the current state: (body-frame, world-frame) 6-tuples.

        Each tuple is ``(Fx, Fy, Tz)`` of the rear body followed by those of the front body.
        The velocities are MuJoCo's, at each centre of mass in the body's inertial frame (the
        body-aligned frame here); the forces are turned into world axes with the headings
        ``phi`` and ``phi + gamma``.
        """
        m, d = self.model, self.data
        res_r, res_f = self._res_rear, self._res_front
        object_velocity = mujoco.mj_objectVelocity
        object_velocity(m, d, self._body_kind, self._rear, res_r, 1)
        object_velocity(m, d, self._body_kind, self._front, res_f, 1)
        _, _, wr, vxr, vyr, _ = res_r.tolist()
        _, _, wf, vxf, vyf, _ = res_f.tolist()
        _, _, phi, gamma = self._qpos.tolist()
        cos, sin, tanh = math.cos, math.sin, math.tanh
        cg = cos(gamma)
        ax_r, ay_r, az_r, ax_f, ay_f, az_f = self._coef
        iv, iw = self._inv_v0, self._inv_w0
        fxr = -ax_r * cg * tanh(vxr * iv)
        fyr = -ay_r * cg * tanh(vyr * iv)
        tzr = -az_r * cg * tanh(wr * iw)
        fxf = -ax_f * cg * tanh(vxf * iv)
        fyf = -ay_f * cg * tanh(vyf * iv)
        tzf = -az_f * cg * tanh(wf * iw)
        c_r, s_r = cos(phi), sin(phi)
        c_f, s_f = cos(phi + gamma), sin(phi + gamma)
        body = (fxr, fyr, tzr, fxf, fyf, tzf)
        world = (c_r * fxr - s_r * fyr, s_r * fxr + c_r * fyr, tzr,
                 c_f * fxf - s_f * fyf, s_f * fxf + c_f * fyf, tzf)
        return body, world

    def friction_forces(self, frame: str = "body") -> np.ndarray:
        """Ground friction of the current state, the one the next `step` applies.

        Parameters
        ----------
        frame : {"body", "world"}
            ``"body"``: ``F_x, F_y`` along each body's own longitudinal and lateral axes, the
            quantities of (A.1)-(A.2); ``"world"``: along the world axes, as written into
            ``xfrc_applied``.

        Returns
        -------
        ndarray, shape (2, 3)
            Rows ``[rear, front]``, columns ``[F_x [N], F_y [N], T_z [N m]]``, applied at each
            body's centre of mass.
        """
        if frame not in ("body", "world"):
            raise MechanicsError(f"frame must be 'body' or 'world', got {frame!r}")
        body, world = self._friction()
        return np.array(body if frame == "body" else world, dtype=float).reshape(2, 3)

    # ------------------------------------------------------------------ step

    def step(self, cylinder_forces: Sequence[float]) -> None:
        """Advance one `MechanicsParameters.timestep` under the given cylinder forces.

        Parameters
        ----------
        cylinder_forces : sequence of 2 floats
            ``[left, right]`` cylinder forces [N], > 0 extending, held over the step.

        The friction is evaluated from the current velocities (explicit in time), written into
        ``xfrc_applied`` at both centres of mass, and the step is ``mj_step2`` followed by
        ``mj_step1``, so the kinematics read afterwards belong to the new state.
        """
        try:
            f_left, f_right = cylinder_forces
            f_left = float(f_left)
            f_right = float(f_right)
        except (TypeError, ValueError):
            raise MechanicsError(
                f"cylinder_forces must be two numbers [left, right], got {cylinder_forces!r}"
            ) from None
        if not (math.isfinite(f_left) and math.isfinite(f_right)):
            raise MechanicsError(f"cylinder forces must be finite, got {[f_left, f_right]}")
        m, d = self.model, self.data
        _, world = self._friction()
        xfrc, rear, front = self._xfrc, self._rear, self._front
        xfrc[rear, 0] = world[0]
        xfrc[rear, 1] = world[1]
        xfrc[rear, 5] = world[2]
        xfrc[front, 0] = world[3]
        xfrc[front, 1] = world[4]
        xfrc[front, 5] = world[5]
        ctrl = self._ctrl
        ctrl[self._act_left] = f_left
        ctrl[self._act_right] = f_right
        t_before = d.time
        mujoco.mj_step2(m, d)
        mujoco.mj_step1(m, d)
        if not d.time > t_before:
            raise MechanicsError(
                f"MuJoCo reset the simulation at t={t_before:.6g} s (non-finite state)")

    # --------------------------------------------------------------- helpers

    def _check_gamma(self, name: str, value: Any) -> float:
        lim = self.params.gamma_limit
        return _finite(name, value, lo=-lim, hi=lim)

    @staticmethod
    def _vector(name: str, value: Any, n: int) -> np.ndarray:
        try:
            v = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise MechanicsError(f"{name} must be {n} numbers, got {value!r}") from None
        if v.shape != (n,):
            raise MechanicsError(f"{name} must have shape ({n},), got {v.shape}")
        if not np.all(np.isfinite(v)):
            raise MechanicsError(f"{name} must be finite, got {v.tolist()}")
        return v

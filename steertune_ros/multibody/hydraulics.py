"""The steering hydraulics of thesis Appendix A.4: pump, relief, OCT valve, lines, two cylinders.

The mechanics give the two cylinders' extensions and extension velocities every call; the circuit
integrates its pressures over the call and returns the two cylinders' extension-positive
forces. Circuit (tank ``T`` at gauge pressure 0)::

                      +--------------- relief valve (p_P > p_relief) -----------> T
                      |
     pump Q_p ---> [  P  ]  pump node, volume V_P (pump outlet, supply line, P gallery)
                      |
                      +--- centre path P->T: open at s = 0, closed for |s| >= s_c --> T
                      |
        OCT valve     +--- P->A  (s > s_0)             +--- P->B  (s < -s_0)
        spool s       |                                |
               T <--- A->T (s < -s_0)          T <--- B->T (s > s_0)
                      |                                |
                   line A  (R_lam, R_turb)          line B  (R_lam, R_turb)
                      |                                |
                   [  A  ]  V_line + chambers       [  B  ]  V_line + chambers
                    |    |                            |    |
          right cap      left rod            left cap      right rod

      left cylinder  (index 0):  | cap: B |=piston=| rod: A |=====>  x_L extension
      right cylinder (index 1):  | cap: A |=piston=| rod: B |=====>  x_R extension
                                          '-- piston-seal leakage cap -> rod

Flow into A extends the right cylinder and retracts the left one (cross connection). The valve
is open-centre tandem: for ``|s| <= s_0`` (the overlap) both work ports are blocked and the
whole pump flow recirculates from P to T through the centre path. This recirculation zone is the
only deadband of the model (thesis A.1, third point; Section 3.2.2). Beyond the overlap the
metering edges open while the centre path is still partly open, so the pump flow divides between
the tank and the cylinders by their pressures (the transition region of thesis Figure 3.2); from
``|s| = s_c`` on the centre is closed and the whole pump flow goes to the cylinders (the pump
saturates the valve, thesis A.4.1).

With the extension :math:`x` (0 at mid-stroke) the chambers hold

.. math::

    V_{cap} = V_{dead} + A_{cap} (L/2 + x), \\qquad V_{rod} = V_{dead} + A_{rod} (L/2 - x),
    \\qquad A_{cap} = \\pi D^2 / 4, \\quad A_{rod} = \\pi (D^2 - d^2) / 4,

so :math:`V_A = V_{line} + V_{cap,R} + V_{rod,L}` and :math:`V_B = V_{line} + V_{cap,L} +
V_{rod,R}`, and a cylinder pushes with :math:`F = p_{cap} A_{cap} - p_{rod} A_{rod}`. Each
pressure node follows

.. math::

    \\dot p = \\frac{\\beta}{V} \\Big(\\sum Q_{in} - \\sum Q_{out} - \\dot V\\Big),

integrated with fixed explicit sub-steps (see `HydraulicCircuit`) in a kernel that numba
compiles on the first `HydraulicCircuit` (plain Python where numba is not installed); the spool
is integrated exactly under the held command. The line losses sit in series with the metering
orifices and are solved in closed form, so A and B are the only nodes behind the valve.
"""

from __future__ import annotations

import dataclasses
import functools
import importlib.util
import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from scipy.linalg import expm

from ..core.checks import real_number

__all__ = [
    "COMPILED",
    "HydraulicsError",
    "HydraulicParameters",
    "HydraulicCircuit",
    "Flows",
    "Volumes",
    "FLOW_NAMES",
    "edge_flow",
    "cylinder_forces",
]

COMPILED = importlib.util.find_spec("numba") is not None
"""True where numba is installed: the sub-stepping kernel runs compiled (else as plain Python).
numba is imported by the first `HydraulicCircuit`, not by importing this module."""

LITRE_PER_MINUTE = 1e-3 / 60.0
"""One litre per minute in m^3/s."""

FLOW_NAMES = ("pump", "relief", "centre", "p_to_a", "b_to_tank", "p_to_b", "a_to_tank",
              "leak_left", "leak_right")
"""The circuit's flows, each positive in the direction its name gives (leakage: cap -> rod)."""

_EXTRA_NAMES = ("compression_p", "compression_a", "compression_b", "displacement_a",
                "displacement_b", "cavitation_p", "cavitation_a", "cavitation_b")

# state vector layout: spool, spool velocity, pressures P, A, B, then the volumes of the last
# call (FLOW_NAMES + _EXTRA_NAMES), then the same volumes summed since `reset`
_S, _SV, _PP, _PA, _PB = 0, 1, 2, 3, 4
_N_VOL = len(FLOW_NAMES) + len(_EXTRA_NAMES)
_LAST = 5
_CUM = _LAST + _N_VOL
_N_STATE = _CUM + _N_VOL
(_V_PUMP, _V_RELIEF, _V_CENTRE, _V_PA, _V_BT, _V_PB, _V_AT, _V_LEAK_L, _V_LEAK_R,
 _V_COMP_P, _V_COMP_A, _V_COMP_B, _V_DISP_A, _V_DISP_B,
 _V_CAV_P, _V_CAV_A, _V_CAV_B) = range(_N_VOL)

# parameter vector layout of the kernel
(_H, _K_MET, _K_CEN, _P_TR, _SQ_TR, _R_LAM, _R_TURB, _OVERLAP, _CLOSE, _Q_PUMP, _G_RELIEF,
 _P_RELIEF, _BETA, _V_P, _V_FIXED, _A_CAP, _A_ROD, _HALF, _C_LEAK, _P_MIN,
 _PHI00, _PHI01, _PHI10, _PHI11, _GAM0, _GAM1) = range(26)
_N_PAR = 26


class HydraulicsError(ValueError):
    """Invalid hydraulic parameters or circuit input."""


def _real(name: str, value: Any, **bounds: Any) -> float:
    return real_number(name, value, HydraulicsError, **bounds)


@dataclass(frozen=True)
class HydraulicParameters:
    """Parameters of the steering circuit, SI units (m, m^2, m^3, s, Pa).

    The thesis gives the pump flow, the valve's nominal flow and the bore (Table A.1), the
    topology and the second-order spool (A.4.1). Every other value below is a placeholder for
    the machine, chosen as typical of a 4-5 t articulated vehicle's steering and documented with
    its meaning, a typical range and its origin; `overlap` and `spool_bandwidth` (with the
    linkage's moment arm) are calibrated once against V0's row of thesis Table 3.3.

    Parameters
    ----------
    pump_flow : float
        Constant pump flow :math:`Q_p` [m^3/s], > 0. Thesis Table A.1: 15 l/min.
    valve_nominal_flow : float
        Rated flow :math:`Q_{nom}` of one fully open metering edge at `rated_pressure_drop`
        [m^3/s], > 0. Thesis Table A.1: 15 l/min.
    bore : float
        Piston diameter :math:`D` [m], > 0. Thesis Table A.1: 63 mm.
    rod : float
        Rod diameter :math:`d` [m], in (0, bore). 36 mm: the ISO 3320 rod series for a 63 mm
        bore (28, 36 or 45 mm); the thesis does not give it. Area ratio
        :math:`A_{rod}/A_{cap} = 1 - d^2/D^2 = 0.67`.
    stroke : float
        Piston stroke [m], > 0; extension ``x = 0`` is mid-stroke, so ``|x| <= stroke/2``.
        0.50 m: the linkage's length change between the stops (-0.18 / +0.19 m on the 0.285 m
        moment arm of `mechanics.MechanicsParameters`) with 3 cm to spare at each end; steering
        cylinders of this machine class have 0.2-0.5 m. Not in the thesis.
    dead_volume : float
        Oil volume of one chamber at its end of stroke (port bore, cushion, fitting) [m^3],
        > 0. 50 cm^3; typically 20-200 cm^3 for a 63 mm cylinder with hose fittings.
    line_volume : float
        Oil volume of one work line, valve port to the two chambers it feeds [m^3], > 0.
        0.4 l: about 3 m of 1/2" hose (12.7 mm inside, 0.38 l) plus the valve's port gallery;
        typically 0.1-1 l.
    pump_volume : float
        Oil volume of the pump node: pump outlet, supply hose, the valve's P gallery [m^3],
        > 0. 0.5 l, the same hose estimate as `line_volume`; typically 0.2-1 l.
    bulk_modulus : float
        Effective bulk modulus :math:`\\beta` of oil and hoses [Pa], > 0. 1.0e9 Pa: mineral oil
        alone has 1.4-1.8e9 Pa; rubber hoses and a little entrained air bring the effective value
        of mobile circuits to 0.5-1.2e9 Pa. Constant (isothermal, thesis A.4.1; no
        pressure dependence).
    relief_pressure : float
        Cracking pressure of the main relief valve, P to T [Pa], above the neutral pump
        pressure. 17.5 MPa: a mid-range steering relief (mobile steering circuits use 14-21 MPa).
    relief_override : float
        Pressure rise above `relief_pressure` at which the relief passes the whole pump flow
        [Pa], > 0: the relief is linear, :math:`Q_r = Q_p (p_P - p_{relief}) / \\Delta p_{ov}`
        above cracking. 1.0 MPa, a direct-acting relief's override (data sheets give 0.5-2 MPa).
    rated_pressure_drop : float
        Pressure drop :math:`\\Delta p_{nom}` per metering edge at which the valve passes
        `valve_nominal_flow` [Pa], > 0. 0.5 MPa: the proportional-valve rating convention of
        10 bar across the valve, 5 bar per control edge; mobile valves are rated at 3-10 bar.
    centre_pressure_drop : float
        Drop over the fully open centre path at `valve_nominal_flow` [Pa], > 0: the open-centre
        valve's neutral pressure drop. 0.5 MPa, the same as a metering edge; data sheets of
        open-centre mobile valves give 2-10 bar at rated flow.
    overlap : float
        Spool position :math:`s_0` where the metering edges start to open, in [0, 1): the
        recirculation zone (the deadband) is ``|s| <= overlap``. 0.379: calibrated once so that
        V0's deadband identified by A-pos is Table 3.3's 0.387 (docs/multibody.md);
        open-centre mobile valves have 20-45 % of their stroke in the recirculation zone.
    centre_close : float
        Spool position :math:`s_c` where the centre path has closed, in (overlap, 1]. 1.0: the
        centre closes linearly over the whole stroke, so the flow to the cylinders grows over
        the whole range past the overlap and the full pump flow reaches them at full command,
        as the linear flow line of the thesis's deadband model (3.3) assumes; open-centre
        spools close the centre at 60-100 % of the stroke.
    spool_bandwidth : float
        Natural frequency :math:`\\omega_s` of the second-order spool [rad/s], > 0 (at
        `spool_damping` 0.7 it is also the -3 dB bandwidth). 33 rad/s: calibrated once so that
        V0's identified lag is Table 3.3's 0.073 s (docs/multibody.md); pilot-operated
        mobile valves lie at 10-60 rad/s.
    spool_damping : float
        Damping ratio :math:`\\zeta_s` of the spool, > 0. 0.7: a well damped spool (thesis A.4.1
        names the parameter, not its value).
    leakage : float
        Laminar piston-seal leakage coefficient :math:`C_{leak}` [m^3/(s Pa)], >= 0:
        :math:`Q_{leak} = C_{leak} (p_{cap} - p_{rod})`. 1e-14: 6 cm^3/min at 10 MPa, a piston
        seal in service (new seals leak below 1 cm^3/min, worn ones 10-100 cm^3/min).
    line_laminar_resistance : float
        Laminar loss coefficient :math:`R_{lam}` of one work line [Pa s/m^3], >= 0:
        :math:`\\Delta p = R_{lam} Q + R_{turb} Q |Q|`. 1.9e8: Hagen-Poiseuille
        :math:`128 \\mu L / (\\pi d^4)` for 3 m of 12.7 mm hose with ISO VG 46 oil at 40 C
        (:math:`\\mu = 0.040` Pa s), 0.47 bar at the pump flow.
    line_turbulent_resistance : float
        Turbulent (fittings, bends) loss coefficient :math:`R_{turb}` of one work line
        [Pa s^2/m^6], >= 0. 1.4e11: :math:`\\zeta \\rho / (2 A^2)` with a total loss coefficient
        :math:`\\zeta = 5` of the fittings in 12.7 mm hose, :math:`\\rho = 870` kg/m^3; 0.09 bar
        at the pump flow.
    laminar_pressure : float
        Orifice drop :math:`p_{tr}` below which every valve orifice is laminar (linear in the
        drop, continuous with the square-root law at :math:`p_{tr}`) [Pa], in
        (0, rated and centre drops). 1e4 Pa (0.1 bar, 2 % of the rated drop): it only smooths
        the square root at zero drop, where it bounds the orifice conductance (and with it the
        sub-step); 0.05-0.5 bar is usual in lumped hydraulic models.
    vapour_pressure : float
        Lowest gauge pressure of any node [Pa], in [-101325, 0]: an expanding chamber that the
        valve does not feed cavitates and stays there (the volume released is counted, see
        `Volumes`). -0.9e5 Pa: about 0.1 bar absolute, where dissolved air comes out of oil.
    precharge_pressure : float
        Gauge pressure of A and B after `HydraulicCircuit.reset` [Pa], in
        [vapour_pressure, relief_pressure). 1e5 Pa: at rest the blocked work ports relax toward
        the tank pressure through the valve's spool clearance (not modelled); a small positive
        value keeps the chambers off the vapour clip at the first small motion.
    """

    pump_flow: float = 15.0 * LITRE_PER_MINUTE
    valve_nominal_flow: float = 15.0 * LITRE_PER_MINUTE
    bore: float = 0.063
    rod: float = 0.036
    stroke: float = 0.50
    dead_volume: float = 5.0e-5
    line_volume: float = 4.0e-4
    pump_volume: float = 5.0e-4
    bulk_modulus: float = 1.0e9
    relief_pressure: float = 17.5e6
    relief_override: float = 1.0e6
    rated_pressure_drop: float = 5.0e5
    centre_pressure_drop: float = 5.0e5
    overlap: float = 0.379
    centre_close: float = 1.0
    spool_bandwidth: float = 33.0
    spool_damping: float = 0.7
    leakage: float = 1.0e-14
    line_laminar_resistance: float = 1.9e8
    line_turbulent_resistance: float = 1.4e11
    laminar_pressure: float = 1.0e4
    vapour_pressure: float = -0.9e5
    precharge_pressure: float = 1.0e5

    def __post_init__(self) -> None:
        for field in dataclasses.fields(self):
            value = _real(field.name, getattr(self, field.name))
            object.__setattr__(self, field.name, value)
        positive = ("pump_flow", "valve_nominal_flow", "bore", "rod", "stroke", "dead_volume",
                    "line_volume", "pump_volume", "bulk_modulus", "relief_override",
                    "rated_pressure_drop", "centre_pressure_drop", "spool_bandwidth",
                    "spool_damping", "laminar_pressure")
        for name in positive:
            _real(name, getattr(self, name), lo=0.0, lo_open=True)
        for name in ("leakage", "line_laminar_resistance", "line_turbulent_resistance"):
            _real(name, getattr(self, name), lo=0.0)
        if not self.rod < self.bore:
            raise HydraulicsError(f"rod must be < bore={self.bore}, got {self.rod}")
        if not 0.0 <= self.overlap < 1.0:
            raise HydraulicsError(f"overlap must be in [0, 1), got {self.overlap}")
        if not self.overlap < self.centre_close <= 1.0:
            raise HydraulicsError(
                f"centre_close must be in (overlap={self.overlap}, 1], got {self.centre_close}")
        drop = min(self.rated_pressure_drop, self.centre_pressure_drop)
        if not self.laminar_pressure < drop:
            raise HydraulicsError(
                f"laminar_pressure must be < {drop:g} (the rated drops), "
                f"got {self.laminar_pressure}")
        if not -101325.0 <= self.vapour_pressure <= 0.0:
            raise HydraulicsError(
                f"vapour_pressure must be in [-101325, 0] (gauge), got {self.vapour_pressure}")
        neutral = self.neutral_pressure
        if not self.relief_pressure > neutral:
            raise HydraulicsError(
                f"relief_pressure must be > {neutral:g} (the neutral pump pressure), "
                f"got {self.relief_pressure}")
        if not self.vapour_pressure <= self.precharge_pressure < self.relief_pressure:
            raise HydraulicsError(
                f"precharge_pressure must be in [vapour_pressure, relief_pressure), "
                f"got {self.precharge_pressure}")

    @property
    def cap_area(self) -> float:
        """Piston area :math:`A_{cap} = \\pi D^2 / 4` [m^2]."""
        return math.pi * self.bore ** 2 / 4.0

    @property
    def rod_area(self) -> float:
        """Annulus area :math:`A_{rod} = \\pi (D^2 - d^2) / 4` [m^2]."""
        return math.pi * (self.bore ** 2 - self.rod ** 2) / 4.0

    @property
    def neutral_pressure(self) -> float:
        """Pump pressure with the spool centred: the centre path's drop at the pump flow [Pa].

        .. math::

            p_{P,0} = \\Delta p_c (Q_p / Q_{nom})^2

        (or on the laminar branch of the orifice law where that is below `laminar_pressure`).
        """
        k_c = self.valve_nominal_flow / math.sqrt(self.centre_pressure_drop)
        return _orifice_drop(self.pump_flow, k_c, self.laminar_pressure)

    def scaled(self, bore: float = 1.0, valve_flow: float = 1.0) -> HydraulicParameters:
        """A copy on the bore and valve-flow axes of thesis Table A.3.

        Parameters
        ----------
        bore : float
            Factor on the bore, > 0; the rod stays (the thesis varies the bore alone, Section
            A.2), so the annulus shrinks faster than the cap area.
        valve_flow : float
            Factor on `valve_nominal_flow`, > 0 (the whole valve: metering edges and centre
            path).
        """
        bore = _real("bore", bore, lo=0.0, lo_open=True)
        valve_flow = _real("valve_flow", valve_flow, lo=0.0, lo_open=True)
        return dataclasses.replace(self, bore=self.bore * bore,
                                   valve_nominal_flow=self.valve_nominal_flow * valve_flow)


def _orifice_drop(q: float, k: float, p_tr: float) -> float:
    """Drop over a fully open orifice of coefficient `k` passing ``q >= 0`` (inverse law)."""
    if q <= k * math.sqrt(p_tr):
        return q * math.sqrt(p_tr) / k
    return (q / k) ** 2


def edge_flow(dp, g, r_lam, r_turb, p_tr, sq_tr):
    """Flow through an orifice in series with a line, for the total drop `dp`.

    The orifice of conductance coefficient :math:`g = K a` (:math:`K = Q_{nom} /
    \\sqrt{\\Delta p_{nom}}`, opening :math:`a`) is turbulent above the drop :math:`p_{tr}`
    and laminar below it, continuous at :math:`p_{tr}`:

    .. math::

        Q = g\\, \\mathrm{sign}(\\Delta p_o) \\sqrt{|\\Delta p_o|} \\quad (|\\Delta p_o| \\ge
        p_{tr}), \\qquad Q = g \\frac{\\Delta p_o}{\\sqrt{p_{tr}}} \\quad (|\\Delta p_o| <
        p_{tr}).

    In series with the line, :math:`\\Delta p = \\Delta p_o + R_{lam} Q + R_{turb} Q |Q|`.
    On either branch that is a quadratic :math:`c q^2 + b q = |\\Delta p|` in
    :math:`q = |Q|`, solved as

    .. math::

        q = \\frac{2 |\\Delta p|}{b + \\sqrt{b^2 + 4 c |\\Delta p|}}

    (no cancellation), with :math:`b = R_{lam}, c = R_{turb} + 1/g^2` (turbulent orifice) or
    :math:`b = R_{lam} + \\sqrt{p_{tr}}/g, c = R_{turb}` (laminar), the branch chosen by
    comparing :math:`|\\Delta p|` with its value at the orifice's transition flow
    :math:`g \\sqrt{p_{tr}}`.

    Parameters
    ----------
    dp : float
        Total drop, upstream minus downstream [Pa].
    g : float
        Orifice coefficient :math:`K a` [m^3/(s Pa^0.5)]; ``<= 0`` is a closed edge (flow 0).
    r_lam, r_turb : float
        Line loss coefficients (0 for an orifice alone).
    p_tr, sq_tr : float
        Laminar transition drop and its square root.

    Returns
    -------
    float
        Flow [m^3/s], the sign of `dp`.
    """
    if g <= 0.0:
        return 0.0
    ad = abs(dp)
    q_tr = g * sq_tr
    if ad <= p_tr + (r_lam + r_turb * q_tr) * q_tr:
        b = sq_tr / g + r_lam
        q = 2.0 * ad / (b + math.sqrt(b * b + 4.0 * r_turb * ad))
    else:
        c = r_turb + 1.0 / (g * g)
        q = 2.0 * ad / (r_lam + math.sqrt(r_lam * r_lam + 4.0 * c * ad))
    return q if dp >= 0.0 else -q


def cylinder_forces(p_a, p_b, a_cap, a_rod, forces) -> None:
    """Write the cylinders' extension-positive forces of the line pressures into `forces`:
    :math:`F_L = p_B A_{cap} - p_A A_{rod}`, :math:`F_R = p_A A_{cap} - p_B A_{rod}` (the left
    cap and right rod on line B, the right cap and left rod on line A)."""
    forces[0] = p_b * a_cap - p_a * a_rod
    forces[1] = p_a * a_cap - p_b * a_rod


def _advance(state, par, n_sub, u, x_l, x_r, v_l, v_r, forces):
    """Advance the circuit by one call (`n_sub` sub-steps); 0, or an error code."""
    if not (math.isfinite(u) and math.isfinite(x_l) and math.isfinite(x_r)
            and math.isfinite(v_l) and math.isfinite(v_r)):
        return 1
    half = par[_HALF]
    if abs(x_l) > half or abs(x_r) > half:
        return 2
    u = min(max(u, -1.0), 1.0)
    h = par[_H]
    k_met = par[_K_MET]
    k_cen = par[_K_CEN]
    p_tr = par[_P_TR]
    sq_tr = par[_SQ_TR]
    r_lam = par[_R_LAM]
    r_turb = par[_R_TURB]
    overlap = par[_OVERLAP]
    close = par[_CLOSE]
    q_pump = par[_Q_PUMP]
    g_relief = par[_G_RELIEF]
    p_relief = par[_P_RELIEF]
    beta = par[_BETA]
    v_p = par[_V_P]
    v_fixed = par[_V_FIXED]
    a_cap = par[_A_CAP]
    a_rod = par[_A_ROD]
    c_leak = par[_C_LEAK]
    p_min = par[_P_MIN]
    s = state[_S]
    sv = state[_SV]
    p_p = state[_PP]
    p_a = state[_PA]
    p_b = state[_PB]
    for i in range(_N_VOL):
        state[_LAST + i] = 0.0
    dv_a = a_cap * v_r - a_rod * v_l
    dv_b = a_cap * v_l - a_rod * v_r
    stroke = 2.0 * half
    for j in range(n_sub):
        t = j * h
        xl = x_l + v_l * t
        xr = x_r + v_r * t
        vol_a = v_fixed + (a_cap * min(max(half + xr, 0.0), stroke)
                           + a_rod * min(max(half - xl, 0.0), stroke))
        vol_b = v_fixed + (a_cap * min(max(half + xl, 0.0), stroke)
                           + a_rod * min(max(half - xr, 0.0), stroke))
        a_pos = (s - overlap) / (1.0 - overlap) if s > overlap else 0.0
        a_neg = (-s - overlap) / (1.0 - overlap) if -s > overlap else 0.0
        a_cen = 1.0 - abs(s) / close if abs(s) < close else 0.0
        q_relief = g_relief * (p_p - p_relief) if p_p > p_relief else 0.0
        q_cen = edge_flow(p_p, k_cen * a_cen, 0.0, 0.0, p_tr, sq_tr)
        q_pa = edge_flow(p_p - p_a, k_met * a_pos, r_lam, r_turb, p_tr, sq_tr)
        q_bt = edge_flow(p_b, k_met * a_pos, r_lam, r_turb, p_tr, sq_tr)
        q_pb = edge_flow(p_p - p_b, k_met * a_neg, r_lam, r_turb, p_tr, sq_tr)
        q_at = edge_flow(p_a, k_met * a_neg, r_lam, r_turb, p_tr, sq_tr)
        leak_r = c_leak * (p_a - p_b)          # right cylinder: cap (A) -> rod (B)
        leak_l = c_leak * (p_b - p_a)          # left cylinder: cap (B) -> rod (A)
        net_p = q_pump - q_relief - q_cen - q_pa - q_pb
        net_a = q_pa - q_at - leak_r + leak_l - dv_a
        net_b = q_pb - q_bt + leak_r - leak_l - dv_b
        new_p = p_p + h * beta / v_p * net_p
        new_a = p_a + h * beta / vol_a * net_a
        new_b = p_b + h * beta / vol_b * net_b
        if new_p < p_min:
            state[_LAST + _V_CAV_P] += v_p / beta * (p_min - new_p)
            new_p = p_min
        if new_a < p_min:
            state[_LAST + _V_CAV_A] += vol_a / beta * (p_min - new_a)
            new_a = p_min
        if new_b < p_min:
            state[_LAST + _V_CAV_B] += vol_b / beta * (p_min - new_b)
            new_b = p_min
        state[_LAST + _V_COMP_P] += v_p / beta * (new_p - p_p)
        state[_LAST + _V_COMP_A] += vol_a / beta * (new_a - p_a)
        state[_LAST + _V_COMP_B] += vol_b / beta * (new_b - p_b)
        state[_LAST + _V_PUMP] += h * q_pump
        state[_LAST + _V_RELIEF] += h * q_relief
        state[_LAST + _V_CENTRE] += h * q_cen
        state[_LAST + _V_PA] += h * q_pa
        state[_LAST + _V_BT] += h * q_bt
        state[_LAST + _V_PB] += h * q_pb
        state[_LAST + _V_AT] += h * q_at
        state[_LAST + _V_LEAK_L] += h * leak_l
        state[_LAST + _V_LEAK_R] += h * leak_r
        state[_LAST + _V_DISP_A] += h * dv_a
        state[_LAST + _V_DISP_B] += h * dv_b
        p_p = new_p
        p_a = new_a
        p_b = new_b
        s_new = par[_PHI00] * s + par[_PHI01] * sv + par[_GAM0] * u
        sv = par[_PHI10] * s + par[_PHI11] * sv + par[_GAM1] * u
        s = s_new
        if s > 1.0:
            s = 1.0
            sv = 0.0
        elif s < -1.0:
            s = -1.0
            sv = 0.0
    state[_S] = s
    state[_SV] = sv
    state[_PP] = p_p
    state[_PA] = p_a
    state[_PB] = p_b
    for i in range(_N_VOL):
        state[_CUM + i] += state[_LAST + i]
    cylinder_forces(p_a, p_b, a_cap, a_rod, forces)
    return 0


@functools.lru_cache(maxsize=None)
def _compiled_advance():
    """`_advance` compiled by numba (loaded from its disk cache after the first compile)."""
    import numba
    from numba.extending import register_jitable

    register_jitable(edge_flow)
    register_jitable(cylinder_forces)
    return numba.njit(cache=True, nogil=True)(_advance)


Flows = NamedTuple("Flows", [(name, float) for name in FLOW_NAMES])
Flows.__doc__ = """Mean flows of the last `HydraulicCircuit.step` [m^3/s], each positive as named
(`FLOW_NAMES`)."""


class Volumes(NamedTuple("_VolumeFields",
                         [(name, float) for name in FLOW_NAMES + _EXTRA_NAMES])):
    """Volumes since `HydraulicCircuit.reset` [m^3], as the integrator accumulated them.

    The flow names of `Flows` hold their integrals. ``compression_*`` is the oil stored by
    compression in node P, A, B: the sum over sub-steps of :math:`V/\\beta\\, \\Delta p`.
    ``displacement_a/b`` is the integral of :math:`\\dot V` of the chambers on line A/B.
    ``cavitation_*`` is the volume released where a node's pressure was held at
    `HydraulicParameters.vapour_pressure` (the fluid the clip added). The balance of each node,

    .. math::

        \\sum V_{in} - \\sum V_{out} + V_{cav} = V_{comp} + V_{disp},

    holds to rounding (`node_residuals`).
    """

    __slots__ = ()

    def node_residuals(self) -> tuple[float, float, float]:
        """In minus out minus stored of nodes P, A, B [m^3] (zero to rounding)."""
        res_p = (self.pump - self.relief - self.centre - self.p_to_a - self.p_to_b
                 + self.cavitation_p - self.compression_p)
        res_a = (self.p_to_a - self.a_to_tank - self.leak_right + self.leak_left
                 + self.cavitation_a - self.compression_a - self.displacement_a)
        res_b = (self.p_to_b - self.b_to_tank + self.leak_right - self.leak_left
                 + self.cavitation_b - self.compression_b - self.displacement_b)
        return res_p, res_a, res_b


class HydraulicCircuit:
    """The steering circuit, stepped once per mechanics step.

    Parameters
    ----------
    params : HydraulicParameters, optional
        The circuit (defaults: `HydraulicParameters()`).
    dt : float
        Length of one `step` [s], > 0 (the mechanics' step, 1 ms).
    substeps : int, optional
        Sub-steps per `step`; None chooses the smallest stable number (below), and a number
        given must not be smaller.

    Notes
    -----
    The pressures are integrated with explicit Euler sub-steps of length :math:`h`; each flow
    is evaluated once per sub-step, taken from one node and given to the other, so the volume
    bookkeeping closes to rounding. Linearised, the nodes follow
    :math:`\\dot p = -\\mathrm{diag}(\\beta/V) L p`, with :math:`L` the symmetric conductance
    matrix :math:`G = \\partial Q/\\partial \\Delta p` of the orifices, lines, relief and seals;
    its eigenvalues are real, and by Gershgorin at most

    .. math::

        \\lambda_{max} = \\max_i \\frac{\\beta}{V_i} \\Big(\\sum_j G_{ij}
        + \\sum_{j \\ne i} G_{ij}\\Big),

    so :math:`h \\le 1/\\lambda_{max}` keeps every mode monotone (no oscillation, let alone
    instability). Each conductance is taken at its largest: an orifice's laminar branch at zero
    drop, :math:`G = (\\sqrt{p_{tr}}/(K a) + R_{lam})^{-1}` with :math:`a = 1`, the relief's
    :math:`Q_p / \\Delta p_{ov}`, with the chamber volumes at their smallest. The stiffest node
    is P: with the defaults the centre path gives 3.5e-9 m^3/(s Pa), a metering edge in series
    with its line 2.1e-9 (and again as the coupling to A), the relief 2.5e-10, so
    :math:`V_P / (\\beta \\sum G) = 85` us and :math:`1/\\lambda_{max} = 62` us: 17 sub-steps
    per millisecond (:math:`h` = 59 us). At the normal neutral operating point the centre path
    is turbulent, :math:`G = Q_p / (2 p_{P,0})` = 2.5e-10, and the time constant
    :math:`V_P / (\\beta G)` of node P is 2 ms, 34 sub-steps; the explicit update is first
    order, and against a 64 times finer sub-step a valve-step transient differs by 1e-4 of the
    pressures.
    The spool is integrated exactly: its sub-step map is the matrix exponential of the
    second-order model under the held command, so the spool is exact at every sub-step up to
    the end stops.

    Within a call the extensions move as :math:`x + v t` with the given velocities (chamber
    volumes and :math:`\\dot V = A v`); the forces returned are those of the pressures at the
    end of the call.
    """

    def __init__(self, params: HydraulicParameters | None = None, dt: float = 1e-3,
                 substeps: int | None = None) -> None:
        if params is None:
            params = HydraulicParameters()
        if not isinstance(params, HydraulicParameters):
            raise HydraulicsError(f"params must be HydraulicParameters, got {type(params)}")
        dt = _real("dt", dt, lo=0.0, lo_open=True)
        p = params
        k_met = p.valve_nominal_flow / math.sqrt(p.rated_pressure_drop)
        k_cen = p.valve_nominal_flow / math.sqrt(p.centre_pressure_drop)
        sq_tr = math.sqrt(p.laminar_pressure)
        g_relief = p.pump_flow / p.relief_override
        g_cen = k_cen / sq_tr
        g_met = 1.0 / (sq_tr / k_met + p.line_laminar_resistance)
        g_leak = 2.0 * p.leakage
        v_line_min = p.line_volume + 2.0 * p.dead_volume
        lam = max(p.bulk_modulus / p.pump_volume * (g_cen + g_relief + 2.0 * g_met),
                  p.bulk_modulus / v_line_min * 2.0 * (g_met + g_leak))
        minimum = max(1, math.ceil(dt * lam * (1.0 - 1e-12)))
        if substeps is None:
            n_sub = minimum
        else:
            if isinstance(substeps, bool) or not isinstance(substeps, (int, np.integer)):
                raise HydraulicsError(f"substeps must be an integer, got {substeps!r}")
            if substeps < minimum:
                raise HydraulicsError(
                    f"substeps must be >= {minimum} (stability) for dt={dt}, got {substeps}")
            n_sub = int(substeps)
        h = dt / n_sub
        w, z = p.spool_bandwidth, p.spool_damping
        aug = np.zeros((3, 3))
        aug[0, 1] = 1.0
        aug[1, 0] = -w * w
        aug[1, 1] = -2.0 * z * w
        aug[1, 2] = w * w
        phi = expm(aug * h)
        par = np.empty(_N_PAR)
        par[_H] = h
        par[_K_MET] = k_met
        par[_K_CEN] = k_cen
        par[_P_TR] = p.laminar_pressure
        par[_SQ_TR] = sq_tr
        par[_R_LAM] = p.line_laminar_resistance
        par[_R_TURB] = p.line_turbulent_resistance
        par[_OVERLAP] = p.overlap
        par[_CLOSE] = p.centre_close
        par[_Q_PUMP] = p.pump_flow
        par[_G_RELIEF] = g_relief
        par[_P_RELIEF] = p.relief_pressure
        par[_BETA] = p.bulk_modulus
        par[_V_P] = p.pump_volume
        par[_V_FIXED] = v_line_min
        par[_A_CAP] = p.cap_area
        par[_A_ROD] = p.rod_area
        par[_HALF] = p.stroke / 2.0
        par[_C_LEAK] = p.leakage
        par[_P_MIN] = p.vapour_pressure
        par[_PHI00], par[_PHI01] = phi[0, 0], phi[0, 1]
        par[_PHI10], par[_PHI11] = phi[1, 0], phi[1, 1]
        par[_GAM0], par[_GAM1] = phi[0, 2], phi[1, 2]
        self._params = p
        self._dt = dt
        self._n_sub = n_sub
        self._time_constant = 1.0 / lam
        self._par = par
        self._state = np.zeros(_N_STATE)
        self._forces = np.zeros(2)
        self._advance = _compiled_advance() if COMPILED else _advance
        self.reset()

    @property
    def params(self) -> HydraulicParameters:
        """The circuit's parameters."""
        return self._params

    @property
    def dt(self) -> float:
        """Length of one `step` [s]."""
        return self._dt

    @property
    def substeps(self) -> int:
        """Explicit sub-steps per `step`."""
        return self._n_sub

    @property
    def stiffest_time_constant(self) -> float:
        """:math:`1/\\lambda_{max}` of the class notes [s]: the longest stable sub-step."""
        return self._time_constant

    def reset(self) -> None:
        """Spool at rest at 0; P at `HydraulicParameters.neutral_pressure`; A and B at the
        precharge; volume records zero.

        P then starts in its steady state of the centred spool (the centre path passes the
        pump flow). A and B start equal, so the seals do not leak and both cylinders push
        outward with :math:`F = p_0 (A_{cap} - A_{rod})` (102 N per bar with the defaults): in
        a linkage whose two cylinders mirror each other the two torques cancel at
        :math:`\\gamma = 0`, and the vehicle at rest stays at rest. Elsewhere the difference of
        the two leverages leaves :math:`p_0 (A_{cap} - A_{rod}) (r_R - r_L)`, tens of N m at
        1 bar, far below the ground's yaw friction; the trapped oil stiffens against any motion
        in any case, since the valve blocks A and B.
        """
        self._state[:] = 0.0
        self._state[_PP] = self._params.neutral_pressure
        self._state[_PA] = self._params.precharge_pressure
        self._state[_PB] = self._params.precharge_pressure
        p0 = self._params.precharge_pressure
        cylinder_forces(p0, p0, self._params.cap_area, self._params.rod_area, self._forces)

    def step(self, command: float, extensions: Any, velocities: Any) -> np.ndarray:
        """Advance by `dt` under the held valve command; the cylinders' forces at its end.

        Parameters
        ----------
        command : float
            Valve command :math:`u`, clipped to [-1, 1]; the spool follows
            :math:`\\ddot s = \\omega_s^2 (u - s) - 2 \\zeta_s \\omega_s \\dot s`, held in [-1, 1]
            (its velocity zeroed at the end stops).
        extensions : pair of float
            Extensions ``(x_left, x_right)`` [m] at the start of the step, 0 at mid-stroke,
            within +-stroke/2.
        velocities : pair of float
            Extension velocities ``(v_left, v_right)`` [m/s], held over the step.

        Returns
        -------
        numpy.ndarray, shape (2,)
            Extension-positive forces ``(F_left, F_right)`` [N]:
            :math:`F_L = p_B A_{cap} - p_A A_{rod}`, :math:`F_R = p_A A_{cap} - p_B A_{rod}`.
        """
        try:
            x_l, x_r = extensions
            v_l, v_r = velocities
            status = self._advance(self._state, self._par, self._n_sub, float(command),
                                   float(x_l), float(x_r), float(v_l), float(v_r),
                                   self._forces)
        except (TypeError, ValueError):
            raise HydraulicsError(
                "command must be a number, extensions and velocities two numbers each, got "
                f"{command!r}, {extensions!r}, {velocities!r}") from None
        if status:
            if status == 1:
                raise HydraulicsError(
                    f"inputs must be finite, got {command!r}, {extensions!r}, {velocities!r}")
            raise HydraulicsError(
                f"extensions must lie within +-{self._params.stroke / 2.0:g} m (half the "
                f"stroke), got {extensions!r}")
        return self._forces.copy()

    @property
    def forces(self) -> np.ndarray:
        """Forces ``(F_left, F_right)`` of the current pressures [N] (a copy)."""
        return self._forces.copy()

    @property
    def spool(self) -> float:
        """Spool position :math:`s`, in [-1, 1]."""
        return float(self._state[_S])

    @property
    def spool_velocity(self) -> float:
        """Spool velocity :math:`\\dot s` [1/s]."""
        return float(self._state[_SV])

    @property
    def pressures(self) -> np.ndarray:
        """Gauge pressures of nodes ``(P, A, B)`` [Pa] (a copy)."""
        return self._state[_PP:_PB + 1].copy()

    @property
    def flows(self) -> Flows:
        """Mean flows of the last `step` (zeros after `reset`)."""
        last = self._state[_LAST:_LAST + len(FLOW_NAMES)] / self._dt
        return Flows(*(float(q) for q in last))

    @property
    def volumes(self) -> Volumes:
        """Volumes accumulated since `reset`."""
        return Volumes(*(float(v) for v in self._state[_CUM:_CUM + _N_VOL]))

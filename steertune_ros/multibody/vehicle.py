"""The multibody hydraulic vehicle behind the simulated-plant interface.

One sample of the controller (``Ts``, 10 ms) holds the valve command (zero-order hold, thesis
Section A.5) over ``Ts / dt`` physics steps of ``dt`` = 1 ms; each physics step runs

.. code-block:: text

    u_valve -> clip [-V_max, V_max] / V_max -> transport delay -> solenoid threshold
            -> hydraulics (spool, valve, lines, chambers) -> cylinder forces
            -> mechanics (MuJoCo: bodies, articulation, ground friction) -> extensions, rates

and the measured angle is the articulation angle at the sample instant plus white noise. The
transport delay, the solenoid's minimum-current threshold with its start/stop hysteresis and the
sensor noise are the Chapter-4 effects of the real vehicle; all three are off in Table A.3's
vehicles, as in the thesis's simulation model (Section A.1).

`MultibodyVehicle` has the interface of `core.plant.SteeringPlant` (``config.Ts``,
``config.v_max``, ``reset(seed=)``, ``measure()``, ``step(u)``, ``simulate(u)``, ``angle``,
``rate``), so the experiments, `core.pipeline.identify_offline`, `core.simulate.
simulate_closed_loop` and the ``sim_vehicle`` node drive it unchanged.
"""

from __future__ import annotations

import dataclasses
from collections import deque
from dataclasses import dataclass
from typing import Any, Mapping, Optional

import numpy as np
from numpy.random import PCG64, Generator

from ..core.checks import fields_from_mapping, noise_seed, real_number
from .hydraulics import HydraulicCircuit, HydraulicParameters
from .mechanics import Mechanics, MechanicsParameters

__all__ = ["MultibodyError", "VehicleRow", "TABLE_A3", "TABLE_3_3", "MultibodyConfig",
           "MultibodyVehicle"]


class MultibodyError(ValueError):
    """Invalid multibody vehicle configuration or input."""


def _finite(name: str, value: Any) -> float:
    return real_number(name, value, MultibodyError)


@dataclass(frozen=True)
class VehicleRow:
    """One vehicle of thesis Table A.3: scalings of Table A.1's baseline and a geometry of
    Table A.2."""

    label: str
    mass: float
    bore: float
    friction: float
    valve_flow: float
    geometry: str


TABLE_A3 = {
    "V0": VehicleRow("nominal", 1.0, 1.0, 1.0, 1.0, "nominal"),
    "V1": VehicleRow("heavy", 1.2, 1.0, 1.0, 1.0, "nominal"),
    "V2": VehicleRow("small-bore", 1.0, 0.8, 1.0, 1.0, "nominal"),
    "V3": VehicleRow("asphalt", 1.0, 1.0, 1.2, 1.0, "nominal"),
    "V4": VehicleRow("long-front", 1.0, 1.0, 1.0, 1.0, "long-front"),
    "V5": VehicleRow("wide-valve", 1.0, 1.0, 1.0, 1.2, "nominal"),
    "V6": VehicleRow("lively-corner", 0.8, 1.0, 1.2, 1.0, "short-sym"),
    "V7": VehicleRow("worst-corner", 1.2, 0.8, 0.8, 0.8, "long-front"),
    "V8": VehicleRow("fast-perm", 1.0, 0.8, 0.8, 1.2, "short-sym"),
}
"""Thesis Table A.3, keyed by vehicle ID."""

TABLE_3_3 = {
    "V0": (0.3868, 0.1478, 0.0734, 1, 0.1478, 2.000),
    "V1": (0.3488, 0.1477, 0.0751, 1, 0.1477, 2.000),
    "V2": (0.4863, 0.2762, 0.0395, 1, 0.2762, 2.000),
    "V3": (0.2422, 0.1477, 0.0751, 1, 0.1477, 2.000),
    "V4": (0.2863, 0.1478, 0.0734, 1, 0.1478, 2.000),
    "V5": (0.2863, 0.1478, 0.0726, 1, 0.1478, 2.000),
    "V6": (0.1522, 0.1478, 0.0731, 1, 0.1478, 2.000),
    "V7": (0.5496, 0.2764, 0.0405, 1, 0.2764, 2.000),
    "V8": (0.3312, 0.2765, 0.0362, 1, 0.2765, 2.000),
}
"""Thesis Table 3.3, the pipeline's output on its model of each vehicle: ``(d, K, tau [s], N,
b0, omega_CL [rad/s])``. V0's ``d, K, tau`` are the calibration target of the parameters the
thesis does not give (docs/multibody.md); the other rows are results to compare with."""


@dataclass(frozen=True)
class MultibodyConfig:
    """A multibody simulated vehicle: a row of Table A.3 and the Chapter-4 effects.

    Parameters
    ----------
    vehicle : str
        Vehicle ID of `TABLE_A3` (``"V0"`` ... ``"V8"``).
    mass, friction : float
        Further scalings of the body masses and of the three ground friction coefficients on
        top of the row's (thesis Section 3.7: 1.2 is +M or +F, 0.8 is -M or -F), > 0.
    delay : float
        Transport delay of the valve command [s], >= 0, resolved to the physics step `dt`
        (Chapter 4: 0.17 s on the real vehicle).
    solenoid_start, solenoid_stop : float
        Minimum-current threshold of the valve solenoid in normalised valve units (Section
        3.2.2; start/stop hysteresis of Section 4.5.4): the spool is commanded only once
        ``|u|`` exceeds `solenoid_start` and until it falls below `solenoid_stop`
        (``0 <= solenoid_stop <= solenoid_start < 1``; None: equal to `solenoid_start`).
        0 (the default) is the thesis's simulation model: the spool moves for any current.
    noise_sigma : float
        Standard deviation of the white noise on the measured angle [rad], >= 0.
    Ts : float
        Controller sample time [s]: a multiple of `dt`.
    dt : float
        Physics step [s] of the hydraulics and the multibody model (thesis: <= 1 ms).
    v_max : float
        Valve limit in valve units (1.0 when normalised).
    seed : int
        Seed of the noise generator, >= 0.
    """

    vehicle: str = "V0"
    mass: float = 1.0
    friction: float = 1.0
    delay: float = 0.0
    solenoid_start: float = 0.0
    solenoid_stop: Optional[float] = None
    noise_sigma: float = 0.0
    Ts: float = 0.01
    dt: float = 0.001
    v_max: float = 1.0
    seed: int = 0

    def __post_init__(self) -> None:
        self.validate()

    def validate(self) -> None:
        """Check every field; raise `MultibodyError` naming the offending one."""
        if not isinstance(self.vehicle, str) or self.vehicle not in TABLE_A3:
            raise MultibodyError(f"vehicle must be one of {', '.join(TABLE_A3)} (thesis Table "
                                 f"A.3), got {self.vehicle!r}")
        for name in ("mass", "friction", "Ts", "dt", "v_max"):
            if not _finite(name, getattr(self, name)) > 0.0:
                raise MultibodyError(f"{name} must be > 0, got {getattr(self, name)}")
        for name in ("delay", "noise_sigma"):
            if _finite(name, getattr(self, name)) < 0.0:
                raise MultibodyError(f"{name} must be >= 0, got {getattr(self, name)}")
        ratio = self.Ts / self.dt
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise MultibodyError(f"Ts={self.Ts} must be a whole multiple of dt={self.dt}")
        start = _finite("solenoid_start", self.solenoid_start)
        if not 0.0 <= start < 1.0:
            raise MultibodyError(f"solenoid_start must be in [0, 1), got {start}")
        stop = self.stop_threshold
        if not 0.0 <= stop <= start:
            raise MultibodyError(f"solenoid_stop must be in [0, solenoid_start={start}], got "
                                 f"{self.solenoid_stop}")
        noise_seed(self.seed, MultibodyError)

    @property
    def row(self) -> VehicleRow:
        """The vehicle's row of Table A.3."""
        return TABLE_A3[self.vehicle]

    @property
    def stop_threshold(self) -> float:
        """The solenoid's stop threshold (`solenoid_start` without hysteresis)."""
        if self.solenoid_stop is None:
            return float(self.solenoid_start)
        return _finite("solenoid_stop", self.solenoid_stop)

    @property
    def substeps(self) -> int:
        """Physics steps per controller sample."""
        return int(round(self.Ts / self.dt))

    def mechanics(self) -> MechanicsParameters:
        """The multibody parameters: Table A.1 scaled by the row and `mass`/`friction`."""
        row = self.row
        base = MechanicsParameters(timestep=self.dt).with_geometry(row.geometry)
        return base.scaled(mass=row.mass * self.mass, friction=row.friction * self.friction)

    def hydraulics(self) -> HydraulicParameters:
        """The hydraulic parameters: Table A.1 scaled by the row's bore and valve flow."""
        row = self.row
        return HydraulicParameters().scaled(bore=row.bore, valve_flow=row.valve_flow)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "MultibodyConfig":
        """Build a config from a mapping (e.g. parsed YAML); unknown keys are refused."""
        return cls(**fields_from_mapping(cls, data, MultibodyError, "multibody vehicle",
                                         as_is=("vehicle", "seed"), optional=("solenoid_stop",)))

    def to_dict(self) -> dict[str, Any]:
        """Return the fields as a plain dict (round-trips through `from_dict`)."""
        return dataclasses.asdict(self)


class MultibodyVehicle:
    """Simulate a vehicle of Table A.3 sample by sample (interface of `SteeringPlant`).

    Noise: a ``numpy.random.Generator(PCG64(seed))`` draws one standard normal per measurement,
    as `SteeringPlant` does, so a seed gives the same noise sequence whatever the input.

    Parameters
    ----------
    config : MultibodyConfig
    angle0 : float
        Initial articulation angle [rad], inside the mechanical stops; the vehicle starts at
        rest with the hydraulics in their rest state (`HydraulicCircuit.reset`).
    mechanics, hydraulics : MechanicsParameters, HydraulicParameters, optional
        Parameters to simulate instead of the config's (`MultibodyConfig.mechanics`,
        `MultibodyConfig.hydraulics`): a model study, e.g. the calibration.
    """

    def __init__(self, config: MultibodyConfig, angle0: float = 0.0, *,
                 mechanics: Optional[MechanicsParameters] = None,
                 hydraulics: Optional[HydraulicParameters] = None) -> None:
        if not isinstance(config, MultibodyConfig):
            raise MultibodyError(f"config must be a MultibodyConfig, got "
                                 f"{type(config).__name__}")
        mechanics = mechanics or config.mechanics()
        if mechanics.timestep != config.dt:
            raise MultibodyError(f"the mechanics' timestep {mechanics.timestep} must be the "
                                 f"config's physics step dt = {config.dt}")
        self.config = config
        self.mechanics = Mechanics(mechanics)
        self.hydraulics = HydraulicCircuit(hydraulics or config.hydraulics(), dt=config.dt)
        self._substeps = config.substeps
        self._delay_steps = int(round(config.delay / config.dt))
        self._v_max = float(config.v_max)
        self._start = float(config.solenoid_start)
        self._stop = config.stop_threshold
        self._sigma = float(config.noise_sigma)
        self.reset(angle0)

    def reset(self, angle0: float = 0.0, seed: Optional[int] = None) -> None:
        """Return to rest at `angle0` and restart the noise stream (config seed unless `seed`)."""
        angle0 = _finite("angle0", angle0)
        limit = self.mechanics.params.gamma_limit
        if not -limit <= angle0 <= limit:
            raise MultibodyError(f"angle0={angle0} outside the mechanical stops +-{limit}")
        if seed is None:
            seed = self.config.seed
        noise_seed(seed, MultibodyError)
        self.mechanics.reset(angle0)
        self.hydraulics.reset()
        self._energised = False
        self._spool_command = 0.0
        self._line = deque([0.0] * self._delay_steps, maxlen=self._delay_steps) \
            if self._delay_steps else None
        self._rng = Generator(PCG64(int(seed)))

    @property
    def angle(self) -> float:
        """True (noise-free) articulation angle [rad]."""
        return self.mechanics.gamma

    @property
    def rate(self) -> float:
        """True articulation rate [rad/s]."""
        return self.mechanics.gamma_rate

    @property
    def spool_command(self) -> float:
        """What the solenoid passes to the spool in the last physics step (normalised)."""
        return self._spool_command

    def _solenoid(self, u: float) -> float:
        """The minimum-current threshold with start/stop hysteresis: ``u`` or 0."""
        magnitude = abs(u)
        if self._energised:
            self._energised = magnitude > self._stop
        else:
            self._energised = magnitude > self._start
        return u if self._energised else 0.0

    def _advance(self, u_valve: float) -> None:
        u = max(-1.0, min(1.0, u_valve / self._v_max))
        mech, hyd, line = self.mechanics, self.hydraulics, self._line
        neutral = mech.neutral_lengths
        for _ in range(self._substeps):
            if line is not None:
                u_now = line[0]         # the command of delay / dt physics steps ago
                line.append(u)
            else:
                u_now = u
            self._spool_command = self._solenoid(u_now)
            forces = hyd.step(self._spool_command, mech.cylinder_lengths() - neutral,
                              mech.cylinder_velocities())
            mech.step(forces)

    def measure(self) -> float:
        """Return a noisy measurement of the current angle (consumes one noise draw)."""
        return self.mechanics.gamma + self._sigma * float(self._rng.standard_normal())

    def step(self, u_valve: float) -> float:
        """Hold `u_valve` for one sample (ZOH), advance, and return the noisy new angle.

        Parameters
        ----------
        u_valve : float
            Valve command in valve units; clipped to ``[-v_max, v_max]``.
        """
        u_valve = _finite("u_valve", u_valve)
        self._advance(u_valve)
        return self.measure()

    def simulate(self, u_valve) -> np.ndarray:
        """Run the vehicle open loop over an input sequence; ``y[k]`` is the measurement after
        applying ``u_valve[k]`` (equal to calling `step` in a loop)."""
        u = np.asarray(u_valve, dtype=float)
        if u.ndim != 1:
            raise MultibodyError(f"u_valve must be 1-D, got shape {u.shape}")
        if not np.all(np.isfinite(u)):
            raise MultibodyError("u_valve contains NaN or inf")
        x = np.empty(u.size)
        for k, uk in enumerate(u.tolist()):
            self._advance(uk)
            x[k] = self.mechanics.gamma
        return x + self._sigma * self._rng.standard_normal(u.size)

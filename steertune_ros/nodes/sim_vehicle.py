"""Simulated vehicle: a synthetic steering plant or the multibody hydraulic vehicle (thesis
Appendix A) that speaks the DBC frames on a CAN bus.

It owns simulated time. Each sample it publishes ``/clock``, sends an angle frame stamped with
the simulated time (the frame timestamp carries it on python-can's virtual bus), and waits for
the valve frame that answers that sample (matched by the alive counter) before it advances the
plant by one sample with that current. So simulation and control run in lockstep: deterministic,
and as fast as the nodes answer. While nobody commands the valve, simulated time stands still.

``lockstep_timeout > 0`` lets time advance without an answer after that much wall time, holding
the last current like a real valve amplifier would. A test that injects faults narrows that
with `may_advance`: asked each time the wait has run out, it lets time advance only where no
answer is due and every node has seen the sample, so that no outcome depends on how fast the
machine runs the nodes.

Run as a process of its own (``sim_vehicle`` on ``interface: remote`` of a `sim_bus`), it
starts on ``autostart`` or when ``~/start`` (std_srvs/Trigger) is called: autotune calls it once
every node it runs has been discovered, so that every node hears the first sample, as in one
process.
"""

from __future__ import annotations

import sys
import threading
import time
from pathlib import Path

import yaml
from rcl_interfaces.msg import IntegerRange, ParameterDescriptor
from rosgraph_msgs.msg import Clock
from std_srvs.srv import Trigger

from .base import SteertuneNode, float_descriptor
from ..cli import one_line
from ..canbus.bus import open_bus, release_bus
from ..canbus.protocol import ProtocolError, SteeringProtocol
from ..core.plant import PlantConfig, SteeringPlant
from ..thread_names import name_os_thread
from .spin import spin_node
from .interfaces import NO_QOS_EVENTS_PUB, sec_to_stamp
from .vehicle import V_MAX_MA

__all__ = ["SimVehicle", "REQUIRED_VEHICLE_KEYS", "REQUIRED_MULTIBODY_KEYS", "VEHICLE_MODELS",
           "load_plant_config", "simulated_plant", "main"]


REQUIRED_VEHICLE_KEYS = ("K", "tau", "delay", "d_pos", "d_neg")
"""What a synthetic vehicle config must state: a default gain, lag, delay or deadband would
simulate a vehicle nobody described. The rest (stops, hysteresis, noise, Ts, ...) has defaults."""

REQUIRED_MULTIBODY_KEYS = ("vehicle",)
"""What a multibody vehicle config must state: its row of thesis Table A.3."""

VEHICLE_MODELS = ("synthetic", "multibody")
"""The ``model:`` of a vehicle config: `core.plant.PlantConfig` (the default) or
`multibody.vehicle.MultibodyConfig`."""


def load_plant_config(path: str, overrides: dict | None = None):
    """Read a simulated-vehicle YAML into its config: ``plant:`` with `REQUIRED_VEHICLE_KEYS` and
    any other `PlantConfig` field; or ``model: multibody`` and ``plant:`` with
    `REQUIRED_MULTIBODY_KEYS` and any other `MultibodyConfig` field.

    Returns
    -------
    PlantConfig or MultibodyConfig

    Raises
    ------
    ValueError
        One line naming the file and what is wrong: unreadable, not YAML, not a mapping of
        ``plant`` (and ``model``), an unknown model, a required key missing, an unknown key, a
        bad value.
    """
    try:
        data = yaml.safe_load(Path(path).read_text())
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"cannot read vehicle config {path}: {exc}") from None
    except yaml.YAMLError as exc:
        where = getattr(exc, "problem_mark", None)
        raise ValueError(f"vehicle config {path} is not YAML"
                         f"{f' (line {where.line + 1})' if where else ''}") from None
    if (not isinstance(data, dict) or "plant" not in data or not set(data) <= {"model", "plant"}
            or not isinstance(data["plant"], dict)):
        raise ValueError(f"vehicle config {path} must be a mapping with the key plant: a "
                         "mapping of the plant parameters (and optionally model: "
                         f"{' or '.join(VEHICLE_MODELS)})")
    model = data.get("model", "synthetic")
    if model not in VEHICLE_MODELS:
        raise ValueError(f"vehicle config {path}: model must be {' or '.join(VEHICLE_MODELS)}, "
                         f"got {model!r}")
    plant = {**data["plant"], **(overrides or {})}
    required = REQUIRED_VEHICLE_KEYS if model == "synthetic" else REQUIRED_MULTIBODY_KEYS
    missing = [key for key in required if key not in plant]
    if missing:
        raise ValueError(f"vehicle config {path}: plant lacks {', '.join(missing)} (required: "
                         f"{', '.join(required)})")
    try:
        if model == "synthetic":
            return PlantConfig.from_dict(plant)
        from ..multibody.vehicle import MultibodyConfig   # loads MuJoCo: only where used
        return MultibodyConfig.from_dict(plant)
    except ImportError as exc:
        raise ValueError(f"vehicle config {path}: model: multibody needs the mujoco package "
                         f"(pip install mujoco): {exc}") from None
    except ValueError as exc:
        raise ValueError(f"vehicle config {path}: {exc}") from None


def simulated_plant(config):
    """The simulated plant of a vehicle config: a `SteeringPlant` of a `PlantConfig`, a
    `MultibodyVehicle` of a `MultibodyConfig`."""
    if isinstance(config, PlantConfig):
        return SteeringPlant(config)
    from ..multibody.vehicle import MultibodyVehicle
    return MultibodyVehicle(config)


class SimVehicle(SteertuneNode):
    """Lockstep simulated steering plant on a CAN bus."""

    def __init__(self, plant_config=None, **kwargs):
        super().__init__("sim_vehicle", **kwargs)
        ro = dict(read_only=True)
        self.declare_parameter("interface", "virtual", ParameterDescriptor(
            description="python-can interface of the simulated bus", **ro))
        self.declare_parameter("channel", "steertune_sim", ParameterDescriptor(
            description="CAN channel of the simulated bus", **ro))
        self.declare_parameter("dbc_file", "", ParameterDescriptor(
            description="DBC file ('' = the package's steering.dbc)", **ro))
        self.declare_parameter("vehicle_config", "", ParameterDescriptor(
            description="YAML with the plant parameters (plant: K, tau, delay, d_pos, ...) in "
                        "normalised valve units, or model: multibody and plant: vehicle: V0 "
                        "... V8; '' keeps the built-in default", **ro))
        self.declare_parameter("v_max_ma", V_MAX_MA, float_descriptor(
            "Valve current of a normalised command of 1 [mA]", 1.0, 3000.0, **ro))
        self.declare_parameter("seed", 0, ParameterDescriptor(
            description="Seed of the measurement noise", **ro))
        self.declare_parameter("lockstep_timeout", 0.0, float_descriptor(
            "Wall time to wait for a valve frame before advancing anyway (0 = wait forever: "
            "strict lockstep)", 0.0, 60.0, **ro))
        self.declare_parameter("clock_every", 1, ParameterDescriptor(
            description="Publish /clock every this many samples (1: every sample); node "
                        "timers then run at that granularity of simulated time", **ro,
            integer_range=[IntegerRange(from_value=1, to_value=1000)]))
        self.declare_parameter("start_time", 1.0, ParameterDescriptor(
            description="Simulated time of the first sample [s]", **ro))
        self.declare_parameter("autostart", True, ParameterDescriptor(
            description="Start simulating once spinning (false: on a call of ~/start)", **ro))
        p = self.get_parameter
        if plant_config is None:
            path = p("vehicle_config").value
            plant_config = load_plant_config(path) if path else PlantConfig(
                K=0.145, tau=0.118, delay=0.17, d_pos=0.54, d_neg=0.54, noise_sigma=0.002)
        self.plant_config = plant_config
        self.plant = simulated_plant(plant_config)
        self.plant.reset(seed=int(p("seed").value))
        self.protocol = SteeringProtocol(p("dbc_file").value or None)
        self._v_max = float(p("v_max_ma").value)
        self._timeout = float(p("lockstep_timeout").value)
        self._Ts = plant_config.Ts
        self._t = float(p("start_time").value)
        self._k = 0
        self._clock_every = int(p("clock_every").value)
        self._current = 0.0
        self.misses = 0
        self.rejected = 0
        self.inject = None  # callable(k, angle) -> angle | None (None: drop the frame); tests
        # callable(sent) -> bool: may an unanswered sample (its frame `sent` or dropped) advance
        # once lockstep_timeout has run out? None: always. Tests.
        self.may_advance = None
        self._stop = threading.Event()
        self._clock_pub = self.create_publisher(Clock, "/clock", 10,
                                                event_callbacks=NO_QOS_EVENTS_PUB)
        self._bus = open_bus(p("interface").value, p("channel").value,
                             preserve_timestamps=p("interface").value == "virtual")
        self._thread = None
        self._autostart = bool(p("autostart").value)
        self.create_service(Trigger, "~/start", self._on_start)
        self.built()

    @property
    def time(self) -> float:
        """Simulated time of the newest sample [s]."""
        return self._t

    @property
    def valve_current(self) -> float:
        """Valve current applied over the current sample [mA]."""
        return self._current

    def start_background(self) -> None:
        """Run the simulation loop in a background thread (once; later calls do nothing)."""
        if self._thread is not None:
            return
        self._thread = threading.Thread(target=self.run, name="sim_vehicle", daemon=True)
        self._thread.start()

    def on_spin(self) -> None:
        """Called by `spin_node` before it spins: start where ``autostart`` says so."""
        if self._autostart:
            self.start_background()

    def _on_start(self, request, response):
        running = self._thread is not None
        self.start_background()
        response.success = True
        response.message = "already running" if running else f"started at t = {self._t:g} s"
        return response

    def run(self) -> None:
        """Simulation loop until `stop` is called, or the bus fails (one ERROR line; the
        simulated vehicle stands still: nothing moves it without a bus)."""
        name_os_thread()
        try:
            self._simulate()
        except Exception as exc:  # noqa: BLE001 - any bus library's failure ends the loop
            if not self._stop.is_set():
                self.get_logger().error(f"simulation stopped at t = {self._t:g} s: the CAN "
                                        f"bus failed: {type(exc).__name__}: {one_line(exc)}")

    def _simulate(self) -> None:
        angle = self.plant.measure()
        while not self._stop.is_set():
            counter = self._k % 256
            if self._k % self._clock_every == 0:
                clock = Clock()
                clock.clock = sec_to_stamp(self._t)
                self._clock_pub.publish(clock)
            out = angle if self.inject is None else self.inject(self._k, angle)
            if out is not None:
                frame = self.protocol.encode_angle(out, counter, timestamp=self._t)
                self._bus.send(frame)
            if not self._await_valve(counter, sent=out is not None):
                return
            try:
                angle = self.plant.step(self._current / self._v_max)
            except ValueError as exc:     # PlantError, MultibodyError: the model cannot go on
                self.get_logger().error(f"simulation stopped at t = {self._t:g} s: the vehicle "
                                        f"model failed: {one_line(exc)}")
                return
            self._k += 1
            self._t = round(self._t + self._Ts, 9)

    def _await_valve(self, counter: int, sent: bool) -> bool:
        """Wait for the valve frame answering `counter`, or for `lockstep_timeout` to run out
        where `may_advance` allows; False if stopped meanwhile."""
        deadline = None if self._timeout <= 0 else time.monotonic() + self._timeout
        while not self._stop.is_set():
            wait = 0.05 if deadline is None else max(0.0, min(0.05, deadline - time.monotonic()))
            msg = self._bus.recv(timeout=wait)
            if msg is None:
                if deadline is not None and time.monotonic() >= deadline:
                    if self.may_advance is None or self.may_advance(sent):
                        self.misses += 1
                        return True
                    deadline = time.monotonic() + self._timeout
                continue
            if msg.arbitration_id != self.protocol.valve_frame_id:
                continue
            try:
                fields = self.protocol.decode_valve(msg)
            except ProtocolError:
                self.rejected += 1
                continue
            if fields.counter != counter:
                continue  # an answer to an earlier sample
            self._current = fields.current_ma if fields.enable else 0.0
            return True
        return False

    def stop(self) -> None:
        """Stop the loop and release the bus (idempotent)."""
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=10.0)
        bus, self._bus = self._bus, None
        if bus is not None:
            release_bus(bus)

    def teardown(self) -> None:
        self.stop()


def main(args=None):
    return spin_node(SimVehicle, args)


if __name__ == "__main__":
    sys.exit(main())

"""``ros2 run steertune_ros autotune``: the standstill auto-tuning run, end to end.

ramp -> deadband -> step -> K, tau, delay -> tuning rule -> controller configured -> validation
sweep (NRMSE, HFR) -> summary and `report.html` beside the bag. The bus side of the stack
(simulated vehicle, CAN bridge, recorder) runs in this process, the experiment, controller and
tuner nodes in a child process (`nodes.node_process`), and every step goes through the nodes'
ROS interfaces (services, parameters, topics), as it would with each node in a process of its
own. With no arguments it runs against the built-in simulated vehicle on a python-can virtual
bus, on simulated time (deterministic: the same seed gives the same tuning). ``--interface
socketcan --channel can0 --yes`` runs it on a vehicle.

On Ctrl-C, SIGTERM or any fault the valve goes to zero and the bag is finalised. The exit
status says what came of the run (`cli`): 0 tuned and validated, 2 tuned but not validated,
1 no tuning, 64 a usage or configuration error (nothing moved, no bag written).
"""

from __future__ import annotations

import argparse
import math
import signal
import sys
import threading
import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path

import rclpy
import yaml
from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.context import Context
from rclpy.exceptions import ParameterException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import remove_ros_args
from std_msgs.msg import String
from std_srvs.srv import SetBool, Trigger

from .bag.writer import BagError
from .canbus.bus import BusError
from .cli import NO_RESULT, NOT_VALIDATED, OK, USAGE, ArgumentParser, one_line
from .config_paths import config_file
from .nodes.can_bridge import CanBridge
from .core.metrics import HFR_MAX, NRMSE_MAX, validation_misses
from .nodes.controller import VALIDATION_TOPIC, Controller
from .nodes.interfaces import (ANGLE_TOPIC, CONTROLLER_OUTPUT_TOPIC, LATCHED_QOS,
                               NO_QOS_EVENTS_SUB, TUNER_SUMMARY_TOPIC, VALVE_CMD_TOPIC,
                               status_values)
from .nodes.node_process import NodeProcess, NodeProcessError, endpoints_matched
from .nodes.ramp_experiment import RampExperimentNode
from .nodes.recorder import Recorder, default_bag_name
from .nodes.sim_vehicle import SimVehicle, load_plant_config
from .nodes.spin import ExecutorThreads, StopSignals, destroy_nodes
from .nodes.step_experiment import StepExperimentNode
from .nodes.tuner import Tuner
from .nodes.vehicle import window_of
from .topics import CLOCK_EVERY, TunerStatus

__all__ = ["AutotuneError", "ConfigError", "AutotuneResult", "Autotune", "build_parser",
           "main"]




class AutotuneError(RuntimeError):
    """The run stopped before producing a tuning; the message says where and why."""

    status = NO_RESULT


class ConfigError(AutotuneError):
    """A flag, params file, parameter value or vehicle config is unusable: nothing was started."""

    status = USAGE


@dataclass
class AutotuneResult:
    """What a run produced."""

    ok: bool = False           # tuned and applied to the controller
    validated: bool = False    # the validation sweep missed nothing (`validation_misses`)
    status: int = NO_RESULT    # the exit status (`cli`)
    reason: str = ""
    bag: str = ""
    params_file: str = ""
    report: str = ""           # report.html beside the bag ("" if none could be made)
    summary: dict = field(default_factory=dict)
    validation: dict = field(default_factory=dict)


def build_parser() -> ArgumentParser:
    parser = ArgumentParser(
        prog="autotune", description="Standstill auto-tuning of the steering ADRC.")
    parser.add_argument("--yes", action="store_true",
                        help="confirm that the vehicle may move (required on a real bus)")
    parser.add_argument("--interface", default="virtual",
                        help="python-can interface (virtual: built-in simulated vehicle; "
                             "socketcan on a vehicle)")
    parser.add_argument("--channel", default="",
                        help="CAN channel (default: a fresh virtual channel, or can0)")
    parser.add_argument("--no-sim", action="store_true",
                        help="do not start the built-in simulated vehicle on a virtual bus "
                             "(something else simulates the vehicle on the channel)")
    parser.add_argument("--sim-time", action="store_true",
                        help="the vehicle is simulated by a sim_vehicle process of its own (on a "
                             "sim_bus, autostart false): run on its simulated time and start it "
                             "once every node is discovered (implies --no-sim; needs --yes)")
    parser.add_argument("--vehicle-config", default="",
                        help="YAML of the simulated vehicle (default config/sim_vehicle.yaml)")
    parser.add_argument("--seed", type=int, default=0, help="noise seed of the simulation")
    parser.add_argument("--output-dir", default="runs", help="where the run's bag goes")
    parser.add_argument("--bag-name", default="",
                        help="name of the bag directory (default run_<UTC time>)")
    parser.add_argument("--rule", choices=("delay_aware", "thesis"), default="delay_aware",
                        help="tuning rule (thesis: Table 3.2 as the thesis applies it)")
    parser.add_argument("--search", action=argparse.BooleanOptionalAction, default=None,
                        help="refine the rule's tuning by the robust closed-loop search on the "
                             "identified plant (default: with the delay_aware rule, not with "
                             "the thesis rule)")
    parser.add_argument("--validation-duration", type=float, default=60.0,
                        help="length of the validation sine sweep in s (0: skip)")
    parser.add_argument("--v-max-ma", type=float, default=None,
                        help="valve current of a full command in mA, overriding can_bridge "
                             "v_max_ma of the params file (and the simulated valve's)")
    parser.add_argument("--phase-timeout", type=float, default=900.0,
                        help="wall-clock limit of each phase in s (the only one: a phase that "
                             "reports progress is waited for up to this)")
    parser.add_argument("--params-file", default="",
                        help="ROS parameter YAML for the nodes (default config/steertune.yaml)")
    parser.add_argument("--clock-every", type=int, default=CLOCK_EVERY,
                        help="simulation: publish /clock every N samples (node timers then "
                             "tick at N samples of simulated time)")
    parser.add_argument("--quiet", action="store_true", help="no progress output")
    return parser


class _Monitor(Node):
    """The run's own node: service/parameter clients and the status it watches."""

    def __init__(self, **kwargs):
        super().__init__("autotune", **kwargs)
        self.lock = threading.Lock()
        self.statuses = {}
        self.latest = {}
        self.summary = None
        self.validation = None
        for name in ("ramp_experiment", "step_experiment", "controller", "tuner"):
            self.create_subscription(DiagnosticStatus, f"/{name}/status",
                                     lambda m, n=name: self._on_status(n, m), LATCHED_QOS,
                                     event_callbacks=NO_QOS_EVENTS_SUB)
        self.create_subscription(String, TUNER_SUMMARY_TOPIC, self._on_summary, LATCHED_QOS,
                                 event_callbacks=NO_QOS_EVENTS_SUB)
        self.create_subscription(String, VALIDATION_TOPIC, self._on_validation, LATCHED_QOS,
                                 event_callbacks=NO_QOS_EVENTS_SUB)
        self.clients_ = {
            "ramp_start": self.create_client(Trigger, "/ramp_experiment/start"),
            "ramp_abort": self.create_client(Trigger, "/ramp_experiment/abort"),
            "step_start": self.create_client(Trigger, "/step_experiment/start"),
            "step_abort": self.create_client(Trigger, "/step_experiment/abort"),
            "arm": self.create_client(SetBool, "/controller/arm"),
            "sim_start": self.create_client(Trigger, "/sim_vehicle/start"),
        }
        self.params = {n: AsyncParameterClient(self, n) for n in ("step_experiment",
                                                                  "controller")}

    def _on_status(self, name, msg):
        with self.lock:
            self.statuses[name] = {"message": msg.message, **status_values(msg)}
            if "angle" in self.statuses[name]:      # the vehicle as a node last saw it
                self.latest = self.statuses[name]

    def _on_summary(self, msg):
        with self.lock:
            self.summary = yaml.safe_load(msg.data)

    def _on_validation(self, msg):
        with self.lock:
            self.validation = yaml.safe_load(msg.data)


class Autotune:
    """One standstill auto-tuning run (build with parsed arguments, then `run`)."""

    def __init__(self, args: argparse.Namespace, ros_args=None):
        """`ros_args`: command-line arguments holding ``--ros-args`` sections for rcl (others
        are ignored), e.g. the whole command line."""
        self.args = args
        # the built-in simulated vehicle; --sim-time: one in a process of its own
        self.simulated = args.interface == "virtual" and not (args.no_sim or args.sim_time)
        self.sim_time = self.simulated or args.sim_time
        self.channel = args.channel or (f"steertune_{uuid.uuid4().hex[:8]}"
                                        if args.interface == "virtual" else "can0")
        # the thesis pipeline is the rule alone; the delay-aware rule comes with the search
        self.search = (args.rule == "delay_aware") if args.search is None else bool(args.search)
        self.bag_name = args.bag_name or default_bag_name()
        self.context = Context()
        params_file = args.params_file or str(config_file("steertune.yaml") or "")
        if params_file and not Path(params_file).is_file():
            raise ConfigError(f"no params file {params_file}")
        self.init_args = ["autotune", "--ros-args", *(["--params-file", params_file]
                                                      if params_file else []), "--",
                          *(ros_args or [])]
        try:
            rclpy.init(args=self.init_args, context=self.context,
                       signal_handler_options=SignalHandlerOptions.NO)
        except RuntimeError as exc:        # rcl: a params file it cannot parse, bad --ros-args
            raise ConfigError(one_line(exc)) from None
        self.nodes = []
        self.executors = None     # ExecutorThreads once started
        self.node_process = None  # NodeProcess of the experiment, controller and tuner nodes
        self.sim = None
        self.bridge = None
        self.recorder = None
        self._last_print = (None, -1.0, 0.0)

    # ----------------------------------------------------------------------------- set-up
    def _node(self, cls, *extra, **kw):
        """Build a node of the stack in this run's context (simulated time if simulated)."""
        overrides = [Parameter("use_sim_time", value=self.sim_time), *extra]
        node = cls(context=self.context, parameter_overrides=overrides, **kw)
        self.nodes.append(node)
        return node

    def _bus_params(self):
        return [Parameter("interface", value=self.args.interface),
                Parameter("channel", value=self.channel)]

    def _valve_params(self):
        """``--v-max-ma`` where given: otherwise the params file (or the node default) holds."""
        a = self.args
        return [] if a.v_max_ma is None else [Parameter("v_max_ma", value=float(a.v_max_ma))]

    def _start(self) -> None:
        a = self.args
        named = []      # a simulated run names its vehicle config; a real one the params file
        if self.simulated:
            path = a.vehicle_config or str(config_file("sim_vehicle.yaml") or "")
            plant = load_plant_config(path) if path else None
            self.sim = SimVehicle(plant, context=self.context, parameter_overrides=[
                *self._bus_params(), Parameter("seed", value=a.seed),
                Parameter("clock_every", value=a.clock_every), *self._valve_params()])
            self.nodes.append(self.sim)
            named = [Parameter("vehicle_name", value=f"simulated ({Path(path).name or 'default'}"
                                                     f", seed {a.seed})")]
        self.bridge = self._node(CanBridge, *self._bus_params(), *self._valve_params(), *named)
        self.monitor = self._node(_Monitor)
        # The bus side (vehicle, bridge, recorder) stays in this process: a virtual CAN bus
        # exists only inside one. The nodes that talk ROS only run in a process of their own,
        # so the recorder's work does not queue behind the control step for the GIL. The
        # three nodes that take every angle sample share one executor: one wake per sample.
        # The bridge keeps an executor of its own: a recorder flush (fsync) must not delay a
        # valve command.
        sim_time = ("use_sim_time", self.sim_time)
        self.params_file = str(Path(a.output_dir) / self.bag_name / "controller.yaml")
        self.node_process = NodeProcess(self.init_args, [
            [(RampExperimentNode, [sim_time]), (StepExperimentNode, [sim_time]),
             (Controller, [sim_time])],
            [(Tuner, [sim_time, ("rule", a.rule), ("search", self.search),
                      ("params_file", self.params_file)])],
        ], expect={("pub", VALVE_CMD_TOPIC): 2, ("pub", CONTROLLER_OUTPUT_TOPIC): 1,
                   ("pub", "/diagnostics"): 1, ("sub", ANGLE_TOPIC): 1})
        # Building the nodes is computing (imports, a compiled loop loaded): no time limit but
        # --phase-timeout while the process lives. The bag is created only once every node
        # took its parameters: a refused configuration leaves no empty bag behind.
        self._wait("the experiment, controller and tuner nodes",
                   lambda: self.node_process.reported("built"))
        self.recorder = self._node(Recorder, *self._bus_params(),
                                   Parameter("output_dir", value=a.output_dir),
                                   Parameter("bag_name", value=self.bag_name))
        self.executors = ExecutorThreads(self.context, [[self.bridge], [self.recorder],
                                                        [n for n in self.nodes if n not in
                                                         (self.bridge, self.recorder)]])
        # Everything that must hear the first sample and every command is matched before
        # the vehicle's first frame: in lockstep a lost message would stop simulated time.
        self._wait("discovery of the node process",
                   lambda: self.node_process.reported("ready"), 60.0)
        self._wait("discovery", lambda: endpoints_matched([self.bridge, self.recorder], {
            ("pub", ANGLE_TOPIC): 4, ("sub", VALVE_CMD_TOPIC): 3,
            ("sub", CONTROLLER_OUTPUT_TOPIC): 1}), 30.0)
        self._say_safety()
        if self.sim is not None:
            self.sim.start_background()
        elif self.args.sim_time:
            response = self._call("sim_start", Trigger.Request(), 30.0)
            self._say(f"simulated vehicle: {response.message}")

    def _say_safety(self) -> None:
        """The bridge's safety parameters in effect, before anything can move."""
        p = self.bridge.get_parameter
        window = window_of(self.bridge)
        lo, hi = window.inner
        self._say(f"safety: valve limit {p('v_max_ma').value:g} mA; articulation window "
                  f"[{lo:g}, {hi:g}] rad (range [{window.lower:g}, {window.upper:g}] less "
                  f"{window.margin:g}); zero current after "
                  f"{p('cmd_timeout').value:g} s without a command or "
                  f"{p('sensor_timeout').value:g} s without an angle")

    # ----------------------------------------------------------------------------- helpers
    def _say(self, text: str) -> None:
        if not self.args.quiet:
            print(text, flush=True)

    def _wait(self, what: str, predicate, timeout=None):
        """Poll `predicate` (wall clock) until it returns a truthy value, showing progress."""
        deadline = time.monotonic() + (timeout or self.args.phase_timeout)
        while time.monotonic() < deadline:
            try:
                value = predicate()
                if value:
                    return value
                if self.node_process is not None:
                    self.node_process.check()
            except NodeProcessError as exc:
                raise (ConfigError if exc.config else AutotuneError)(str(exc)) from None
            if self.executors is not None and self.executors.error is not None:
                raise AutotuneError(f"executor failed: {self.executors.error}")
            self._progress(what)
            time.sleep(0.02)
        raise AutotuneError(f"timed out waiting for {what}")

    def _progress(self, what: str) -> None:
        if self.args.quiet:
            return
        m = self.monitor
        with m.lock:
            status = m.statuses.get(what, {})
            angle = m.latest.get("angle")
            valve = float(m.latest.get("command", 0.0))
        pct = float(status.get("progress", 0.0)) * 100.0
        phase = status.get("phase", status.get("state", ""))
        now = time.monotonic()
        last_phase, last_pct, last_t = self._last_print
        if phase != last_phase or pct >= last_pct + 10.0 or now - last_t > 2.0:
            self._last_print = (phase, pct, now)
            sim = f" t={self.sim.time:7.2f}s" if self.sim else ""
            if "time_left" in status:                # a computation, not the vehicle
                print(f"  [{what:15s}] {phase:9s} {pct:5.1f}%  {status.get('closed_loops')} "
                      f"closed loops simulated, about {status['time_left']} s left",
                      flush=True)
                return
            ang = "   n/a  " if angle is None else f"{float(angle):+.4f}"
            rms = (f"  tracking error so far {float(status['tracking_rms']):.4f} rad rms"
                   if "tracking_rms" in status else "")
            print(f"  [{what:15s}] {phase:9s} {pct:5.1f}%  angle {ang} rad  valve "
                  f"{valve:+.3f}{sim}{rms}", flush=True)

    def _call(self, name: str, request, timeout=10.0):
        client = self.monitor.clients_[name]
        if not client.wait_for_service(timeout_sec=timeout):
            raise AutotuneError(f"service {client.srv_name} not available")
        future = client.call_async(request)
        self._wait(name, future.done, timeout)
        return future.result()

    def _set(self, node: str, **values) -> None:
        future = self.monitor.params[node].set_parameters(
            [Parameter(k, value=v) for k, v in values.items()])
        self._wait(f"{node} parameters", future.done, 10.0)
        for result in future.result().results:
            if not result.successful:
                raise AutotuneError(f"{node} rejected {values}: {result.reason}")

    def _experiment(self, name: str) -> None:
        response = self._call(f"{name[:4]}_start", Trigger.Request())
        if not response.success:
            raise AutotuneError(f"{name} refused to start: {response.message}")
        self._say(f"{name}: started")

        def finished():
            s = self.monitor.statuses.get(name, {})
            return s if s.get("phase") in ("done", "aborted") else None
        status = self._wait(name, finished)
        if status["phase"] == "aborted":
            raise AutotuneError(f"{name} aborted: {status.get('reason') or status['message']}")
        if status.get("warnings"):
            self._say(f"{name}: warning: {status['warnings']}")
        self._say(f"{name}: done")

    def _summary(self, statuses) -> dict:
        def ready():
            s = self.monitor.summary
            return s if s and s.get("status") in statuses else None
        # no wall-clock guess for the search: a busy computer takes longer, and a tuner that
        # dies is caught by the node process check; only --phase-timeout bounds it
        return self._wait("tuner", ready)

    # -------------------------------------------------------------------------------- run
    def run(self) -> AutotuneResult:
        result = AutotuneResult()
        try:
            if not self.simulated and not self.args.yes:
                # before any node exists: nothing on the bus may answer a commander
                raise ConfigError("refusing to move a real vehicle without --yes")
            try:
                self._start()
            except (BagError, ParameterException, ValueError) as exc:
                # a parameter, vehicle config or DBC the nodes refuse, an unwritable output
                # directory (nothing may move that cannot be recorded)
                raise ConfigError(f"cannot start: {one_line(exc)}") from None
            except BusError as exc:
                raise AutotuneError(f"cannot start: {one_line(exc)}") from None
            result.bag = str(self.recorder.path)
            self._wait("angle", lambda: self.node_process.reported("angle"), 20.0)
            self._require_recording()
            self._say(f"autotune on {self.args.interface}:{self.channel}"
                      f"{' (simulated vehicle)' if self.simulated else ''}; bag {result.bag}")
            self._experiment("ramp_experiment")
            deadband = self._summary((TunerStatus.OK, TunerStatus.REJECTED))
            if deadband["status"] != TunerStatus.OK or deadband.get("stage") != "deadband":
                raise AutotuneError(f"deadband identification failed: {deadband['reason']}")
            d = deadband["deadband"]
            self._say(f"deadband from the ramp: d+ {d['d_pos']:.4f}  d- {d['d_neg']:.4f} of V_max "
                      "(the steps' compensation; refined with the steps below)")
            self._set("step_experiment", d_pos=float(d["d_pos"]), d_neg=float(d["d_neg"]))
            self._require_recording()
            self._experiment("step_experiment")
            summary = self._summary((TunerStatus.APPLIED, TunerStatus.APPLY_FAILED,
                                     TunerStatus.REJECTED, TunerStatus.TUNED_NOT_APPLIED))
            result.summary = summary
            if summary["status"] != TunerStatus.APPLIED:
                raise AutotuneError(f"tuning {summary['status']}: {summary['reason']}")
            result.params_file = self.params_file
            self._report_tuning(summary)
            result.ok = True
            if self.args.validation_duration > 0:
                self._require_recording()
                result.validation = self._validate(self.args.validation_duration)
                result.validated = not validation_misses(result.validation)
        except ConfigError as exc:
            result.reason, result.status = str(exc), exc.status
            print(f"autotune: {exc}", file=sys.stderr)
        except AutotuneError as exc:
            result.reason, result.status = str(exc), exc.status
            self._say(f"autotune stopped: {exc}")
        except KeyboardInterrupt:
            result.ok = False            # whatever was tuned, the run did not complete
            result.reason = "interrupted"
            self._say("autotune interrupted: valve to zero, bag finalised")
        finally:
            self.stop()
        try:
            if result.ok:
                validating = self.args.validation_duration > 0
                result.status = NOT_VALIDATED if validating and not result.validated else OK
            if result.bag:
                self._write_summary(result)
                result.report = self._write_report(result)
        finally:
            self.shutdown()
        return result

    def _require_recording(self) -> None:
        """Refuse to move the vehicle for anything that cannot be recorded (disk full, ...)."""
        if not self.recorder.healthy:
            raise AutotuneError(f"cannot record: {self.recorder.last_error}")

    def _report_tuning(self, summary: dict) -> None:
        p, c, d = summary["plant"], summary["controller"], summary["deadband"]
        search = summary.get("search")
        self._say(f"plant: K {p['K']:.4f} (±{p['K_se']:.4f})  tau {p['tau']:.4f} s "
                  f"(±{p['tau_se']:.4f})  theta {p['theta']:.3f} s (±{p['theta_se']:.3f})")
        stops = (f"; stop d+ {d['d_stop_pos']:.4f}  d- {d['d_stop_neg']:.4f}"
                 if "d_stop_pos" in d else "")
        self._say(f"deadband identified: d+ {d['d_pos']:.4f}  d- {d['d_neg']:.4f}{stops} of V_max")
        stops = (f"; stop d+ {c['deadband_stop_pos']:.4f}  d- {c['deadband_stop_neg']:.4f}"
                 if "deadband_stop_pos" in c else "")
        self._say(f"compensator applied: d+ {c['deadband_pos']:.4f}  d- "
                  f"{c['deadband_neg']:.4f}{stops} of V_max, window g {c['g']}")
        source = (f"tuning search around the {summary['rule']} rule"
                  if search and not search["from_rule"] else f"{summary['rule']} rule")
        self._say(f"controller ({source}): order {c['order']}  b0 {c['b0']:.4f}  "
                  f"omega_cl {c['omega_cl']:.3f} rad/s  k_eso {c['k_eso']:.2f}  "
                  f"input_delay {c['input_delay']}")
        if search and not search["from_rule"]:
            rule = search["rule_nrmse"]
            rule = (f"rule {rule:.3f}" if math.isfinite(rule)
                    else "the rule's tuning misses the HFR/saturation limits there")
            self._say(f"tuning search: compensator at {search['deadband_scale']:.3f} x the "
                      f"identified deadband; simulated on {search['n_checked']} tunings x 7 "
                      f"perturbed plants: NRMSE {search['nrmse']:.3f} ({rule}), "
                      f"HFR <= {search['hfr']:.4f}")
        for w in summary.get("warnings", []):
            self._say(f"warning: {w}")

    def _validate(self, duration: float) -> dict:
        self._set("controller", reference_mode="sweep", sweep_duration=float(duration))
        self.monitor.validation = None
        response = self._call("arm", SetBool.Request(data=True))
        if not response.success:
            raise AutotuneError(f"controller refused to arm: {response.message}")
        self._say(f"validation: sine sweep of {duration:.0f} s")

        def disarmed():
            s = self.monitor.statuses.get("controller", {})
            return s if s.get("state") == "disarmed" else None
        status = self._wait("controller", disarmed, self.args.phase_timeout + duration)
        if status.get("reason") != "sweep complete":
            raise AutotuneError(f"validation stopped: {status.get('reason')}")
        validation = self._wait("validation", lambda: self.monitor.validation, 10.0)
        if "error" in validation:
            raise AutotuneError(f"validation: {validation['error']}")
        self._say(f"validation: NRMSE {validation['nrmse']:.3f} (<= {NRMSE_MAX}: "
                  f"{'yes' if validation['nrmse_ok'] else 'no'})  HFR {validation['hfr']:.4f} "
                  f"(<= {HFR_MAX}: {'yes' if validation['hfr_ok'] else 'no'})  at valve limit "
                  f"{100 * validation['saturation']:.1f}% of samples")
        return validation

    def stop(self) -> None:
        """Valve to zero, stop everything, finalise the bag (idempotent): what the run's
        summary and report need, before any node is destroyed (a middleware that fails while
        nodes are destroyed then loses nothing)."""
        if self.bridge is not None:
            self.bridge.close()          # zero current now, ignore later commands
        if self.sim is not None:
            self.sim.stop()
        if self.node_process is not None and not self.node_process.stop(timeout=10.0):
            print("autotune: the node process did not stop; terminated", file=sys.stderr)
        if self.executors is not None:
            for name in self.executors.stop(timeout=10.0):
                print(f"autotune: {name} did not stop", file=sys.stderr)
        if self.recorder is not None:
            self.recorder.close()

    def shutdown(self) -> None:
        """`stop`, then destroy the nodes and shut rclpy's context down (idempotent)."""
        self.stop()
        for name, exc in destroy_nodes(self.nodes):
            print(f"autotune: error while destroying {name}: {exc}", file=sys.stderr)
        self.nodes = []
        rclpy.try_shutdown(context=self.context)

    def _write_summary(self, result: AutotuneResult) -> None:
        out = {"ok": result.ok, "validated": result.validated, "reason": result.reason,
               "params_file": result.params_file,
               "tuning": result.summary, "validation": result.validation}
        try:
            (Path(result.bag) / "autotune_summary.yaml").write_text(
                yaml.safe_dump(out, sort_keys=False))
        except OSError as exc:
            print(f"autotune: cannot write the summary: {exc}", file=sys.stderr)


    def _write_report(self, result: AutotuneResult) -> str:
        """The run report beside the bag, from the bag alone (also after a failed run);
        "" if it cannot be made, which never fails the run."""
        from .report.data import load_report_data
        from .report.render import write_report
        try:
            return str(write_report(load_report_data(result.bag),
                                    Path(result.bag) / "report.html"))
        except Exception as exc:  # the report is an extra: any failure is one line
            print(f"autotune: no report: {one_line(exc)}", file=sys.stderr)
            return ""


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    args = build_parser().parse_args(remove_ros_args(["autotune", *argv])[1:])
    try:
        with StopSignals((signal.SIGTERM,)):     # SIGTERM interrupts a run as Ctrl-C does
            result = Autotune(args, argv).run()
    except ConfigError as exc:                   # refused before anything was built
        print(f"autotune: {exc}", file=sys.stderr)
        return USAGE
    if not args.quiet and result.bag:
        print(f"bag: {result.bag}")
        if result.params_file:
            print(f"controller parameters: {result.params_file}")
        if result.report:
            print(f"report: {result.report}")
    if result.status == NOT_VALIDATED:
        print("autotune: tuned, but the validation sweep missed "
              + "; ".join(validation_misses(result.validation or {}))
              + f" (exit status {NOT_VALIDATED})")
    return result.status


if __name__ == "__main__":
    sys.exit(main())

"""The deployment shape: the launch file, ``python -m`` for every node, parameters as users
write them, and one-line errors with documented exit statuses for every user error."""

from __future__ import annotations

import ast
import importlib
import os
import subprocess
import sys
import types
from pathlib import Path

import pytest
import rclpy
import yaml
from rclpy.context import Context
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions

from steertune_ros import cli
from steertune_ros.nodes.base import SteertuneNode

ROOT = Path(__file__).resolve().parents[2]
LAUNCH = ROOT / "launch" / "steertune.launch.py"
PARAMS = ROOT / "config" / "steertune.yaml"
NODE_MODULES = ("can_bridge", "controller", "ramp_experiment", "step_experiment", "tuner",
                "recorder", "sim_vehicle")


def console_scripts() -> dict:
    """setup.py's console scripts: executable -> module."""
    tree = ast.parse((ROOT / "setup.py").read_text())
    scripts = next(node for node in ast.walk(tree) if isinstance(node, ast.Dict) and any(
        isinstance(k, ast.Constant) and k.value == "console_scripts" for k in node.keys))
    entries = ast.literal_eval(scripts.values[0])
    return {name.strip(): target.split(":")[0].strip()
            for name, target in (entry.split("=") for entry in entries)}


def launch_description():
    """Run the launch file's generate_launch_description against stand-ins of launch and
    launch_ros (not installable from PyPI): what it would start, with which parameters."""
    class Recorded:
        def __init__(self, *args, **kwargs):
            self.args, self.kwargs = args, kwargs

    class Config(Recorded):
        pass

    stubs = {"launch": dict(LaunchDescription=Recorded), "launch.actions": dict(
        DeclareLaunchArgument=Recorded), "launch.substitutions": dict(
        LaunchConfiguration=Config), "launch_ros": {}, "launch_ros.actions": dict(Node=Recorded),
        "ament_index_python.packages": dict(get_package_share_directory=lambda p: str(ROOT))}
    saved = {name: sys.modules.get(name) for name in stubs}
    try:
        for name, attrs in stubs.items():
            module = types.ModuleType(name)
            module.__dict__.update(attrs)
            sys.modules[name] = module
        namespace = {}
        exec(compile(LAUNCH.read_text(), str(LAUNCH), "exec"), namespace)
        return namespace["generate_launch_description"](), Config
    finally:
        for name, module in saved.items():
            if module is None:
                sys.modules.pop(name, None)
            else:
                sys.modules[name] = module


def build_node(module_name: str, name: str, context, tmp_path, channel: str):
    """The SteertuneNode class the module `module_name` defines, built in `context` (the bus
    nodes on a virtual bus, the recorder into `tmp_path`)."""
    module = importlib.import_module(module_name)
    cls = next(v for v in vars(module).values() if isinstance(v, type)
               and issubclass(v, SteertuneNode) and v.__module__ == module.__name__)
    return cls(context=context, parameter_overrides=[
        Parameter("interface", value="virtual"), Parameter("channel", value=channel),
        Parameter("output_dir", value=str(tmp_path))] if name in (
        "can_bridge", "recorder") else [])


@pytest.fixture
def context():
    ctx = Context()
    rclpy.init(args=["--ros-args", "--params-file", str(PARAMS)], context=ctx,
               signal_handler_options=SignalHandlerOptions.NO)
    yield ctx
    rclpy.try_shutdown(context=ctx)


def test_launch_file_starts_every_node_of_the_stack_with_the_params_file(context, tmp_path):
    description, Config = launch_description()
    (items,) = description.args
    arguments = {a.args[0]: a.kwargs["default_value"] for a in items
                 if not hasattr(a, "kwargs") or "package" not in a.kwargs}
    nodes = [a.kwargs for a in items if "package" in a.kwargs]
    assert arguments["params_file"] == os.path.join(str(ROOT), "config", "steertune.yaml")
    scripts = console_scripts()
    names = {n["name"] for n in nodes}
    assert names == {"can_bridge", "recorder", "ramp_experiment", "step_experiment", "tuner",
                     "controller"}
    blocks = yaml.safe_load(PARAMS.read_text())
    for spec in nodes:
        assert spec["package"] == "steertune_ros"
        params, *extra = spec["parameters"]
        assert isinstance(params, Config) and params.args == ("params_file",)
        # the node the executable builds carries the launch name, and declares every
        # parameter the launch file and the params file give it
        node = build_node(scripts[spec["executable"]], spec["name"], context, tmp_path,
                          "launch")
        try:
            assert node.get_name() == spec["name"]
            given = set((blocks.get(spec["name"]) or {}).get("ros__parameters", {}))
            given |= set(blocks["/**"]["ros__parameters"]) & set(
                node.list_parameters([], 0).names)
            for extra_params in extra:
                given |= set(extra_params)
            assert all(node.has_parameter(p) for p in given), \
                (spec["name"], sorted(p for p in given if not node.has_parameter(p)))
        finally:
            node.destroy_node()


@pytest.mark.parametrize("module", NODE_MODULES)
def test_every_node_module_runs_with_python_m(module, tmp_path):
    """``python -m steertune_ros.nodes.<node>`` is the executable: here a bad parameter file
    makes each one exit at once, with the documented status and one line."""
    bad = tmp_path / "bad.yaml"
    bad.write_text("/**:\n  ros__parameters:\n    angle_min: \"left\"\n"
                   "tuner:\n  ros__parameters:\n    g: \"left\"\n"        # (no window there)
                   "recorder:\n  ros__parameters:\n    output_dir: [\"left\"]\n"
                   "sim_vehicle:\n  ros__parameters:\n    v_max_ma: \"left\"\n")
    done = subprocess.run([sys.executable, "-m", f"steertune_ros.nodes.{module}",
                           "--ros-args", "--params-file", str(bad)], cwd=ROOT,
                          capture_output=True, text=True, timeout=60,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert done.returncode == cli.USAGE, done.stdout + done.stderr
    lines = [line for line in done.stderr.splitlines() if not line.startswith("[")]
    assert len(lines) == 1 and "left" in lines[0] and "parameter" in lines[0], done.stderr
    assert "Traceback" not in done.stderr


SIGNALLED_NODE = """
import signal, sys
import rclpy.signals
from rclpy.node import Node
from steertune_ros.nodes.spin import spin_node

phase, signum = sys.argv[1], getattr(signal, sys.argv[2])

class Signalled(Node):
    def __init__(self):
        super().__init__("signalled")
        if phase == "build":
            signal.raise_signal(signum)
        self.create_timer(0.01, self.tick)

    def tick(self):
        print("spinning, rclpy handlers", rclpy.signals.get_current_signal_handlers_options(),
              flush=True)
        signal.raise_signal(signum)

    def destroy_node(self):
        print("destroyed", flush=True)
        super().destroy_node()

sys.exit(spin_node(Signalled))
"""


@pytest.mark.parametrize("signame", ["SIGTERM", "SIGINT"])
@pytest.mark.parametrize("phase", ["spin", "build"])
def test_a_stop_signal_ends_a_node_executable_cleanly(phase, signame):
    """SIGINT and SIGTERM end `spin_node` with status 0 and the node's teardown, through its
    own handlers (rclpy's, which under load miss about one stop in twenty, are not
    installed); a signal while the node is built ends the build."""
    done = subprocess.run([sys.executable, "-c", SIGNALLED_NODE, phase, signame], cwd=ROOT,
                          capture_output=True, text=True, timeout=60,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert done.returncode == cli.OK, done.stdout + done.stderr
    assert "Traceback" not in done.stderr, done.stderr
    if phase == "spin":
        assert done.stdout.splitlines() == [
            f"spinning, rclpy handlers {SignalHandlerOptions.NO}", "destroyed"], done.stdout
    else:
        assert "spinning" not in done.stdout, done.stdout


def test_params_file_restates_the_defaults_within_their_ranges(tmp_path):
    """config/steertune.yaml is a copy of defaults for users to edit: every value it gives is
    the default the node declares (the experiments' come from the core dataclasses, e.g.
    `StepConfig`) and lies in the range its descriptor states."""
    from steertune_ros.core.experiments import RampConfig, SafetyConfig, StepConfig
    from steertune_ros.nodes.experiment_base import SAFETY_PARAMS, ExperimentNode

    ctx = Context()
    rclpy.init(args=[], context=ctx, signal_handler_options=SignalHandlerOptions.NO)
    blocks = yaml.safe_load(PARAMS.read_text())
    scripts = {module.rsplit(".", 1)[-1]: module for module in console_scripts().values()}
    checked = 0
    try:
        for name, block in blocks.items():
            names = NODE_MODULES if name == "/**" else (name,)
            for node_name in names:
                node = build_node(scripts[node_name], node_name, ctx, tmp_path, "yaml")
                try:
                    for param, value in block["ros__parameters"].items():
                        if not node.has_parameter(param):
                            assert name == "/**", (node_name, param)
                            continue
                        assert node.get_parameter(param).value == value, (node_name, param)
                        descriptor = node.describe_parameters([param])[0]
                        for r in [*descriptor.floating_point_range,
                                  *descriptor.integer_range]:
                            assert r.from_value <= value <= r.to_value, (node_name, param)
                        checked += 1
                    if isinstance(node, ExperimentNode):
                        for config, table in ((SafetyConfig, SAFETY_PARAMS),
                                              (node.CONFIG, node.EXPERIMENT_PARAMS)):
                            for param in table:
                                assert node.get_parameter(param).value == getattr(config, param)
                        assert node.CONFIG in (RampConfig, StepConfig)
                finally:
                    node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)
    assert checked >= 20


def test_double_parameters_take_integers(context, tmp_path):
    from steertune_ros.nodes.controller import Controller

    node = Controller(context=context, parameter_overrides=[Parameter("omega_cl", value=2)])
    try:
        value = node.get_parameter("omega_cl").value
        assert value == 2.0 and isinstance(value, float)
        result = node.set_parameters([Parameter("omega_cl", value=3)])[0]
        assert result.successful, result.reason
        assert node.get_parameter("omega_cl").value == 3.0
        # other type errors are still refused
        assert not node.set_parameters([Parameter("omega_cl", value="fast")])[0].successful
        assert not node.set_parameters([Parameter("order", value=1.5)])[0].successful
    finally:
        node.destroy_node()


def test_a_node_refusing_its_parameters_tears_down_nothing_half_built(tmp_path):
    """rclpy destroys a half-built node when its context shuts down: no AttributeError."""
    from steertune_ros.nodes.controller import Controller
    from steertune_ros.nodes.spin import spin_node

    bad = tmp_path / "bad.yaml"
    bad.write_text("controller:\n  ros__parameters:\n    omega_cl: fast\n")
    assert spin_node(Controller, ["x", "--ros-args", "--params-file", str(bad)]) == cli.USAGE

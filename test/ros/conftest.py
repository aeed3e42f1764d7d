"""Fixtures for the rclpy tests: a private context per test, background executors, CAN channels.

Every test in this directory is marked ``ros`` (it starts rclpy), so ``-m "not ros"`` runs the
plain-Python suite alone. Run these inside a private network namespace, e.g.
``tools/netns-exec .venv/bin/python -m pytest test/ros`` from the project root.
"""

from __future__ import annotations

import math
import threading
import time
import uuid
from pathlib import Path

import pytest
import rclpy
import yaml
from rclpy.context import Context
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

from steertune_ros.config_paths import config_file

_HERE = Path(__file__).resolve().parent
DATA = _HERE.parent / "data"
GOLDEN_SEED = 7
"""The vehicles' seed in the golden bags (`tools/make_golden_bags`)."""


ROUNDING = 1e-9
"""Relative difference a float may show between two runs of the same code and seed on
different computers: BLAS and numpy pick their kernels by CPU (AVX2, AVX-512), whose last bits
differ. Every other value (int, bool, string, structure) must be equal."""


def assert_equal_to_rounding(new, old, where: str = "") -> None:
    """``new`` equals ``old`` (nested dicts and lists) up to `ROUNDING` in every float."""
    if isinstance(old, dict):
        assert isinstance(new, dict) and new.keys() == old.keys(), where
        for key in old:
            assert_equal_to_rounding(new[key], old[key], f"{where}.{key}")
    elif isinstance(old, list):
        assert isinstance(new, list) and len(new) == len(old), where
        for i, (a, b) in enumerate(zip(new, old)):
            assert_equal_to_rounding(a, b, f"{where}[{i}]")
    elif isinstance(old, float) and type(new) in (float, int):
        assert math.isclose(new, old, rel_tol=ROUNDING, abs_tol=1e-12) or (
            math.isnan(new) and math.isnan(old)), (where, new, old)
    else:
        assert type(new) is type(old) and new == old, (where, new, old)


def recorded_summary(golden: str) -> dict:
    """The golden bag's autotune summary."""
    return yaml.safe_load((DATA / golden / "autotune_summary.yaml").read_text())


def assert_tunes_as_recorded(summary: dict, golden: str) -> None:
    """A run's tuning (autotune's summary) equals the golden bag's recorded one, to rounding:
    deadband, plant, controller and search."""
    recorded = recorded_summary(golden)["tuning"]
    for key in ("deadband", "plant", "controller", "search"):
        assert_equal_to_rounding(summary[key], recorded[key], key)


QUICK_EXPERIMENTS = {"ramp_experiment": {"slope": 0.06},
                     "step_experiment": {"repeats": 2, "repeats_max": 2, "wave": False}}
"""Experiment parameters for the runs whose tuning a test does not check (a signal, a full disk,
the installed executable): a ramp four times as steep and two steps per direction, no square
wave. The default simulated vehicle is still identified and tuned, on less than half the
simulated time."""


def quick_params_file(directory: Path, base: Path | None = None) -> Path:
    """Write the params file `base` (default: the project's ``config/steertune.yaml``) with
    `QUICK_EXPERIMENTS` into `directory`; return its path."""
    base = config_file("steertune.yaml") if base is None else base
    params = yaml.safe_load(Path(base).read_text())
    for node, values in QUICK_EXPERIMENTS.items():
        params[node]["ros__parameters"].update(values)
    path = Path(directory) / "quick_experiments.yaml"
    path.write_text(yaml.safe_dump(params, sort_keys=False))
    return path


def pytest_collection_modifyitems(config, items):
    """Mark the tests of this directory (and only those) with ``ros``."""
    for item in items:
        path = Path(str(getattr(item, "path", item.fspath))).resolve()
        if _HERE == path.parent or _HERE in path.parents:
            item.add_marker(pytest.mark.ros)


class Spinner:
    """A SingleThreadedExecutor spinning some nodes in a daemon thread."""

    def __init__(self, context: Context, nodes):
        self.executor = SingleThreadedExecutor(context=context)
        for node in nodes:
            self.executor.add_node(node)
        self.error = None
        self._thread = threading.Thread(target=self._run, name="test-executor", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        try:
            self.executor.spin()
        except ExternalShutdownException:
            pass
        except Exception as exc:  # noqa: BLE001 - surfaced by RosHarness.wait_for
            self.error = exc

    def stop(self) -> None:
        """Stop spinning and join the thread (idempotent)."""
        self.executor.shutdown(timeout_sec=2.0)
        self._thread.join(timeout=5.0)
        assert not self._thread.is_alive(), "executor thread did not stop"


class RosHarness:
    """Build nodes in one private context, spin them, wait for conditions, tear down in order."""

    def __init__(self, context: Context):
        self.context = context
        self.nodes = []
        self.spinners = []

    def node(self, cls, *args, params=None, **kwargs):
        """Build ``cls(*args, context=..., parameter_overrides=[Parameter(k, value=v), ...])``."""
        from rclpy.parameter import Parameter

        overrides = [Parameter(k, value=v) for k, v in (params or {}).items()]
        node = cls(*args, context=self.context, parameter_overrides=overrides, **kwargs)
        self.nodes.append(node)
        return node

    def plain_node(self, name: str):
        """Build a bare rclpy Node (publishers, subscriptions and clients of the test)."""
        from rclpy.node import Node

        node = Node(name, context=self.context)
        self.nodes.append(node)
        return node

    def spin(self, *nodes) -> Spinner:
        """Spin `nodes` on a SingleThreadedExecutor in a background thread."""
        spinner = Spinner(self.context, nodes)
        self.spinners.append(spinner)
        return spinner

    def check(self) -> None:
        """Raise if a background executor died."""
        for spinner in self.spinners:
            if spinner.error is not None:
                raise AssertionError(f"executor raised {spinner.error!r}") from spinner.error

    def wait_for(self, predicate, what: str, timeout: float = 10.0, interval: float = 0.005):
        """Poll `predicate` until it returns a truthy value; fail saying `what` was awaited."""
        return wait_for(predicate, what, timeout, interval, check=self.check)

    def call(self, client, request, timeout: float = 10.0):
        """Call a service from the test thread (the client's node must be spinning)."""
        self.wait_for(lambda: client.service_is_ready(), f"service {client.srv_name}", timeout)
        future = client.call_async(request)
        self.wait_for(future.done, f"response of {client.srv_name}", timeout)
        return future.result()

    def close(self) -> None:
        for spinner in self.spinners:
            spinner.stop()
        self.spinners = []
        for node in reversed(self.nodes):
            node.destroy_node()
        self.nodes = []


def wait_for(predicate, what: str, timeout: float = 10.0, interval: float = 0.005, check=None):
    """Poll `predicate` (wall clock, generous timeout) until truthy and return its value."""
    return _poll(predicate, lambda: None, what, timeout, check, interval,
                 f"timed out after {timeout:.0f} s")


def wait_progressing(predicate, progress, what: str, stall: float, check=None,
                     interval: float = 0.005):
    """Poll `predicate` until truthy and return its value, for as long as `progress()` keeps
    changing: fail once it stayed the same for `stall` wall seconds (a hang), never because
    the machine runs slowly."""
    return _poll(predicate, progress, what, stall, check, interval,
                 f"no progress for {stall:.0f} s")


def _poll(predicate, progress, what, stall, check, interval, failure):
    seen, since = progress(), time.monotonic()
    while True:
        if check is not None:
            check()
        value = predicate()
        if value:
            return value
        now = progress()
        if now != seen:
            seen, since = now, time.monotonic()
        elif time.monotonic() - since > stall:
            raise AssertionError(f"{failure} waiting for {what}")
        time.sleep(interval)


@pytest.fixture
def ros_context():
    """A private rclpy Context, initialised for this test and shut down after it."""
    context = Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    try:
        yield context
    finally:
        rclpy.try_shutdown(context=context)


@pytest.fixture
def ros(ros_context):
    """A RosHarness on the test's private context (executors stopped, nodes destroyed after)."""
    harness = RosHarness(ros_context)
    try:
        yield harness
    finally:
        harness.close()


@pytest.fixture
def can_channel():
    """A python-can 'virtual' channel name no other test uses."""
    return f"steertune_test_{uuid.uuid4().hex[:12]}"

"""Nodes of the stack in a process of their own, started and stopped by the process that owns the
CAN bus.

autotune runs the bus side (simulated vehicle, CAN bridge, recorder) in its own process: the
python-can ``virtual`` bus exists only inside one process, and its ``main(argv)`` must let a
caller put a simulated vehicle on a channel of its own process. The experiment, controller and
tuner nodes talk only over ROS topics, services and parameters, so they run here, in a child
process, as they would under ``ros2 launch``. Two processes means two interpreters: the
recorder's work on every sample no longer waits for the GIL behind the control step
(``bench/bench_autotune.py``).

The child reports over a pipe: ``built`` once every node is built (its parameters taken),
``ready`` once each of its endpoints named in ``expect`` is
matched to enough peers (a reliable volatile message sent before the match would be lost, and in
lockstep simulation a lost valve command stops simulated time), ``angle`` once every node that
waits for an angle sample has one, ``config_error`` when a node refused its parameters (one
line, no traceback), ``error`` when building or spinning failed otherwise. It stops on
``stop``, on the end of the pipe (its parent died, even by ``kill -9``, or exited without
stopping it) and on SIGTERM; it ignores SIGINT, which the parent handles (valve to zero
first). Stopping destroys its nodes, so a running experiment aborts and commands zero.
"""

from __future__ import annotations

import atexit
import multiprocessing
import signal
import time
import traceback

import rclpy
from rclpy.context import Context
from rclpy.exceptions import ParameterException
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions

from ..cli import one_line
from .spin import ExecutorThreads, StopSignals, destroy_nodes

__all__ = ["NodeProcess", "NodeProcessError", "endpoints_matched"]


class NodeProcessError(RuntimeError):
    """The node process failed to start, died or reported an error.

    `config` is True when a node refused its parameters (a configuration error).
    """

    def __init__(self, message: str, config: bool = False):
        super().__init__(message)
        self.config = config


def endpoints_matched(nodes, expect: dict) -> bool:
    """True when every endpoint of `nodes` on a topic of `expect` has the matched peers it needs.

    `expect` maps ``("pub", topic)`` to the subscriptions each publisher on `topic` must be
    matched to, and ``("sub", topic)`` to the publishers each subscription must be matched to.
    """
    for node in nodes:
        for pub in node.publishers:
            if pub.get_subscription_count() < expect.get(("pub", pub.topic_name), 0):
                return False
        for sub in node.subscriptions:
            if sub.get_publisher_count() < expect.get(("sub", sub.topic_name), 0):
                return False
    return True


def _serve(conn, init_args, groups, expect, timeout) -> None:
    """The node process (see the module docstring): Ctrl-C is the parent's to handle, SIGTERM
    interrupts."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    with StopSignals((signal.SIGTERM,)):
        _serve_nodes(conn, init_args, groups, expect, timeout)


def _serve_nodes(conn, init_args, groups, expect, timeout) -> None:
    """Build, spin and tear down the node groups, reporting to the parent over `conn`."""
    context = Context()
    nodes, executors = [], None
    building = ""                         # the node being built, for an error message
    try:
        rclpy.init(args=init_args, context=context,
                   signal_handler_options=SignalHandlerOptions.NO)
        built = []
        for group in groups:
            built.append([])
            for cls, overrides in group:
                building = cls.__name__
                node = cls(context=context, parameter_overrides=[
                    Parameter(name, value=value) for name, value in overrides])
                nodes.append(node)
                built[-1].append(node)
        building = ""
        conn.send(("built", ""))
        executors = ExecutorThreads(context, built, name="node_process")
        deadline = time.monotonic() + timeout
        state = "matching"
        while True:
            if executors.error is not None:
                raise executors.error
            if state == "matching" and endpoints_matched(nodes, expect):
                conn.send(("ready", ""))
                state = "angle"
            elif state == "angle" and all(getattr(n, "has_angle", True) for n in nodes):
                conn.send(("angle", ""))
                state = "running"
            elif state == "matching" and time.monotonic() > deadline:
                raise NodeProcessError(f"endpoints not matched within {timeout:g} s")
            if conn.poll(0.01):
                conn.recv()               # "stop" (EOFError: the parent is gone)
                break
    except (EOFError, OSError, KeyboardInterrupt):
        pass
    except (ParameterException, ValueError) as exc:     # a parameter or configuration
        try:
            conn.send(("config_error", f"{building + ': ' if building else ''}{one_line(exc)}"))
        except (OSError, ValueError):
            pass
    except Exception as exc:  # noqa: BLE001 - everything goes back to the parent
        traceback.print_exc()             # the whole story on stderr, the gist to the parent
        try:
            conn.send(("error", f"{type(exc).__name__}: {exc}"))
        except (OSError, ValueError):
            pass
    finally:
        if executors is not None:
            executors.stop(timeout=5.0)
        destroy_nodes(nodes)
        rclpy.try_shutdown(context=context)
        conn.close()


class NodeProcess:
    """A child process that builds and spins groups of nodes until told to end.

    Parameters
    ----------
    init_args : list of str
        rclpy init arguments (``--ros-args`` with a params file, remappings...).
    groups : list of list of (type, list of (str, value))
        Nodes by executor: each node as its class (importable: the child imports it by name)
        and its parameter overrides. Each group is spun by an executor thread of its own.
    expect : dict
        ``{("pub" | "sub", topic): n}``: the process reports ``ready`` once each of its
        publishers (subscriptions) on that topic is matched to at least n subscriptions
        (publishers).
    match_timeout : float
        Longest wait for the matches [s]; then the process reports an error.
    """

    def __init__(self, init_args, groups, expect: dict, match_timeout: float = 30.0,
                 name: str = "steertune-nodes"):
        ctx = multiprocessing.get_context("spawn")
        self._conn, child = ctx.Pipe()
        # Not a daemon: the tuner starts its search in a process of its own.
        self._proc = ctx.Process(target=_serve, name=name, daemon=False,
                                 args=(child, list(init_args), groups, dict(expect),
                                       float(match_timeout)))
        self._proc.start()
        child.close()
        self._seen = set()        # the kinds of report received
        self._stopping = False    # stop() called: the process ending is no failure
        self.error = None
        self.config = False       # the error is a configuration error
        # At exit multiprocessing joins the child, which ends when the pipe does: close the
        # pipe first (atexit runs this before multiprocessing's hook, registered earlier),
        # so an owner that never called stop() cannot hang its own exit.
        atexit.register(self._conn.close)

    def _poll(self) -> None:
        try:
            while self._conn.poll():
                kind, text = self._conn.recv()
                if kind in ("error", "config_error"):
                    self.error = text
                    self.config = kind == "config_error"
                self._seen.add(kind)
        except (EOFError, OSError):
            pass
        if self.error is None and not self._stopping and not self._proc.is_alive():
            self.error = f"node process ended (exit code {self._proc.exitcode})"

    def check(self) -> None:
        """Raise NodeProcessError if the process failed or died."""
        self._poll()
        if self.error is not None:
            raise NodeProcessError(self.error, self.config)

    @property
    def pid(self):
        """The child's process id (for ``top -H -p``, ``/proc``)."""
        return self._proc.pid

    def reported(self, kind: str) -> bool:
        """True once the process reported `kind` ("ready", "angle"); raises on a failure."""
        self.check()
        return kind in self._seen

    def stop(self, timeout: float = 10.0) -> bool:
        """Stop the process (idempotent); False if it had to be terminated."""
        self._stopping = True
        if self._proc.is_alive():
            try:
                self._conn.send(("stop", ""))
            except (OSError, ValueError):
                pass
            self._proc.join(timeout)
        clean = not self._proc.is_alive()
        if not clean:
            self._proc.terminate()
            self._proc.join(5.0)
        self._conn.close()
        atexit.unregister(self._conn.close)
        return clean

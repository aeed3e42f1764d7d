"""Spinning nodes: the ``main(args=None)`` body every node executable shares, and the executor
threads of the in-process runs (autotune, replay)."""

from __future__ import annotations

import signal
import sys
import threading

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

from ..cli import NO_RESULT, OK, USAGE, one_line
from ..thread_names import name_os_thread

__all__ = ["spin_node", "ExecutorThreads", "destroy_nodes", "StopSignals", "STOP_SIGNALS",
           "STOP_POLL"]

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
STOP_POLL = 0.1
"""Longest an idle node's executor waits before it looks at `STOP_SIGNALS` again [s, wall
clock]: how soon a node stops, not a limit on anything it computes."""


class ExecutorThreads:
    """Groups of nodes, each group spun by a SingleThreadedExecutor of its own in a daemon thread.

    An exception that ends a spin is kept in `error` for the owner to surface.
    """

    def __init__(self, context, groups, name: str = "executor"):
        self.error = None
        self._executors = []
        self._threads = []
        for i, nodes in enumerate(groups):
            executor = SingleThreadedExecutor(context=context)
            for node in nodes:
                executor.add_node(node)
            self._executors.append(executor)
            self._threads.append(threading.Thread(target=self._spin, args=(executor,),
                                                  name=f"{name}{i}", daemon=True))
        for thread in self._threads:
            thread.start()

    def _spin(self, executor) -> None:
        name_os_thread()
        try:
            executor.spin()
        except ExternalShutdownException:
            pass
        except Exception as exc:  # noqa: BLE001 - surfaced through `error`
            self.error = exc

    def stop(self, timeout: float = 10.0) -> list:
        """Shut the executors down and join their threads (idempotent).

        Returns the names of the threads still running after `timeout`.
        """
        for executor in self._executors:
            executor.shutdown(timeout_sec=timeout)
        for thread in self._threads:
            thread.join(timeout=timeout)
        stuck = [thread.name for thread in self._threads if thread.is_alive()]
        self._executors, self._threads = [], []
        return stuck


def destroy_nodes(nodes) -> list:
    """Destroy `nodes` in reverse order, going on past failures; return (name, error) pairs."""
    errors = []
    for node in reversed(list(nodes)):
        try:
            node.destroy_node()
        except Exception as exc:  # noqa: BLE001 - keep tearing down the rest
            errors.append((node.get_name(), exc))
    return errors


class StopSignals:
    """Stop signals (default SIGINT and SIGTERM) as Python handlers, while in the block, in the
    main thread (elsewhere the handlers stay as they are).

    rclpy's own handlers (C, `rclpy.init`'s default) shut the context down from a thread of
    their own and wake the executor; under load they miss about one stop in twenty, and the
    executor waits on with the process running. These handlers record the signal in
    `received`, and while `interrupting` raise KeyboardInterrupt where the main thread is:
    that ends work blocked on, say, a bus. A node executable's spin loop (`spin_node`), which
    wakes at least every `STOP_POLL`, turns `interrupting` off and ends on `received`, so that
    later signals cannot cut its teardown short; autotune and its node process keep it on.
    """

    def __init__(self, signals=STOP_SIGNALS) -> None:
        self.received = threading.Event()
        self.interrupting = True
        self._signals = tuple(signals)
        self._previous = {}

    def __enter__(self) -> "StopSignals":
        if threading.current_thread() is threading.main_thread():
            for signum in self._signals:
                self._previous[signum] = signal.signal(signum, self._on_signal)
        return self

    def __exit__(self, *exc) -> None:
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)

    def _on_signal(self, signum, frame) -> None:
        self.received.set()
        if self.interrupting:
            raise KeyboardInterrupt


def _spin_until_stopped(node, stop: threading.Event) -> None:
    """Spin `node` until `stop` is set or its context is shut down."""
    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    try:
        while not stop.is_set() and node.context.ok():
            executor.spin_once(timeout_sec=STOP_POLL)
    finally:
        executor.shutdown(timeout_sec=0.0)


def spin_node(factory, args=None) -> int:
    """Init rclpy, build the node with `factory`, spin until SIGINT, SIGTERM or shutdown, clean
    up.

    Returns an exit status of `cli`: a params file rcl cannot parse, a parameter value of the
    wrong type or out of range, or a configuration the node refuses is `cli.USAGE`; a bus or
    device failure `cli.NO_RESULT`. Each is one line on stderr. A stop signal is `cli.OK`.
    """
    name = getattr(factory, "__name__", "node")
    node = None
    status = OK
    with StopSignals() as signals:
        try:
            try:
                rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
            except RuntimeError as exc:  # rcl: an unreadable params file, malformed --ros-args
                print(f"{name}: {one_line(exc)}", file=sys.stderr)
                return USAGE
            node = factory()
            on_spin = getattr(node, "on_spin", None)     # e.g. the simulated vehicle's loop
            if on_spin is not None:
                on_spin()
            signals.interrupting = False
            _spin_until_stopped(node, signals.received)
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        except (ParameterException, ValueError) as exc:    # a parameter or configuration
            print(f"{name}: {one_line(exc)}", file=sys.stderr)
            status = USAGE
        except RuntimeError as exc:                         # the bus or a device
            print(f"{name}: {one_line(exc)}", file=sys.stderr)
            status = NO_RESULT
        finally:
            signals.interrupting = False
            if node is not None:
                node.destroy_node()
            rclpy.try_shutdown()
    return status

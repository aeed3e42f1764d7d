"""Spinning nodes: the ``main(args=None)`` body every node executable shares, and the executor
threads of the in-process runs (autotune, replay)."""

from __future__ import annotations

import sys
import threading

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

from ..cli import NO_RESULT, OK, USAGE, one_line

__all__ = ["spin_node", "ExecutorThreads", "destroy_nodes"]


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


def spin_node(factory, args=None) -> int:
    """Init rclpy, build the node with `factory`, spin until Ctrl-C or shutdown, clean up.

    Returns an exit status of `cli`: a params file rcl cannot parse, a parameter value of the
    wrong type or out of range, or a configuration the node refuses is `cli.USAGE`; a bus or
    device failure `cli.NO_RESULT`. Each is one line on stderr.
    """
    name = getattr(factory, "__name__", "node")
    try:
        rclpy.init(args=args)
    except RuntimeError as exc:      # rcl: an unreadable params file, malformed --ros-args
        print(f"{name}: {one_line(exc)}", file=sys.stderr)
        return USAGE
    node = None
    status = OK
    try:
        node = factory()
        on_spin = getattr(node, "on_spin", None)     # e.g. the simulated vehicle's loop
        if on_spin is not None:
            on_spin()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ParameterException, ValueError) as exc:    # a parameter or configuration
        print(f"{name}: {one_line(exc)}", file=sys.stderr)
        status = USAGE
    except RuntimeError as exc:                         # the bus or a device
        print(f"{name}: {one_line(exc)}", file=sys.stderr)
        status = NO_RESULT
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return status

"""The ``main(args=None)`` body every node executable shares."""

from __future__ import annotations

import rclpy
from rclpy.executors import ExternalShutdownException

__all__ = ["spin_node"]


def spin_node(factory, args=None) -> int:
    """Init rclpy, build the node with `factory`, spin until Ctrl-C or shutdown, clean up."""
    rclpy.init(args=args)
    node = None
    try:
        node = factory()
        start = getattr(node, "start_background", None)
        if start is not None:
            start()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ValueError, RuntimeError) as exc:  # configuration and bus errors: say why, exit 1
        print(f"{getattr(factory, '__name__', 'node')}: {exc}")
        return 1
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0

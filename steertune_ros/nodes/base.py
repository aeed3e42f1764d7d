"""What every node of the package shares: numbers as a user writes them, the descriptor of a
bounded double parameter, and a safe teardown.

* A double parameter takes an integer (``omega_cl: 2`` in a params file, ``ros2 param set
  /controller omega_cl 2``): rclpy would refuse both, a params file with a traceback while the
  node is built.
* ``destroy_node`` runs the node's `teardown` (valve to zero, bag finalised, bus released) only
  once the node was completely built: rclpy destroys a node whose constructor failed (a bad
  parameter value) when its context shuts down, and a half-built node has nothing to tear down.
"""

from __future__ import annotations

from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor
from rclpy.node import Node
from rclpy.parameter import Parameter

__all__ = ["SteertuneNode", "float_descriptor"]


def float_descriptor(description: str, lo: float, hi: float, *,
                     read_only: bool = False) -> ParameterDescriptor:
    """The descriptor of a double parameter in [lo, hi] (rclpy refuses values outside)."""
    return ParameterDescriptor(description=description, read_only=read_only,
                               floating_point_range=[FloatingPointRange(from_value=lo,
                                                                        to_value=hi)])


def _as_double(param: Parameter, expected) -> Parameter:
    """`param` as a DOUBLE if it is an INTEGER where `expected` is a double (else `param`)."""
    if param.type_ == Parameter.Type.INTEGER and expected == Parameter.Type.DOUBLE:
        return Parameter(param.name, Parameter.Type.DOUBLE, float(param.value))
    return param


class SteertuneNode(Node):
    """A Node whose double parameters accept integers, and whose teardown is construction-safe.

    Subclasses call ``self.built()`` at the end of their ``__init__`` and put what
    ``destroy_node`` must do in `teardown`.
    """

    def __init__(self, node_name: str, **kwargs):
        self._built = False
        super().__init__(node_name, **kwargs)
        self.add_pre_set_parameters_callback(self._integers_as_doubles)

    def declare_parameter(self, name, value=None, descriptor=None, ignore_override=False):
        override = self._parameter_overrides.get(name)
        if override is not None and isinstance(value, float) and not isinstance(value, bool):
            self._parameter_overrides[name] = _as_double(override, Parameter.Type.DOUBLE)
        return super().declare_parameter(name, value, descriptor, ignore_override)

    def _integers_as_doubles(self, params: list) -> list:
        return [_as_double(p, self.get_parameter(p.name).type_) if self.has_parameter(p.name)
                else p for p in params]

    def built(self) -> None:
        """Mark the node completely built: from now on `destroy_node` runs `teardown`."""
        self._built = True

    def teardown(self) -> None:
        """What destroying the node must do first (subclasses: zero the valve, close files)."""

    def destroy_node(self):
        if self._built:
            self.teardown()
        return super().destroy_node()

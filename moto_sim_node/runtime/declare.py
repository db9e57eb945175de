"""
Declare a node's parameters from a table of :mod:`moto_sim_node.runtime.parameters` in one call.

A row is ``(name, default, description, (lo, hi) or None, read_only)``. Each parameter gets a
typed default and a ``ParameterDescriptor`` with the description (which names the unit), a
``FloatingPointRange`` or ``IntegerRange`` where the row has a range, and ``read_only``
(CONVENTIONS.md item 10). A wrong type or an out-of-range override becomes
:class:`~moto_sim_node.errors.StartupError` naming the parameter, which
:func:`moto_sim_node.runtime.start.run_node` turns into one ``cannot start`` line.
"""

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rcl_interfaces.msg import ParameterType
from rclpy.exceptions import InvalidParameterTypeException, ParameterException
from rclpy.parameter import Parameter

from ..errors import StartupError

__all__ = ['declare_string_array', 'declare_table']


def declare_table(node, table) -> dict:
    """
    Declare every parameter of ``table`` on ``node``; return ``{name: value}``.

    :param node: an rclpy node
    :param table: rows ``(name, default, description, range, read_only)``
    :raises StartupError: an override of the wrong type or outside the range (named)
    """
    values = {}
    for name, default, text, rng, read_only in table:
        desc = ParameterDescriptor(description=text, read_only=read_only)
        if rng is not None and isinstance(default, float):
            desc.floating_point_range = [FloatingPointRange(
                from_value=float(rng[0]), to_value=float(rng[1]), step=0.0)]
        elif rng is not None:
            desc.integer_range = [IntegerRange(from_value=int(rng[0]), to_value=int(rng[1]),
                                               step=1)]
        try:
            values[name] = node.declare_parameter(name, default, desc).value
        except InvalidParameterTypeException as exc:
            hint = ' (write floating-point values with a decimal point, e.g. 100.0)' \
                if isinstance(default, float) else ''
            raise StartupError(name, f'{exc}{hint}') from None
        except ParameterException as exc:
            raise StartupError(name, str(exc)) from None
    return values


def declare_string_array(node, name, description):
    """
    Declare a string-array parameter whose default is the empty list.

    rclpy infers BYTE_ARRAY from a ``[]`` default, so the parameter is declared by type and
    set to ``[]`` when no override gave it a value.

    :param node: the node
    :param name: parameter name
    :param description: parameter description
    :returns: the value, a list of strings
    """
    desc = ParameterDescriptor(description=description,
                               type=ParameterType.PARAMETER_STRING_ARRAY)
    value = node.declare_parameter(name, Parameter.Type.STRING_ARRAY, desc).value
    if value is None:
        node.set_parameters([Parameter(name, Parameter.Type.STRING_ARRAY, [])])
        value = []
    return [str(v) for v in value]

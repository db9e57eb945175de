"""
Declare a node's parameters from a table of :mod:`moto_sim_node.runtime.parameters` in one call.

Every node of the package declares its parameters here, and only here. A row is
``(name, default, description, (lo, hi) or None, read_only)`` or
``(..., read_only, choices)``. Each parameter gets a typed default (a ``list`` default is a
string array, ``[]`` included) and a ``ParameterDescriptor`` with the description (which names
the unit), a ``FloatingPointRange`` or ``IntegerRange`` where the row has a range,
``additional_constraints`` ``one of: ...`` where it has choices, and ``read_only``
(CONVENTIONS.md item 10). A wrong type, an out-of-range override or a value outside the
choices becomes :class:`~moto_sim_node.errors.StartupError` naming the parameter, which
:func:`moto_sim_node.runtime.start.run_node` (or the tool's ``main()``) turns into one line.
"""

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rcl_interfaces.msg import ParameterType
from rclpy.exceptions import InvalidParameterTypeException, ParameterException
from rclpy.parameter import Parameter

from ..errors import StartupError

__all__ = ['declare_table']

_FLOAT_HINT = ' (write floating-point values with a decimal point, e.g. 100.0)'


def _descriptor(row, read_only_note: str) -> ParameterDescriptor:
    name, default, text, rng, read_only, *choices = row
    desc = ParameterDescriptor(description=text + (read_only_note if read_only else ''),
                               read_only=read_only)
    if rng is not None and isinstance(default, float):
        desc.floating_point_range = [FloatingPointRange(
            from_value=float(rng[0]), to_value=float(rng[1]), step=0.0)]
    elif rng is not None:
        desc.integer_range = [IntegerRange(from_value=int(rng[0]), to_value=int(rng[1]),
                                           step=1)]
    if choices:
        desc.additional_constraints = 'one of: ' + ', '.join(choices[0])
    return desc


def _declare_string_array(node, name: str, default: list, desc: ParameterDescriptor) -> list:
    """
    Declare a string-array parameter; return its value as a list of strings.

    rclpy infers BYTE_ARRAY from a ``[]`` default, so such a parameter is declared by type
    and set to ``[]`` when no override gave it a value (read-only only after that).
    """
    if default:
        value = node.declare_parameter(name, list(default), desc).value
        return [str(v) for v in value]
    read_only = desc.read_only
    desc.read_only = False
    desc.type = ParameterType.PARAMETER_STRING_ARRAY
    value = node.declare_parameter(name, Parameter.Type.STRING_ARRAY, desc).value
    if value is None:
        node.set_parameters([Parameter(name, Parameter.Type.STRING_ARRAY, [])])
        value = []
    if read_only:
        desc.read_only = True
        node.set_descriptor(name, desc)
    return [str(v) for v in value]


def declare_table(node, table, *, read_only_note: str = '') -> dict:
    """
    Declare every parameter of ``table`` on ``node``; return ``{name: value}``.

    :param node: an rclpy node
    :param table: rows ``(name, default, description, range, read_only[, choices])``
    :param read_only_note: appended to the description of each read-only parameter
    :raises StartupError: an override of the wrong type, outside the range or not one of the
        choices (named)
    """
    values = {}
    for row in table:
        name, default = row[0], row[1]
        desc = _descriptor(row, read_only_note)
        try:
            if isinstance(default, (list, tuple)):
                values[name] = _declare_string_array(node, name, default, desc)
            else:
                values[name] = node.declare_parameter(name, default, desc).value
        except InvalidParameterTypeException as exc:
            hint = _FLOAT_HINT if isinstance(default, float) else ''
            raise StartupError(name, f'{exc}{hint}') from None
        except ParameterException as exc:
            raise StartupError(name, str(exc)) from None
        choices = row[5] if len(row) > 5 else None
        if choices and values[name] not in choices:
            raise StartupError(name, f'must be one of {list(choices)}, got {values[name]!r}')
    return values

"""The nodes' parameters in ROS: descriptors built from ``params_schema``, declared with one-line errors.

A floating-point parameter also takes an integer (``ros2 param set /plant voltage_limit 10``,
``-p voltage_limit:=10``): it is declared with ``dynamic_typing`` and an integer becomes the
float before the node uses it (at run time in a pre-set callback, so the parameter stays a
double). The nodes' own range checks refuse what is not a number."""

from __future__ import annotations

import re
from collections.abc import Callable
from typing import Any

from . import ensure_ament_environment

ensure_ament_environment()

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType  # noqa: E402
from rclpy.exceptions import (  # noqa: E402
    InvalidParameterValueException,
    ParameterException,
    ParameterUninitializedException,
)
from rclpy.node import Node  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402

from .. import params_schema as schema  # noqa: E402
from ..errors import RockerBogieError  # noqa: E402

TYPES = {str: ParameterType.PARAMETER_STRING, bool: ParameterType.PARAMETER_BOOL, int: ParameterType.PARAMETER_INTEGER,
         float: ParameterType.PARAMETER_DOUBLE, list: ParameterType.PARAMETER_INTEGER_ARRAY}


def descriptor(o: schema.Option, typed: bool = True) -> ParameterDescriptor:
    """The descriptor of a schema option: description (with the unit) and read-only flag; ``typed``: also its
    type and range (else rclpy types it from the default, and the node checks the range itself)."""
    d = ParameterDescriptor(description=schema.describe(o), read_only=o.read_only)
    if is_float(o):  # an integer is accepted too (see the module's docstring)
        d.dynamic_typing = True
    if not typed:
        return d
    if not is_float(o):
        d.type = TYPES[type(o.default)]
    if o.lo is not None and o.hi is not None and o.integer:
        d.integer_range = [IntegerRange(from_value=int(o.lo), to_value=int(o.hi), step=1)]
    elif o.lo is not None and o.hi is not None:
        d.floating_point_range = [FloatingPointRange(from_value=float(o.lo), to_value=float(o.hi), step=0.0)]
    return d


def is_float(o: schema.Option) -> bool:
    return type(o.default) is float


def as_float(o: schema.Option, value: Any) -> Any:
    """An integer given to a floating-point option as that float; any other value unchanged."""
    return float(value) if is_float(o) and isinstance(value, int) and not isinstance(value, bool) else value


def integers_as_floats(table: dict[str, schema.Option]) -> Callable[[list[Parameter]], list[Parameter]]:
    """A pre-set-parameters callback: integers given to floating-point parameters become doubles."""
    def convert(changes: list[Parameter]) -> list[Parameter]:
        return [Parameter(p.name, Parameter.Type.DOUBLE, as_float(table[p.name], p.value))
                if p.name in table and p.type_ is Parameter.Type.INTEGER and is_float(table[p.name]) else p
                for p in changes]
    return convert


def declare_problem(table: dict[str, schema.Option], name: str, exc: ParameterException) -> str:
    """One line for a value rclpy refused while declaring ``name`` (out of its range, or of the wrong type)."""
    text = (str(exc.args[0]) if exc.args else str(exc)).removesuffix(f": {name}")
    if isinstance(exc, InvalidParameterValueException) and table[name].ranged:
        found = re.search(r"value \((.*?)\) for parameter", text)
        shown = found.group(1) if found else "?"
        return f"parameter '{name}' = {shown} is out of range {schema.range_text(table[name])}"
    return f"parameter '{name}': {text}"


def declare_all(node: Node, parameters: dict[str, tuple[Any, ParameterDescriptor]], table: dict[str, schema.Option],
                error: type[RockerBogieError] = RockerBogieError) -> dict[str, Any]:
    """Declare every parameter, then read them all (an integer for a float as the float); a refused value
    raises ``error`` with one line."""
    node.add_pre_set_parameters_callback(integers_as_floats(table))
    for name, (default, d) in parameters.items():
        try:
            node.declare_parameter(name, default, d)
        except ParameterException as exc:
            raise error(declare_problem(table, name, exc)) from None
    values: dict[str, Any] = {}
    for name, (default, _) in parameters.items():
        try:
            values[name] = as_float(table[name], node.get_parameter(name).value)
        except ParameterUninitializedException:  # `-p NAME:=[]`: an empty list has no type
            raise error(f"parameter '{name}' = []: an empty list has no type; give a value like {default!r}") from None
    return values


def usage(doc: str | None, table: dict[str, schema.Option]) -> str:
    """A node's --help text: the first paragraph of its docstring and its parameters."""
    return ((doc or "").split("\n\n")[0] + "\n\nparameters (--ros-args -p NAME:=VALUE):\n"
            + "\n".join(schema.usage_lines(table)))

"""The nodes' parameters in ROS: descriptors built from ``params_schema``, declared with one-line errors."""

from __future__ import annotations

import re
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

from .. import params_schema as schema  # noqa: E402
from ..errors import RockerBogieError  # noqa: E402

TYPES = {str: ParameterType.PARAMETER_STRING, bool: ParameterType.PARAMETER_BOOL, int: ParameterType.PARAMETER_INTEGER,
         float: ParameterType.PARAMETER_DOUBLE, list: ParameterType.PARAMETER_INTEGER_ARRAY}


def descriptor(o: schema.Option, typed: bool = True) -> ParameterDescriptor:
    """The descriptor of a schema option: description (with the unit) and read-only flag; ``typed``: also its
    type and range (else rclpy types it from the default, and the node checks the range itself)."""
    d = ParameterDescriptor(description=schema.describe(o), read_only=o.read_only)
    if not typed:
        return d
    d.type = TYPES[type(o.default)]
    if o.lo is not None and o.hi is not None and o.integer:
        d.integer_range = [IntegerRange(from_value=int(o.lo), to_value=int(o.hi), step=1)]
    elif o.lo is not None and o.hi is not None:
        d.floating_point_range = [FloatingPointRange(from_value=float(o.lo), to_value=float(o.hi), step=0.0)]
    return d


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
    """Declare every parameter, then read them all; a refused value raises ``error`` with one line."""
    for name, (default, d) in parameters.items():
        try:
            node.declare_parameter(name, default, d)
        except ParameterException as exc:
            raise error(declare_problem(table, name, exc)) from None
    values: dict[str, Any] = {}
    for name, (default, _) in parameters.items():
        try:
            values[name] = node.get_parameter(name).value
        except ParameterUninitializedException:  # `-p NAME:=[]`: an empty list has no type
            raise error(f"parameter '{name}' = []: an empty list has no type; give a value like {default!r}") from None
    return values


def usage(doc: str | None, table: dict[str, schema.Option]) -> str:
    """A node's --help text: the first paragraph of its docstring and its parameters."""
    return ((doc or "").split("\n\n")[0] + "\n\nparameters (--ros-args -p NAME:=VALUE):\n"
            + "\n".join(schema.usage_lines(table)))

"""The one reader of every input file: rover and scenario YAML, terrain profile CSV.

Every file is read the same way, and every problem is one short line that names the file
(and the line) and is raised as the caller's error type (ConfigError, TerrainError):

* a regular file only (no FIFO or device, which could block or never end), at most
  ``MAX_CONFIG_BYTES`` (YAML) or ``MAX_PROFILE_BYTES`` (CSV): a rover config is a few KB;
* UTF-8 text (a UTF-8 byte-order mark is allowed); no NUL bytes (binary, UTF-16);
* YAML with the YAML 1.2 core schema: ``1:30`` is the text "1:30", not 90; ``yes``, ``no``,
  ``on``, ``off`` are text, not booleans; ``1e-12`` is a number; only null, booleans, numbers,
  text, lists and mappings (no other tags); mapping keys are text and never repeat; no anchors
  or aliases (``&a``, ``*a``: an alias bomb is refused at its first anchor); nesting at most
  ``MAX_DEPTH`` levels; integers at most ``MAX_INT_DIGITS`` digits;
* CSV with at most ``MAX_PROFILE_ROWS`` rows; a field beyond the csv module's limit is an error.

The fields themselves (types and ranges) are checked by their readers (params, scenario, terrain).
"""

from __future__ import annotations

import csv
import os
import re
import stat
from pathlib import Path
from typing import Any

import yaml
from yaml.events import AliasEvent
from yaml.nodes import MappingNode, Node, ScalarNode, SequenceNode

from ..errors import RockerBogieError

MAX_CONFIG_BYTES = 1 << 20
"""Largest YAML config file (bytes): 1 MiB (the packaged rover.yaml is about 5 KB)."""
MAX_PROFILE_BYTES = 1 << 20
"""Largest terrain profile CSV file (bytes): 1 MiB."""
MAX_PROFILE_ROWS = 10_000
"""Most lines a terrain profile CSV may have."""
MAX_DEPTH = 16
"""Deepest nesting of lists and mappings in a YAML config (the rover config has 3 levels)."""
MAX_INT_DIGITS = 1000
"""Longest integer in a YAML config (digits); longer ones are refused while parsing."""
_SHOW_CHARS = 60


def show(value: Any, limit: int = _SHOW_CHARS) -> str:
    """A value for an error line: its repr on one line, cut to about ``limit`` characters."""
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) >= 10 ** 15:
        digits = len(str(abs(value)))
        return f"{str(value)[:12]}... ({digits} digits)"
    return clip(repr(value), limit)


def clip(text: str, limit: int = _SHOW_CHARS) -> str:
    """A text for an error line: control characters escaped, cut to about ``limit`` characters."""
    if not text.isprintable():
        text = text.encode("unicode_escape", "backslashreplace").decode("ascii")
    return text if len(text) <= limit else text[:limit] + f"... ({len(text)} characters)"


def _name(path: Path) -> str:
    """The file name for an error line (control characters escaped: the line stays one line)."""
    return clip(str(path), 400)


def read_text(path: str | Path, what: str, limit_bytes: int, error: type[RockerBogieError]) -> str:
    """The text of a regular UTF-8 file of at most ``limit_bytes``; else ``error`` naming the file."""
    path = Path(path)
    name = _name(path)
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except OSError as exc:
        raise error(f"cannot read {what} '{name}': {exc.strerror}") from None
    except ValueError:  # a NUL character in the path
        raise error(f"cannot read {what} '{name}': the path holds a NUL character") from None
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise error(f"{what} '{name}' is not a regular file")
        if info.st_size > limit_bytes:
            raise error(f"{what} '{name}' is {info.st_size} bytes, over the limit of {limit_bytes} bytes")
        with os.fdopen(fd, "rb", closefd=False) as fh:
            data = fh.read(limit_bytes + 1)
    except OSError as exc:
        raise error(f"cannot read {what} '{name}': {exc.strerror}") from None
    finally:
        os.close(fd)
    if len(data) > limit_bytes:  # grew while read
        raise error(f"{what} '{name}' is over the limit of {limit_bytes} bytes")
    if b"\x00" in data:
        raise error(f"{what} '{name}' holds NUL bytes: it is binary or UTF-16, not UTF-8 text")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise error(f"{what} '{name}' is not UTF-8 text (byte 0x{data[exc.start]:02x} at offset {exc.start})") \
            from None


# ------------------------------------------------------------------------ YAML
class _Refused(Exception):
    """A construct the strict loader does not accept (message, 1-based line)."""

    def __init__(self, message: str, node_or_event: Any) -> None:
        super().__init__(message)
        mark = getattr(node_or_event, "start_mark", None)
        self.line = mark.line + 1 if mark is not None else None


_NULL = re.compile(r"^(?:~|null|Null|NULL|)$")
_BOOL = re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$")
_INT = re.compile(r"^(?:[-+]?[0-9]+|0o[0-7]+|0x[0-9a-fA-F]+)$")
_FLOAT = re.compile(r"^(?:[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?|[-+]?\.(?:inf|Inf|INF)"
                    r"|\.(?:nan|NaN|NAN))$")
_TAG = "tag:yaml.org,2002:"


class _StrictLoader(yaml.SafeLoader):
    """SafeLoader with the YAML 1.2 core schema, no anchors or aliases and bounded depth."""

    # Own tables, filled below: only what the core schema needs (SafeLoader's would be copied).
    yaml_implicit_resolvers = {}  # noqa: RUF012
    yaml_constructors = {}  # noqa: RUF012

    def __init__(self, stream: str) -> None:
        super().__init__(stream)
        self._depth = 0

    def compose_node(self, parent: Node | None, index: Any) -> Node | None:
        event = self.peek_event()
        if isinstance(event, AliasEvent) or getattr(event, "anchor", None) is not None:
            raise _Refused("YAML anchors and aliases (&name, *name) are not allowed", event)
        self._depth += 1
        try:
            if self._depth > MAX_DEPTH:
                raise _Refused(f"nested deeper than {MAX_DEPTH} levels", event)
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1


def _scalar(loader: _StrictLoader, node: Node, pattern: re.Pattern[str], kind: str) -> str:
    if not isinstance(node, ScalarNode):
        raise _Refused(f"a {kind} tag on a list or mapping", node)
    value = str(node.value)
    if not pattern.match(value):
        raise _Refused(f"{show(value)} is not a YAML 1.2 {kind}", node)
    return value


def _null(loader: _StrictLoader, node: Node) -> None:
    _scalar(loader, node, _NULL, "null")


def _bool(loader: _StrictLoader, node: Node) -> bool:
    return _scalar(loader, node, _BOOL, "boolean").lower() == "true"


def _int(loader: _StrictLoader, node: Node) -> int:
    value = _scalar(loader, node, _INT, "integer")
    if len(value) > MAX_INT_DIGITS:
        raise _Refused(f"an integer of {len(value)} digits is out of range (at most {MAX_INT_DIGITS})", node)
    if value[:2] in ("0o", "0x"):
        return int(value[2:], 8 if value[1] == "o" else 16)
    return int(value)


def _float(loader: _StrictLoader, node: Node) -> float:
    value = _scalar(loader, node, _FLOAT, "number")
    if len(value) > MAX_INT_DIGITS:
        raise _Refused(f"a number of {len(value)} characters is out of range (at most {MAX_INT_DIGITS})", node)
    low = value.lower()
    if low.endswith(".inf"):
        return float("-inf") if low.startswith("-") else float("inf")
    if low == ".nan":
        return float("nan")
    return float(value)


def _str(loader: _StrictLoader, node: Node) -> str:
    if not isinstance(node, ScalarNode):
        raise _Refused("a str tag on a list or mapping", node)
    return str(node.value)


def _seq(loader: _StrictLoader, node: Node) -> list[Any]:
    if not isinstance(node, SequenceNode):
        raise _Refused("a seq tag on a scalar or mapping", node)
    return [loader.construct_object(item, deep=True) for item in node.value]


def _map(loader: _StrictLoader, node: Node) -> dict[str, Any]:
    if not isinstance(node, MappingNode):
        raise _Refused("a map tag on a scalar or list", node)
    out: dict[str, Any] = {}
    first: dict[str, int] = {}
    for key_node, value_node in node.value:
        key = loader.construct_object(key_node, deep=True)
        if not isinstance(key, str):
            raise _Refused(f"mapping key {show(key)} is not text ({type(key).__name__})", key_node)
        line = key_node.start_mark.line + 1
        if key in out:
            raise _Refused(f"duplicate key {show(key)} (first at line {first[key]})", key_node)
        first[key] = line
        out[key] = loader.construct_object(value_node, deep=True)
    return out


def _undefined(loader: _StrictLoader, node: Node) -> None:
    raise _Refused(f"YAML tag {show(node.tag)} is not allowed", node)


for _tag, _pattern, _first in (("null", _NULL, "~nN"), ("bool", _BOOL, "tTfF"), ("int", _INT, "-+0123456789"),
                               ("float", _FLOAT, "-+0123456789.")):
    _StrictLoader.add_implicit_resolver(_TAG + _tag, _pattern, list(_first) + ([""] if _tag == "null" else []))
for _tag, _construct in (("null", _null), ("bool", _bool), ("int", _int), ("float", _float), ("str", _str),
                         ("seq", _seq), ("map", _map)):
    _StrictLoader.add_constructor(_TAG + _tag, _construct)
_StrictLoader.add_constructor(None, _undefined)


def parse_yaml(text: str, what: str, name: str, error: type[RockerBogieError]) -> Any:
    """Parse one YAML document strictly (see the module docstring); ``error`` names ``what 'name'``."""
    loader: _StrictLoader | None = None
    try:
        loader = _StrictLoader(text)  # checks for unprintable characters first
        return loader.get_single_data()
    except _Refused as exc:
        where = f" line {exc.line}" if exc.line is not None else ""
        raise error(f"{what} '{name}'{where}: {exc}") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None) or getattr(exc, "reason", None)
        detail = f": {clip(str(problem), 80)}" if problem else ""
        raise error(f"{what} '{name}' is not valid YAML{where}{detail}") from None
    finally:
        if loader is not None:
            loader.dispose()


def load_yaml(path: str | Path, what: str, error: type[RockerBogieError]) -> Any:
    """Read and parse a YAML config file (size, encoding and syntax checked; see the module docstring)."""
    text = read_text(path, what, MAX_CONFIG_BYTES, error)
    return parse_yaml(text, what, _name(Path(path)), error)


# ------------------------------------------------------------------------- CSV
def read_csv_rows(path: str | Path, what: str, error: type[RockerBogieError]) -> list[tuple[int, list[str]]]:
    """The rows of a CSV file with their 1-based line numbers (size, encoding and row count checked)."""
    text = read_text(path, what, MAX_PROFILE_BYTES, error)
    lines = text.splitlines()
    if len(lines) > MAX_PROFILE_ROWS:
        raise error(f"{what} '{_name(Path(path))}' has {len(lines)} lines, more than {MAX_PROFILE_ROWS}")
    reader = csv.reader(lines)
    rows: list[tuple[int, list[str]]] = []
    try:
        for row in reader:
            rows.append((reader.line_num, row))
    except csv.Error as exc:
        raise error(f"{what} '{_name(Path(path))}' line {reader.line_num}: {clip(str(exc), 80)}") from None
    return rows

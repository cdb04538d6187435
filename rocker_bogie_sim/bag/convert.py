"""Any message object to rosbags' classes, field by field, from the typestore's field definitions.

The source is an rclpy message (numeric arrays are ``array.array``, ``byte`` fields are
``bytes``), a mapping or any object with the fields as attributes. A field the source lacks
gets its zero value, so a field added to a ``.msg`` since the source was written is still
serialised. Converters are built once per type and cached.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

DTYPES = {"bool": np.bool_, "byte": np.uint8, "char": np.uint8, "int8": np.int8, "uint8": np.uint8,
          "int16": np.int16, "uint16": np.uint16, "int32": np.int32, "uint32": np.uint32, "int64": np.int64,
          "uint64": np.uint64, "float32": np.float32, "float64": np.float64}
_INTS = {"byte", "char", "int8", "uint8", "int16", "uint16", "int32", "uint32", "int64", "uint64"}


def _get(src: Any, name: str) -> Any:
    if isinstance(src, Mapping):
        return src.get(name)
    return getattr(src, name, None)


def _scalar(base: str) -> Callable[[Any], Any]:
    if base == "string" or base == "wstring":
        return lambda v: "" if v is None else str(v)
    if base == "bool":
        return lambda v: bool(v) if v is not None else False
    if base in _INTS:
        def to_int(v: Any) -> int:
            if v is None:
                return 0
            if isinstance(v, (bytes, bytearray)):
                return v[0] if v else 0
            return int(v)
        return to_int
    return lambda v: 0.0 if v is None else float(v)


class Converter:
    """Converts objects to instances of one typestore's classes."""

    def __init__(self, store: Any) -> None:
        self.store = store
        self._cache: dict[str, Callable[[Any], Any]] = {}

    def __call__(self, msgtype: str, src: Any) -> Any:
        return self.for_type(msgtype)(src)

    def for_type(self, msgtype: str) -> Callable[[Any], Any]:
        conv = self._cache.get(msgtype)
        if conv is None:
            conv = self._build(msgtype)
            self._cache[msgtype] = conv
        return conv

    def _field(self, desc: Any) -> Callable[[Any], Any]:
        from rosbags.interfaces import Nodetype

        kind, rest = desc
        if kind == Nodetype.BASE:
            return _scalar(rest[0])
        if kind == Nodetype.NAME:
            sub = rest
            return lambda v: self.for_type(sub)(v if v is not None else {})
        inner, length = rest
        ikind, irest = inner
        if ikind == Nodetype.BASE and irest[0] in DTYPES:
            dtype = DTYPES[irest[0]]
            fixed = length if kind == Nodetype.ARRAY else 0

            def arr(v: Any) -> np.ndarray:
                if v is None:
                    return np.zeros(fixed, dtype=dtype)
                if isinstance(v, (bytes, bytearray)):
                    return np.frombuffer(bytes(v), dtype=np.uint8).astype(dtype)
                return np.asarray(v, dtype=dtype)
            return arr
        elem = self._field(inner)
        return lambda v: [elem(x) for x in (v or ())]

    def _build(self, msgtype: str) -> Callable[[Any], Any]:
        cls = self.store.types[msgtype]
        _, fields = self.store.fielddefs[msgtype]
        plan = [(name, self._field(desc)) for name, desc in fields]

        def convert(src: Any) -> Any:
            return cls(**{name: f(_get(src, name)) for name, f in plan})
        return convert


def to_plain(msg: Any) -> Any:
    """A rosbags message as plain Python (dicts, lists, floats), e.g. to compare or print."""
    if dataclasses.is_dataclass(msg):
        return {f.name: to_plain(getattr(msg, f.name)) for f in dataclasses.fields(msg) if f.name != "__msgtype__"}
    if isinstance(msg, np.ndarray):
        return msg.tolist()
    if isinstance(msg, (list, tuple)):
        return [to_plain(x) for x in msg]
    if isinstance(msg, np.generic):
        return msg.item()
    return msg

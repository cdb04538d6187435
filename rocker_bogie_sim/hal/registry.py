"""Backends by name, imported lazily; more come from the ``rocker_bogie_sim.backends`` entry points.

A third-party package adds a backend with, in its setup.py::

    entry_points={"rocker_bogie_sim.backends": ["mybus = mypkg.mybackend:MyBackend"]}

The class is built with ``cls.from_options(params, options)``: ``params`` is the rover's
``RoverParams``, ``options`` a plain dict (what the plant node's parameters hold).
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from importlib.metadata import entry_points
from typing import TYPE_CHECKING, Any

from .errors import UnknownBackendError

if TYPE_CHECKING:
    from ..physics.params import RoverParams
    from .base import Backend

ENTRY_POINT_GROUP = "rocker_bogie_sim.backends"
BUILTIN: dict[str, str] = {
    "sim": "rocker_bogie_sim.hal.sim:SimBackend",
    "vesc": "rocker_bogie_sim.hal.vesc:VescBackend",
    "odrive": "rocker_bogie_sim.hal.odrive:OdriveBackend",
}


def available() -> dict[str, str]:
    """Every backend name and its ``module:Class`` (built-ins, then entry points)."""
    found = dict(BUILTIN)
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        found.setdefault(ep.name, ep.value)
    return found


def backend_class(name: str) -> type[Backend]:
    """The class registered under ``name`` (imported now)."""
    table = available()
    if name not in table:
        raise UnknownBackendError(f"backend '{name}' is unknown; available: {', '.join(sorted(table))}")
    module, _, cls = table[name].partition(":")
    try:
        found: type[Backend] = getattr(importlib.import_module(module), cls)
    except (ImportError, AttributeError) as exc:
        raise UnknownBackendError(f"backend '{name}' ({table[name]}) cannot be loaded: {exc}") from exc
    return found


def create_backend(name: str, params: RoverParams, options: Mapping[str, Any]) -> Backend:
    """Build (not configure) the backend ``name`` from the rover parameters and its options."""
    return backend_class(name).from_options(params, dict(options))

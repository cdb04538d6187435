"""What happened in a run, one record per event (the ``events`` of summary.json)."""

from __future__ import annotations

from typing import TypedDict


class Event(TypedDict):
    time: float  # s
    wheel: str  # front, middle or rear
    what: str  # "meets the obstacle", "tops the edge", "leaves the ground", "touches down", ...

"""The control laws a sweep can drive its runs with, by name (the SPEC's ``control``).

A law is a function ``(params, point, voltage_v) -> voltage``: a constant (V, every motor) or a function
of time giving the three motor voltages, which is what :func:`..physics.simulate.run_offline` drives the
motors with. ``open`` is the constant voltage; a closed-loop law joins this table by name.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np

from ..physics.params import RoverParams

Voltage = Callable[[float], np.ndarray] | float


def open_loop(params: RoverParams, point: Mapping[str, float], voltage_v: float) -> Voltage:
    """The same constant voltage on every motor."""
    return voltage_v


CONTROL_LAWS: dict[str, Callable[[RoverParams, Mapping[str, float], float], Voltage]] = {"open": open_loop}
"""Control law name -> the motor voltages of a run."""

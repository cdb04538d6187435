"""The control laws a sweep can drive its runs with, by name (the SPEC's ``control``).

A law is a function ``(params, point, voltage_v) -> voltage``: a constant (V, every motor) or a function
of time giving the three motor voltages, which is what :func:`..physics.simulate.run_offline` drives the
motors with. ``open`` is the constant voltage.

The closed-loop laws of :mod:`..control.laws` (:data:`CLOSED_LOOP_LAWS`) are SPEC control laws too: their
runs go through :func:`..control.offline.run_closed_loop` (the law at 100 Hz against the fixed-step plant,
at the SPEC's ``speed_m_s`` with the output clamp ``voltage_limit_v``), as ``climbmap --control`` does.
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


CLOSED_LOOP_LAWS = {"speed": "speed", "coordinated": "coordinated", "traction": "traction", "climb": "climb",
                    "feedforward": "open"}
"""SPEC name -> the law of :data:`..control.laws.LAWS` run in closed loop. ``feedforward`` is that module's
``open`` law (the same voltage on every motor, in proportion to the commanded speed); the SPEC's ``open``
is the constant voltage of the offline integrator."""


def law_names() -> tuple[str, ...]:
    """Every control law a SPEC can name."""
    return (*CONTROL_LAWS, *CLOSED_LOOP_LAWS)

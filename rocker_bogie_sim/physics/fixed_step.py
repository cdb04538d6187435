"""What the real-time plants (planar :class:`~.plant.SimPlant`, spatial
:class:`~.spatial.simplant3d.SpatialSimPlant`) share: a fixed-step :class:`~.simulate.Stepper`
from a start state, the inputs ``u`` held between steps, and whole steps on simulated time.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from .simulate import Stepper

if TYPE_CHECKING:
    from .rover_model import RoverModel


class FixedStepPlant:
    """A model on a fixed step ``dt = 1 / physics_rate_hz`` (s), started (and reset) at ``x0``."""

    def __init__(self, model: RoverModel, x0: np.ndarray, physics_rate_hz: float) -> None:
        self.dt = 1.0 / physics_rate_hz
        self._x0 = x0
        self.stepper = Stepper(model, x0, self.dt)
        self.u = np.zeros(len(model.compiled.inputs))

    @property
    def t(self) -> float:
        return self.stepper.t

    def reset(self) -> None:
        """Back to the start state at simulated time 0 (the inputs stay)."""
        self.stepper = Stepper(self.stepper.model, self._x0, self.dt)

    def advance_to(self, t_target: float, max_steps: int) -> tuple[int, bool]:
        """Whole steps up to ``t_target``; returns (steps taken, True if capped by max_steps)."""
        n = math.floor((t_target - self.stepper.t) / self.dt + 1e-9)
        if n <= 0:
            return 0, False
        capped = n > max_steps
        n = min(n, max_steps)
        self.stepper.advance(n, self.u)
        return n, capped

    def healthy(self) -> bool:
        """False when the state has gone non-finite."""
        return bool(np.all(np.isfinite(self.stepper.x)))

"""The plant node's timing, without ROS (no rclpy here): tick statistics and the paced simulated clock.

* :class:`TickStats`: jitter of each tick against the timer period (from the second tick on),
  ticks later than ``LATE_MS``, overruns (ticks whose physics fell behind), the command delays
  (:meth:`TickStats.command_delay`), and the percentiles and real-time factor of each status
  window (one a second).
* :class:`PacedClock`: where the backend's clock should be at a wall-clock instant: the simulated
  time at the last sync plus the wall time since, times the real-time factor. A hiccup is caught up
  at most ``CATCH_UP_TICKS`` ticks' worth of physics; beyond that the tick is an overrun and the
  clock is resynchronised to the wall.
"""

from __future__ import annotations

import math
import os

LATE_MS = 2.0
"""A tick this much off its period is counted late (ms)."""
CATCH_UP_TICKS = 10
STATUS_PERIOD_S = 1.0


class TickStats:
    """Tick timing of a periodic timer (every time in seconds on one monotonic clock)."""

    def __init__(self, period_s: float, now_s: float, backend_t_s: float) -> None:
        self.period_s = period_s
        self.ticks = 0
        self.late = 0
        self.overruns = 0
        self.p50_ms = self.p99_ms = 0.0
        self._jitter_ms: list[float] = []
        self.command_p50_ms = self.command_p99_ms = 0.0  # 0: no command timed in the last window
        self.commands_timed = 0
        self._command_ms: list[float] = []
        self._last_s: float | None = None
        self._window_wall_s = now_s
        self._window_t_s = backend_t_s

    def tick(self, now_s: float) -> None:
        """Record a tick at ``now_s`` (the first gives no jitter: there is no period before it)."""
        if self._last_s is not None:
            jitter_ms = abs(now_s - self._last_s - self.period_s) * 1000.0
            self._jitter_ms.append(jitter_ms)
            self.ticks += 1
            self.late += jitter_ms > LATE_MS
        self._last_s = now_s

    def command_delay(self, delay_ms: float) -> None:
        """Record how far (simulated ms) from its arrival a command started to act on the physics."""
        self._command_ms.append(delay_ms)
        self.commands_timed += 1

    def overrun(self) -> int:
        """Count an overrun; returns the count so far."""
        self.overruns += 1
        return self.overruns

    def status_due(self, now_s: float) -> bool:
        return now_s - self._window_wall_s >= STATUS_PERIOD_S

    def real_time_factor(self, now_s: float, backend_t_s: float) -> float:
        """Backend seconds per wall second since the window started (0 before any wall time passed)."""
        dt = now_s - self._window_wall_s
        return (backend_t_s - self._window_t_s) / dt if dt > 0.0 else 0.0

    def close_window(self, now_s: float, backend_t_s: float) -> float:
        """End the status window: set ``p50_ms``/``p99_ms`` from its jitter, start the next; returns its
        real-time factor."""
        rtf = (backend_t_s - self._window_t_s) / (now_s - self._window_wall_s)
        self._window_wall_s, self._window_t_s = now_s, backend_t_s
        jitter = sorted(self._jitter_ms) or [0.0]
        self._jitter_ms = []
        self.p50_ms, self.p99_ms = _percentiles(jitter)
        delays = sorted(self._command_ms)
        self._command_ms = []
        self.command_p50_ms, self.command_p99_ms = _percentiles(delays) if delays else (0.0, 0.0)
        return rtf


def _percentiles(values: list[float]) -> tuple[float, float]:
    """(p50, p99) of sorted ``values`` (nearest rank below)."""
    return values[len(values) // 2], values[min(len(values) - 1, int(0.99 * len(values)))]


class PacedClock:
    """The target of the backend's clock: it follows the wall clock at ``real_time_factor``."""

    def __init__(self, real_time_factor: float, steps_per_tick: float) -> None:
        self.real_time_factor = real_time_factor
        self.steps_per_tick = steps_per_tick  # physics steps per timer tick at real_time_factor 1
        self._wall0_s = 0.0
        self._t0_s = 0.0

    def sync(self, now_s: float, backend_t_s: float) -> None:
        """The backend is at ``backend_t_s`` at wall time ``now_s``."""
        self._wall0_s, self._t0_s = now_s, backend_t_s

    def target(self, now_s: float) -> float:
        return self._t0_s + (now_s - self._wall0_s) * self.real_time_factor

    def max_steps(self) -> int:
        """The most physics steps one tick may take (CATCH_UP_TICKS ticks' worth, at least 1)."""
        per_tick = self.steps_per_tick * self.real_time_factor
        return max(1, math.ceil(CATCH_UP_TICKS * per_tick))


def use_realtime_priority(priority: int) -> str | None:
    """Put the calling thread on SCHED_FIFO at ``priority`` (1 ... 99; 0 leaves it alone). Returns why it could
    not (one line: not permitted, no such scheduler), else None. Linux: the thread's id is its own."""
    if priority <= 0:
        return None
    if not hasattr(os, "sched_setscheduler") or not hasattr(os, "SCHED_FIFO"):
        return "realtime_priority: this system has no SCHED_FIFO; the loop runs on the normal scheduler"
    import threading

    try:
        os.sched_setscheduler(threading.get_native_id(), os.SCHED_FIFO, os.sched_param(priority))
    except PermissionError:
        return (f"realtime_priority {priority}: SCHED_FIFO is not permitted (needs CAP_SYS_NICE or an rtprio "
                "limit); the loop runs on the normal scheduler")
    except OSError as exc:
        return f"realtime_priority {priority}: SCHED_FIFO refused ({exc}); the loop runs on the normal scheduler"
    return None

"""What the ``controller`` node decides, without ROS: a control law fed by validated messages.

:class:`LawController` takes the node's inputs as plain numbers, checks them and runs a law
(:mod:`.laws`) on each tick:

* ``cmd_vel`` (:meth:`command`): a non-finite component or a non-zero angular.z is rejected and
  the last valid command stays (it times out after ``cmd_timeout_s``, then the target is 0);
* ``joint_states`` (:meth:`joints`): the wheel joints' velocities, and for a law that needs them
  (every law but ``open`` and ``speed``) the rocker and bogie positions and velocities; a
  missing or non-finite one rejects the message;
* ``imu`` (:meth:`imu`): pitch, pitch rate and the specific force, needed by the laws that
  estimate contact angles; a non-finite value rejects the reading;
* ``motor_states`` (:meth:`motors`): the currents (a non-finite one rejects the message).

Every rejection is counted. From a rejected joint_states or imu reading until the next valid one,
and when the last valid one is older than its timeout (``joint_states_timeout_s``,
``imu_timeout_s``: the stream stopped), every wheel is held at 0 V and the law is not run (its
integrators stay as they were). The clock is the controller's own: it advances at most
``MAX_DT_PERIODS`` control periods from one event to the next (a paused process neither winds
the law's integrators up nor times its inputs out under it).

The law runs on the measurements' time, not on the controller's clock, when the readings are
stamped (the plant's stamps are its simulated time): its ``dt`` is the change of the joint_states
stamp from one tick to the next (0 when no new one came; at most ``joint_states_timeout_s``), and
each IMU reading adds its world acceleration times its own interval, from its stamp and the
previous reading's, to ``Measurements.imu_velocity_m_s`` (an interval longer than
``imu_timeout_s``, or a stamp that went back, adds nothing). So a tick that comes late, sees no new
reading or several, or a plant that falls behind the wall clock, leaves the law's integrals and
timers as the offline run has them, where one reading covers one period. Unstamped readings (a
zero stamp) fall back to the controller's clock and the latest reading's specific force.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from .laws import Law
from .measurements import Measurements, world_acceleration_m_s2
from .wheel import EventClock, twist_problem, wheel_speeds

WHEEL_JOINTS = ("wheel_front", "wheel_middle", "wheel_rear")
LINK_JOINTS = ("rocker", "bogie")


def _finite(values: Sequence[float], names: Sequence[str], what: str) -> str | None:
    for name, v in zip(names, values, strict=True):
        if not math.isfinite(v):
            return f"{what} '{name}' = {v} is not finite"
    return None


class LawController(EventClock):
    """A law behind input checks, timeouts and holds (times in s on the caller's monotonic clock)."""

    def __init__(self, law: Law, period_s: float, cmd_timeout_s: float, joint_states_timeout_s: float,
                 imu_timeout_s: float) -> None:
        super().__init__(period_s, joint_states_timeout_s)
        self.set_law(law)
        self.cmd_timeout_s = cmd_timeout_s
        self.imu_timeout_s = imu_timeout_s
        self.target_m_s = 0.0
        self.last_cmd_s = -math.inf
        self.wheels: list[float] | None = None
        self.links = (0.0, 0.0, 0.0, 0.0)  # rocker, bogie angles; rates
        self.imu_reading: tuple[float, float, float, float] | None = None
        self.last_imu_s = -math.inf
        self.imu_valid = False
        self.currents = (0.0, 0.0, 0.0)
        self.cmd_rejected = 0
        self.joints_rejected = 0
        self.imu_rejected = 0
        self.motors_rejected = 0
        self.held_ticks = 0
        self.joints_stamp_s: float | None = None
        """The stamp of the last valid joint_states (s), None when unstamped."""
        self.imu_stamp_s: float | None = None
        self.imu_velocity: tuple[float, float] | None = None
        """The running sum of the stamped IMU readings' world accelerations times their intervals (m/s)."""
        self.law_t_s = 0.0
        """The law's time (s): the sum of the dt it was given."""
        self._last_tick_stamp_s: float | None = None

    def set_law(self, law: Law) -> None:
        """Run ``law`` from the next tick (a mode changed at run time); the inputs it needs follow it."""
        self.law = law
        self.needs_links = law.uses_estimator
        self.needs_imu = law.uses_estimator

    @property
    def measurements_rejected(self) -> int:
        return self.joints_rejected + self.imu_rejected + self.motors_rejected

    # ----------------------------------------------------------------- inputs
    def command(self, linear: Sequence[float], angular: Sequence[float], now_s: float) -> str | None:
        """Take a cmd_vel; returns why it was rejected, or None."""
        t = self._advance(now_s)
        problem = twist_problem(linear, angular)
        if problem is not None:
            self.cmd_rejected += 1
            return problem
        self.target_m_s = float(linear[0])
        self.last_cmd_s = t
        return None

    def joints(self, names: Sequence[str], position: Sequence[float], velocity: Sequence[float],
               now_s: float, stamp_s: float | None = None) -> str | None:
        """Take a joint_states (``stamp_s``: its header stamp, s; 0 or None: unstamped); why rejected, or None."""
        t = self._advance(now_s)
        speeds, problem = wheel_speeds(names, velocity, WHEEL_JOINTS)
        links: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
        if speeds is not None and self.needs_links:
            names = list(names)
            missing = [j for j in LINK_JOINTS if j not in names]
            if missing:
                problem = f"no joint '{missing[0]}' in name (mode '{self.law.name}' needs the rocker and bogie)"
            else:
                k = [names.index(j) for j in LINK_JOINTS]
                if max(k) >= min(len(position), len(velocity)):
                    problem = f"no position or velocity for the rocker or bogie ({len(position)} positions, " \
                              f"{len(velocity)} velocities for {len(names)} names)"
                else:
                    links = (float(position[k[0]]), float(position[k[1]]), float(velocity[k[0]]),
                             float(velocity[k[1]]))
                    problem = _finite(links, ("rocker position", "bogie position", "rocker velocity",
                                              "bogie velocity"), "joint")
        if speeds is None or problem is not None:
            self.joints_rejected += 1
            self.joints_valid = False
            return problem
        self.wheels, self.links = speeds, links
        self.last_joints_s = t
        self.joints_stamp_s = stamp_s if stamp_s is not None and stamp_s > 0.0 else None
        self.joints_valid = True
        return None

    def imu(self, pitch_rad: float, pitch_rate_rad_s: float, fx_m_s2: float, fy_m_s2: float,
            now_s: float, stamp_s: float | None = None) -> str | None:
        """Take an IMU reading (planar: pitch nose-up, specific force forward and up; ``stamp_s`` its
        header stamp, 0 or None: unstamped); why rejected, or None."""
        t = self._advance(now_s)
        reading = (float(pitch_rad), float(pitch_rate_rad_s), float(fx_m_s2), float(fy_m_s2))
        problem = _finite(reading, ("pitch", "pitch rate", "acceleration x", "acceleration z"), "imu")
        if problem is not None:
            self.imu_rejected += 1
            self.imu_valid = False
            return problem
        self.imu_reading = reading
        self.last_imu_s = t
        self.imu_valid = True
        if stamp_s is not None and stamp_s > 0.0:
            self._integrate_imu(reading, float(stamp_s))
        return None

    def _integrate_imu(self, reading: tuple[float, float, float, float], stamp_s: float) -> None:
        """Add this reading's world acceleration times its interval since the previous stamped one."""
        vx, vy = self.imu_velocity if self.imu_velocity is not None else (0.0, 0.0)
        previous, self.imu_stamp_s = self.imu_stamp_s, stamp_s
        if previous is not None and 0.0 < stamp_s - previous <= self.imu_timeout_s:
            a = world_acceleration_m_s2(reading[0], (reading[2], reading[3]), self.law.params.gravity_m_s2)
            dt = stamp_s - previous
            vx, vy = vx + float(a[0]) * dt, vy + float(a[1]) * dt
        self.imu_velocity = (vx, vy)

    def motors(self, currents_a: Sequence[float], now_s: float) -> str | None:
        """Take the motor currents (WHEEL_ORDER); why rejected, or None."""
        self._advance(now_s)
        if len(currents_a) != 3:
            self.motors_rejected += 1
            return f"{len(currents_a)} currents, expected 3"
        problem = _finite([float(c) for c in currents_a], ("front", "middle", "rear"), "current")
        if problem is not None:
            self.motors_rejected += 1
            return problem
        self.currents = (float(currents_a[0]), float(currents_a[1]), float(currents_a[2]))
        return None

    # ----------------------------------------------------------------- output
    def waiting(self) -> str | None:
        """What the controller still waits for before its first output, or None."""
        if self.wheels is None:
            return "waiting for joint_states"
        if self.needs_imu and self.imu_reading is None:
            return "waiting for imu"
        return None

    def holding(self) -> str | None:
        """Why the wheels are held at 0 V (one line), or None while the law runs."""
        if self.waiting() is not None:
            return None
        joints = self._joints_hold()
        if joints is not None or not self.needs_imu:
            return joints
        return self._input_hold(self.imu_valid, self.last_imu_s, self.imu_timeout_s, "imu reading", "imu")

    def measurements(self) -> Measurements:
        assert self.wheels is not None
        target = self.target_m_s if self.t_s - self.last_cmd_s <= self.cmd_timeout_s else 0.0
        rocker, bogie, rocker_rate, bogie_rate = self.links
        pitch, rate, fx, fy = self.imu_reading if self.imu_reading is not None else (rocker, rocker_rate, 0.0, 9.81)
        w = self.wheels
        return Measurements(t_s=self.law_t_s, target_m_s=target, rocker_rad=rocker, bogie_rad=bogie,
                            rocker_rate_rad_s=rocker_rate, bogie_rate_rad_s=bogie_rate,
                            wheel_rel_rad_s=(w[0], w[1], w[2]), current_a=self.currents, pitch_rad=pitch,
                            pitch_rate_rad_s=rate, specific_force_m_s2=(fx, fy),
                            imu_velocity_m_s=self.imu_velocity)

    def tick(self, now_s: float) -> list[float] | None:
        """The wheel voltages to publish now, or None before the first valid inputs."""
        _, clock_dt = self._tick_clock(now_s)
        stamp, previous_stamp = self.joints_stamp_s, self._last_tick_stamp_s
        self._last_tick_stamp_s = stamp
        if self.waiting() is not None:
            return None
        if self.holding() is not None:
            self.held_ticks += 1  # the law is not called: its integrators stay as they were
            return [0.0, 0.0, 0.0]
        if stamp is not None and previous_stamp is not None and stamp >= previous_stamp:
            dt = min(stamp - previous_stamp, self.joint_states_timeout_s)  # the measurements' time
        else:
            dt = clock_dt
        self.law_t_s += dt
        volts = list(self.law.update(self.measurements(), dt))
        if not all(math.isfinite(u) for u in volts):  # the laws clamp; never send a non-finite number
            self.held_ticks += 1
            return [0.0, 0.0, 0.0]
        return volts

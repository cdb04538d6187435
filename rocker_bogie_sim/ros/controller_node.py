"""The ``controller`` node: cmd_vel in, wheel_voltages out (PI wheel-speed loop per wheel).

Each wheel gets the target speed v / r from the forward velocity of ``cmd_vel``. The voltage is
the back-EMF feedforward k_e n omega* plus a PI correction on the measured wheel speed from
``joint_states``, clamped to ``voltage_limit`` with the integrator frozen while the output
saturates (anti-windup). The planar model drives straight: a command with a non-zero
angular.z is rejected with a warning. After ``cmd_timeout_s`` without cmd_vel the target is 0.

Bad input never reaches the output (the rules are in ``control/wheel.py``): a non-finite cmd_vel
is rejected (the last valid one stays, and times out); a joint_states with a non-finite wheel
velocity is rejected and every wheel is held at 0 V until a valid one arrives, as
when no valid joint_states came for ``joint_states_timeout_s``. Rejections are counted, warned
about at most every 2 s and reported on /diagnostics (1 Hz). The loop runs on the steady clock
(``use_sim_time`` does not stop it); the integrators and timeouts count at most five control
periods per tick, so a pause of the process does not wind them up.
"""

from __future__ import annotations

import sys
import time
from typing import Any

from . import ensure_ament_environment

ensure_ament_environment()

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue  # noqa: E402
from geometry_msgs.msg import Twist, TwistStamped  # noqa: E402
from rcl_interfaces.msg import SetParametersResult  # noqa: E402
from rclpy.clock import Clock, ClockType  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from rocker_bogie_msgs.msg import WheelVoltages  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from .. import params_schema as schema  # noqa: E402
from ..control.wheel import SpeedController  # noqa: E402
from ..errors import RockerBogieError  # noqa: E402
from ..physics.params import WHEEL_ORDER, load_params  # noqa: E402
from .parameters import declare_all, descriptor, usage  # noqa: E402
from .spin import run_node  # noqa: E402

WHEEL_JOINTS = tuple(f"wheel_{w}" for w in WHEEL_ORDER)
PARAMETERS = {name: (o.default, descriptor(o, typed=False)) for name, o in schema.CONTROLLER.items()}
"""Typed by rclpy from the default; the ranges are checked by number_problem."""
MAX_RATE_HZ = schema.CONTROLLER_MAX_RATE_HZ
TUNABLE = tuple(name for name, o in schema.CONTROLLER.items() if o.ranged and not o.read_only)
"""Parameters that may change while the node runs (each a finite number in its range)."""


def number_problem(name: str, value: Any) -> str | None:
    """Why a numeric controller parameter is refused (one line), or None."""
    o = schema.CONTROLLER[name]
    if not o.in_range(value):
        return f"parameter '{name}' = {value!r} must be a finite number {'in ' if o.hi is not None else ''}" \
               f"{schema.range_text(o)}"
    return None


class ControllerNode(Node):
    def __init__(self) -> None:
        super().__init__("controller")
        g = declare_all(self, PARAMETERS, schema.CONTROLLER)
        for name in ("rate_hz", *TUNABLE):
            problem = number_problem(name, g[name])
            if problem is not None:
                raise RockerBogieError(problem)
            g[name] = float(g[name])
        params = load_params(g["rover_config"] or None)
        m = params.motor
        self.ctl = SpeedController(g["kp"], g["ki"], m.back_emf_v_s_per_rad * m.gear_ratio, g["voltage_limit"],
                                   params.wheel_radius_m, len(WHEEL_ORDER), 1.0 / g["rate_hz"],
                                   g["cmd_timeout_s"], g["joint_states_timeout_s"])
        self.cfg = g
        self._reported_hold: str | None = None
        self._reported_counts = (0, 0)
        msg_type: Any = TwistStamped if g["stamped"] else Twist
        # Best effort: matches best-effort and reliable publishers alike; only the latest command is used.
        self.create_subscription(msg_type, "cmd_vel", self._on_cmd,
                                 QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
        self.create_subscription(JointState, "joint_states", self._on_joints, 10)
        self.pub = self.create_publisher(WheelVoltages, "wheel_voltages",
                                         QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE))
        self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics",
                                              QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
        self.add_on_set_parameters_callback(self._on_set_parameters)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(1.0 / g["rate_hz"], self._tick, clock=steady)
        self.create_timer(1.0, self._publish_diagnostics, clock=steady)

    # ----------------------------------------------------------------- inputs
    def _on_set_parameters(self, changes: list[Parameter]) -> SetParametersResult:
        for p in changes:
            problem = number_problem(p.name, p.value) if p.name in TUNABLE else None
            if problem is not None:
                return SetParametersResult(successful=False, reason=problem)
        for p in changes:
            if p.name not in TUNABLE:
                continue
            value = float(p.value)
            self.cfg[p.name] = value
            for loop in self.ctl.loops:
                loop.kp, loop.ki, loop.limit = self.cfg["kp"], self.cfg["ki"], self.cfg["voltage_limit"]
            self.ctl.cmd_timeout_s = self.cfg["cmd_timeout_s"]
            self.ctl.measurement_timeout_s = self.cfg["joint_states_timeout_s"]
        return SetParametersResult(successful=True)

    def _on_cmd(self, msg: Any) -> None:
        t = msg.twist if self.cfg["stamped"] else msg
        problem = self.ctl.command((float(t.linear.x), float(t.linear.y), float(t.linear.z)),
                                   (float(t.angular.x), float(t.angular.y), float(t.angular.z)), time.monotonic())
        if problem is not None:
            self.get_logger().warning(f"rejected cmd_vel ({self.ctl.cmd_rejected} so far): {problem}",
                                      throttle_duration_sec=2.0)

    def _on_joints(self, msg: JointState) -> None:
        problem = self.ctl.measure(list(msg.name), list(msg.velocity), WHEEL_JOINTS, time.monotonic())
        if problem is not None:
            self.get_logger().warning(f"rejected joint_states ({self.ctl.measurements_rejected} so far): {problem}; "
                                      f"wheels at 0 V until a valid one", throttle_duration_sec=2.0)

    # ----------------------------------------------------------------- loop
    def _tick(self) -> None:
        volts = self.ctl.tick(time.monotonic())
        if volts is None:
            return
        hold = self.ctl.holding()
        if hold != self._reported_hold:
            self._reported_hold = hold
            if hold is not None and self.ctl.measurement_valid:  # rejections have their own warning
                self.get_logger().warning(f"{hold}: wheels at 0 V")
            elif hold is None:
                self.get_logger().info("valid joint_states again: wheel loops running")
        self.pub.publish(WheelVoltages(names=list(WHEEL_ORDER), volts=volts))

    def _publish_diagnostics(self) -> None:
        ctl = self.ctl
        hold = ctl.holding()
        counts = (ctl.measurements_rejected, ctl.cmd_rejected)
        new_js, new_cmd = (n - n0 for n, n0 in zip(counts, self._reported_counts, strict=True))
        self._reported_counts = counts
        if hold is not None:
            level, message = DiagnosticStatus.WARN, f"wheels at 0 V: {hold}"
        elif ctl.speeds is None:
            level, message = DiagnosticStatus.WARN, "waiting for joint_states"
        elif new_js or new_cmd:
            level, message = DiagnosticStatus.WARN, f"rejected {new_js} joint_states, {new_cmd} cmd_vel in 1 s"
        else:
            level, message = DiagnosticStatus.OK, "running"
        values = {"joint_states_rejected": str(ctl.measurements_rejected), "cmd_vel_rejected": str(ctl.cmd_rejected),
                  "held_ticks": str(ctl.held_ticks), "target_m_s": f"{ctl.target_m_s:.4f}"}
        diag = DiagnosticArray()
        diag.header.stamp = self.get_clock().now().to_msg()
        diag.status.append(DiagnosticStatus(level=level, name="controller", hardware_id="controller",
                                            message=message,
                                            values=[KeyValue(key=k, value=v) for k, v in values.items()]))
        self.pub_diag.publish(diag)

    def stop(self) -> None:
        self.pub.publish(WheelVoltages(names=list(WHEEL_ORDER), volts=[0.0] * len(WHEEL_ORDER)))


def main(args: list[str] | None = None) -> int:
    return run_node(ControllerNode, "controller", args, usage(__doc__, schema.CONTROLLER))


if __name__ == "__main__":
    sys.exit(main())

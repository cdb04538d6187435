"""The ``controller`` node: cmd_vel in, wheel_voltages out, through a control law (``mode``).

``mode`` picks the law of ``control/laws.py`` (docs/control.md): ``open`` (equal voltage),
``speed`` (the default: a PI wheel-speed loop per wheel with back-EMF feedforward, clamped to
``voltage_limit`` with anti-windup), ``coordinated``, ``traction`` or ``climb``. The node uses only
what a rover measures: ``joint_states`` (wheel speeds relative to their links; rocker and bogie),
``motor_states`` (currents), ``imu`` (sensor_msgs/Imu: pitch, pitch rate, acceleration; needed by
``coordinated``, ``traction`` and ``climb``) and ``cmd_vel`` (its forward speed; the planar model
drives straight: a non-zero angular.z is rejected). After ``cmd_timeout_s`` without cmd_vel the
target is 0.

``model`` spatial drives the spatial plant (``control/spatial.py``): ``mode`` ``speed`` turns cmd_vel
(linear.x, angular.z) through the corner-steering inverse kinematics into four steering angles
(``steering_angles``) and six wheel speeds, each held by a PI loop; ``skid`` steers by the wheel
speeds alone (steering angles 0). It uses only ``joint_states`` and ``cmd_vel``. Each tick's
``steering_angles`` and ``wheel_voltages`` carry the tick's instant (the node's clock) as their stamp.

Bad input never reaches the output (the rules are in ``control/node_logic.py``): a non-finite
cmd_vel is rejected (the last valid one stays, and times out); a joint_states or imu reading with
a non-finite value is rejected and every wheel is held at 0 V until a valid one arrives, as when
no valid one came for ``joint_states_timeout_s`` or ``imu_timeout_s``. Rejections are counted,
warned about at most every 2 s and reported on /diagnostics (1 Hz), with the hold and its reason.
``kp``, ``ki``, ``voltage_limit`` and the timeouts take effect when set while the node runs
(checked in the on-set callback, applied in the post-set one). The loop runs on the steady clock
(``use_sim_time`` does not stop it); the timeouts count at most five control periods per tick, so
a pause of the process does not wind them up. With stamped joint_states and imu (the plant's), the
law runs on the measurements' time: its dt is the joint_states stamp's change from tick to tick,
and each imu reading is integrated over its own interval (``control/node_logic.py``).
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
from rocker_bogie_msgs.msg import MotorStates, SteeringAngles, WheelVoltages  # noqa: E402
from sensor_msgs.msg import Imu, JointState  # noqa: E402
from std_msgs.msg import Header  # noqa: E402

from .. import params_schema as schema  # noqa: E402
from ..control.laws import LAWS, SpeedLaw, make_law  # noqa: E402
from ..control.node_logic import LawController  # noqa: E402
from ..errors import RockerBogieError  # noqa: E402
from ..hal.imu import planar_from_ros  # noqa: E402
from ..physics.params import WHEEL_ORDER, load_params  # noqa: E402
from .parameters import declare_all, descriptor, usage  # noqa: E402
from .spin import run_node  # noqa: E402

PARAMETERS = {name: (o.default, descriptor(o, typed=False)) for name, o in schema.CONTROLLER.items()}
"""Typed by rclpy from the default; the ranges are checked by number_problem."""
MAX_RATE_HZ = schema.CONTROLLER_MAX_RATE_HZ
TUNABLE = tuple(name for name, o in schema.CONTROLLER.items() if o.ranged and not o.read_only)
"""Parameters that may change while the node runs (each a finite number in its range)."""
WARN_EVERY_S = 2.0


def _seconds(stamp: Any) -> float:
    """A header stamp in seconds (0 for an unstamped message)."""
    return float(stamp.sec) + 1e-9 * float(stamp.nanosec)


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
        self.spatial: Any = None  # the SpatialController of model spatial
        self._reported_hold: str | None = None
        g = declare_all(self, PARAMETERS, schema.CONTROLLER)
        for name in ("rate_hz", *TUNABLE):
            problem = number_problem(name, g[name])
            if problem is not None:
                raise RockerBogieError(problem)
            g[name] = float(g[name])
        if g["model"] not in ("planar", "spatial"):
            raise RockerBogieError(f"parameter 'model' = {g['model']!r} is unknown: use planar or spatial")
        if g["model"] == "spatial":
            self._init_spatial(g)
            return
        if g["mode"] not in LAWS:
            raise RockerBogieError(f"parameter 'mode' = {g['mode']!r} is unknown: use one of {', '.join(LAWS)}")
        self.params = load_params(g["rover_config"] or None)
        self.cfg = g
        self.ctl = LawController(self._law(g["mode"]), 1.0 / g["rate_hz"], g["cmd_timeout_s"],
                                 g["joint_states_timeout_s"], g["imu_timeout_s"])
        self._reported_hold = None
        self._reported_counts = (0, 0, 0, 0)
        msg_type: Any = TwistStamped if g["stamped"] else Twist
        # Best effort: matches best-effort and reliable publishers alike; only the latest command is used.
        self.create_subscription(msg_type, "cmd_vel", self._on_cmd,
                                 QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
        self.create_subscription(JointState, "joint_states", self._on_joints, 10)
        # Every imu reading is integrated (node_logic): a queue of 1 s, so that a late executor drops none.
        self.create_subscription(Imu, "imu", self._on_imu, 100)
        self.create_subscription(MotorStates, "motor_states", self._on_motors, 10)
        self.pub = self.create_publisher(WheelVoltages, "wheel_voltages",
                                         QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE))
        self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics",
                                              QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._after_set_parameters)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(1.0 / g["rate_hz"], self._tick, clock=steady)
        self.create_timer(1.0, self._publish_diagnostics, clock=steady)
        self.get_logger().info(f"mode '{g['mode']}', {g['rate_hz']:g} Hz, voltage limit {g['voltage_limit']:g} V")

    def _law(self, mode: str) -> Any:
        """A fresh law ``mode`` with the current gains and limit."""
        c = self.cfg
        options: dict[str, Any] = {"voltage_limit_v": c["voltage_limit"]}
        if mode in ("speed", "coordinated"):
            options.update(kp=c["kp"], ki=c["ki"])
        return make_law(mode, self.params, **options)
    def _init_spatial(self, g: dict[str, Any]) -> None:
        """The spatial rover: corner steering (mode speed) or skid steering, from joint_states and cmd_vel."""
        from ..control.spatial import SPATIAL_MODES, STEERED_NAMES, WHEEL_NAMES3D, SpatialController
        from ..physics.spatial.params3d import load_params3d
        if g["mode"] not in SPATIAL_MODES:
            raise RockerBogieError(f"parameter 'mode' = {g['mode']!r} is not a mode of model spatial: use one of "
                                   f"{', '.join(SPATIAL_MODES)}")
        self.cfg = g
        self.spatial = SpatialController(load_params3d(g["rover_config"] or None), g["mode"], 1.0 / g["rate_hz"],
                                         g["cmd_timeout_s"], g["joint_states_timeout_s"], g["kp"], g["ki"],
                                         g["voltage_limit"])
        self._names3d, self._steered = list(WHEEL_NAMES3D), list(STEERED_NAMES)
        msg_type: Any = TwistStamped if g["stamped"] else Twist
        self.create_subscription(msg_type, "cmd_vel", self._on_cmd3d,
                                 QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
        self.create_subscription(JointState, "joint_states", self._on_joints3d, 10)
        reliable = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE)
        self.pub = self.create_publisher(WheelVoltages, "wheel_voltages", reliable)
        self.pub_steer = self.create_publisher(SteeringAngles, "steering_angles", reliable)
        self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics",
                                              QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._after_set_parameters)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(1.0 / g["rate_hz"], self._tick3d, clock=steady)
        self.create_timer(1.0, self._publish_diagnostics3d, clock=steady)
        self.get_logger().info(f"model spatial, mode '{g['mode']}', {g['rate_hz']:g} Hz, voltage limit "
                               f"{g['voltage_limit']:g} V")

    def _on_cmd3d(self, msg: Any) -> None:
        assert self.spatial is not None
        t = msg.twist if self.cfg["stamped"] else msg
        problem = self.spatial.command((float(t.linear.x), float(t.linear.y), float(t.linear.z)),
                                       (float(t.angular.x), float(t.angular.y), float(t.angular.z)), time.monotonic())
        if problem is not None:
            self._warn("cmd_vel", self.spatial.cmd_rejected, problem)

    def _on_joints3d(self, msg: JointState) -> None:
        assert self.spatial is not None
        problem = self.spatial.joints(list(msg.name), list(msg.velocity), time.monotonic())
        if problem is not None:
            self._warn("joint_states", self.spatial.joints_rejected, problem + "; wheels at 0 V until a valid one")

    def _tick3d(self) -> None:
        assert self.spatial is not None
        out = self.spatial.tick(time.monotonic())
        if out is None:
            return
        hold = self.spatial.holding()
        if hold != self._reported_hold:
            self._reported_hold = hold
            if hold is not None and "rejected" not in hold:
                self.get_logger().warning(f"{hold}: wheels at 0 V")
        volts, steer = out
        stamp = self.get_clock().now().to_msg()  # both commands of the tick carry its instant
        self.pub_steer.publish(SteeringAngles(header=Header(stamp=stamp), names=self._steered, angles=steer))
        self.pub.publish(WheelVoltages(header=Header(stamp=stamp), names=self._names3d, volts=volts))

    def _publish_diagnostics3d(self) -> None:
        assert self.spatial is not None
        s = self.spatial
        hold = s.holding()
        if hold is not None:
            level, message = DiagnosticStatus.WARN, f"wheels at 0 V: {hold}"
        elif s.wheels is None:
            level, message = DiagnosticStatus.WARN, "waiting for joint_states"
        else:
            level, message = DiagnosticStatus.OK, "running"
        values = {"model": "spatial", "mode": self.cfg["mode"], "target_m_s": f"{s.target[0]:.4f}",
                  "target_yaw_rate_rad_s": f"{s.target[1]:.4f}", "cmd_vel_rejected": str(s.cmd_rejected),
                  "joint_states_rejected": str(s.joints_rejected), "held_ticks": str(s.held_ticks),
                  "steering_rad": ",".join(f"{a:.4f}" for a in s.steer_rad)}
        diag = DiagnosticArray()
        diag.header.stamp = self.get_clock().now().to_msg()
        diag.status.append(DiagnosticStatus(level=level, name="controller", hardware_id="controller", message=message,
                                            values=[KeyValue(key=k, value=v) for k, v in values.items()]))
        self.pub_diag.publish(diag)

    # ----------------------------------------------------------------- parameters
    def _on_set_parameters(self, changes: list[Parameter]) -> SetParametersResult:
        """Check only: a refused change leaves every value as it was."""
        for p in changes:
            problem = number_problem(p.name, p.value) if p.name in TUNABLE else None
            if p.name == "mode" and self.spatial is not None and p.value != self.cfg["mode"]:
                problem = "parameter 'mode' of model spatial is fixed at start"
            elif p.name == "mode" and self.spatial is None and p.value not in LAWS:
                problem = f"parameter 'mode' = {p.value!r} is unknown: use one of {', '.join(LAWS)}"
            if problem is not None:
                return SetParametersResult(successful=False, reason=problem)
        return SetParametersResult(successful=True)

    def _after_set_parameters(self, changes: list[Parameter]) -> None:
        """Apply the accepted changes: the next tick runs with them (a new mode starts a fresh law)."""
        new_mode = None
        for p in changes:
            if p.name in TUNABLE:
                self.cfg[p.name] = float(p.value)
            elif p.name == "mode" and p.value != self.cfg["mode"]:
                new_mode = str(p.value)
        c = self.cfg
        if self.spatial is not None:
            self.spatial.set_gains(c["kp"], c["ki"], c["voltage_limit"])
            self.spatial.cmd_timeout_s = c["cmd_timeout_s"]
            self.spatial.joint_states_timeout_s = c["joint_states_timeout_s"]
            return
        ctl = self.ctl
        if new_mode is not None:
            c["mode"] = new_mode
            ctl.set_law(self._law(new_mode))
            self.get_logger().info(f"mode '{new_mode}'")
        if isinstance(ctl.law, SpeedLaw):
            ctl.law.set_gains(c["kp"], c["ki"], c["voltage_limit"])
        ctl.law.voltage_limit_v = c["voltage_limit"]
        ctl.cmd_timeout_s = c["cmd_timeout_s"]
        ctl.joint_states_timeout_s = c["joint_states_timeout_s"]
        ctl.imu_timeout_s = c["imu_timeout_s"]

    # ----------------------------------------------------------------- inputs
    def _warn(self, what: str, count: int, problem: str) -> None:
        self.get_logger().warning(f"rejected {what} ({count} so far): {problem}", throttle_duration_sec=WARN_EVERY_S)

    def _on_cmd(self, msg: Any) -> None:
        t = msg.twist if self.cfg["stamped"] else msg
        problem = self.ctl.command((float(t.linear.x), float(t.linear.y), float(t.linear.z)),
                                   (float(t.angular.x), float(t.angular.y), float(t.angular.z)), time.monotonic())
        if problem is not None:
            self._warn("cmd_vel", self.ctl.cmd_rejected, problem)

    def _on_joints(self, msg: JointState) -> None:
        problem = self.ctl.joints(list(msg.name), list(msg.position), list(msg.velocity), time.monotonic(),
                                  _seconds(msg.header.stamp))
        if problem is not None:
            self._warn("joint_states", self.ctl.joints_rejected, problem + "; wheels at 0 V until a valid one")

    def _on_imu(self, msg: Imu) -> None:
        o, w, a = msg.orientation, msg.angular_velocity, msg.linear_acceleration
        pitch, rate, fx, fy = planar_from_ros((o.x, o.y, o.z, o.w), w.y, (a.x, a.y, a.z))
        problem = self.ctl.imu(pitch, rate, fx, fy, time.monotonic(), _seconds(msg.header.stamp))
        if problem is not None and self.ctl.needs_imu:
            self._warn("imu", self.ctl.imu_rejected, problem + "; wheels at 0 V until a valid one")

    def _on_motors(self, msg: MotorStates) -> None:
        names = list(msg.names)
        try:
            currents = [float(msg.current[names.index(w)]) for w in WHEEL_ORDER]
        except (ValueError, IndexError):
            self.ctl.motors_rejected += 1
            self._warn("motor_states", self.ctl.motors_rejected, f"names {names} lack a wheel of {WHEEL_ORDER}")
            return
        problem = self.ctl.motors(currents, time.monotonic())
        if problem is not None:
            self._warn("motor_states", self.ctl.motors_rejected, problem)

    # ----------------------------------------------------------------- loop
    def _tick(self) -> None:
        volts = self.ctl.tick(time.monotonic())
        if volts is None:
            return
        hold = self.ctl.holding()
        if hold != self._reported_hold:
            self._reported_hold = hold
            if hold is not None and "rejected" not in hold:  # rejections have their own warning
                self.get_logger().warning(f"{hold}: wheels at 0 V")
            elif hold is None:
                self.get_logger().info("valid inputs again: the law runs")
        self.pub.publish(WheelVoltages(header=Header(stamp=self.get_clock().now().to_msg()), names=list(WHEEL_ORDER),
                                       volts=volts))

    def _publish_diagnostics(self) -> None:
        ctl = self.ctl
        hold = ctl.holding()
        counts = (ctl.joints_rejected, ctl.imu_rejected, ctl.motors_rejected, ctl.cmd_rejected)
        new = [n - n0 for n, n0 in zip(counts, self._reported_counts, strict=True)]
        self._reported_counts = counts
        waiting = ctl.waiting()
        if hold is not None:
            level, message = DiagnosticStatus.WARN, f"wheels at 0 V: {hold}"
        elif waiting is not None:
            level, message = DiagnosticStatus.WARN, waiting
        elif any(new):
            level, message = DiagnosticStatus.WARN, (f"rejected {new[0]} joint_states, {new[1]} imu, "
                                                     f"{new[2]} motor_states, {new[3]} cmd_vel in 1 s")
        else:
            level, message = DiagnosticStatus.OK, "running"
        values = {"mode": self.cfg["mode"], "law_state": ctl.law.mode,
                  "joint_states_rejected": str(ctl.joints_rejected), "imu_rejected": str(ctl.imu_rejected),
                  "motor_states_rejected": str(ctl.motors_rejected), "cmd_vel_rejected": str(ctl.cmd_rejected),
                  "held_ticks": str(ctl.held_ticks), "target_m_s": f"{ctl.target_m_s:.4f}",
                  "kp": f"{self.cfg['kp']:g}", "ki": f"{self.cfg['ki']:g}",
                  "voltage_limit": f"{self.cfg['voltage_limit']:g}"}
        diag = DiagnosticArray()
        diag.header.stamp = self.get_clock().now().to_msg()
        diag.status.append(DiagnosticStatus(level=level, name="controller", hardware_id="controller",
                                            message=message,
                                            values=[KeyValue(key=k, value=v) for k, v in values.items()]))
        self.pub_diag.publish(diag)

    def stop(self) -> None:
        names = self._names3d if self.spatial is not None else list(WHEEL_ORDER)
        self.pub.publish(WheelVoltages(header=Header(stamp=self.get_clock().now().to_msg()), names=names,
                                       volts=[0.0] * len(names)))


def main(args: list[str] | None = None) -> int:
    return run_node(ControllerNode, "controller", args, usage(__doc__, schema.CONTROLLER))


if __name__ == "__main__":
    sys.exit(main())

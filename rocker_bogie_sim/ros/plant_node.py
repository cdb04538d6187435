"""The ``plant`` node: wheel-voltage commands in; joint states, odometry, contact forces out.

The ``backend`` parameter chooses what the voltages drive, through the backend registry
(``rocker_bogie_sim.hal``): ``sim``, the bond-graph plant, or the motor controllers of a
physical rover (``vesc``, ``odrive``, or a backend of the ``rocker_bogie_sim.backends`` entry
point group). The topics, commands and services are the same for all of them.

Here are the timer, the publishers, the services and the parameter callbacks; what they decide
(tick, watchdog, faults, checks, outputs) is in ``hal/plant_core.py`` and its neighbours, without
ROS; the parameters are ``params_schema.PLANT``.

Stamps: with the sim backend and ``real_time_factor`` 1 they are the wall-clock start time plus
the simulated time; otherwise the simulated time itself, and /clock is published for
``use_sim_time`` users. With a hardware backend they are the wall-clock time of the tick.
The plant is the clock: ``use_sim_time`` true is refused, and ``real_time_factor`` is fixed at
start (changing it would move the stamps off the clock they were started on).
"""

from __future__ import annotations

import math
import sys
import time
from typing import Any

from . import ensure_ament_environment

ensure_ament_environment()

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue  # noqa: E402
from geometry_msgs.msg import Quaternion  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rcl_interfaces.msg import SetParametersResult  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from rclpy.time import Time  # noqa: E402
from rocker_bogie_msgs.msg import ContactForces, MotorStates, PlantStatus, WheelContact, WheelVoltages  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import Imu, JointState  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from .. import params_schema as schema  # noqa: E402
from ..hal import (  # noqa: E402
    Backend,
    available,
    outputs,
)
from ..hal.checks import SIM_TIME_REFUSED, change_problem, startup_problem  # noqa: E402
from ..hal.imu import ImuModel, ros_imu_fields  # noqa: E402
from ..hal.plant_core import PlantConfigError, PlantCore, start_backend  # noqa: E402
from ..hal.tf import Scene  # noqa: E402
from ..physics.params import (  # noqa: E402
    WHEEL_ORDER,
    RoverParams,
    load_params,
)
from ..physics.terrain import Terrain  # noqa: E402
from .parameters import declare_all, descriptor, usage  # noqa: E402
from .scene import ScenePublisher  # noqa: E402
from .spin import run_node  # noqa: E402

LEVELS = {"OK": DiagnosticStatus.OK, "WARN": DiagnosticStatus.WARN, "ERROR": DiagnosticStatus.ERROR}
PARAMETERS = {name: (o.default, descriptor(o)) for name, o in schema.PLANT.items()}


class PlantNode(Node):
    def __init__(self) -> None:
        super().__init__("plant")
        self._cfg = declare_all(self, PARAMETERS, schema.PLANT, PlantConfigError)
        self._cfg["can.ids"] = list(self._cfg["can.ids"])
        self._stopped = False
        if self.get_parameter("use_sim_time").value is True:
            raise PlantConfigError(f"parameter 'use_sim_time' = true: {SIM_TIME_REFUSED}")
        problem = startup_problem(self._cfg, available())
        if problem is not None:
            raise PlantConfigError(problem)
        self.params: RoverParams = load_params(self._cfg["rover_config"] or None)
        self.backend: Backend = start_backend(self.params, self._cfg)
        try:
            self._setup()
        except BaseException:
            self.stop()
            raise

    def _setup(self) -> None:
        c, log = self._cfg, self.get_logger()
        self.simulated = bool(self.backend.simulated)
        self.core = PlantCore(self.params, c, self.backend, time.monotonic(), self._log)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self.pub_joints = self.create_publisher(JointState, "joint_states", qos)
        self.pub_odom = self.create_publisher(Odometry, "odom", qos)
        self.pub_contacts = self.create_publisher(ContactForces, "contact_forces", qos)
        self.pub_motors = self.create_publisher(MotorStates, "motor_states", qos)
        self.pub_status = self.create_publisher(PlantStatus, "plant_status", qos)
        self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", qos)
        self.pub_clock = self.create_publisher(Clock, "/clock", qos) \
            if self.simulated and c["real_time_factor"] != 1.0 else None
        # The simulated IMU (sim backend only: a rover's own IMU driver publishes it otherwise).
        self.imu = ImuModel.from_parameters(self.params.gravity_m_s2, c) if self.simulated else None
        self.pub_imu = self.create_publisher(Imu, "imu", qos) if self.simulated else None
        # Best effort: it matches best-effort and reliable publishers alike (a reliable one would not match
        # the former); the last command_queue_depth commands are kept.
        self.create_subscription(WheelVoltages, "wheel_voltages", self._on_command,
                                 QoSProfile(depth=c["command_queue_depth"], reliability=ReliabilityPolicy.BEST_EFFORT))
        self.create_service(Trigger, "~/reset", self._on_reset)
        self.create_service(Trigger, "~/reset_fault", self._on_reset_fault)
        self._stamp0 = self.get_clock().now().nanoseconds * 1e-9
        terrain = getattr(self.backend, "terrain", None)
        self.scene = ScenePublisher(self, Scene(self.params), qos, bool(c["publish_link_tf"]),
                                    terrain if isinstance(terrain, Terrain) else None, c["x_rear_m"], self._stamp())
        self._timer = self.create_timer(1.0 / c["publish_rate_hz"], self._tick)
        log.info(self.core.startup_line())

    def _log(self, level: str, text: str) -> None:  # one call per severity: rclpy keys a logging call by its line
        if level == "error":
            self.get_logger().error(text)
        elif level == "warning":
            self.get_logger().warning(text)
        else:
            self.get_logger().info(text)

    # ----------------------------------------------------------------- parameters, inputs, services
    def _on_set_parameters(self, changes: list[Parameter]) -> SetParametersResult:
        for p in changes:
            problem = change_problem(p.name, p.value)
            if problem is not None:
                return SetParametersResult(successful=False, reason=problem)
        self._cfg.update({p.name: p.value for p in changes if p.name in self._cfg})
        return SetParametersResult(successful=True)

    def _on_command(self, msg: WheelVoltages) -> None:
        self.core.command(list(msg.names), [float(v) for v in msg.volts], time.monotonic())

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        response.success, response.message = self.core.reset(time.monotonic())
        return response

    def _on_reset_fault(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        response.success, response.message = self.core.reset_fault()
        return response

    # ----------------------------------------------------------------- loop
    def _tick(self) -> None:
        now = time.monotonic()
        out, new_fault = self.core.tick(now)
        if new_fault:
            self._publish_diagnostics(self.get_clock().now().to_msg(),
                                      self.core.stats.real_time_factor(time.monotonic(), self.core.backend_time()))
        if out is not None:
            self._publish(now, out)

    def _stamp(self) -> Any:
        if not self.simulated:
            return self.get_clock().now().to_msg()
        t = self.core.stamp_time() if self.pub_clock is not None else self._stamp0 + self.core.stamp_time()
        return Time(seconds=t).to_msg()

    def _publish(self, now: float, out: outputs.PlantOutputs) -> None:
        stamp = self._stamp()
        if self.pub_clock is not None:
            self.pub_clock.publish(Clock(clock=stamp))
        j = out.joints
        js = JointState(name=j.names, position=j.position, velocity=j.velocity, effort=j.effort)
        js.header.stamp = stamp
        self.pub_joints.publish(js)
        if out.odometry is not None:
            self._publish_odometry(stamp, out.odometry)
            if self.imu is not None:
                self._publish_imu(stamp, out.odometry)
        self.scene.publish(stamp, out, now)
        if (c := out.contacts) is not None:
            cf = ContactForces(estimated=c.estimated)
            cf.header.stamp, cf.header.frame_id = stamp, "odom"
            cf.wheels = [WheelContact(wheel=name, normal_force=c.normal_n[k], tangential_force=c.tangential_n[k],
                                      contact_angle=c.contact_angle_rad[k], slip=c.slip_m_s[k],
                                      in_contact=c.in_contact[k]) for k, name in enumerate(WHEEL_ORDER)]
            self.pub_contacts.publish(cf)
        m = out.motors
        ms = MotorStates(names=list(WHEEL_ORDER), current=m.current_a, torque=m.torque_nm, voltage=m.voltage_v)
        ms.header.stamp = stamp
        self.pub_motors.publish(ms)
        if self.core.stats.status_due(now):
            rtf, fields = self.core.status(now)
            st = PlantStatus(**fields)
            st.header.stamp = stamp
            self.pub_status.publish(st)
            self._publish_diagnostics(stamp, rtf)

    def _publish_odometry(self, stamp: Any, o: outputs.Odometry) -> None:
        od = Odometry()
        od.header.stamp, od.header.frame_id, od.child_frame_id = stamp, "odom", "base_link"
        # REP-103: planar X -> x, planar Y -> z; a nose-up pitch is a negative rotation about y.
        od.pose.pose.position.x, od.pose.pose.position.z = o.x_m, o.z_m
        od.pose.pose.orientation = Quaternion(x=0.0, y=math.sin(-o.pitch_rad / 2), z=0.0, w=math.cos(-o.pitch_rad / 2))
        od.twist.twist.linear.x, od.twist.twist.linear.z = o.v_forward_m_s, o.v_up_m_s  # in base_link
        od.twist.twist.angular.y = -o.pitch_rate_rad_s
        od.pose.covariance, od.twist.covariance = list(o.pose_covariance), list(o.twist_covariance)
        self.pub_odom.publish(od)

    def _publish_imu(self, stamp: Any, o: outputs.Odometry) -> None:
        assert self.imu is not None and self.pub_imu is not None
        c, sn = math.cos(o.pitch_rad), math.sin(o.pitch_rad)
        v_world = (c * o.v_forward_m_s - sn * o.v_up_m_s, sn * o.v_forward_m_s + c * o.v_up_m_s)
        q, rate_y, accel = ros_imu_fields(self.imu.read(self.core.stamp_time(), o.pitch_rad, o.pitch_rate_rad_s,
                                                        v_world))
        msg = Imu()
        msg.header.stamp, msg.header.frame_id = stamp, "base_link"
        msg.orientation = Quaternion(x=q[0], y=q[1], z=q[2], w=q[3])
        msg.angular_velocity.y = rate_y
        msg.linear_acceleration.x, msg.linear_acceleration.y, msg.linear_acceleration.z = accel
        self.pub_imu.publish(msg)

    def _publish_diagnostics(self, stamp: Any, rtf: float) -> None:
        level, message, values = self.core.diagnostics(rtf)
        diag = DiagnosticArray()
        diag.header.stamp = stamp
        diag.status.append(DiagnosticStatus(level=LEVELS[level], name="plant", hardware_id=self._cfg["backend"],
                                            message=message,
                                            values=[KeyValue(key=k, value=v) for k, v in values.items()]))
        self.pub_diag.publish(diag)

    def stop(self) -> None:
        """Zero every motor, then release the backend (shutdown). Idempotent."""
        if self._stopped:
            return
        self._stopped = True
        if getattr(self, "core", None) is not None:
            self.core.volts = [0.0, 0.0, 0.0]
        backend = getattr(self, "backend", None)
        if backend is not None:
            try:
                backend.deactivate()  # zero commands while the bus is still up
            finally:
                backend.close()


def main(args: list[str] | None = None) -> int:
    return run_node(PlantNode, "plant", args, usage(__doc__, schema.PLANT))


if __name__ == "__main__":
    sys.exit(main())

"""The ``plant`` node: wheel-voltage commands in; joint states, odometry, contact forces out.

The ``backend`` parameter chooses what the voltages drive, through the backend registry
(``rocker_bogie_sim.hal``): ``sim``, the bond-graph plant, or the motor controllers of a
physical rover (``vesc``, ``odrive``, or a backend of the ``rocker_bogie_sim.backends`` entry
point group). The topics, commands and services are the same for all of them.

Here are the timer, the publishers, the services and the parameter callbacks; what they decide
(tick, watchdog, faults, checks, outputs) is in ``hal/plant_core.py`` and its neighbours, without
ROS; the parameters are ``params_schema.PLANT``.

``model`` spatial runs the spatial rover (six wheels, four corner-steering servos; backend sim, or vesc /
odrive with the CAN ids of the rover3d config's ``can:`` section):
``terrain`` takes the 2.5D specs, the wheels are named front_left ... rear_right, odometry and imu
are 3D, and ``steering_angles`` (rocker_bogie_msgs/SteeringAngles, rad) commands the servos; a
malformed steering command is rejected and counted as a malformed voltage command is.

The loop (physics, then publishing) runs in a thread of its own at ``publish_rate_hz``, not on an
executor timer: the executor wakes only for commands, services and parameters (each of its
wake-ups rebuilds the wait set of every subscription, service and timer of the node). Inputs and
the loop share the core under one lock, held for the physics only, not while publishing. The
messages of each topic are reused from tick to tick.

Stamps: with the sim backend and ``real_time_factor`` 1 they are the wall-clock start time plus
the simulated time; otherwise the simulated time itself, and /clock is published for
``use_sim_time`` users. With a hardware backend they are the wall-clock time of the tick.
The plant is the clock: ``use_sim_time`` true is refused, and ``real_time_factor`` is fixed at
start (changing it would move the stamps off the clock they were started on).
"""

from __future__ import annotations

import array
import gc
import math
import sys
import threading
import time
from typing import Any

from . import ensure_ament_environment

ensure_ament_environment()

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rcl_interfaces.msg import SetParametersResult  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from rclpy.time import Time  # noqa: E402
from rocker_bogie_msgs.msg import (  # noqa: E402
    ContactForces,
    MotorStates,
    PlantStatus,
    SteeringAngles,
    WheelContact,
    WheelVoltages,
)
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
from ..hal.imu import ImuModel, SpatialImu, ros_imu_fields  # noqa: E402
from ..hal.plant_core import PlantConfigError, PlantCore, start_backend  # noqa: E402
from ..hal.tf import Scene  # noqa: E402
from ..hal.ticks import use_realtime_priority  # noqa: E402
from ..physics.params import (  # noqa: E402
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
        self.spatial = self._cfg["model"] == "spatial"
        params3d = None
        if self.spatial:
            from ..physics.spatial.params3d import load_params3d
            params3d = load_params3d(self._cfg["rover_config"] or None)
            self.params: RoverParams = params3d.planar
        else:
            self.params = load_params(self._cfg["rover_config"] or None)
        self.params3d = params3d
        self._lock = threading.Lock()  # the core, between the loop thread and the executor's callbacks
        self._halt = threading.Event()
        self._thread: threading.Thread | None = None
        self.backend: Backend = start_backend(self.params, self._cfg, params3d)
        try:
            self._setup()
        except BaseException:
            self.stop()
            raise

    def _setup(self) -> None:
        c, log = self._cfg, self.get_logger()
        self.simulated = bool(self.backend.simulated)
        self.core = PlantCore(self.params, c, self.backend, time.monotonic(), self._log, self.params3d)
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
        self.imu3d = SpatialImu.from_parameters(self.params.gravity_m_s2, c) if self.spatial else None
        self.pub_imu = self.create_publisher(Imu, "imu", qos) if self.simulated else None
        # Best effort: it matches best-effort and reliable publishers alike (a reliable one would not match
        # the former); the last command_queue_depth commands are kept.
        self.create_subscription(WheelVoltages, "wheel_voltages", self._on_command,
                                 QoSProfile(depth=c["command_queue_depth"], reliability=ReliabilityPolicy.BEST_EFFORT))
        self.create_service(Trigger, "~/reset", self._on_reset)
        self.create_service(Trigger, "~/reset_fault", self._on_reset_fault)
        if self.spatial:
            self.create_subscription(SteeringAngles, "steering_angles", self._on_steering,
                                     QoSProfile(depth=c["command_queue_depth"],
                                                reliability=ReliabilityPolicy.BEST_EFFORT))
        self._stamp0 = self.get_clock().now().nanoseconds * 1e-9
        terrain = getattr(self.backend, "terrain", None)
        if self.spatial:
            from ..hal.tf import Scene3D
            if terrain is None:  # hardware: the markers draw the ground the ``terrain`` parameter describes
                from ..physics.spatial.terrain25d import parse_terrain25d
                terrain = parse_terrain25d(c["terrain"])
            scene: Any = Scene3D(self.params3d, terrain)
        else:
            scene = Scene(self.params)
        self.scene = ScenePublisher(self, scene, qos, bool(c["publish_link_tf"]),
                                    terrain if isinstance(terrain, Terrain) else None, c["x_rear_m"], self._stamp())
        self._msgs = Messages(self.core.wheels)
        if self.imu3d is not None:
            self._msgs.imu.orientation_covariance = self.imu3d.orientation_covariance()
        self._period_s = 1.0 / c["publish_rate_hz"]
        log.info(self.core.startup_line())
        # The objects of the imports and the set-up stay: the collector no longer walks them (a full collection
        # over them took milliseconds, in the loop thread's way).
        gc.collect()
        gc.freeze()
        # A thread that wants the GIL while another runs Python waits up to this long before the holder is asked
        # to let it go (measured: 0.5 ms gave more late ticks than CPython's 5 ms with realtime_priority).
        sys.setswitchinterval(c["switch_interval_ms"] / 1000.0)
        self._thread = threading.Thread(target=self._loop, name="plant_loop", daemon=True)
        self._thread.start()
        self._prioritise_executor(int(c["realtime_priority"]))

    def _prioritise_executor(self, priority: int) -> None:
        """With ``realtime_priority`` P >= 2, the executor's thread (this one) on SCHED_FIFO at P - 1, after the
        set-up (the threads it started stay on the normal scheduler): on the normal scheduler it was preempted
        while it held the GIL, and the loop thread waited for it (measured once 68 ms)."""
        if priority > 1:
            use_realtime_priority(priority - 1)  # the loop thread warns if it is not permitted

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
        now = time.monotonic()
        names, volts = list(msg.names), [float(v) for v in msg.volts]
        with self._lock:
            self.core.command(names, volts, now)

    def _on_steering(self, msg: SteeringAngles) -> None:
        now = time.monotonic()
        names, angles = list(msg.names), [float(v) for v in msg.angles]
        with self._lock:
            self.core.steer(names, angles, now)

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        with self._lock:
            response.success, response.message = self.core.reset(time.monotonic())
        return response

    def _on_reset_fault(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        with self._lock:
            response.success, response.message = self.core.reset_fault()
        return response

    # ----------------------------------------------------------------- loop
    def _loop(self) -> None:
        """The tick at every period on the monotonic clock, until stop(); a late tick is not repeated."""
        # SCHED_FIFO at realtime_priority for this thread, one below for the executor's (_prioritise_executor);
        # the DDS threads stay on the normal scheduler.
        problem = use_realtime_priority(int(self._cfg["realtime_priority"]))
        if problem is not None:
            self.get_logger().warning(problem)
        next_s = time.monotonic() + self._period_s
        while not self._halt.is_set():
            if self._wait_until(next_s):
                break
            try:
                self._tick()
            except Exception:
                if not self.context.ok() or self._halt.is_set():
                    break  # shutting down: a publish into a closed context
                raise
            next_s += self._period_s
            now = time.monotonic()
            if next_s <= now:  # fell behind by a whole period: resynchronise
                next_s = now + self._period_s

    def _wait_until(self, deadline_s: float) -> bool:
        """Sleep until the monotonic instant ``deadline_s``; True when stop() was asked meanwhile."""
        wait_s = deadline_s - time.monotonic()
        return wait_s > 0.0 and self._halt.wait(wait_s)

    def _tick(self) -> None:
        now = time.monotonic()
        with self._lock:
            out, new_fault = self.core.tick(now)
            status = self.core.status(now) if out is not None and self.core.stats.status_due(now) else None
            rtf_fault = self.core.stats.real_time_factor(time.monotonic(), self.core.backend_time()) \
                if new_fault else 0.0
            stamp_t = self._stamp_time()
            imu = self._imu_reading(out)
            diag = self.core.diagnostics(status[0] if status is not None else rtf_fault) \
                if new_fault or status is not None else None
        if new_fault and diag is not None:
            self._publish_diagnostics(self.get_clock().now().to_msg(), diag)
        if out is not None:
            self._publish(now, out, stamp_t, imu, status, diag)

    def _stamp_time(self) -> float | None:
        """The stamp's seconds (sim backend), None for the wall clock (hardware)."""
        if not self.simulated:
            return None
        return self.core.stamp_time() if self.pub_clock is not None else self._stamp0 + self.core.stamp_time()

    def _stamp(self, t: float | None = None) -> Any:
        if t is None:
            t = self._stamp_time()
        if t is None:
            return self.get_clock().now().to_msg()
        return Time(seconds=t).to_msg()

    def _imu_reading(self, out: outputs.PlantOutputs | None) -> Any:
        if self.imu is None or out is None or out.odometry is None:
            return None
        o = out.odometry
        if isinstance(o, outputs.Odometry3D):
            assert self.imu3d is not None
            return self.imu3d.read(self.core.stamp_time(), o)
        c, sn = math.cos(o.pitch_rad), math.sin(o.pitch_rad)
        v_world = (c * o.v_forward_m_s - sn * o.v_up_m_s, sn * o.v_forward_m_s + c * o.v_up_m_s)
        return self.imu.read(self.core.stamp_time(), o.pitch_rad, o.pitch_rate_rad_s, v_world)

    def _publish(self, now: float, out: outputs.PlantOutputs, stamp_t: float | None, imu: Any,
                 status: tuple[float, dict[str, Any]] | None, diag: Any) -> None:
        stamp = self._stamp(stamp_t)
        m = self._msgs
        if self.pub_clock is not None:
            self.pub_clock.publish(Clock(clock=stamp))
        j = out.joints
        js = m.joints
        js.header.stamp = stamp
        if js.name != j.names:
            js.name = j.names
        js.position, js.velocity, js.effort = _d(j.position), _d(j.velocity), _d(j.effort)
        self.pub_joints.publish(js)
        if out.odometry is not None:
            self._publish_odometry(stamp, out.odometry)
            if imu is not None:
                self._publish_imu(stamp, imu)
        self.scene.publish(stamp, out, now)
        if (c := out.contacts) is not None:
            self._publish_contacts(stamp, out.wheels, c)
        mo = out.motors
        ms = m.motors
        ms.header.stamp = stamp
        ms.current, ms.torque, ms.voltage = _d(mo.current_a), _d(mo.torque_nm), _d(mo.voltage_v)
        self.pub_motors.publish(ms)
        if status is not None:
            st = PlantStatus(**status[1])
            st.header.stamp = stamp
            self.pub_status.publish(st)
            self._publish_diagnostics(stamp, diag)

    def _publish_contacts(self, stamp: Any, wheels: tuple[str, ...], c: outputs.Contacts) -> None:
        cf = self._msgs.contacts
        cf.header.stamp, cf.estimated = stamp, c.estimated
        for k, w in enumerate(cf.wheels):
            w.normal_force, w.tangential_force = c.normal_n[k], c.tangential_n[k]
            w.contact_angle, w.slip, w.in_contact = c.contact_angle_rad[k], c.slip_m_s[k], c.in_contact[k]
            if c.lateral_n is not None:
                w.lateral_force = c.lateral_n[k]
            if c.contact_point_m is not None:
                w.contact_point[:] = c.contact_point_m[k]
        self.pub_contacts.publish(cf)

    def _publish_odometry(self, stamp: Any, o: outputs.Odometry | outputs.Odometry3D) -> None:
        od = self._msgs.odom
        od.header.stamp = stamp
        pose, twist = od.pose.pose, od.twist.twist
        if isinstance(o, outputs.Odometry3D):
            pose.position.x, pose.position.y, pose.position.z = o.position_m
            q = pose.orientation
            q.x, q.y, q.z, q.w = o.quaternion_xyzw
            twist.linear.x, twist.linear.y, twist.linear.z = o.velocity_m_s  # in base_link
            twist.angular.x, twist.angular.y, twist.angular.z = o.angular_velocity_rad_s
        else:
            # REP-103: planar X -> x, planar Y -> z; a nose-up pitch is a negative rotation about y.
            pose.position.x, pose.position.z = o.x_m, o.z_m
            pose.orientation.y, pose.orientation.w = math.sin(-o.pitch_rad / 2), math.cos(-o.pitch_rad / 2)
            twist.linear.x, twist.linear.z = o.v_forward_m_s, o.v_up_m_s  # in base_link
            twist.angular.y = -o.pitch_rate_rad_s
        if self._msgs.covariances != (o.pose_covariance, o.twist_covariance):  # constant in simulation
            self._msgs.covariances = (o.pose_covariance, o.twist_covariance)
            od.pose.covariance, od.twist.covariance = list(o.pose_covariance), list(o.twist_covariance)
        self.pub_odom.publish(od)

    def _publish_imu(self, stamp: Any, reading: Any) -> None:
        assert self.pub_imu is not None
        msg = self._msgs.imu
        msg.header.stamp = stamp
        if self.spatial:
            q, rate, accel = reading
            msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z = rate
        else:
            q, rate_y, accel = ros_imu_fields(reading)
            msg.angular_velocity.y = rate_y
        o = msg.orientation
        o.x, o.y, o.z, o.w = q
        msg.linear_acceleration.x, msg.linear_acceleration.y, msg.linear_acceleration.z = accel
        self.pub_imu.publish(msg)

    def _publish_diagnostics(self, stamp: Any, diag: tuple[str, str, dict[str, str]]) -> None:
        level, message, values = diag
        msg = DiagnosticArray()
        msg.header.stamp = stamp
        msg.status.append(DiagnosticStatus(level=LEVELS[level], name="plant", hardware_id=self._cfg["backend"],
                                           message=message,
                                           values=[KeyValue(key=k, value=v) for k, v in values.items()]))
        self.pub_diag.publish(msg)

    def stop(self) -> None:
        """Zero every motor, then release the backend (shutdown). Idempotent."""
        if self._stopped:
            return
        self._stopped = True
        if getattr(self, "_halt", None) is not None:
            self._halt.set()
        thread = getattr(self, "_thread", None)
        if thread is not None and thread is not threading.current_thread():
            thread.join(timeout=5.0)
        if getattr(self, "core", None) is not None:
            self.core.volts = [0.0] * len(self.core.wheels)
        backend = getattr(self, "backend", None)
        if backend is not None:
            try:
                backend.deactivate()  # zero commands while the bus is still up
            finally:
                backend.close()


def _d(values: Any) -> array.array:
    """float64[] field values: an array('d') is taken as it is (a list is checked element by element)."""
    return array.array("d", values)


class Messages:
    """The messages of the 100 Hz topics, built once and refilled on every tick (publish serialises at once)."""

    def __init__(self, wheels: tuple[str, ...]) -> None:
        self.joints = JointState()
        self.odom = Odometry()
        self.odom.header.frame_id, self.odom.child_frame_id = "odom", "base_link"
        self.covariances: tuple[Any, Any] | None = None
        self.imu = Imu()
        self.imu.header.frame_id = "base_link"
        self.motors = MotorStates(names=list(wheels))
        self.contacts = ContactForces()
        self.contacts.header.frame_id = "odom"
        self.contacts.wheels = [WheelContact(wheel=name) for name in wheels]


def main(args: list[str] | None = None) -> int:
    return run_node(PlantNode, "plant", args, usage(__doc__, schema.PLANT))


if __name__ == "__main__":
    sys.exit(main())

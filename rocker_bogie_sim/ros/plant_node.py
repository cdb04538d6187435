"""The ``plant`` node: wheel-voltage commands in; joint states, odometry, contact forces out.

The ``backend`` parameter chooses what the voltages drive, through the backend registry
(``rocker_bogie_sim.hal``): ``sim``, the bond-graph plant, or the motor controllers of a
physical rover (``vesc``, ``odrive``, or a backend of the ``rocker_bogie_sim.backends`` entry
point group). The topics, commands and services are the same for all of them.

One timer drives everything: each tick writes the command to the backend, brings the backend
up to date (sim: whole fixed physics steps on simulated time, never on wall-clock time;
hardware: poll the bus, check the feedback age) and publishes. The subscription callback
only validates and stores the latest command. A watchdog holds every motor at 0 V when
commands stop; malformed commands are rejected whole, counted and warned about at a limited
rate; the node never dies on one.

With a hardware backend the node publishes measured joint states (the wheels, and rocker and
bogie where angle sensors report them), odometry from the wheel speeds, and contact forces
estimated from the motor currents and the quasi-static model (``estimated`` true in the
message). A backend fault (e.g. feedback older than ``can.feedback_timeout_s``) holds every
wheel at 0 V, is logged and reported on /diagnostics at ERROR level, and clears only when
the feedback is back and ``~/reset_fault`` is called. The backend is configured and
activated at start; on shutdown it is deactivated (zero commands) and then closed.

Stamps: with the sim backend and ``real_time_factor`` 1 they are the wall-clock start time plus
the simulated time; otherwise the simulated time itself, and /clock is published for
``use_sim_time`` users. With a hardware backend they are the wall-clock time of the tick.
The plant is the clock: ``use_sim_time`` true is refused, and ``real_time_factor`` is fixed at
start (changing it would move the stamps off the clock they were started on).
"""

from __future__ import annotations

import math
import re
import sys
import time
from typing import Any

from . import ensure_ament_environment

ensure_ament_environment()

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue  # noqa: E402
from geometry_msgs.msg import Quaternion  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rcl_interfaces.msg import (  # noqa: E402
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
from rclpy.exceptions import (  # noqa: E402
    InvalidParameterValueException,
    ParameterException,
    ParameterUninitializedException,
)
from rclpy.node import Node  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from rclpy.time import Time  # noqa: E402
from rocker_bogie_msgs.msg import (  # noqa: E402
    ContactForces,
    MotorStates,
    PlantStatus,
    WheelContact,
    WheelVoltages,
)
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

try:  # tf2_msgs is not on PyPI: /tf is published on ROS installs that have it
    from geometry_msgs.msg import TransformStamped
    from tf2_msgs.msg import TFMessage
except ImportError:  # pragma: no cover - depends on the install
    TFMessage = None

from .. import params_schema as schema  # noqa: E402
from ..errors import RockerBogieError  # noqa: E402
from ..hal import Backend, BackendFault, Feedback, HalError, State, available, backend_class  # noqa: E402
from ..hal.estimate import (  # noqa: E402
    WheelOdometry,
    absolute_wheel_speeds,
    estimate_contacts,
    integrate_odometry,
    joint_states,
    wheel_torque_nm,
)
from ..physics.params import RoverParams, load_params  # noqa: E402
from ..physics.plant import JOINTS, WHEEL_ORDER, Snapshot  # noqa: E402
from .spin import run_node  # noqa: E402

CATCH_UP_TICKS = 10

SIM_TIME_REFUSED = ("the plant is the clock (its timer runs on the wall clock; with real_time_factor != 1 it "
                    "publishes /clock for the other nodes)")
FIXED_WHILE_RUNNING = tuple(o.name for o in schema.PLANT.values() if o.fixed_while_running)


class PlantConfigError(RockerBogieError):
    """A parameter of the plant node is invalid."""


def descriptor(option: schema.Option) -> ParameterDescriptor:
    """The ROS descriptor of a schema option: its type, description (with the unit), range, read-only flag."""
    default = option.default
    kind = (ParameterType.PARAMETER_STRING if isinstance(default, str) else
            ParameterType.PARAMETER_BOOL if isinstance(default, bool) else
            ParameterType.PARAMETER_INTEGER if isinstance(default, int) else
            ParameterType.PARAMETER_DOUBLE if isinstance(default, float) else ParameterType.PARAMETER_INTEGER_ARRAY)
    d = ParameterDescriptor(description=schema.describe(option), type=kind, read_only=option.read_only)
    lo, hi = option.lo, option.hi
    if lo is not None and hi is not None and option.integer:
        d.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=1)]
    elif lo is not None and hi is not None:
        d.floating_point_range = [FloatingPointRange(from_value=float(lo), to_value=float(hi), step=0.0)]
    return d


PARAMETERS: dict[str, tuple[Any, ParameterDescriptor]] = {
    name: (option.default, descriptor(option)) for name, option in schema.PLANT.items()}
_RANGE_CHECKED = {name for name, option in schema.PLANT.items() if option.ranged}


def _out_of_range(name: str, shown: str) -> str:
    return f"parameter '{name}' = {shown} is out of range {schema.range_text(schema.PLANT[name])}"


def range_problem(name: str, value: Any) -> str | None:
    """Why a range-checked parameter value is refused (one line), or None."""
    o = schema.PLANT[name]
    if not isinstance(value, int if o.integer else float) or not o.in_range(value):
        return _out_of_range(name, repr(value))
    return None


def declare_problem(name: str, exc: ParameterException) -> str:
    """One line for a value rclpy refused while declaring ``name`` (out of its range, or of the wrong type)."""
    text = str(exc.args[0]) if exc.args else str(exc)
    text = text.removesuffix(f": {name}")
    if isinstance(exc, InvalidParameterValueException) and name in _RANGE_CHECKED:
        found = re.search(r"value \((.*?)\) for parameter", text)
        return _out_of_range(name, found.group(1) if found else "?")
    return f"parameter '{name}': {text}"


def validate_command(names: list[str], volts: list[float]) -> str | None:
    """Why a WheelVoltages command is malformed (one line), or None if it is fine."""
    if len(names) != len(volts):
        return f"names has {len(names)} entries but volts has {len(volts)}"
    if len(volts) != len(WHEEL_ORDER):
        return f"expected {len(WHEEL_ORDER)} wheels ({', '.join(WHEEL_ORDER)}), got {len(volts)}"
    for name in names:
        if name not in WHEEL_ORDER:
            return f"unknown wheel '{name}'; allowed: {', '.join(WHEEL_ORDER)}"
    if len(set(names)) != len(names):
        return f"wheel names repeat: {', '.join(names)}"
    for k, v in enumerate(volts):
        if not math.isfinite(v):
            return f"volts[{k}] = {v} is not finite"
    return None


def backend_options(cfg: dict[str, Any], simulated: bool) -> dict[str, Any]:
    """The options the chosen backend is built with, from the node's parameters."""
    if simulated:
        return {"terrain": cfg["terrain"], "physics_rate_hz": cfg["physics_rate_hz"], "x_rear_m": cfg["x_rear_m"],
                "supply_v": cfg["voltage_limit"]}
    options = {key: cfg[schema.CAN_PREFIX + key] for key in schema.CAN}
    options["ids"] = [int(v) for v in options["ids"]]
    return options


class PlantNode(Node):
    def __init__(self) -> None:
        super().__init__("plant")
        for name, (default, descriptor) in PARAMETERS.items():
            try:
                self.declare_parameter(name, default, descriptor)
            except ParameterException as exc:
                raise PlantConfigError(declare_problem(name, exc)) from None
        self._cfg = {}
        for name, (default, _) in PARAMETERS.items():
            try:
                self._cfg[name] = self.get_parameter(name).value
            except ParameterUninitializedException:  # `-p NAME:=[]`: an empty list has no type
                raise PlantConfigError(f"parameter '{name}' = []: an empty list has no type; give a value like "
                                       f"{default!r}") from None
        self._cfg["can.ids"] = list(self._cfg["can.ids"])
        self._stopped = False
        if self.get_parameter("use_sim_time").value is True:
            raise PlantConfigError(f"parameter 'use_sim_time' = true: {SIM_TIME_REFUSED}")
        self._check_startup()
        self.params: RoverParams = load_params(self._cfg["rover_config"] or None)
        self.backend: Backend = self._start_backend()
        try:
            self._setup()
        except BaseException:
            self.stop()
            raise

    def _start_backend(self) -> Backend:
        """Build, configure and activate the chosen backend (closed again if any of it fails)."""
        name = self._cfg["backend"]
        try:
            cls = backend_class(name)
        except ImportError as exc:
            raise PlantConfigError(f"parameter 'backend' = '{name}': the backend cannot be loaded ({exc})") from None
        self.simulated = bool(cls.simulated)
        if not self.simulated and self._cfg["real_time_factor"] != 1.0:
            raise PlantConfigError(f"parameter 'real_time_factor' = {self._cfg['real_time_factor']:g}: backend "
                                   f"'{name}' runs in real time (1.0 only)")
        backend = cls.from_options(self.params, backend_options(self._cfg, self.simulated))
        try:
            backend.configure()
            backend.activate()
        except BaseException:
            backend.close()
            raise
        return backend

    def _setup(self) -> None:
        self.add_on_set_parameters_callback(self._on_set_parameters)
        reliable10 = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self.pub_joints = self.create_publisher(JointState, "joint_states", reliable10)
        self.pub_odom = self.create_publisher(Odometry, "odom", reliable10)
        self.pub_contacts = self.create_publisher(ContactForces, "contact_forces", reliable10)
        self.pub_motors = self.create_publisher(MotorStates, "motor_states", reliable10)
        self.pub_status = self.create_publisher(PlantStatus, "plant_status", reliable10)
        self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", reliable10)
        self.pub_clock = self.create_publisher(Clock, "/clock", reliable10) \
            if self.simulated and self._cfg["real_time_factor"] != 1.0 else None
        self.pub_tf = self.create_publisher(TFMessage, "/tf", reliable10) if TFMessage is not None else None
        self.create_subscription(WheelVoltages, "wheel_voltages", self._on_command,
                                 QoSProfile(depth=self._cfg["command_queue_depth"],
                                            reliability=ReliabilityPolicy.RELIABLE))
        self.create_service(Trigger, "~/reset", self._on_reset)
        self.create_service(Trigger, "~/reset_fault", self._on_reset_fault)
        self.accepted = 0
        self.rejected = 0
        self.overruns = 0
        self.backend_errors = 0
        self._volts = [0.0, 0.0, 0.0]
        self._last_command = -math.inf
        self._watchdog_active = True
        self._reported_fault: str | None = None
        self._odometry: WheelOdometry | None = None
        self._feedback: Feedback | None = None
        self._stamp0 = self.get_clock().now().nanoseconds * 1e-9
        self._time0 = self.backend.time_s
        self._sync(time.monotonic())
        self._first_tick = True
        self._last_tick: float | None = None
        self._jitter: list[float] = []
        self._ticks = 0
        self._late = 0
        self._p50 = self._p99 = 0.0
        self._period = 1.0 / self._cfg["publish_rate_hz"]
        self._status_wall = time.monotonic()
        self._status_sim = self._backend_time()
        self._timer = self.create_timer(1.0 / self._cfg["publish_rate_hz"], self._tick)
        name = self._cfg["backend"]
        if self.simulated:
            plant = getattr(self.backend, "plant", None)
            equations = f" ({plant.model.engine} equations)" if plant is not None else ""
            where = f"terrain {self._cfg['terrain']}, physics {self._cfg['physics_rate_hz']:g} Hz"
        else:
            equations = ""
            where = (f"CAN {self._cfg['can.interface']}:{self._cfg['can.channel']}, ids {self._cfg['can.ids']}, "
                     f"feedback timeout {self._cfg['can.feedback_timeout_s']:g} s")
        self.get_logger().info(
            f"plant up: backend {name}{equations}, {where}, publishing {self._cfg['publish_rate_hz']:g} Hz, "
            f"real-time factor {self._cfg['real_time_factor']:g}")

    # ----------------------------------------------------------------- parameters
    def _check_startup(self) -> None:
        c = self._cfg
        for name in _RANGE_CHECKED:
            problem = range_problem(name, c[name])
            if problem is not None:
                raise PlantConfigError(problem)
        if c["publish_rate_hz"] > c["physics_rate_hz"]:
            raise PlantConfigError(f"parameter 'publish_rate_hz' = {c['publish_rate_hz']:g} must not exceed "
                                   f"physics_rate_hz = {c['physics_rate_hz']:g}")
        table = available()
        if c["backend"] not in table:
            raise PlantConfigError(f"parameter 'backend' = '{c['backend']}' is unknown; available: "
                                   f"{', '.join(sorted(table))}")
        ids = c["can.ids"]
        if len(ids) != len(WHEEL_ORDER):
            raise PlantConfigError(f"parameter 'can.ids' has {len(ids)} entries, expected {len(WHEEL_ORDER)} "
                                   f"({', '.join(WHEEL_ORDER)})")
        if len(set(ids)) != len(ids) or min(ids) < 0:
            raise PlantConfigError(f"parameter 'can.ids' = {ids} must be distinct ids >= 0")

    def _on_set_parameters(self, changes: list[Parameter]) -> SetParametersResult:
        for p in changes:
            if p.name in FIXED_WHILE_RUNNING:
                return SetParametersResult(successful=False, reason=f"'{p.name}' is fixed while the plant runs")
            if p.name == "use_sim_time" and p.value is True:
                return SetParametersResult(successful=False, reason=f"'use_sim_time' stays false: {SIM_TIME_REFUSED}")
            problem = range_problem(p.name, p.value) if p.name in _RANGE_CHECKED else None
            if problem is not None:
                return SetParametersResult(successful=False, reason=problem)
        for p in changes:
            if p.name in self._cfg:
                self._cfg[p.name] = p.value
        return SetParametersResult(successful=True)

    # ----------------------------------------------------------------- inputs
    def _on_command(self, msg: WheelVoltages) -> None:
        names, volts = list(msg.names), [float(v) for v in msg.volts]
        problem = validate_command(names, volts)
        if problem is not None:
            self.rejected += 1
            self.get_logger().warning(f"rejected wheel_voltages ({self.rejected} so far): {problem}",
                                      throttle_duration_sec=2.0)
            return
        limit = self._cfg["voltage_limit"]
        by_name = dict(zip(names, volts, strict=True))
        self._volts = [max(-limit, min(limit, by_name[w])) for w in WHEEL_ORDER]
        self._last_command = time.monotonic()
        self.accepted += 1
        if self._watchdog_active and self.accepted > 1:
            self.get_logger().info("commands resumed")
        self._watchdog_active = False

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        if not self.simulated:
            response.success = False
            response.message = (f"backend '{self._cfg['backend']}' drives real wheels: the rover cannot be put back; "
                                f"~/reset_fault clears a fault")
            return response
        try:
            self.backend.reset()
        except HalError as exc:
            response.success = False
            response.message = str(exc)
            return response
        self._sync(time.monotonic())
        response.success = True
        response.message = f"rover back at x_rear = {self._cfg['x_rear_m']:g} m"
        self.get_logger().info(response.message)
        return response

    def _on_reset_fault(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        was = self.backend.fault
        if self.backend.reset_fault():
            response.success = True
            if was is None:
                response.message = "no fault"
            else:
                # Wheels move again only on a command sent after the reset.
                self._watchdog_active = True
                self._last_command = -math.inf
                response.message = f"fault cleared ({was}); motors at 0 V until the next command"
                self.get_logger().info(response.message)
                self._reported_fault = None
        else:
            response.success = False
            response.message = f"fault persists: {self.backend.fault}"
        return response

    # ----------------------------------------------------------------- loop
    def _backend_time(self) -> float:
        """Seconds on the backend's clock since start (simulated time for sim, since its last reset)."""
        return self.backend.time_s if self.simulated else self.backend.time_s - self._time0

    def _sync(self, now: float) -> None:
        self._wall0 = now
        self._sim0 = self.backend.time_s

    def _tick(self) -> None:
        now = time.monotonic()
        if self._first_tick:  # start the simulated clock at the first tick, not at construction
            self._first_tick = False
            self._sync(now)
        elif self._last_tick is not None:
            jitter_ms = abs(now - self._last_tick - self._period) * 1000.0
            self._jitter.append(jitter_ms)
            self._ticks += 1
            self._late += jitter_ms > 2.0
        self._last_tick = now
        if not self._watchdog_active and now - self._last_command > self._cfg["command_timeout_s"]:
            self._watchdog_active = True
            self.get_logger().warning(f"no wheel_voltages for {self._cfg['command_timeout_s']:g} s: motors at 0 V")
        self._write([0.0, 0.0, 0.0] if self._watchdog_active else self._volts)
        if self.simulated:
            rtf = self._cfg["real_time_factor"]
            target = self._sim0 + (now - self._wall0) * rtf
            per_tick = self._cfg["physics_rate_hz"] / self._cfg["publish_rate_hz"] * rtf
            # Catch up at most CATCH_UP_TICKS ticks' worth of physics (a scheduler hiccup); beyond
            # that the tick is an overrun and the simulated clock is resynchronised to the wall.
            capped = self._update(target, max(1, math.ceil(CATCH_UP_TICKS * per_tick)))
        else:
            capped = self._update(now, CATCH_UP_TICKS)
        if capped:
            self.overruns += 1
            self.get_logger().warning(f"physics fell behind its target time ({self.overruns} overruns)",
                                      throttle_duration_sec=5.0)
            self._sync(now)
        if not self.backend.healthy():
            self.get_logger().error("the plant blew up (non-finite state): reset to the start")
            self.backend.reset()
            self._sync(now)
        try:
            fb = self.backend.read()
        except HalError as exc:
            self._backend_error("read", exc)
            return
        self._feedback = fb
        self._check_fault()
        self._publish(now, fb)

    def _write(self, volts: list[float]) -> None:
        if self.backend.state is not State.ACTIVE:  # FAULT: the backend holds 0 V itself
            return
        try:
            self.backend.write(volts)
        except BackendFault:
            pass  # entered the fault inside write: reported by _check_fault
        except HalError as exc:
            self._backend_error("write", exc)

    def _update(self, t_s: float, max_steps: int) -> bool:
        try:
            return self.backend.update(t_s, max_steps)
        except HalError as exc:
            self._backend_error("update", exc)
            return False

    def _backend_error(self, what: str, exc: HalError) -> None:
        self.backend_errors += 1
        self.get_logger().warning(f"backend {what} failed ({self.backend_errors} errors so far): {exc}",
                                  throttle_duration_sec=2.0)

    def _check_fault(self) -> None:
        fault = self.backend.fault
        if fault == self._reported_fault:
            return
        self._reported_fault = fault
        if fault is not None:
            self.get_logger().error(f"backend fault: {fault}; motors at 0 V until the feedback is back and "
                                    f"~/reset_fault is called")
            self._publish_diagnostics(self.get_clock().now().to_msg(), self._status_rtf())

    def _stamp(self) -> Any:
        if not self.simulated:
            return self.get_clock().now().to_msg()
        t = self.backend.time_s if self.pub_clock is not None else self._stamp0 + self.backend.time_s
        return Time(seconds=t).to_msg()

    def _publish(self, now: float, fb: Feedback) -> None:
        stamp = self._stamp()
        if self.pub_clock is not None:
            clock = Clock()
            clock.clock = stamp
            self.pub_clock.publish(clock)
        if fb.snapshot is not None:
            self._publish_simulated(stamp, fb.snapshot)
        else:
            self._publish_measured(stamp, fb)
        if now - self._status_wall >= 1.0:
            self._publish_status(now, stamp)

    def _publish_odometry(self, stamp: Any, x: float, z: float, pitch: float, v_forward: float, v_up: float,
                          pitch_rate: float) -> None:
        od = Odometry()
        od.header.stamp = stamp
        od.header.frame_id = "odom"
        od.child_frame_id = "base_link"
        # REP-103: planar X -> x, planar Y -> z; a nose-up pitch is a negative rotation about y.
        od.pose.pose.position.x = x
        od.pose.pose.position.z = z
        od.pose.pose.orientation = Quaternion(x=0.0, y=math.sin(-pitch / 2), z=0.0, w=math.cos(-pitch / 2))
        od.twist.twist.linear.x = v_forward  # in base_link
        od.twist.twist.linear.z = v_up
        od.twist.twist.angular.y = -pitch_rate
        self.pub_odom.publish(od)
        if self.pub_tf is not None:
            tf = TransformStamped()
            tf.header = od.header
            tf.child_frame_id = "base_link"
            tf.transform.translation.x, tf.transform.translation.z = x, z
            tf.transform.rotation = od.pose.pose.orientation
            self.pub_tf.publish(TFMessage(transforms=[tf]))

    def _publish_simulated(self, stamp: Any, s: Snapshot) -> None:
        js = JointState()
        js.header.stamp = stamp
        js.name = list(JOINTS)
        js.position, js.velocity, js.effort = s.joint_position, s.joint_velocity, s.joint_effort
        self.pub_joints.publish(js)
        c, sn = math.cos(s.pitch), math.sin(s.pitch)
        self._publish_odometry(stamp, s.x_G, s.y_G, s.pitch, c * s.v_Gx + sn * s.v_Gy, -sn * s.v_Gx + c * s.v_Gy,
                               s.pitch_rate)
        cf = ContactForces(estimated=False)
        cf.header.stamp = stamp
        cf.header.frame_id = "odom"
        for k, name in enumerate(WHEEL_ORDER):
            cf.wheels.append(WheelContact(wheel=name, normal_force=s.normal_force[k],
                                          tangential_force=s.tangential_force[k], contact_angle=s.contact_angle[k],
                                          slip=s.slip[k], in_contact=s.normal_force[k] > 1e-3))
        self.pub_contacts.publish(cf)
        ms = MotorStates()
        ms.header.stamp = stamp
        ms.names = list(WHEEL_ORDER)
        ms.current, ms.torque, ms.voltage = s.current, s.wheel_torque, s.voltage
        self.pub_motors.publish(ms)

    def _publish_measured(self, stamp: Any, fb: Feedback) -> None:
        motor = self.params.motor
        js = JointState()
        js.header.stamp = stamp
        js.name, js.position, js.velocity, js.effort = joint_states(fb, motor)
        self.pub_joints.publish(js)
        speeds = [w.velocity_rad_s for w in fb.wheels]
        currents = [w.current_a for w in fb.wheels]
        pitch = fb.rocker_rad if fb.rocker_rad is not None and math.isfinite(fb.rocker_rad) else None
        rate = fb.rocker_rate_rad_s if fb.rocker_rate_rad_s is not None and math.isfinite(fb.rocker_rate_rad_s) \
            else None
        finite = all(math.isfinite(v) for v in speeds + currents)
        if finite and (self._odometry is None or fb.t_s >= self._odometry.t_s):
            absolute = absolute_wheel_speeds(speeds, fb.rocker_rate_rad_s, fb.bogie_rate_rad_s)
            self._odometry = integrate_odometry(self._odometry, fb.t_s, absolute, self.params.wheel_radius_m,
                                                pitch, rate)
        if self._odometry is not None:
            o = self._odometry
            self._publish_odometry(stamp, o.x_m, o.z_m, o.pitch_rad, o.speed_m_s, 0.0, o.pitch_rate_rad_s)
        est = None
        if finite:
            try:
                est = estimate_contacts(self.params, currents, speeds, fb.rocker_rad, fb.bogie_rad)
            except ValueError as exc:  # a non-finite angle, a pose the model cannot hold
                self.get_logger().warning(f"no contact-force estimate: {exc}", throttle_duration_sec=5.0)
        if est is not None:
            cf = ContactForces(estimated=True)
            cf.header.stamp = stamp
            cf.header.frame_id = "odom"
            for k, name in enumerate(WHEEL_ORDER):
                cf.wheels.append(WheelContact(wheel=name, normal_force=est.normal_n[k],
                                              tangential_force=est.tangential_n[k],
                                              contact_angle=est.contact_angle_rad[k], slip=math.nan,
                                              in_contact=est.in_contact[k]))
            self.pub_contacts.publish(cf)
        ms = MotorStates()
        ms.header.stamp = stamp
        ms.names = list(WHEEL_ORDER)
        ms.current = currents
        ms.torque = [wheel_torque_nm(i, motor) for i in currents]
        ms.voltage = list(fb.commanded_v)
        self.pub_motors.publish(ms)

    def _status_rtf(self) -> float:
        dt = time.monotonic() - self._status_wall
        return (self._backend_time() - self._status_sim) / dt if dt > 0.0 else 0.0

    def _publish_status(self, now: float, stamp: Any) -> None:
        t_s = self._backend_time()
        rtf = (t_s - self._status_sim) / (now - self._status_wall)
        self._status_wall, self._status_sim = now, t_s
        jitter = sorted(self._jitter) or [0.0]
        self._jitter = []
        self._p50, self._p99 = jitter[len(jitter) // 2], jitter[min(len(jitter) - 1, int(0.99 * len(jitter)))]
        st = PlantStatus(backend=self._cfg["backend"], sim_time=t_s, real_time_factor=max(rtf, 0.0),
                         commands_accepted=self.accepted, commands_rejected=self.rejected, overruns=self.overruns,
                         watchdog_active=self._watchdog_active, tick_jitter_p50_ms=self._p50,
                         tick_jitter_p99_ms=self._p99, ticks=self._ticks, ticks_late_2ms=self._late)
        st.header.stamp = stamp
        self.pub_status.publish(st)
        self._publish_diagnostics(stamp, rtf)

    def _publish_diagnostics(self, stamp: Any, rtf: float) -> None:
        fault = self.backend.fault
        if fault is not None:
            level, message = DiagnosticStatus.ERROR, f"fault: {fault}"
        elif self.overruns or self._watchdog_active:
            level = DiagnosticStatus.WARN
            message = "watchdog: motors at 0 V" if self._watchdog_active else "running"
        else:
            level, message = DiagnosticStatus.OK, "running"
        values = {"sim_time_s": f"{self._backend_time():.3f}", "real_time_factor": f"{rtf:.3f}",
                  "commands_accepted": str(self.accepted), "commands_rejected": str(self.rejected),
                  "overruns": str(self.overruns), "watchdog_active": str(self._watchdog_active),
                  "tick_jitter_p99_ms": f"{self._p99:.3f}", "backend_state": self.backend.state.value,
                  "fault": fault or "", "backend_errors": str(self.backend_errors)}
        fb = self._feedback
        if fb is not None and not self.simulated:
            for name, w in zip(WHEEL_ORDER, fb.wheels, strict=True):
                values[f"{name}_feedback_age_s"] = f"{w.age_s:.3f}"
                values[f"{name}_bus_voltage_v"] = f"{w.bus_voltage_v:.2f}"
                values[f"{name}_temperature_c"] = f"{w.temperature_c:.1f}"
                values[f"{name}_fault_flags"] = ",".join(w.fault_flags)
        for key, value in self.backend.diagnostics().items():  # CAN: frame counters, interface, feedback ages
            values.setdefault(f"backend_{key}", value)
        diag = DiagnosticArray()
        diag.header.stamp = stamp
        diag.status.append(DiagnosticStatus(level=level, name="plant", hardware_id=self._cfg["backend"],
                                            message=message,
                                            values=[KeyValue(key=k, value=v) for k, v in values.items()]))
        self.pub_diag.publish(diag)

    def stop(self) -> None:
        """Zero every motor, then release the backend (shutdown). Idempotent."""
        if self._stopped:
            return
        self._stopped = True
        self._volts = [0.0, 0.0, 0.0]
        backend = getattr(self, "backend", None)
        if backend is not None:
            try:
                backend.deactivate()  # zero commands while the bus is still up
            finally:
                backend.close()


def usage() -> str:
    """The --help text: what the node does and its parameters."""
    return ((__doc__ or "").split("\n\n")[0] + "\n\nparameters (--ros-args -p NAME:=VALUE):\n"
            + "\n".join(schema.usage_lines(schema.PLANT)))


def main(args: list[str] | None = None) -> int:
    return run_node(PlantNode, "plant", args, usage())


if __name__ == "__main__":
    sys.exit(main())

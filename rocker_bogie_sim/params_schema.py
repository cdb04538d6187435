"""The parameters of the ``plant`` and ``controller`` nodes, and the CAN options: one table (no rclpy here).

Each :class:`Option` has its default, its range, its unit, a description and whether it is
read-only (declared read-only in ROS). The plant node builds its parameter descriptors from
:data:`PLANT`, the controller node from :data:`CONTROLLER`; the CAN backends validate their
options against :data:`CAN` (the plant's ``can.*`` parameters without the prefix) and the CAN
emulator's command line takes its CAN arguments from it. ``config/plant.yaml`` and the docs
are held to these tables by ``test/test_params_schema.py``.

The CAN ranges are the ones real hardware allows:

* ``bitrate`` 10 kbit/s to 1 Mbit/s, the CAN 2.0 bit rates (CAN FD's faster data phase is not used);
* ``send_rate_hz`` 1 to 1000 Hz: one command tick per millisecond at most (a 1 kHz loop; three
  wheels at 1 Mbit/s take about 0.4 ms of bus time per tick), and a rate below 1 Hz would let a
  wheel run on a stale command for seconds;
* ``feedback_timeout_s`` 0.01 to 10 s: below 10 ms the feedback of a controller sending at
  100 Hz would fault on one late frame; above 10 s a silent controller would drive unwatched for
  too long;
* ``angle_sensor_id`` -1 (none) or an 11-bit standard id, as the sensor sends (``can_angle``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Option:
    """One parameter: ``lo`` / ``hi`` bound a number (inclusive unless ``lo_open``); None: no range."""

    name: str
    default: Any
    description: str
    unit: str = ""
    lo: float | None = None
    hi: float | None = None
    read_only: bool = False
    lo_open: bool = False
    fixed_while_running: bool = False
    """Not read-only in ROS, but refused by the node's parameter callback while it runs."""

    @property
    def ranged(self) -> bool:
        return self.lo is not None or self.hi is not None

    @property
    def integer(self) -> bool:
        return isinstance(self.default, int) and not isinstance(self.default, bool)

    def in_range(self, value: Any) -> bool:
        """True if ``value`` is a number of the option's kind inside its range."""
        if isinstance(value, bool) or not isinstance(value, int | float):
            return False
        if self.integer and not isinstance(value, int):
            return False
        if not math.isfinite(value):
            return False
        lo = -math.inf if self.lo is None else self.lo
        hi = math.inf if self.hi is None else self.hi
        return (lo < value if self.lo_open else lo <= value) and value <= hi


def _table(*options: Option) -> dict[str, Option]:
    return {o.name: o for o in options}


ANGLE_SENSOR_MAX_ID = 0x7FF
"""The angle sensor sends on an 11-bit standard id."""

CAN = _table(
    Option("interface", "socketcan", "python-can interface: socketcan | virtual | udp_multicast | ...",
           read_only=True),
    Option("channel", "can0", "python-can channel, e.g. can0", read_only=True),
    Option("bitrate", 500000, "CAN bit rate", "bit/s", 10_000, 1_000_000, read_only=True),
    Option("ids", [1, 2, 3], "controller CAN ids of the front, middle and rear wheels", read_only=True),
    Option("feedback_timeout_s", 0.2, "fault when a wheel's feedback is older", "s", 0.01, 10.0, read_only=True),
    Option("angle_sensor_id", -1, "CAN id of the rocker/bogie angle sensor (-1: none)", "", -1,
           ANGLE_SENSOR_MAX_ID, read_only=True),
    Option("send_rate_hz", 100.0, "rate at which commands are sent to the controllers", "Hz", 1.0, 1000.0,
           read_only=True),
)
"""The options of every CAN backend; the plant node has them as ``can.NAME`` parameters."""

CAN_PREFIX = "can."

PLANT = _table(
    Option("model", "planar", "planar (three wheel pairs, drives straight) | spatial (six wheels, corner steering; "
                              "CAN ids in rover3d.yaml's can:)", read_only=True),
    Option("rover_config", "", "rover YAML path ('' = the installed config/rover.yaml, spatial: config/rover3d.yaml)",
           read_only=True),
    Option("terrain", "flat", "terrain spec: flat | slope:angle=30,start=1.0 | step:height=0.1,start=1.0 | "
                              "ditch:... | profile:PATH.csv; spatial: the 2.5D specs (rock:..., rough:..., "
                              "oblique_step:..., heightmap:PATH, combined with +)", read_only=True),
    Option("x_rear_m", 0.0, "rear wheel x at the start and after reset", "m", -1000.0, 1000.0,
           fixed_while_running=True),
    Option("physics_rate_hz", 1000.0, "fixed physics step rate", "Hz", 100.0, 10000.0, fixed_while_running=True),
    Option("publish_rate_hz", 100.0, "timer and publishing rate", "Hz", 1.0, 1000.0, fixed_while_running=True),
    Option("command_timeout_s", 0.5, "watchdog: 0 V after this long without a command", "s", 0.01, 60.0),
    Option("voltage_limit", 12.0, "commands are clamped to +-voltage_limit", "V", 0.0, 48.0),
    Option("backend", "sim", "sim (bond-graph plant) | vesc | odrive | a backend of the rocker_bogie_sim.backends "
                             "entry points", read_only=True),
    Option("real_time_factor", 1.0, "simulated s per wall s, fixed at start; != 1 publishes /clock", "", 0.01, 100.0,
           fixed_while_running=True),
    Option("command_queue_depth", 1, "wheel_voltages subscription depth (best effort, keep last)", "", 1, 10000,
           read_only=True),
    # The simulated IMU (sim backend only): white noise (standard deviations) and constant biases.
    Option("imu_pitch_noise_rad", 0.0, "imu: pitch noise (standard deviation)", "rad", 0.0, 1.0, read_only=True),
    Option("imu_rate_noise_rad_s", 0.0, "imu: pitch-rate noise (standard deviation)", "rad/s", 0.0, 10.0,
           read_only=True),
    Option("imu_accel_noise_m_s2", 0.0, "imu: acceleration noise per axis (standard deviation)", "m/s^2", 0.0, 100.0,
           read_only=True),
    Option("imu_pitch_bias_rad", 0.0, "imu: pitch bias", "rad", -1.0, 1.0, read_only=True),
    Option("imu_rate_bias_rad_s", 0.0, "imu: pitch-rate bias", "rad/s", -10.0, 10.0, read_only=True),
    Option("imu_accel_bias_m_s2", 0.0, "imu: acceleration bias, both axes", "m/s^2", -100.0, 100.0, read_only=True),
    Option("imu_orientation_noise_rad", 0.0, "imu, model spatial: orientation noise per body axis (standard "
                                             "deviation of a small rotation)", "rad", 0.0, 1.0, read_only=True),
    Option("imu_orientation_bias_rad", 0.0, "imu, model spatial: orientation bias, a rotation by this angle about "
                                            "each body axis", "rad", -1.0, 1.0, read_only=True),
    Option("realtime_priority", 0, "SCHED_FIFO priority of the plant's loop thread (1 ... 99; 0: the normal "
                                   "scheduler), the executor's thread one below; where not permitted, a warning "
                                   "and the normal scheduler", "", 0, 99,
           read_only=True),
    Option("switch_interval_ms", 5.0, "the interpreter's thread switch interval (sys.setswitchinterval; 5 ms is "
                                      "CPython's default): how long a thread that wants the GIL waits before the "
                                      "holder is asked to let it go", "ms", 0.05, 100.0, read_only=True),
    Option("publish_link_tf", True, "publish the links on /tf and /tf_static and the URDF on robot_description "
                                    "(false: robot_state_publisher does; odom -> base_link always)", read_only=True),
    # Hardware backends only (passed to them as options without the "can." prefix).
    *(Option(CAN_PREFIX + o.name, o.default, o.description, o.unit, o.lo, o.hi, o.read_only) for o in CAN.values()),
)
"""The ``plant`` node's parameters."""

CONTROLLER_MAX_RATE_HZ = 10000.0

CONTROLLER = _table(
    Option("rover_config", "", "rover YAML ('' = installed)", read_only=True),
    Option("rate_hz", 100.0, "control rate", "Hz", 0.0, CONTROLLER_MAX_RATE_HZ, read_only=True, lo_open=True),
    Option("kp", 2.0, "proportional gain", "V per rad/s", 0.0),
    Option("ki", 20.0, "integral gain", "V per rad", 0.0),
    Option("voltage_limit", 12.0, "output clamp", "V", 0.0),
    Option("cmd_timeout_s", 0.5, "0 target after this", "s", 0.0),
    Option("joint_states_timeout_s", 0.5, "0 V when no valid joint_states came for this long", "s", 0.0,
           lo_open=True),
    Option("imu_timeout_s", 0.5, "0 V when no valid imu came for this long (the modes that estimate contact angles)",
           "s", 0.0, lo_open=True),
    Option("mode", "speed", "control law: open | speed | coordinated | traction | climb (docs/control.md); "
                          "model spatial: speed (corner steering) | skid; a change at run time starts a fresh law "
                          "(planar; fixed at start with model spatial)"),
    Option("model", "planar", "planar | spatial (six wheels and corner steering, as the plant's model)",
           read_only=True),
    Option("stamped", False, "cmd_vel is TwistStamped", read_only=True),
)
"""The ``controller`` node's parameters."""


def describe(option: Option) -> str:
    """The description with its unit, as ROS and --help show it: ``fixed physics step rate (Hz)``."""
    return f"{option.description} ({option.unit})" if option.unit else option.description


def bounds(option: Option) -> tuple[float, float]:
    """(lo, hi) of an option with both bounds."""
    if option.lo is None or option.hi is None:
        raise ValueError(f"option '{option.name}' has no range")  # a programming error, never user input
    return option.lo, option.hi


def _number(option: Option, value: float) -> str:
    return str(int(value)) if option.integer else f"{value:g}"


def range_text(option: Option) -> str:
    """The range as the error messages show it: ``[100, 10000]``, ``(0, 10000]``, ``>= 0``, ``> 0``."""
    lo = -math.inf if option.lo is None else option.lo
    if option.hi is None:
        return f"> {_number(option, lo)}" if option.lo_open else f">= {_number(option, lo)}"
    return f"{'(' if option.lo_open else '['}{_number(option, lo)}, {_number(option, option.hi)}]"


def usage_lines(table: dict[str, Option]) -> list[str]:
    """One --help line per parameter: ``  name (default, fixed): description (unit)``."""
    return [f"  {o.name} ({o.default!r}{', fixed' if o.read_only else ''}): {describe(o)}" for o in table.values()]

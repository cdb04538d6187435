"""Rover parameters: frozen dataclasses in SI units, read from YAML and validated once.

Every error names the field (``geometry.pivot_K``) and what is allowed, in one line.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ConfigError
from ..prefix import install_prefixes
from .loader import clip, load_yaml, show

DEFAULT_CONFIG = Path(__file__).resolve().parent.parent.parent / "config" / "rover.yaml"

WHEELS = ("A", "B", "C")
"""Wheel keys: A front, B middle, C rear (thesis notation)."""
WHEEL_NAMES = {"A": "front", "B": "middle", "C": "rear"}
WHEEL_ORDER = tuple(WHEEL_NAMES[w] for w in WHEELS)
"""The wheels by name, front to rear: the order of every per-wheel list in messages and backends."""
POINTS = ("A", "B", "C", "K", "D", "G")


@dataclass(frozen=True)
class Geometry:
    """Design points (m) in the nominal pose: flat ground, rho = beta = 0, C at the origin."""

    C: tuple[float, float]
    B: tuple[float, float]
    A: tuple[float, float]
    K: tuple[float, float]
    D: tuple[float, float]
    G: tuple[float, float]

    def vec(self, frm: str, to: str) -> np.ndarray:
        """Link vector from design point ``frm`` to ``to`` in the nominal pose (m)."""
        a = getattr(self, frm)
        b = getattr(self, to)
        return np.array([b[0] - a[0], b[1] - a[1]])

    def length(self, frm: str, to: str) -> float:
        """Fixed link length between two design points (m)."""
        return float(np.hypot(*self.vec(frm, to)))


@dataclass(frozen=True)
class JointLimits:
    rocker_rad: tuple[float, float]
    bogie_rad: tuple[float, float]


@dataclass(frozen=True)
class MotorParams:
    """Brushed DC motor with gearhead, one per wheel (values at the motor shaft unless noted)."""

    part: str
    resistance_ohm: float
    inductance_h: float
    torque_constant_nm_per_a: float
    back_emf_v_s_per_rad: float
    rotor_inertia_kg_m2: float
    coulomb_friction_nm: float
    gear_ratio: float
    gear_efficiency: float
    nominal_voltage_v: float
    # Magnet pole pairs, for the ERPM a VESC reports (brushed DC: 1, the firmware's convention).
    pole_pairs: int = 1


ODRIVE_CONTROL_MODES = ("velocity", "torque")


@dataclass(frozen=True)
class CanParams:
    """What the CAN motor controllers and their emulator need beyond the motor (SI units)."""

    supply_voltage_v: float = 24.0  # battery voltage the controllers see (the emulator's V_in)
    min_bus_voltage_v: float = 12.0  # below this a CAN backend faults (no duty can reach the command)
    max_duty: float = 0.95  # VESC duty-cycle limit (|duty| <= max_duty)
    odrive_control: str = "velocity"  # ODrive: "velocity" (its own P loop is the motor law) or "torque" (host law)


@dataclass(frozen=True)
class GroundParams:
    stiffness_n_per_m: float
    damping_n_s_per_m2: float
    friction_coefficient: float
    slip_velocity_m_s: float
    rolling_resistance: float
    wheel_speed_rad_s: float


@dataclass(frozen=True)
class LinkParams:
    bogie_inertia_kg_m2: float
    bogie_stop_stiffness_nm_per_rad: float
    bogie_stop_damping_nm_s_per_rad2: float


@dataclass(frozen=True)
class RoverParams:
    geometry: Geometry
    wheel_radius_m: float
    mass_kg: float
    pitch_inertia_kg_m2: float
    limits: JointLimits
    gravity_m_s2: float
    motor: MotorParams
    ground: GroundParams
    links: LinkParams
    wheel_inertia_kg_m2: float
    can: CanParams = CanParams()

    @property
    def weight_n(self) -> float:
        return self.mass_kg * self.gravity_m_s2


_COORD_M = (-10.0, 10.0, True)
# Type and range of every field: (lo, hi, lo_allowed); hi is always allowed. Numbers are ints or
# floats (not text, not booleans); the design points and joint limits are pairs of such numbers.
RANGES: dict[str, tuple[float, float, bool]] = {
    **{f"geometry.{key}": _COORD_M for key in ("rear_wheel_C", "middle_wheel_B", "front_wheel_A", "pivot_K",
                                               "body_joint_D", "body_com_G")},
    "wheel.radius_m": (0.0, 10.0, False),
    "body.mass_kg": (0.0, 1e5, False),
    "body.pitch_inertia_kg_m2": (0.0, 1e6, False),
    "joint_limits.rocker_rad": (-math.pi, math.pi, True),
    "joint_limits.bogie_rad": (-math.pi, math.pi, True),
    "gravity_m_s2": (0.0, 100.0, False),
    "motor.resistance_ohm": (0.0, 1e4, False),
    "motor.inductance_h": (0.0, 10.0, False),
    "motor.torque_constant_nm_per_a": (0.0, 100.0, False),
    "motor.back_emf_v_s_per_rad": (0.0, 100.0, False),
    "motor.rotor_inertia_kg_m2": (0.0, 10.0, False),
    "motor.coulomb_friction_nm": (0.0, 100.0, False),
    "motor.gear_ratio": (0.0, 1e5, False),
    "motor.gear_efficiency": (0.0, 1.0, False),
    "motor.nominal_voltage_v": (0.0, 48.0, False),
    "motor.pole_pairs": (1, 100, True),
    "can.supply_voltage_v": (0.0, 100.0, False),
    "can.min_bus_voltage_v": (0.0, 100.0, False),
    "can.max_duty": (0.0, 1.0, False),
    "ground.stiffness_n_per_m": (0.0, 1e10, False),
    "ground.damping_n_s_per_m2": (0.0, 1e12, False),
    "ground.friction_coefficient": (0.0, 5.0, False),
    "ground.slip_velocity_m_s": (0.0, 10.0, False),
    "ground.rolling_resistance": (0.0, 1.0, True),
    "ground.wheel_speed_rad_s": (0.0, 100.0, False),
    "links.bogie_inertia_kg_m2": (0.0, 1e4, False),
    "links.bogie_stop_stiffness_nm_per_rad": (0.0, 1e9, False),
    "links.bogie_stop_damping_nm_s_per_rad2": (0.0, 1e12, False),
    "wheel_dynamics.inertia_kg_m2": (0.0, 1e4, False),
}
MAX_TEXT_CHARS = 200
"""Longest text field (``motor.part``)."""


def _range_text(path: str) -> str:
    lo, hi, lo_ok = RANGES[path]
    return f"{'[' if lo_ok else '('}{lo:g}, {hi:g}]"


def _get(tree: Mapping[str, Any], path: str) -> Any:
    node: Any = tree
    for part in path.split("."):
        if not isinstance(node, Mapping) or part not in node:
            raise ConfigError(f"missing config field '{path}'")
        node = node[part]
    return node


def _in_range(path: str, value: Any, shown: str | None = None) -> float:
    """``value`` as a float, if it is a finite number in ``RANGES[path]``; else a ConfigError."""
    shown = shown or path
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"config field '{shown}' must be a number, got {show(value)}")
    if isinstance(value, float) and not math.isfinite(value):
        raise ConfigError(f"config field '{shown}' must be finite, got {show(value)}")
    lo, hi, lo_ok = RANGES[path]
    if not ((lo <= value) if lo_ok else (lo < value)) or not value <= hi:  # exact for any int: no overflow
        if lo == 0.0 and not lo_ok and value <= 0:
            raise ConfigError(f"config field '{shown}' must be > 0, got {show(value)}")
        raise ConfigError(f"config field '{shown}' must be in {_range_text(path)}, got {show(value)}")
    return float(value)


def _number(tree: Mapping[str, Any], path: str) -> float:
    return _in_range(path, _get(tree, path))


def _pair(tree: Mapping[str, Any], path: str) -> tuple[float, float]:
    value = _get(tree, path)
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        raise ConfigError(f"config field '{path}' must be a list of two numbers [x, y], got {show(value)}")
    return _in_range(path, value[0], f"{path}[0]"), _in_range(path, value[1], f"{path}[1]")


def check_keys(tree: Mapping[str, Any], path: str, allowed: set[str]) -> None:
    """Refuse a field name that is not text or not in ``allowed``, naming it and what is allowed."""
    where = f"'{path}'" if path else "the top level"
    for key in tree:
        if not isinstance(key, str):
            raise ConfigError(f"config field name {show(key)} in {where} must be text")
    unknown = sorted(set(tree) - allowed)
    if unknown:
        raise ConfigError(f"unknown config field '{(path + '.') if path else ''}{clip(unknown[0])}' in {where}; "
                          f"allowed: {', '.join(sorted(allowed))}")


_GEOMETRY_KEYS = {"rear_wheel_C": "C", "middle_wheel_B": "B", "front_wheel_A": "A",
                  "pivot_K": "K", "body_joint_D": "D", "body_com_G": "G"}


def params_from_dict(tree: Mapping[str, Any]) -> RoverParams:
    """Build and validate :class:`RoverParams` from a parsed YAML mapping."""
    if not isinstance(tree, Mapping):
        raise ConfigError("rover config must be a mapping of sections (geometry, wheel, body, ...)")
    check_keys(tree, "", {"geometry", "wheel", "body", "joint_limits", "gravity_m_s2", "motor", "wheel_dynamics",
                           "links", "ground", "can"})
    for section in ("geometry", "wheel", "body", "joint_limits", "motor", "wheel_dynamics", "links", "ground"):
        sub = _get(tree, section)
        if not isinstance(sub, Mapping):
            raise ConfigError(f"config field '{section}' must be a mapping")
    check_keys(tree["geometry"], "geometry", set(_GEOMETRY_KEYS))
    check_keys(tree["wheel"], "wheel", {"radius_m"})
    check_keys(tree["body"], "body", {"mass_kg", "pitch_inertia_kg_m2"})
    check_keys(tree["joint_limits"], "joint_limits", {"rocker_rad", "bogie_rad"})

    check_keys(tree["motor"], "motor", set(MotorParams.__dataclass_fields__))
    check_keys(tree["ground"], "ground", set(GroundParams.__dataclass_fields__))
    check_keys(tree["links"], "links", set(LinkParams.__dataclass_fields__))
    check_keys(tree["wheel_dynamics"], "wheel_dynamics", {"inertia_kg_m2"})
    part = _get(tree, "motor.part")
    if not isinstance(part, str) or not 0 < len(part) <= MAX_TEXT_CHARS:
        raise ConfigError(f"config field 'motor.part' must be text of 1 ... {MAX_TEXT_CHARS} characters, "
                          f"got {show(part)}")
    motor = MotorParams(part=part, pole_pairs=_pole_pairs(tree),
                        **{k: _number(tree, f"motor.{k}")
                           for k in MotorParams.__dataclass_fields__ if k not in ("part", "pole_pairs")})
    ground = GroundParams(**{k: _number(tree, f"ground.{k}") for k in GroundParams.__dataclass_fields__})
    links = LinkParams(**{k: _number(tree, f"links.{k}") for k in LinkParams.__dataclass_fields__})
    points = {short: _pair(tree, f"geometry.{key}") for key, short in _GEOMETRY_KEYS.items()}
    geometry = Geometry(**points)
    radius = _number(tree, "wheel.radius_m")
    limits = JointLimits(_pair(tree, "joint_limits.rocker_rad"), _pair(tree, "joint_limits.bogie_rad"))
    params = RoverParams(
        geometry=geometry,
        wheel_radius_m=radius,
        mass_kg=_number(tree, "body.mass_kg"),
        pitch_inertia_kg_m2=_number(tree, "body.pitch_inertia_kg_m2"),
        limits=limits,
        gravity_m_s2=_number(tree, "gravity_m_s2"),
        motor=motor,
        ground=ground,
        links=links,
        wheel_inertia_kg_m2=_number(tree, "wheel_dynamics.inertia_kg_m2"),
        can=_can_params(tree),
    )
    validate(params)
    return params


def _pole_pairs(tree: Mapping[str, Any]) -> int:
    """``motor.pole_pairs``: optional (default 1), a whole number 1 ... 100."""
    value = tree["motor"].get("pole_pairs", 1)
    if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= 100:
        raise ConfigError(f"config field 'motor.pole_pairs' must be a whole number 1 ... 100, got {show(value)}")
    return value


def _can_params(tree: Mapping[str, Any]) -> CanParams:
    """The optional ``can`` section (defaults from :class:`CanParams`)."""
    if "can" not in tree:
        return CanParams()
    if not isinstance(tree["can"], Mapping):
        raise ConfigError("config field 'can' must be a mapping")
    check_keys(tree["can"], "can", set(CanParams.__dataclass_fields__))
    defaults = CanParams()
    values: dict[str, Any] = {k: _number(tree, f"can.{k}") if k in tree["can"] else getattr(defaults, k)
                              for k in CanParams.__dataclass_fields__ if k != "odrive_control"}
    mode = tree["can"].get("odrive_control", defaults.odrive_control)
    if not isinstance(mode, str) or mode not in ODRIVE_CONTROL_MODES:
        raise ConfigError(f"config field 'can.odrive_control' = {show(mode)} is unknown; allowed: "
                          f"{', '.join(ODRIVE_CONTROL_MODES)}")
    values["odrive_control"] = mode
    can = CanParams(**values)
    if can.min_bus_voltage_v >= can.supply_voltage_v:
        raise ConfigError(f"config field 'can.min_bus_voltage_v' ({can.min_bus_voltage_v}) must be below "
                          f"can.supply_voltage_v ({can.supply_voltage_v})")
    return can


def validate(p: RoverParams) -> None:
    """Check that the geometry closes and the limits make sense; raise ConfigError if not."""
    g = p.geometry
    r = p.wheel_radius_m
    for name, (lo, hi) in (("rocker_rad", p.limits.rocker_rad), ("bogie_rad", p.limits.bogie_rad)):
        if not lo < 0.0 < hi:
            raise ConfigError(f"config field 'joint_limits.{name}' must be [lo, hi] with lo < 0 < hi, got [{lo}, {hi}]")
        if hi - lo > math.pi:
            raise ConfigError(f"config field 'joint_limits.{name}' spans more than pi rad: [{lo}, {hi}]")
    if not (abs(g.A[1] - g.C[1]) < 1e-9 and abs(g.B[1] - g.C[1]) < 1e-9):
        raise ConfigError("geometry does not close: the nominal pose is on flat ground, so "
                          "front_wheel_A, middle_wheel_B and rear_wheel_C must have the same y")
    if not g.C[0] + 2 * r <= g.B[0]:
        raise ConfigError(f"geometry does not close: middle_wheel_B must be at least 2 r = {2 * r} m "
                          f"ahead of rear_wheel_C (wheels would overlap)")
    if not g.B[0] + 2 * r <= g.A[0]:
        raise ConfigError(f"geometry does not close: front_wheel_A must be at least 2 r = {2 * r} m "
                          f"ahead of middle_wheel_B (wheels would overlap)")
    if not g.B[0] < g.K[0] < g.A[0]:
        raise ConfigError("geometry does not close: pivot_K must lie between middle_wheel_B and "
                          "front_wheel_A in x, or the bogie cannot carry load on both wheels")
    if not g.K[1] > g.C[1]:
        raise ConfigError("geometry does not close: pivot_K must be above the wheel axles")
    if not g.C[0] < g.D[0] < g.K[0]:
        raise ConfigError("geometry does not close: body_joint_D must lie between rear_wheel_C and "
                          "pivot_K in x, or the rocker cannot carry the body on its wheels")
    if not g.C[0] < g.G[0] < g.K[0]:
        raise ConfigError("geometry does not close: body_com_G must lie between rear_wheel_C and "
                          "pivot_K in x, or the rover tips over on flat ground")


def load_params(path: str | Path | None = None) -> RoverParams:
    """Read a rover YAML file (default: the packaged config/rover.yaml)."""
    path = Path(path) if path is not None else default_config_path()
    return params_from_dict(load_yaml(path, "rover config", ConfigError))


def config_file(rel: Path | str) -> Path:
    """``config/<rel>`` of the source tree, else the one installed in share/rocker_bogie_sim/config."""
    share = Path("share") / "rocker_bogie_sim" / "config" / rel
    candidates = [DEFAULT_CONFIG.parent / rel] + [prefix / share for prefix in install_prefixes()]
    for candidate in candidates:
        if candidate.is_file():
            return candidate
    return candidates[-1]


def default_config_path() -> Path:
    """The rover.yaml of the source tree, else the one installed in share/rocker_bogie_sim."""
    return config_file("rover.yaml")

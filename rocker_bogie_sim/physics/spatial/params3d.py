"""Spatial rover parameters (``config/rover3d.yaml``): frozen dataclasses in SI units, validated once.

Each side's planar geometry, wheel, joint limits, drive motor, ground and bogie come from the
planar config the file names (``planar:``, relative to the file), read with the planar loader;
this file adds the track width, the body's three inertias, the rocker and differential
inertias and the corner-steering servos. Every error is one line naming the field.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ...errors import ConfigError
from ..loader import clip, load_yaml, show
from ..params import WHEEL_NAMES, WHEELS, RoverParams, check_keys, config_file, load_params

SIDES = ("L", "R")
"""Left (+Y) and right (-Y) side."""
SIDE_SIGN = {"L": 1.0, "R": -1.0}
"""Lateral sign of each side: its wheel plane is at y = sign * track / 2."""
STEERED = ("A", "C")
"""Wheels with a corner-steering servo: front A and rear C (the middle wheels B are fixed)."""
CORNERS = tuple(f"{w}{s}" for w in STEERED for s in SIDES)
"""The four steered wheels: AL, AR, CL, CR."""
_SIDE_WORDS = {"L": "left", "R": "right"}
DRIVE_NAMES = tuple(f"{WHEEL_NAMES[w]}_{_SIDE_WORDS[s]}" for w in WHEELS for s in SIDES)
"""The six drive wheels by name, in the plant's order: front_left, front_right, ..., rear_right."""
STEER_NAMES = tuple(f"{WHEEL_NAMES[c[0]]}_{_SIDE_WORDS[c[1]]}" for c in CORNERS)
"""The four steered wheels by name: front_left, front_right, rear_left, rear_right."""
MAX_CAN_ID = 253
"""The largest controller id in ``can.drive_ids`` / ``can.steer_ids`` (VESC; an ODrive node takes 0 ... 63)."""


@dataclass(frozen=True)
class BodyParams:
    mass_kg: float
    roll_inertia_kg_m2: float
    pitch_inertia_kg_m2: float
    yaw_inertia_kg_m2: float


@dataclass(frozen=True)
class Links3D:
    rocker_inertia_kg_m2: float
    differential_inertia_kg_m2: float


@dataclass(frozen=True)
class SteeringParams:
    angle_limit_rad: float
    rate_limit_rad_s: float
    torque_limit_nm: float
    position_gain_1_per_s: float
    velocity_gain_nm_s_per_rad: float
    steer_inertia_kg_m2: float


@dataclass(frozen=True)
class Can3DParams:
    """The spatial rover's CAN controllers (``can:`` of the rover3d config; the CAN backends only)."""

    drive_ids: tuple[int, ...]  # one drive controller per wheel, DRIVE_NAMES order
    steer_ids: tuple[int, ...]  # one steering controller per corner, STEER_NAMES order
    steer_gear_ratio: float  # steering motor turns per turn of the steering axis (the ODrive's encoder is on the motor)


@dataclass(frozen=True)
class Rover3DParams:
    planar: RoverParams
    """Each side's geometry in its plane, wheel, limits, motor, ground, bogie (the planar rover's)."""
    track_width_m: float
    body: BodyParams
    links: Links3D
    steering: SteeringParams
    can: Can3DParams | None = None
    """The CAN controllers' ids (None: the config has no ``can:`` section; the sim backend needs none)."""

    @property
    def half_track_m(self) -> float:
        return 0.5 * self.track_width_m

    @property
    def weight_n(self) -> float:
        return self.body.mass_kg * self.planar.gravity_m_s2

    def side_params(self) -> RoverParams:
        """The planar rover one side is: half the mass, and half the pitch inertia of the body with its two
        rockers (the planar rocker turns with the body; each rocker adds its inertia about its axis)."""
        return dataclasses.replace(self.planar, mass_kg=0.5 * self.body.mass_kg,
                                   pitch_inertia_kg_m2=0.5 * self.body.pitch_inertia_kg_m2
                                   + self.links.rocker_inertia_kg_m2)


RANGES: dict[str, tuple[float, float, bool]] = {
    "track_width_m": (0.0, 20.0, False),
    "body.mass_kg": (0.0, 1e5, False),
    "body.roll_inertia_kg_m2": (0.0, 1e6, False),
    "body.pitch_inertia_kg_m2": (0.0, 1e6, False),
    "body.yaw_inertia_kg_m2": (0.0, 1e6, False),
    "links.rocker_inertia_kg_m2": (0.0, 1e4, False),
    "links.differential_inertia_kg_m2": (0.0, 1e4, False),
    "steering.angle_limit_rad": (0.0, 1.5708, False),
    "steering.rate_limit_rad_s": (0.0, 100.0, False),
    "steering.torque_limit_nm": (0.0, 1e4, False),
    "steering.position_gain_1_per_s": (0.0, 1e4, False),
    "steering.velocity_gain_nm_s_per_rad": (0.0, 1e6, False),
    "steering.steer_inertia_kg_m2": (0.0, 1e3, False),
    "can.steer_gear_ratio": (0.0, 1e4, False),
}
"""Every numeric field: (lo, hi, lo allowed); hi is allowed."""
_SECTIONS: dict[str, Any] = {"body": BodyParams, "links": Links3D, "steering": SteeringParams}
MAX_PATH_CHARS = 400


def _number(tree: Mapping[str, Any], path: str) -> float:
    node: Any = tree
    for part in path.split("."):
        if not isinstance(node, Mapping) or part not in node:
            raise ConfigError(f"missing config field '{path}'")
        node = node[part]
    if isinstance(node, bool) or not isinstance(node, (int, float)):
        raise ConfigError(f"config field '{path}' must be a number, got {show(node)}")
    if not math.isfinite(node):
        raise ConfigError(f"config field '{path}' must be finite, got {show(node)}")
    lo, hi, lo_ok = RANGES[path]
    if not ((lo <= node) if lo_ok else (lo < node)) or not node <= hi:
        if lo == 0.0 and not lo_ok and node <= 0:
            raise ConfigError(f"config field '{path}' must be > 0, got {show(node)}")
        raise ConfigError(f"config field '{path}' must be in {'[' if lo_ok else '('}{lo:g}, {hi:g}], "
                          f"got {show(node)}")
    return float(node)


def params3d_from_dict(tree: Any, base_dir: Path, planar: RoverParams | None = None) -> Rover3DParams:
    """Build and validate :class:`Rover3DParams` from a parsed mapping; ``planar:`` is read relative
    to ``base_dir`` unless ``planar`` (the planar parameters) is given."""
    if not isinstance(tree, Mapping):
        raise ConfigError("rover3d config must be a mapping of sections (planar, track_width_m, body, ...)")
    check_keys(tree, "", {"planar", "track_width_m", "can", *_SECTIONS})
    if "planar" not in tree:
        raise ConfigError("missing config field 'planar'")
    ref = tree["planar"]
    if not isinstance(ref, str) or not 0 < len(ref) <= MAX_PATH_CHARS:
        raise ConfigError(f"config field 'planar' must be the path of a planar rover config (text of 1 ... "
                          f"{MAX_PATH_CHARS} characters), got {show(ref)}")
    if planar is None:
        path = Path(ref) if Path(ref).is_absolute() else base_dir / ref
        try:
            planar = load_params(path)
        except ConfigError as exc:
            raise ConfigError(f"config field 'planar' ({clip(ref)}): {exc}") from None
    values: dict[str, Any] = {}
    for section, cls in _SECTIONS.items():
        if section not in tree:
            raise ConfigError(f"missing config field '{section}'")
        if not isinstance(tree[section], Mapping):
            raise ConfigError(f"config field '{section}' must be a mapping")
        check_keys(tree[section], section, set(cls.__dataclass_fields__))
        values[section] = cls(**{k: _number(tree, f"{section}.{k}") for k in cls.__dataclass_fields__})
    can = _can3d(tree["can"]) if "can" in tree else None
    params = Rover3DParams(planar=planar, track_width_m=_number(tree, "track_width_m"), can=can, **values)
    validate3d(params)
    return params


def _ids(tree: Mapping[str, Any], key: str, names: tuple[str, ...]) -> tuple[int, ...]:
    path = f"can.{key}"
    if key not in tree:
        raise ConfigError(f"missing config field '{path}'")
    node = tree[key]
    if not isinstance(node, Mapping):
        raise ConfigError(f"config field '{path}' must map each wheel ({', '.join(names)}) to a controller id")
    check_keys(node, path, set(names))
    out = []
    for name in names:
        if name not in node:
            raise ConfigError(f"missing config field '{path}.{name}'")
        cid = node[name]
        if isinstance(cid, bool) or not isinstance(cid, int) or not 0 <= cid <= MAX_CAN_ID:
            raise ConfigError(f"config field '{path}.{name}' must be a controller id 0 ... {MAX_CAN_ID}, "
                              f"got {show(cid)}")
        out.append(cid)
    return tuple(out)


def _can3d(node: Any) -> Can3DParams:
    """The ``can:`` section: ``drive_ids`` and ``steer_ids`` (wheel name -> id, every id once) and the
    steering gear ratio."""
    if not isinstance(node, Mapping):
        raise ConfigError("config field 'can' must be a mapping (drive_ids, steer_ids, steer_gear_ratio)")
    check_keys(node, "can", {"drive_ids", "steer_ids", "steer_gear_ratio"})
    drive = _ids(node, "drive_ids", DRIVE_NAMES)
    steer = _ids(node, "steer_ids", STEER_NAMES)
    seen: dict[int, str] = {}
    for path, cid in [*(("can.drive_ids." + n, i) for n, i in zip(DRIVE_NAMES, drive, strict=True)),
                      *(("can.steer_ids." + n, i) for n, i in zip(STEER_NAMES, steer, strict=True))]:
        if cid in seen:
            raise ConfigError(f"config field '{path}' = {cid}: the id is already used by '{seen[cid]}'")
        seen[cid] = path
    return Can3DParams(drive, steer, _number({"can": node}, "can.steer_gear_ratio"))


def validate3d(p: Rover3DParams) -> None:
    """Cross-field checks: the wheels of the two sides must not overlap."""
    # A wheel steered by 90 degrees sweeps a disc of radius r about its centre: the two sides' wheels
    # must clear each other then, so the track must be at least 2 r.
    r = p.planar.wheel_radius_m
    if not p.track_width_m >= 2.0 * r:
        raise ConfigError(f"config field 'track_width_m' ({p.track_width_m:g}) must be at least the wheel "
                          f"diameter 2 r = {2.0 * r:g} m, or the two sides' steered wheels would overlap")


def load_params3d(path: str | Path | None = None) -> Rover3DParams:
    """Read a spatial rover YAML file (default: the packaged config/rover3d.yaml)."""
    path = Path(path) if path is not None else config_file("rover3d.yaml")
    return params3d_from_dict(load_yaml(path, "rover3d config", ConfigError), path.parent)

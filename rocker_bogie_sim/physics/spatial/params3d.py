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
from ..params import RoverParams, check_keys, config_file, load_params

SIDES = ("L", "R")
"""Left (+Y) and right (-Y) side."""
SIDE_SIGN = {"L": 1.0, "R": -1.0}
"""Lateral sign of each side: its wheel plane is at y = sign * track / 2."""
STEERED = ("A", "C")
"""Wheels with a corner-steering servo: front A and rear C (the middle wheels B are fixed)."""
CORNERS = tuple(f"{w}{s}" for w in STEERED for s in SIDES)
"""The four steered wheels: AL, AR, CL, CR."""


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
class Rover3DParams:
    planar: RoverParams
    """Each side's geometry in its plane, wheel, limits, motor, ground, bogie (the planar rover's)."""
    track_width_m: float
    body: BodyParams
    links: Links3D
    steering: SteeringParams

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
    check_keys(tree, "", {"planar", "track_width_m", *_SECTIONS})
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
    params = Rover3DParams(planar=planar, track_width_m=_number(tree, "track_width_m"), **values)
    validate3d(params)
    return params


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

"""The rover as a URDF robot: links, joints and their transforms, from the rover config (no ROS).

One :class:`Robot` per model (only ``planar`` so far) is the single source of the URDF text
(:meth:`Robot.to_urdf`, the ``rocker-bogie urdf`` command, the shipped ``urdf/*.urdf``) and of
the plant's own link transforms (:meth:`Robot.joint_transforms`, published on /tf).

Frames (REP-103): x forward, y left, z up. The planar model's plane (X forward, Y up,
angles counter-clockwise) is the x-z plane seen from the rover's right side, so a
counter-clockwise planar angle is a rotation about -y, and a wheel rolling forwards (the model's
wheel angles count clockwise) turns about +y.

The planar chain (``base_link`` is at the body's centre of mass G, pitched with the body, as the
``odom`` message places it):

* ``base_link`` -> ``body`` (fixed): the body box and the rover's mass and pitch inertia;
* ``base_link`` -> ``rocker_level`` at the rocker pivot D: mimic of ``rocker``, multiplier -1.
  The planar differential makes the body pitch follow the rocker (phi = rho) and joint_states'
  ``rocker`` is the absolute angle rho; this joint turns base_link's pitch back out, so that
  ``rocker`` turns the rocker by rho from a frame level with odom;
* ``rocker_level`` -> ``rocker`` (``rocker`` joint, rho) -> ``bogie`` at the pivot K (``bogie``
  joint, beta, relative) -> ``wheel_front`` and ``wheel_middle``; ``rocker`` -> ``wheel_rear``.
  The wheel joints are relative to their link, as joint_states gives them.

The model is one side of a symmetric rover; the URDF draws both: the modelled side on the
left (+y), and the right side's joints (``rocker_right``, ``bogie_right``, ``wheel_front_right``
...) as mimics of the left ones (multiplier 1), so that a viewer shows a six-wheeled rover
from the planar state. The lateral offsets and the sizes drawn are not in the config (the model
has none): :data:`ROCKER_Y_M`, :data:`WHEEL_Y_M`, :data:`WHEEL_WIDTH_M`, :data:`BODY_SIZE_M`.

Mass properties are the model's, on the modelled side: the body carries the rover's mass and
its pitch inertia (``body.mass_kg``, ``body.pitch_inertia_kg_m2``; roll and yaw inertia, not in
the config, are those of a uniform box of :data:`BODY_SIZE_M`); the bogie and the wheels are
massless (thesis 5.1) with their inertia about their axle (``links.bogie_inertia_kg_m2``,
``wheel_dynamics.inertia_kg_m2``); the rocker moves with the body and has none of its own. The
mirrored side is drawn, not weighed. Limits: ``joint_limits`` for the rocker and the bogie
(passive joints: effort and velocity 0); the wheels are continuous, with the motor's stall
torque and no-load speed at the wheel at ``motor.nominal_voltage_v``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING
from xml.sax.saxutils import quoteattr

import numpy as np

from .params import RoverParams

if TYPE_CHECKING:
    from .spatial.params3d import Rover3DParams

MODELS = ("planar", "spatial")
"""Robot models ``rocker-bogie urdf --model`` knows."""
ROBOT_NAME = "rocker_bogie"
ROCKER_Y_M = 0.22
"""Lateral offset of each rocker and bogie from the body's mid-plane (m; drawn, not in the model)."""
WHEEL_Y_M = 0.30
"""Lateral offset of each wheel's centre plane (m)."""
WHEEL_WIDTH_M = 0.08
BAR_M = 0.03
"""Thickness of the rocker and bogie bars drawn (m)."""
BODY_SIZE_M = (0.6, 0.36, 0.25)
"""The body box drawn (length, width, height; m): the 0.6 m x 0.25 m box the config's pitch inertia is taken from."""
PLANAR_JOINTS = ("rocker", "bogie", "wheel_front", "wheel_middle", "wheel_rear")
"""The joints the planar plant reports in joint_states (physics/plant.JOINTS)."""
RIGHT = "_right"
"""Suffix of the mirrored side's joints and links."""

_CCW = (0.0, -1.0, 0.0)  # a counter-clockwise planar angle
_CW = (0.0, 1.0, 0.0)  # a clockwise one: a wheel rolling forwards


@dataclass(frozen=True)
class Shape:
    """A box (``size`` = x, y, z) or a cylinder (``size`` = radius, length, along z) at ``xyz``/``rpy``."""

    kind: str
    size: tuple[float, ...]
    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    material: str = "grey"


@dataclass(frozen=True)
class Inertial:
    mass_kg: float
    ixx: float
    iyy: float
    izz: float


@dataclass(frozen=True)
class Link:
    name: str
    shapes: tuple[Shape, ...] = ()
    inertial: Inertial | None = None


@dataclass(frozen=True)
class Joint:
    """A joint whose origin has no rotation (all the rover's do); ``axis`` is a unit vector."""

    name: str
    kind: str  # fixed, revolute, continuous
    parent: str
    child: str
    xyz: tuple[float, float, float]
    axis: tuple[float, float, float] = _CCW
    lower: float = 0.0
    upper: float = 0.0
    effort: float = 0.0
    velocity: float = 0.0
    mimic: tuple[str, float] | None = None  # (joint, multiplier)


MATERIALS = {"grey": (0.75, 0.75, 0.72, 1.0), "dark": (0.25, 0.27, 0.3, 1.0), "black": (0.08, 0.08, 0.08, 1.0),
             "orange": (0.95, 0.55, 0.1, 1.0)}


@dataclass(frozen=True)
class Transform:
    """Child frame in its parent: translation (m) and unit quaternion (x, y, z, w)."""

    parent: str
    child: str
    translation: tuple[float, float, float]
    rotation: tuple[float, float, float, float]


@dataclass(frozen=True)
class Robot:
    name: str
    links: tuple[Link, ...]
    joints: tuple[Joint, ...]
    reported: tuple[str, ...] = field(default=PLANAR_JOINTS)  # the joints whose values come from joint_states

    @property
    def root(self) -> str:
        children = {j.child for j in self.joints}
        return next(link.name for link in self.links if link.name not in children)

    def fixed_transforms(self) -> list[Transform]:
        """The fixed joints (for /tf_static)."""
        return [_transform(j, 0.0) for j in self.joints if j.kind == "fixed"]

    def joint_transforms(self, positions: Mapping[str, float]) -> list[Transform]:
        """Every movable joint's child in its parent, at ``positions`` (rad) of the reported joints.

        Mimic joints follow their joint. A joint whose value (or whose mimicked joint's) is not in
        ``positions`` is left out, and so is every joint below it: what is published is one tree.
        """
        out = []
        reached = {self.root}
        for j in self.joints:  # parents come before their children
            if j.parent not in reached:
                continue
            if j.kind == "fixed":
                reached.add(j.child)
                continue
            source, factor = j.mimic if j.mimic is not None else (j.name, 1.0)
            if source in positions:
                out.append(_transform(j, factor * positions[source]))
                reached.add(j.child)
        return out

    def to_urdf(self, header: str = "") -> str:
        """The URDF XML text (deterministic: the shipped file is compared with it)."""
        lines = ['<?xml version="1.0"?>']
        if header:
            lines.append(f"<!-- {header} -->")
        lines.append(f"<robot name={quoteattr(self.name)}>")
        for name, rgba in MATERIALS.items():
            lines.append(f'  <material name="{name}"><color rgba="{_nums(rgba)}"/></material>')
        for link in self.links:
            lines += _link_xml(link)
        for j in self.joints:
            lines += _joint_xml(j)
        lines.append("</robot>")
        return "\n".join(lines) + "\n"


def odom_to_base_link(x_m: float, z_m: float, pitch_rad: float) -> Transform:
    """``odom`` -> ``base_link`` of a body CoM at planar (x, z) with a counter-clockwise (nose-up) pitch:
    a rotation about -y (REP-103)."""
    return Transform("odom", "base_link", (x_m, 0.0, z_m), (0.0, math.sin(-pitch_rad / 2.0), 0.0,
                                                             math.cos(-pitch_rad / 2.0)))


def _num(v: float) -> str:
    text = f"{v:.9g}"
    return "0" if text in ("-0", "0") else text


def _nums(values: tuple[float, ...]) -> str:
    return " ".join(_num(v) for v in values)


def _geometry(s: Shape) -> str:
    if s.kind == "box":
        return f'<box size="{_nums(s.size)}"/>'
    return f'<cylinder radius="{_num(s.size[0])}" length="{_num(s.size[1])}"/>'


def _link_xml(link: Link) -> list[str]:
    if link.inertial is None and not link.shapes:
        return [f'  <link name="{link.name}"/>']
    lines = [f'  <link name="{link.name}">']
    if link.inertial is not None:
        i = link.inertial
        lines += ["    <inertial>", '      <origin xyz="0 0 0" rpy="0 0 0"/>',
                  f'      <mass value="{_num(i.mass_kg)}"/>',
                  f'      <inertia ixx="{_num(i.ixx)}" ixy="0" ixz="0" iyy="{_num(i.iyy)}" iyz="0" '
                  f'izz="{_num(i.izz)}"/>',
                  "    </inertial>"]
    for s in link.shapes:
        origin = f'<origin xyz="{_nums(s.xyz)}" rpy="{_nums(s.rpy)}"/>'
        lines += [f"    <visual>{origin}<geometry>{_geometry(s)}</geometry>"
                  f'<material name="{s.material}"/></visual>',
                  f"    <collision>{origin}<geometry>{_geometry(s)}</geometry></collision>"]
    lines.append("  </link>")
    return lines


def _joint_xml(j: Joint) -> list[str]:
    lines = [f'  <joint name="{j.name}" type="{j.kind}">', f'    <parent link="{j.parent}"/>',
             f'    <child link="{j.child}"/>', f'    <origin xyz="{_nums(j.xyz)}" rpy="0 0 0"/>']
    if j.kind != "fixed":
        lines.append(f'    <axis xyz="{_nums(j.axis)}"/>')
    if j.kind == "revolute":
        lines.append(f'    <limit lower="{_num(j.lower)}" upper="{_num(j.upper)}" effort="{_num(j.effort)}" '
                     f'velocity="{_num(j.velocity)}"/>')
    elif j.kind == "continuous":
        lines.append(f'    <limit effort="{_num(j.effort)}" velocity="{_num(j.velocity)}"/>')
    if j.mimic is not None:
        lines.append(f'    <mimic joint="{j.mimic[0]}" multiplier="{_num(j.mimic[1])}" offset="0"/>')
    lines.append("  </joint>")
    return lines


def _transform(j: Joint, q_rad: float) -> Transform:
    s = math.sin(q_rad / 2.0)
    ax, ay, az = j.axis
    return Transform(j.parent, j.child, j.xyz, (ax * s, ay * s, az * s, math.cos(q_rad / 2.0)))


def _xz(v: np.ndarray, y: float = 0.0) -> tuple[float, float, float]:
    """A planar vector (X forward, Y up) as x, y, z."""
    return (float(v[0]), float(y), float(v[1]))


def _bar(frm: np.ndarray, to: np.ndarray, y: float = 0.0) -> Shape:
    """A bar from planar point ``frm`` to ``to`` (in the link's frame)."""
    d = to - frm
    mid = (frm + to) / 2.0
    return Shape("box", (float(np.hypot(*d)), BAR_M, BAR_M), _xz(mid, y), (0.0, -math.atan2(d[1], d[0]), 0.0), "dark")


def _wheel(radius_m: float) -> tuple[Shape, ...]:
    """A wheel (a cylinder along y) and a spoke, so that its turning shows."""
    tyre = Shape("cylinder", (radius_m, WHEEL_WIDTH_M), rpy=(math.pi / 2, 0.0, 0.0), material="black")
    spoke = Shape("box", (1.6 * radius_m, WHEEL_WIDTH_M * 1.05, 0.2 * radius_m), material="orange")
    return tyre, spoke


def planar_robot(p: RoverParams) -> Robot:
    """The planar rover (one modelled side, mirrored) as a :class:`Robot`."""
    g = p.geometry
    m = p.motor
    length, width, height = BODY_SIZE_M
    body_inertia = Inertial(p.mass_kg, p.mass_kg * (width ** 2 + height ** 2) / 12.0, p.pitch_inertia_kg_m2,
                            p.mass_kg * (length ** 2 + width ** 2) / 12.0)
    stall_current_a = m.nominal_voltage_v / m.resistance_ohm
    wheel_effort_nm = m.torque_constant_nm_per_a * stall_current_a * m.gear_ratio * m.gear_efficiency
    wheel_velocity_rad_s = m.nominal_voltage_v / m.back_emf_v_s_per_rad / m.gear_ratio
    rocker_lo, rocker_hi = p.limits.rocker_rad
    bogie_lo, bogie_hi = p.limits.bogie_rad
    zero = np.zeros(2)
    links = [Link("base_link"), Link("body", (Shape("box", BODY_SIZE_M),), body_inertia), Link("rocker_level")]
    joints = [Joint("base_to_body", "fixed", "base_link", "body", (0.0, 0.0, 0.0)),
              Joint("rocker_level", "revolute", "base_link", "rocker_level", _xz(g.vec("G", "D")), _CCW,
                    -rocker_hi, -rocker_lo, mimic=("rocker", -1.0))]
    wheel_off = WHEEL_Y_M - ROCKER_Y_M
    for side, sign in (("", 1.0), (RIGHT, -1.0)):
        weighed = side == ""

        def mimic(name: str, side: str = side) -> tuple[str, float] | None:
            return (name, 1.0) if side else None

        def wheel_link(name: str, weighed: bool = weighed, side: str = side) -> Link:
            inertial = Inertial(0.0, 0.0, p.wheel_inertia_kg_m2, 0.0) if weighed else None
            return Link(name + side, _wheel(p.wheel_radius_m), inertial)

        links += [Link("rocker" + side, (_bar(zero, g.vec("D", "C")), _bar(zero, g.vec("D", "K")))),
                  Link("bogie" + side, (_bar(zero, g.vec("K", "A")), _bar(zero, g.vec("K", "B"))),
                       Inertial(0.0, 0.0, p.links.bogie_inertia_kg_m2, 0.0) if weighed else None),
                  wheel_link("wheel_front"), wheel_link("wheel_middle"), wheel_link("wheel_rear")]
        wheel = {"effort": wheel_effort_nm, "velocity": wheel_velocity_rad_s}
        joints += [
            Joint("rocker" + side, "revolute", "rocker_level", "rocker" + side, (0.0, sign * ROCKER_Y_M, 0.0), _CCW,
                  rocker_lo, rocker_hi, mimic=mimic("rocker")),
            Joint("bogie" + side, "revolute", "rocker" + side, "bogie" + side, _xz(g.vec("D", "K")), _CCW,
                  bogie_lo, bogie_hi, mimic=mimic("bogie")),
            Joint("wheel_rear" + side, "continuous", "rocker" + side, "wheel_rear" + side,
                  _xz(g.vec("D", "C"), sign * wheel_off), _CW, mimic=mimic("wheel_rear"), **wheel),
            Joint("wheel_front" + side, "continuous", "bogie" + side, "wheel_front" + side,
                  _xz(g.vec("K", "A"), sign * wheel_off), _CW, mimic=mimic("wheel_front"), **wheel),
            Joint("wheel_middle" + side, "continuous", "bogie" + side, "wheel_middle" + side,
                  _xz(g.vec("K", "B"), sign * wheel_off), _CW, mimic=mimic("wheel_middle"), **wheel),
        ]
    return Robot(ROBOT_NAME, tuple(links), tuple(joints), PLANAR_JOINTS)


def robot(p: RoverParams, model: str = "planar") -> Robot:
    if model != "planar":
        raise ValueError(f"model {model!r}: the planar rover's robot only (spatial: spatial_robot)")
    return planar_robot(p)


def urdf_text(p: RoverParams, model: str = "planar", source: str = "config/rover.yaml") -> str:
    """The URDF of the rover ``p`` (``source`` names the config in the file's header comment)."""
    header = f"Made by 'rocker-bogie urdf' (model {model}) from {source}: do not edit."  # no '--' in a comment
    return robot(p, model).to_urdf(header)


UPRIGHT_SIZE_M = (0.03, 0.03, 0.12)
"""The drawn steering upright: a post above the steered wheel's centre (not in the config)."""


def spatial_robot(p3: Rover3DParams) -> Robot:
    """The spatial rover as a :class:`Robot`: both sides modelled, each in its plane y = +-track / 2
    (``physics/spatial/kinematics3d.py``), joints named as the spatial plant's joint_states
    (``physics/spatial/simplant3d.JOINTS3D``).

    ``base_link`` at G with the body's orientation -> ``body`` (fixed: the body box, the rover's mass and
    the body's three inertias) -> ``rocker_left`` / ``rocker_right`` at the pivots D (their angle relative
    to the body, +delta and -delta: the differential) -> ``bogie_*`` at K (beta relative to the rocker)
    -> the front and middle wheels; ``rocker_*`` -> the rear wheels. The front and rear wheels hang on a
    steering upright: ``steer_*`` (about the link's z, counter-clockwise seen from above, limits the
    servo's) -> ``upright_*`` -> ``wheel_*``. Planar angles turn about -y, the wheels about +y (rolling
    forwards), as in the planar URDF."""
    from .spatial.params3d import CORNERS, SIDE_SIGN, SIDES
    from .spatial.steering import wheel_name

    pl, g, m, st = p3.planar, p3.planar.geometry, p3.planar.motor, p3.steering
    b = p3.body
    stall_current_a = m.nominal_voltage_v / m.resistance_ohm
    wheel_effort_nm = m.torque_constant_nm_per_a * stall_current_a * m.gear_ratio * m.gear_efficiency
    wheel_velocity_rad_s = m.nominal_voltage_v / m.back_emf_v_s_per_rad / m.gear_ratio
    rocker_lo, rocker_hi = pl.limits.rocker_rad
    bogie_lo, bogie_hi = pl.limits.bogie_rad
    zero = np.zeros(2)
    words = {"L": "left", "R": "right"}
    links = [Link("base_link"), Link("body", (Shape("box", BODY_SIZE_M),),
                                     Inertial(b.mass_kg, b.roll_inertia_kg_m2, b.pitch_inertia_kg_m2,
                                              b.yaw_inertia_kg_m2))]
    joints = [Joint("base_to_body", "fixed", "base_link", "body", (0.0, 0.0, 0.0))]
    for s in SIDES:
        side = words[s]
        d = g.vec("G", "D")
        lo, hi = (rocker_lo, rocker_hi) if SIDE_SIGN[s] > 0 else (-rocker_hi, -rocker_lo)
        links += [Link(f"rocker_{side}", (_bar(zero, g.vec("D", "C")), _bar(zero, g.vec("D", "K"))),
                       Inertial(0.0, 0.0, p3.links.rocker_inertia_kg_m2, 0.0)),
                  Link(f"bogie_{side}", (_bar(zero, g.vec("K", "A")), _bar(zero, g.vec("K", "B"))),
                       Inertial(0.0, 0.0, pl.links.bogie_inertia_kg_m2, 0.0))]
        joints += [Joint(f"rocker_{side}", "revolute", "body", f"rocker_{side}",
                         (float(d[0]), SIDE_SIGN[s] * p3.half_track_m, float(d[1])), _CCW, lo, hi),
                   Joint(f"bogie_{side}", "revolute", f"rocker_{side}", f"bogie_{side}", _xz(g.vec("D", "K")), _CCW,
                         bogie_lo, bogie_hi)]
        for w, link, frm in (("A", "bogie", "K"), ("B", "bogie", "K"), ("C", "rocker", "D")):
            name = wheel_name(f"{w}{s}")
            parent = f"{link}_{side}"
            at = _xz(g.vec(frm, w))
            if f"{w}{s}" in CORNERS:
                links.append(Link(f"upright_{name}", (Shape("box", UPRIGHT_SIZE_M, (0.0, 0.0, UPRIGHT_SIZE_M[2] / 2),
                                                            material="dark"),), Inertial(0.0, 0.0, 0.0,
                                                                                         st.steer_inertia_kg_m2)))
                joints.append(Joint(f"steer_{name}", "revolute", parent, f"upright_{name}", at, (0.0, 0.0, 1.0),
                                    -st.angle_limit_rad, st.angle_limit_rad, st.torque_limit_nm, st.rate_limit_rad_s))
                parent, at = f"upright_{name}", (0.0, 0.0, 0.0)
            links.append(Link(f"wheel_{name}", _wheel(pl.wheel_radius_m), Inertial(0.0, 0.0, pl.wheel_inertia_kg_m2,
                                                                                   0.0)))
            joints.append(Joint(f"wheel_{name}", "continuous", parent, f"wheel_{name}", at, _CW,
                                effort=wheel_effort_nm, velocity=wheel_velocity_rad_s))
    reported = tuple(j.name for j in joints if j.kind != "fixed")
    return Robot(ROBOT_NAME, tuple(links), tuple(joints), reported)


def urdf_text3d(p3: Rover3DParams, source: str = "config/rover3d.yaml") -> str:
    """The URDF of the spatial rover ``p3``."""
    header = f"Made by 'rocker-bogie urdf' (model spatial) from {source}: do not edit."
    return spatial_robot(p3).to_urdf(header)

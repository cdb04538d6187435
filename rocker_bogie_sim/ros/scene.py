"""The plant's viewer topics: robot_description, /tf, /tf_static, terrain_markers, contact_markers.

What they carry is decided in ``hal/tf.py`` (no ROS); here are the publishers and the messages.
Latched (transient local, depth 1, as robot_state_publisher and tf2's static broadcaster do):
``robot_description``, ``/tf_static``, ``terrain_markers``. With ``publish_link_tf`` false the
plant publishes only ``odom`` -> ``base_link`` on /tf: robot_state_publisher publishes the rest and
the URDF.
"""

from __future__ import annotations

from typing import Any

from geometry_msgs.msg import Point, TransformStamped
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import ColorRGBA, String
from visualization_msgs.msg import Marker, MarkerArray

from ..hal.outputs import PlantOutputs
from ..hal.tf import (
    CONTACT_MARKER_PERIOD_S,
    ODOM_FRAME,
    Scene,
    Scene3D,
    terrain_grid,
    terrain_profile,
    terrain_triangles,
)
from ..physics.terrain import Terrain
from ..physics.urdf import WHEEL_Y_M, Transform

try:  # built into the venv by scripts/setup.sh where no tf2_msgs is installed
    from tf2_msgs.msg import TFMessage
except ImportError:  # pragma: no cover - depends on the install
    TFMessage = None

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
COLORS = {"normal": (0.1, 0.4, 1.0, 1.0), "traction": (1.0, 0.2, 0.1, 1.0), "ground": (0.55, 0.5, 0.42, 0.8),
          "line": (0.2, 0.18, 0.15, 1.0)}


def _color(name: str) -> ColorRGBA:
    r, g, b, a = COLORS[name]
    return ColorRGBA(r=r, g=g, b=b, a=a)


def transform_msg(t: Transform, stamp: Any, msg: Any = None) -> Any:
    """``t`` as a TransformStamped (filled into ``msg`` when given: reusing one is cheaper than a new one)."""
    if msg is None:
        msg = TransformStamped(child_frame_id=t.child)
        msg.header.frame_id = t.parent
    msg.header.stamp = stamp
    tr, q = msg.transform.translation, msg.transform.rotation
    tr.x, tr.y, tr.z = t.translation
    q.x, q.y, q.z, q.w = t.rotation
    return msg


def _point(p: tuple[float, float, float]) -> Point:
    return Point(x=p[0], y=p[1], z=p[2])


class ScenePublisher:
    """Publishers of one plant node; :meth:`publish` on every tick with the tick's stamp and outputs."""

    def __init__(self, node: Node, scene: Scene | Scene3D, qos: QoSProfile, link_tf: bool, terrain: Terrain | None,
                 x_start_m: float, stamp: Any) -> None:
        self.scene, self.link_tf = scene, link_tf
        self.pub_tf = node.create_publisher(TFMessage, "/tf", qos) if TFMessage is not None else None
        self.pub_contacts = node.create_publisher(MarkerArray, "contact_markers", qos)
        self._next_markers_s = -1.0
        self._markers: MarkerArray | None = None
        self._arrow_points: list[list[Point]] = []
        self._tf_msgs: dict[str, Any] = {}  # the last tick's messages, refilled (publish serialises them at once)
        self.latched: list[Any] = []  # published once: transient local keeps the message for late joiners
        if link_tf:
            self._latch(node, String, "robot_description", String(data=scene.urdf))
            if TFMessage is not None:
                static = [transform_msg(t, stamp) for t in scene.static_transforms()]
                self._latch(node, TFMessage, "/tf_static", TFMessage(transforms=static))
        if terrain is not None:
            self._latch(node, MarkerArray, "terrain_markers", self._terrain(terrain, x_start_m, stamp))
        elif isinstance(scene, Scene3D):
            self._latch(node, MarkerArray, "terrain_markers", self._terrain3d(scene, x_start_m, stamp))

    def _latch(self, node: Node, msg_type: Any, topic: str, msg: Any) -> None:
        pub = node.create_publisher(msg_type, topic, LATCHED)
        pub.publish(msg)
        self.latched.append(pub)

    def publish(self, stamp: Any, out: PlantOutputs, now_s: float) -> None:
        if self.pub_tf is not None:
            tfs = [transform_msg(t, stamp, self._tf_msgs.get(t.child))
                   for t in self.scene.transforms(out, self.link_tf)]
            if tfs:
                self._tf_msgs = {m.child_frame_id: m for m in tfs}
                self.pub_tf.publish(TFMessage(transforms=tfs))
        if now_s >= self._next_markers_s:
            self._next_markers_s = max(self._next_markers_s + CONTACT_MARKER_PERIOD_S, now_s)
            self.pub_contacts.publish(self._contacts(out, stamp))

    def _contacts(self, out: PlantOutputs, stamp: Any) -> MarkerArray:
        """The arrows, in one MarkerArray built once and refilled (a Marker is costly to build)."""
        wheels = self.scene.wheel_names
        if self._markers is None:
            markers = []
            for k, _ in enumerate(wheels):
                for kind in ("normal", "traction"):
                    m = Marker(ns=f"contact_{kind}", id=k, type=Marker.ARROW, action=Marker.DELETE)
                    m.header.frame_id = ODOM_FRAME
                    m.scale.x, m.scale.y, m.scale.z = 0.012, 0.025, 0.03  # shaft and head diameter, head length
                    m.color = _color(kind)
                    m.pose.orientation.w = 1.0
                    markers.append(m)
            self._markers = MarkerArray(markers=markers)
            self._arrow_points = [[Point(), Point()] for _ in markers]
        arrows = {(a.wheel, a.kind): a for a in self.scene.contact_arrows(out)}
        k = 0
        for wheel in wheels:
            for kind in ("normal", "traction"):
                m = self._markers.markers[k]
                m.header.stamp = stamp
                arrow = arrows.get((wheel, kind))
                if arrow is None:  # not in contact, or not known: the arrow goes
                    m.action, m.points = Marker.DELETE, []
                else:
                    start, end = self._arrow_points[k]
                    start.x, start.y, start.z = arrow.start
                    end.x, end.y, end.z = arrow.end
                    m.action, m.points = Marker.ADD, self._arrow_points[k]
                k += 1
        return self._markers

    def _terrain3d(self, scene: Scene3D, x_start_m: float, stamp: Any) -> MarkerArray:
        surface = Marker(ns="terrain", id=0, type=Marker.TRIANGLE_LIST, action=Marker.ADD)
        surface.points = [_point(p) for p in terrain_grid(scene.terrain, x_start_m)]
        surface.scale.x = surface.scale.y = surface.scale.z = 1.0
        surface.color = _color("ground")
        surface.header.stamp, surface.header.frame_id = stamp, ODOM_FRAME
        surface.pose.orientation.w = 1.0
        return MarkerArray(markers=[surface])

    def _terrain(self, terrain: Terrain, x_start_m: float, stamp: Any) -> MarkerArray:
        profile = terrain_profile(terrain, x_start_m)
        surface = Marker(ns="terrain", id=0, type=Marker.TRIANGLE_LIST, action=Marker.ADD)
        surface.points = [_point(p) for p in terrain_triangles(profile)]
        surface.scale.x = surface.scale.y = surface.scale.z = 1.0
        surface.color = _color("ground")
        line = Marker(ns="terrain", id=1, type=Marker.LINE_STRIP, action=Marker.ADD)
        line.points = [_point((x, WHEEL_Y_M, z)) for x, z in profile]
        line.scale.x = 0.01
        line.color = _color("line")
        for m in (surface, line):
            m.header.stamp, m.header.frame_id = stamp, ODOM_FRAME
            m.pose.orientation.w = 1.0
        return MarkerArray(markers=[surface, line])

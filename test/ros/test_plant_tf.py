"""The plant's viewer topics on real DDS: robot_description and /tf_static for late joiners, one TF tree
rooted at odom with every frame from one source, the force arrows of the published contacts."""

from __future__ import annotations

import math
from typing import Any

import pytest

from ..urdf_fk import parse
from .test_plant_node import PLANT, Harness, start_plant

pytestmark = [pytest.mark.dds, pytest.mark.skipif(not PLANT.exists(), reason="run `make setup` first")]


class ViewerHarness(Harness):
    def __init__(self) -> None:
        super().__init__()
        from tf2_msgs.msg import TFMessage
        from visualization_msgs.msg import MarkerArray

        self.tf: list[Any] = []
        self.markers: list[Any] = []
        self.node.create_subscription(TFMessage, "/tf", self.tf.append, 100)
        self.node.create_subscription(MarkerArray, "contact_markers", self.markers.append, 100)

    def late_joiner(self) -> dict[str, list[Any]]:
        """Transient-local subscriptions made now, after the plant published its latched topics."""
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from std_msgs.msg import String
        from tf2_msgs.msg import TFMessage
        from visualization_msgs.msg import MarkerArray

        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        got: dict[str, list[Any]] = {"robot_description": [], "/tf_static": [], "terrain_markers": []}
        self.node.create_subscription(String, "robot_description", got["robot_description"].append, latched)
        self.node.create_subscription(TFMessage, "/tf_static", got["/tf_static"].append, latched)
        self.node.create_subscription(MarkerArray, "terrain_markers", got["terrain_markers"].append, latched)
        return got


@pytest.fixture
def viewer(request):
    proc = start_plant(*getattr(request, "param", ()))
    h = ViewerHarness()
    try:
        assert h.spin_until(lambda: len(h.tf) > 5 and len(h.markers) > 1, 30.0), "no /tf or contact_markers"
        yield proc, h
    finally:
        h.close()
        proc.terminate()
        proc.wait(timeout=15)


def test_late_joiners_get_the_urdf_and_the_static_frames_and_the_frames_form_one_tree(viewer):
    _, h = viewer
    got = h.late_joiner()
    assert h.spin_until(lambda: all(got.values()), 10.0), {k: len(v) for k, v in got.items()}
    robot = parse(got["robot_description"][0].data)
    static = {t.child_frame_id: t.header.frame_id for t in got["/tf_static"][0].transforms}
    dynamic: dict[str, str] = {}
    for msg in h.tf:
        for t in msg.transforms:
            assert dynamic.setdefault(t.child_frame_id, t.header.frame_id) == t.header.frame_id
    assert not set(static) & set(dynamic), "a frame published by two sources"
    parents = {**static, **dynamic}
    assert set(parents) == {link.name for link in robot.links}  # every link, and only they, plus the root odom
    for frame in parents:
        seen = [frame]
        while frame in parents:
            frame = parents[frame]
            assert frame not in seen, "a cycle"
            seen.append(frame)
        assert frame == "odom"
    # every /tf message is one tick: all its transforms share the joint_states' stamp
    stamps = {(t.header.stamp.sec, t.header.stamp.nanosec) for t in h.tf[-1].transforms}
    assert len(stamps) == 1
    surface = got["terrain_markers"][0].markers[0]
    assert surface.header.frame_id == "odom" and len(surface.points) % 3 == 0 and len(surface.points) >= 6
    assert all(p.z == 0.0 for p in surface.points)  # flat


def test_contact_arrows_are_the_published_forces(viewer):
    _, h = viewer
    by_stamp = {}
    assert h.spin_until(lambda: len(h.markers) > 3, 10.0)
    for cf in h.contacts:
        by_stamp[(cf.header.stamp.sec, cf.header.stamp.nanosec)] = cf
    matched = 0
    for ma in h.markers:
        key = (ma.markers[0].header.stamp.sec, ma.markers[0].header.stamp.nanosec)
        cf = by_stamp.get(key)
        if cf is None:
            continue
        matched += 1
        arrows = {(m.ns, m.id): m for m in ma.markers}
        assert len(arrows) == 6
        for k, w in enumerate(cf.wheels):
            normal = arrows[("contact_normal", k)]
            traction = arrows[("contact_traction", k)]
            if not w.in_contact:
                assert normal.action == normal.DELETE
                continue
            a, b = normal.points
            length = math.dist((a.x, a.y, a.z), (b.x, b.y, b.z))
            assert math.isclose(length, 0.002 * w.normal_force, rel_tol=1e-6, abs_tol=1e-9)
            assert b.z > a.z  # flat ground: the normal points up
            a, b = traction.points
            assert math.isclose(b.x - a.x, 0.002 * w.tangential_force, rel_tol=1e-6, abs_tol=1e-9)
    assert matched >= 1


@pytest.mark.parametrize("viewer", [("publish_link_tf:=false",)], indirect=True)
def test_with_publish_link_tf_false_only_odom_to_base_link(viewer):
    _, h = viewer
    got = h.late_joiner()
    h.spin_until(lambda: bool(got["terrain_markers"]), 5.0)
    assert got["terrain_markers"] and not got["robot_description"] and not got["/tf_static"]
    assert {(t.header.frame_id, t.child_frame_id) for m in h.tf for t in m.transforms} == {("odom", "base_link")}

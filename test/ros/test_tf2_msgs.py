"""tf2_msgs/msg/TFMessage in the venv (built by scripts/setup.sh where no tf2_msgs is installed) is the
ROS 2 Jazzy wire type: a message serialised by rclpy decodes with rosbags' own Jazzy definition."""

from __future__ import annotations

import pytest

from ..conftest import VENV

tf2 = pytest.importorskip("tf2_msgs.msg", reason="run `make setup` first")


def test_tfmessage_has_the_jazzy_definition_and_wire_format():
    from geometry_msgs.msg import TransformStamped
    from rclpy.serialization import serialize_message
    from rosbags.typesys import Stores, get_typestore

    assert tf2.TFMessage.get_fields_and_field_types() == {"transforms": "sequence<geometry_msgs/TransformStamped>"}
    t = TransformStamped(child_frame_id="base_link")
    t.header.frame_id = "odom"
    t.header.stamp.sec, t.header.stamp.nanosec = 12, 345
    t.transform.translation.x, t.transform.translation.z = 1.5, 0.25
    t.transform.rotation.y, t.transform.rotation.w = 0.6, 0.8
    raw = serialize_message(tf2.TFMessage(transforms=[t, t]))
    store = get_typestore(Stores.ROS2_JAZZY)
    msg = store.deserialize_cdr(raw, "tf2_msgs/msg/TFMessage")
    assert len(msg.transforms) == 2
    got = msg.transforms[1]
    assert (got.header.frame_id, got.child_frame_id, got.header.stamp.sec, got.header.stamp.nanosec) == \
        ("odom", "base_link", 12, 345)
    assert (got.transform.translation.x, got.transform.translation.z) == (1.5, 0.25)
    assert (got.transform.rotation.y, got.transform.rotation.w) == (0.6, 0.8)


def test_built_here_only_when_none_was_installed():
    """The set-up builds tf2_msgs only into its own venv, and marks it so that it never overwrites another."""
    if not (VENV / ".stamp-tf2").exists():
        pytest.skip("tf2_msgs comes from the install, not from the set-up")
    msg_dir = VENV / "share" / "tf2_msgs" / "msg"
    assert sorted(p.name for p in msg_dir.glob("*.msg")) == ["TFMessage.msg"]
    assert (msg_dir / "TFMessage.msg").read_text().strip() == "geometry_msgs/TransformStamped[] transforms"
    assert tf2.__file__.startswith(str(VENV))

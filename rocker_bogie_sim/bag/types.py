"""A rosbags typestore with rocker_bogie_msgs registered from its ``.msg`` texts, found at run time.

The texts are read from the installed share directory (``<prefix>/share/rocker_bogie_msgs/msg``
for every prefix on AMENT_PREFIX_PATH, then this Python's prefix), else from the source tree,
so a field another engineer adds to a ``.msg`` is in the bag without a change here.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path
from typing import Any

from ..errors import RockerBogieError
from ..prefix import search_prefixes

MSGS_PACKAGE = "rocker_bogie_msgs"

PLANT_TOPICS: dict[str, str] = {
    "/joint_states": "sensor_msgs/msg/JointState",
    "/odom": "nav_msgs/msg/Odometry",
    "/contact_forces": "rocker_bogie_msgs/msg/ContactForces",
    "/motor_states": "rocker_bogie_msgs/msg/MotorStates",
    "/plant_status": "rocker_bogie_msgs/msg/PlantStatus",
    "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
    "/wheel_voltages": "rocker_bogie_msgs/msg/WheelVoltages",
    "/clock": "rosgraph_msgs/msg/Clock",
    "/tf": "tf2_msgs/msg/TFMessage",
    "/tf_static": "tf2_msgs/msg/TFMessage",
    "/robot_description": "std_msgs/msg/String",
    "/terrain_markers": "visualization_msgs/msg/MarkerArray",
    "/contact_markers": "visualization_msgs/msg/MarkerArray",
    "/imu": "sensor_msgs/msg/Imu",
    "/steering_angles": "rocker_bogie_msgs/msg/SteeringAngles",
}
"""The project's topics (names as the plant publishes them in the root namespace) and their types."""
LATCHED_TOPICS = frozenset({"/tf_static", "/robot_description", "/terrain_markers"})
"""Published once, transient local: recorded with a transient-local subscription (a late recorder gets them)."""


class BagTypeError(RockerBogieError):
    """A message type cannot be found or registered."""


def source_msg_dir() -> Path:
    """rocker_bogie_msgs/msg in the source tree this package was imported from."""
    return Path(__file__).resolve().parents[2] / MSGS_PACKAGE / "msg"


def msg_dirs(package: str) -> list[Path]:
    """Folders that may hold ``package``'s .msg files, installed ones first."""
    dirs = [p / "share" / package / "msg" for p in search_prefixes()]
    if package == MSGS_PACKAGE:
        dirs.append(source_msg_dir())
    return dirs


def find_msg_dir(package: str = MSGS_PACKAGE) -> Path:
    for d in msg_dirs(package):
        if d.is_dir() and any(d.glob("*.msg")):
            return d
    raise BagTypeError(f"no .msg files of {package} found (looked in {', '.join(str(d) for d in msg_dirs(package))})")


def read_msg_texts(msg_dir: Path, package: str = MSGS_PACKAGE) -> dict[str, str]:
    """{'pkg/msg/Name': text} for every .msg file in ``msg_dir``."""
    return {f"{package}/msg/{p.stem}": p.read_text() for p in sorted(msg_dir.glob("*.msg"))}


def make_typestore(msg_dir: Path | None = None) -> Any:
    """ROS 2 Jazzy's types plus rocker_bogie_msgs' (from ``msg_dir``, default: found at run time)."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    texts = read_msg_texts(msg_dir or find_msg_dir())
    types: dict[str, Any] = {}
    for name, text in texts.items():
        try:
            types.update(get_types_from_msg(text, name))
        except Exception as exc:  # rosbags' parser errors have no common base
            raise BagTypeError(f"cannot parse {name}: {exc}") from exc
    store.register(types)
    return store


@lru_cache(maxsize=4)
def default_typestore() -> Any:
    return make_typestore()


def ensure_type(store: Any, msgtype: str) -> None:
    """Register ``msgtype`` (and what it uses) from an installed share directory if the store lacks it."""
    from rosbags.typesys import get_types_from_msg

    if msgtype in store.fielddefs:
        return
    pkg, _, name = msgtype.split("/")
    for d in msg_dirs(pkg):
        path = d / f"{name}.msg"
        if path.is_file():
            store.register(get_types_from_msg(path.read_text(), msgtype))
            _, fields = store.fielddefs[msgtype]
            for _fname, desc in fields:
                for dep in _names_in(desc):
                    ensure_type(store, dep)
            return
    raise BagTypeError(f"unknown message type {msgtype}: not a ROS 2 Jazzy type and no {name}.msg in "
                       + ", ".join(str(d) for d in msg_dirs(pkg)))


def _names_in(desc: Any) -> list[str]:
    from rosbags.interfaces import Nodetype

    kind, rest = desc
    if kind == Nodetype.NAME:
        return [rest]
    if kind in (Nodetype.ARRAY, Nodetype.SEQUENCE):
        return _names_in(rest[0])
    return []

"""The spatial plant's topics from an offline ``simulate --model spatial`` run, written to a bag like the
recorder's (the counterpart of :mod:`.offline` for the planar rover).

The live spatial plant's topics and types, from the same measurements of the state
(:class:`~..physics.spatial.simplant3d.Measurements3D`): joint_states (the 14 spatial joints), the 3D
odom (G, the body quaternion, the twist in ``base_link``), six-wheel contact_forces (with the lateral
force and the contact point) and motor_states, wheel_voltages (six names) and steering_angles (the
four commands), /tf (odom -> base_link and the links of the spatial URDF) and /clock at every
sample, plant_status and /diagnostics at 1 Hz, /tf_static and robot_description once at the start.
Stamps and log times are the simulated time; the run's options are in metadata.yaml's custom_data.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..physics.spatial.params3d import Rover3DParams
from ..physics.spatial.run3d import SpatialRun
from ..physics.spatial.simplant3d import JOINTS3D, STEERED_NAMES, WHEEL_NAMES3D, Measurements3D
from ..physics.urdf import Transform, spatial_robot, urdf_text3d
from .convert import Converter
from .offline import _stamp, _transform, status_messages
from .types import PLANT_TOPICS, default_typestore
from .writer import BagWriter

OFFLINE_TOPICS3D = ("/joint_states", "/odom", "/contact_forces", "/motor_states", "/wheel_voltages",
                    "/steering_angles", "/plant_status", "/diagnostics", "/clock", "/tf", "/tf_static",
                    "/robot_description")


def write_offline_bag3d(path: str | Path, run: SpatialRun, params: Rover3DParams, inputs: np.ndarray,
                        info: dict[str, str], storage: str = "mcap", real_time_factor: float | None = None,
                        store: Any = None) -> dict[str, Any]:
    """Write the run to a bag folder; ``inputs`` the input vector per sample ((samples, 10): six voltages, four
    steering commands) or one for the whole run ((10,)). Returns the bag's metadata."""
    store = store if store is not None else default_typestore()
    conv = Converter(store)
    n = len(run.t)
    u_rows = np.broadcast_to(np.asarray(inputs, dtype=float), (n, 10)) if np.ndim(inputs) == 1 else inputs
    measure = Measurements3D(params, run.states, run.probe_names)
    robot = spatial_robot(params)
    bag = BagWriter(path, storage=storage, store=store, flush_interval_s=None, custom_data=dict(info))
    for topic in OFFLINE_TOPICS3D:
        bag.add_topic(topic, PLANT_TOPICS[topic])
    t0 = round(float(run.t[0]) * 1e9) if n else 0
    start = {"stamp": _stamp(float(run.t[0]) if n else 0.0), "frame_id": ""}
    bag.write("/robot_description", t0, conv(PLANT_TOPICS["/robot_description"], {"data": urdf_text3d(params)}))
    bag.write("/tf_static", t0, conv(PLANT_TOPICS["/tf_static"], {
        "transforms": [_transform(tf, start) for tf in robot.fixed_transforms()]}))
    wheels, steered = list(WHEEL_NAMES3D), list(STEERED_NAMES)
    next_status = 1.0
    for k in range(n):
        tk = float(run.t[k])
        s = measure(tk, run.x[k], run.probes[k], u_rows[k])
        header = {"stamp": _stamp(tk), "frame_id": ""}
        R = s.rotation()
        v_body = R.T @ np.asarray(s.velocity_m_s)
        (px, py, pz), (qx, qy, qz, qw) = s.position_m, s.quaternion_xyzw
        od = {"header": {**header, "frame_id": "odom"}, "child_frame_id": "base_link",
              "pose": {"pose": {"position": {"x": px, "y": py, "z": pz},
                                "orientation": {"x": qx, "y": qy, "z": qz, "w": qw}}},
              "twist": {"twist": {"linear": dict(zip("xyz", (float(v) for v in v_body), strict=True)),
                                  "angular": dict(zip("xyz", s.angular_velocity_rad_s, strict=True))}}}
        contacts = [{"wheel": w, "normal_force": s.normal_force[j], "tangential_force": s.traction_force[j],
                     "lateral_force": s.lateral_force[j], "slip": s.slip[j], "contact_angle": 0.0,
                     "contact_point": list(s.contact_point[j]), "in_contact": s.normal_force[j] > 1e-3}
                    for j, w in enumerate(wheels)]
        msgs: dict[str, Any] = {
            "/clock": {"clock": _stamp(tk)},
            "/wheel_voltages": {"header": header, "names": wheels, "volts": s.voltage},
            "/steering_angles": {"header": header, "names": steered, "angles": s.steer_command},
            "/joint_states": {"header": header, "name": list(JOINTS3D), "position": s.joint_position,
                              "velocity": s.joint_velocity, "effort": s.joint_effort},
            "/odom": od,
            "/contact_forces": {"header": {**header, "frame_id": "odom"}, "wheels": contacts},
            "/tf": {"transforms": [_transform(tf, header) for tf in (
                Transform("odom", "base_link", s.position_m, s.quaternion_xyzw),
                *robot.joint_transforms(dict(zip(JOINTS3D, s.joint_position, strict=True))))]},
            "/motor_states": {"header": header, "names": wheels, "current": s.current, "torque": s.wheel_torque,
                              "voltage": s.voltage},
        }
        if tk >= next_status or k == n - 1:
            next_status += 1.0
            msgs.update(status_messages(header, tk, k, real_time_factor, "offline simulation (spatial)"))
        for topic, msg in msgs.items():
            bag.write(topic, round(tk * 1e9), conv(PLANT_TOPICS[topic], msg))
    return bag.close()

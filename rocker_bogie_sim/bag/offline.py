"""The plant's topics from an offline ``simulate`` run, written to a bag like the recorder's.

The same topics and types as the live plant: joint_states, odom, contact_forces,
motor_states, wheel_voltages and /tf (odom -> base_link and the links) at every sample,
plant_status and /diagnostics at 1 Hz, /clock at every sample, /tf_static and
robot_description once at the start. Stamps and log times are the simulated time (as the plant stamps
them when it runs off real time), so live and offline runs are analysed alike. The
scenario, terrain, voltage and friction are in metadata.yaml's custom_data.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from ..physics.params import WHEEL_NAMES, WHEELS, RoverParams
from ..physics.plant import JOINTS
from ..physics.urdf import Transform, odom_to_base_link, planar_robot, urdf_text
from .convert import Converter
from .types import PLANT_TOPICS, default_typestore
from .writer import BagWriter

OFFLINE_TOPICS = ("/joint_states", "/odom", "/contact_forces", "/motor_states", "/wheel_voltages", "/plant_status",
                  "/diagnostics", "/clock", "/tf", "/tf_static", "/robot_description")


def _transform(t: Transform, header: dict[str, Any]) -> dict[str, Any]:
    x, y, z = t.translation
    qx, qy, qz, qw = t.rotation
    return {"header": {**header, "frame_id": t.parent}, "child_frame_id": t.child,
            "transform": {"translation": {"x": x, "y": y, "z": z}, "rotation": {"x": qx, "y": qy, "z": qz, "w": qw}}}


def _stamp(t: float) -> dict[str, int]:
    ns = round(t * 1e9)
    return {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}


def _cumtrapz(y: np.ndarray, t: np.ndarray) -> np.ndarray:
    out = np.zeros_like(y)
    if len(y) > 1:
        out[1:] = np.cumsum(0.5 * (y[1:] + y[:-1]) * np.diff(t))
    return out


def _rate(y: np.ndarray, t: np.ndarray) -> np.ndarray:
    return np.gradient(y, t) if len(t) > 1 else np.zeros_like(y)


def status_messages(header: dict[str, Any], t_s: float, ticks: int, real_time_factor: float | None,
                    message: str) -> dict[str, dict[str, Any]]:
    """The once-a-second /plant_status and /diagnostics of an offline bag, at sim time ``t_s``."""
    rtf = real_time_factor if real_time_factor is not None else 0.0
    return {
        "/plant_status": {"header": header, "backend": "offline", "sim_time": t_s, "real_time_factor": rtf,
                          "ticks": ticks},
        "/diagnostics": {"header": header, "status": [{
            "level": 0, "name": "plant", "hardware_id": "offline", "message": message,
            "values": [{"key": "sim_time_s", "value": f"{t_s:.3f}"},
                       {"key": "real_time_factor", "value": f"{rtf:.3f}"}]}]},
    }


def write_offline_bag(path: str | Path, traj: dict[str, np.ndarray], extra: dict[str, np.ndarray],
                      params: RoverParams, voltages: np.ndarray, info: dict[str, str], storage: str = "mcap",
                      real_time_factor: float | None = None, store: Any = None) -> dict[str, Any]:
    """Write the run (``voltages``: shape (3, n), front/middle/rear) to a bag folder; returns its metadata."""
    store = store if store is not None else default_typestore()
    conv = Converter(store)
    m = params.motor
    t = traj["t"]
    n = len(t)
    theta = {w: _cumtrapz(traj[f"omega_{w}"], t) for w in WHEELS}
    rho_dot = _rate(traj["rho"], t)
    beta_dot = _rate(traj["beta"], t)
    dx, dy = _rate(traj["x_G"], t), _rate(traj["y_G"], t)
    lo, hi = params.limits.bogie_rad
    names = [WHEEL_NAMES[w] for w in WHEELS]
    bag = BagWriter(path, storage=storage, store=store, flush_interval_s=None,
                    custom_data={k: str(v) for k, v in info.items()})
    for topic in OFFLINE_TOPICS:
        bag.add_topic(topic, PLANT_TOPICS[topic])
    robot = planar_robot(params)
    start = {"stamp": _stamp(float(t[0]) if n else 0.0), "frame_id": ""}
    t0 = round(float(t[0]) * 1e9) if n else 0
    bag.write("/robot_description", t0, conv(PLANT_TOPICS["/robot_description"], {"data": urdf_text(params)}))
    bag.write("/tf_static", t0, conv(PLANT_TOPICS["/tf_static"], {
        "transforms": [_transform(tf, start) for tf in robot.fixed_transforms()]}))
    next_status = 1.0
    for k in range(n):
        tk = float(t[k])
        ts = round(tk * 1e9)
        header = {"stamp": _stamp(tk), "frame_id": ""}
        currents = [float(traj[f"i_{w}"][k]) for w in WHEELS]
        torques = [m.gear_ratio * m.torque_constant_nm_per_a * c for c in currents]
        beta = float(traj["beta"][k])
        over = max(beta - hi, 0.0) + min(beta - lo, 0.0)
        position = [float(traj["rho"][k]), beta] + [float(theta[w][k]) for w in WHEELS]
        js = {"header": header, "name": list(JOINTS), "position": position,
              "velocity": [float(rho_dot[k]), float(beta_dot[k])] + [float(traj[f"omega_{w}"][k]) for w in WHEELS],
              "effort": [0.0, -params.links.bogie_stop_stiffness_nm_per_rad * over, *torques]}
        rho = float(traj["rho"][k])
        # v_G is the signed speed of the CoM; its direction is the path's tangent.
        h = math.hypot(dx[k], dy[k])
        ux, uy = (dx[k] / h, dy[k] / h) if h > 1e-12 else (1.0, 0.0)
        if ux < 0 or (ux == 0 and uy < 0):
            ux, uy = -ux, -uy
        v_gx, v_gy = float(traj["v_G"][k]) * ux, float(traj["v_G"][k]) * uy
        c, s = math.cos(rho), math.sin(rho)
        od = {"header": {**header, "frame_id": "odom"}, "child_frame_id": "base_link",
              "pose": {"pose": {"position": {"x": float(traj["x_G"][k]), "z": float(traj["y_G"][k])},
                                "orientation": {"y": math.sin(-rho / 2), "w": math.cos(-rho / 2)}}},
              "twist": {"twist": {"linear": {"x": c * v_gx + s * v_gy, "z": -s * v_gx + c * v_gy},
                                  "angular": {"y": -float(rho_dot[k])}}}}
        wheels = []
        for w in WHEELS:
            normal = float(traj[f"N_{w}"][k])
            wheels.append({"wheel": WHEEL_NAMES[w], "normal_force": normal,
                           "tangential_force": float(traj[f"T_{w}"][k]),
                           "contact_angle": float(extra[f"alpha_{w}"][k]) if f"alpha_{w}" in extra else 0.0,
                           "slip": float(extra[f"slip_{w}"][k]) if f"slip_{w}" in extra else 0.0,
                           "in_contact": normal > 1e-3})
        volts = [float(v) for v in voltages[:, k]]
        msgs = {
            "/clock": {"clock": _stamp(tk)},
            "/wheel_voltages": {"header": header, "names": names, "volts": volts},
            "/joint_states": js,
            "/odom": od,
            "/contact_forces": {"header": {**header, "frame_id": "odom"}, "wheels": wheels},
            "/tf": {"transforms": [_transform(tf, header) for tf in (
                odom_to_base_link(float(traj["x_G"][k]), float(traj["y_G"][k]), rho),
                *robot.joint_transforms(dict(zip(JOINTS, position, strict=True))))]},
            "/motor_states": {"header": header, "names": names, "current": currents, "torque": torques,
                              "voltage": volts},
        }
        if tk >= next_status or k == n - 1:
            next_status += 1.0
            msgs.update(status_messages(header, tk, k, real_time_factor, "offline simulation"))
        for topic, msg in msgs.items():
            bag.write(topic, ts, conv(PLANT_TOPICS[topic], msg))
    return bag.close()

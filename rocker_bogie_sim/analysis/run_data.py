"""A run to analyse, from a bag (either storage) or a ``simulate`` output folder (no rclpy).

:func:`load_run` gives a :class:`RunData`: flat per-topic tables (for the CSVs), the
trajectory columns of ``simulate`` (wheel and CoM paths from odometry and the kinematics,
speed, joint angles, wheel speeds, currents, contact forces) and the extra series (slip,
contact angles, motor voltages and torques) where the run has them, with notes on what is
missing and a report of how much of the bag was read.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..bag.reader import BagReadError, ReadReport, read_bag
from ..errors import RockerBogieError
from ..paths import check_input
from ..physics.kinematics import points, pose_from_body
from ..physics.params import WHEEL_NAMES, WHEELS, RoverParams, load_params
from ..physics.simulate import COLUMNS

NEEDED = ("/odom", "/joint_states", "/contact_forces", "/motor_states")
_LETTER = {name: w for w, name in WHEEL_NAMES.items()}


class RunLoadError(RockerBogieError):
    """The input is neither a bag nor a simulate output folder."""


@dataclass
class RunData:
    name: str
    source: Path
    kind: str  # "bag" or "simulate"
    tables: dict[str, list[dict[str, Any]]] = field(default_factory=dict)  # topic -> rows
    types: dict[str, str] = field(default_factory=dict)
    traj: dict[str, np.ndarray] | None = None
    extra: dict[str, np.ndarray] = field(default_factory=dict)
    summary_in: dict[str, Any] = field(default_factory=dict)  # simulate's summary.json, bag custom_data
    notes: list[str] = field(default_factory=list)
    report: ReadReport | None = None
    status: list[Any] = field(default_factory=list)  # plant_status messages


def _stamp(msg: Any) -> float | None:
    h = getattr(msg, "header", None)
    if h is None:
        return None
    return h.stamp.sec + h.stamp.nanosec * 1e-9


def _label(item: Any, k: int) -> str:
    for key in ("wheel", "name", "key"):
        v = getattr(item, key, None)
        if isinstance(v, str) and v:
            return v.replace("/", "_")
    return str(k)


def flatten(msg: Any, prefix: str = "", out: dict[str, Any] | None = None) -> dict[str, Any]:
    """One message as flat columns: nested fields joined by '.', arrays indexed by their names
    (a ``name``/``names`` field of the same length) or position, lists of messages by their
    ``wheel``/``name``/``key`` field."""
    out = {} if out is None else out
    if not dataclasses.is_dataclass(msg):
        out[prefix.rstrip(".")] = msg
        return out
    fields = [f.name for f in dataclasses.fields(msg) if f.name != "__msgtype__"]
    labels = None
    for key in ("name", "names"):
        v = getattr(msg, key, None)
        if isinstance(v, list) and v and all(isinstance(x, str) for x in v):
            labels = v
    for name in fields:
        v = getattr(msg, name)
        key = f"{prefix}{name}"
        if isinstance(v, np.ndarray):
            if v.ndim == 1 and labels is not None and len(labels) == len(v):
                for lab, x in zip(labels, v.tolist(), strict=True):
                    out[f"{key}.{lab}"] = x
            else:
                for k, x in enumerate(v.tolist()):
                    out[f"{key}.{k}"] = x
        elif isinstance(v, list):
            if v and dataclasses.is_dataclass(v[0]):
                for k, item in enumerate(v):
                    flatten(item, f"{key}.{_label(item, k)}.", out)
            elif name not in ("name", "names") or labels is None:
                out[key] = ";".join(str(x) for x in v)
        elif dataclasses.is_dataclass(v) and not isinstance(v, type):
            t: Any = v
            if name == "stamp" or getattr(v, "__msgtype__", "") == "builtin_interfaces/msg/Time":
                out[key] = t.sec + t.nanosec * 1e-9
            else:
                flatten(v, f"{key}.", out)
        else:
            out[key] = v.item() if isinstance(v, np.generic) else v
    return out


def trajectory_from_messages(odom: list[Any], joints: list[Any], contacts: list[Any], motors: list[Any],
                             params: RoverParams, origin_m: tuple[float, float] = (0.0, 0.0)
                             ) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """The simulate columns (and slip, contact angles, voltages, torques) from the plant's topics,
    joined on their header stamps (the plant stamps the four topics of a tick alike).

    ``origin_m``: where the odometry's origin lies on the terrain (a hardware backend's odometry
    starts at 0 at the start pose; the sim backend's is in terrain coordinates already)."""
    by_stamp = [{_stamp(m): m for m in msgs} for msgs in (joints, contacts, motors)]
    geom = params.geometry
    cols: dict[str, list[float]] = {c: [] for c in COLUMNS}
    ext: dict[str, list[float]] = {f"{k}_{w}": [] for k in ("slip", "alpha", "volt", "torque") for w in WHEELS}
    t0: float | None = None
    for od in odom:
        st = _stamp(od)
        if st is None:
            continue
        joint, contact, motor = (d.get(st) for d in by_stamp)
        if joint is None or contact is None or motor is None:
            continue
        if t0 is None:
            t0 = st
        rho, beta = float(joint.position[0]), float(joint.position[1])
        x_g, y_g = origin_m[0] + od.pose.pose.position.x, origin_m[1] + od.pose.pose.position.z
        pts = points(geom, pose_from_body(geom, x_g, y_g, rho, beta))
        c, s = math.cos(rho), math.sin(rho)
        vx, vz = od.twist.twist.linear.x, od.twist.twist.linear.z
        v_world = (c * vx - s * vz, s * vx + c * vz)
        vals = {"t": st - t0, "v_G": math.copysign(math.hypot(*v_world), v_world[0]), "rho": rho, "beta": beta,
                "phi": rho}
        for name in ("A", "B", "C", "G"):
            vals[f"x_{name}"], vals[f"y_{name}"] = float(pts[name][0]), float(pts[name][1])
        wheels = {_LETTER.get(w.wheel, ""): w for w in contact.wheels}
        motor_idx = {_LETTER.get(n, ""): k for k, n in enumerate(motor.names)}
        joint_idx = {n: k for k, n in enumerate(joint.name)}
        for j, w in enumerate(WHEELS):
            vals[f"omega_{w}"] = float(joint.velocity[joint_idx.get(f"wheel_{WHEEL_NAMES[w]}", 2 + j)])
            k = motor_idx.get(w, j)
            vals[f"i_{w}"] = float(motor.current[k])
            wc = wheels.get(w) or contact.wheels[j]
            vals[f"N_{w}"], vals[f"T_{w}"] = float(wc.normal_force), float(wc.tangential_force)
            ext[f"slip_{w}"].append(float(wc.slip))
            ext[f"alpha_{w}"].append(float(wc.contact_angle))
            ext[f"volt_{w}"].append(float(motor.voltage[k]))
            ext[f"torque_{w}"].append(float(motor.torque[k]))
        for key in COLUMNS:
            cols[key].append(vals[key])
    return {k: np.array(v) for k, v in cols.items()}, {k: np.array(v) for k, v in ext.items()}


def _load_simulate(path: Path) -> RunData:
    run = RunData(name=path.name, source=path, kind="simulate")
    with (path / "trajectory.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    if not rows:
        raise RunLoadError(f"{path / 'trajectory.csv'} has no rows")
    missing = [c for c in COLUMNS if c not in rows[0]]
    if missing:
        raise RunLoadError(f"{path / 'trajectory.csv'} lacks the columns {', '.join(missing)}")
    run.traj = {c: np.array([float(r[c]) for r in rows]) for c in COLUMNS}
    run.tables["trajectory"] = [dict(r) for r in rows]
    summ = path / "summary.json"
    if summ.is_file():
        run.summary_in = json.loads(summ.read_text())
    for k in ("slip", "alpha", "volt", "torque"):
        if f"{k}_A" in rows[0]:
            for w in WHEELS:
                run.extra[f"{k}_{w}"] = np.array([float(r[f"{k}_{w}"]) for r in rows])
    if "slip_A" not in run.extra:
        run.notes.append("a simulate folder has no slip, contact angle or motor voltage: those plots are skipped "
                         "(run `simulate --bag` to have them)")
    return run


def find_bag(path: Path) -> Path:
    """The bag in ``path``: the folder itself, or its one sub-folder holding a bag (runs/<time>/bag)."""
    if path.is_file() or any(path.glob("*.mcap")) or any(path.glob("*.db3")) or (path / "metadata.yaml").is_file():
        return path
    subs = [d for d in sorted(path.iterdir()) if d.is_dir() and ((d / "metadata.yaml").is_file()
                                                                  or any(d.glob("*.mcap")) or any(d.glob("*.db3"))
                                                                  or any(d.glob("*/*.mcap")))]
    if len(subs) == 1:
        return subs[0]
    if not subs:
        return path
    raise RunLoadError(f"{path} holds {len(subs)} bags ({', '.join(d.name for d in subs)}): name one")


def load_run(path: str | Path, params: RoverParams | None = None,
             progress: Callable[[int, int], None] | None = None) -> RunData:
    """A bag folder or file, a run folder holding one bag, or a simulate output folder."""
    p = Path(path)
    if not p.exists():
        raise RunLoadError(f"{p}: no such file or folder")
    check_input(p, "", (".mcap", ".db3"))
    if p.is_dir() and (p / "trajectory.csv").is_file() and not any(p.glob("*.mcap")):
        return _load_simulate(p)
    bag = find_bag(p)
    try:
        msgs, types, report = read_bag(bag, progress=progress)
    except BagReadError as exc:
        raise RunLoadError(str(exc)) from exc
    run = RunData(name=(bag.parent.name if bag.name == "bag" else bag.name), source=bag, kind="bag",
                  types=types, report=report)
    meta = bag / "metadata.yaml" if bag.is_dir() else None
    if meta is not None and meta.is_file():
        import yaml

        try:
            info = yaml.safe_load(meta.read_text())["rosbag2_bagfile_information"]
            run.summary_in = dict(info.get("custom_data") or {})
        except Exception:
            run.notes.append("metadata.yaml cannot be parsed: ignored")
    for topic, items in msgs.items():
        t_bag0 = items[0][0]
        rows = []
        for ts, m in items:
            row = {"log_time_s": (ts - t_bag0) * 1e-9}
            flatten(m, "", row)
            rows.append(row)
        run.tables[topic] = rows
    run.status = [m for _, m in msgs.get("/plant_status", [])]
    missing = [t for t in NEEDED if t not in msgs]
    if missing:
        run.notes.append(f"no {', '.join(missing)} in the bag: the trajectory, speed, force, motor and slip plots "
                         "are skipped")
    else:
        od, js, cf, ms = ([m for _, m in msgs[t]] for t in NEEDED)
        run.traj, run.extra = trajectory_from_messages(od, js, cf, ms, params=params or load_params())
        if len(run.traj["t"]) == 0:
            run.notes.append("the plant's topics share no stamps: no trajectory")
            run.traj = None
    return run

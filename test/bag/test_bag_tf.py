"""Bags carry /tf, /tf_static and robot_description, and the recorded URDF (parsed by an independent
library) at the recorded joint_states and odom -> base_link puts the wheels where the plant's own
kinematics does, within 1 mm: offline bags (``simulate --bag``) and the live run that ``make run`` records."""

from __future__ import annotations

import math
import os
import subprocess
from pathlib import Path

import pytest

from rocker_bogie_sim.physics.kinematics import points, pose_from_body
from rocker_bogie_sim.physics.params import load_params
from rocker_bogie_sim.physics.spatial.kinematics3d import WHEELS3D, forward_kinematics
from rocker_bogie_sim.physics.spatial.params3d import load_params3d
from rocker_bogie_sim.physics.spatial.simplant3d import joints_from_named
from rocker_bogie_sim.physics.spatial.steering import wheel_name

from ..conftest import REPO, VENV
from ..independent import read_mcap
from ..urdf_fk import bag_wheel_errors, quaternion_matrix

PARAMS = load_params()
PARAMS3D = load_params3d()
CLI = VENV / "bin" / "rocker-bogie"
TOPICS = {"/tf", "/tf_static", "/robot_description"}


def plant_wheel_centres(odom: dict, q: dict[str, float]) -> dict[str, tuple[float, float]]:
    """The plant's own wheel centres from its odometry (body CoM) and joint angles: physics/kinematics."""
    p, o = odom["pose"]["pose"]["position"], odom["pose"]["pose"]["orientation"]
    pitch = -2.0 * math.atan2(o["y"], o["w"])
    assert math.isclose(pitch, q["rocker"], abs_tol=1e-9)  # phi = rho
    pts = points(PARAMS.geometry, pose_from_body(PARAMS.geometry, p["x"], p["z"], q["rocker"], q["bogie"]))
    return {link: (float(pts[w][0]), float(pts[w][1])) for w, link in
            (("A", "wheel_front"), ("B", "wheel_middle"), ("C", "wheel_rear"))}


def plant_wheel_centres3d(odom: dict, q: dict[str, float]) -> dict[str, tuple[float, float, float]]:
    """The spatial plant's own wheel centres from its odometry (G, quaternion) and joint angles."""
    p, o = odom["pose"]["pose"]["position"], odom["pose"]["pose"]["orientation"]
    R = quaternion_matrix((o["x"], o["y"], o["z"], o["w"]))
    f = forward_kinematics(PARAMS3D, [p["x"], p["y"], p["z"]], R, joints_from_named(q))
    return {f"wheel_{wheel_name(w)}": tuple(float(v) for v in f.points[w]) for w in WHEELS3D}


def read_bag(folder: Path) -> dict:
    topics: dict = {}
    files = sorted(folder.glob("*.mcap"))
    assert files, f"no MCAP file in {folder}"
    for f in files:
        part, clean = read_mcap(f)
        assert clean, f
        for topic, msgs in part.items():
            topics.setdefault(topic, []).extend(msgs)
    return topics


@pytest.mark.skipif(not CLI.exists(), reason="run `make setup` first")
def test_an_offline_bag_over_a_step(tmp_path):
    p = subprocess.run([str(CLI), "simulate", "step", "--duration", "6", "--bag", "--out", str(tmp_path)],
                       capture_output=True, text=True, timeout=300, cwd=REPO)
    assert p.returncode == 0, p.stderr
    topics = read_bag(tmp_path / "bag")
    assert TOPICS <= set(topics)
    errors = bag_wheel_errors(topics, plant_wheel_centres, every=4)
    assert len(errors) > 1000 and max(errors) < 1e-3
    rhos = [m["position"][0] for _, m in topics["/joint_states"]]
    assert max(rhos) - min(rhos) > 0.05  # the step pitched the rover: the check covers a pose that moves


def test_an_offline_spatial_bag_turning_over_a_rock(tmp_path):
    """``simulate --model spatial --bag``: the independent reader finds the live spatial plant's topics; the
    odometry and contact points are the run's trajectory.csv, the URDF's FK at the recorded joints and TF puts
    the wheels where the spatial kinematics does (1 mm), the steering commands are the run's."""
    import csv
    import json

    from rocker_bogie_sim.cli import main

    out = tmp_path / "sp"
    assert main(["simulate", "--model", "spatial", "--terrain", "flat+rock:x=0.9,y=0.25,height=0.05,radius=0.25",
                 "--yaw-rate", "0.15", "--duration", "2", "--bag", "--out", str(out)]) == 0
    topics = read_bag(out / "bag")
    assert TOPICS | {"/joint_states", "/odom", "/contact_forces", "/motor_states", "/wheel_voltages",
                     "/steering_angles", "/plant_status", "/clock"} <= set(topics)
    assert 'joint name="steer_front_left"' in topics["/robot_description"][0][1]["data"]
    with (out / "trajectory.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(topics["/odom"]) == len(rows)
    for (_, od), (_, cf), r in zip(topics["/odom"], topics["/contact_forces"], rows, strict=True):
        p = od["pose"]["pose"]["position"]
        assert (p["x"], p["y"], p["z"]) == pytest.approx((float(r["x_G"]), float(r["y_G"]), float(r["z_G"])), abs=1e-8)
        front_left = next(w for w in cf["wheels"] if w["wheel"] == "front_left")
        assert front_left["contact_point"] == pytest.approx([float(r[f"cp{a}_AL"]) for a in "xyz"], abs=1e-8)
        assert front_left["normal_force"] == pytest.approx(float(r["N_AL"]), rel=1e-7)  # the CSV has 9 digits
    assert [w["wheel"] for w in topics["/contact_forces"][-1][1]["wheels"]] == [
        "front_left", "front_right", "middle_left", "middle_right", "rear_left", "rear_right"]
    errors = bag_wheel_errors(topics, plant_wheel_centres3d, every=4)
    assert len(errors) > 1000 and max(errors) < 1e-3
    summary = json.loads((out / "summary.json").read_text())
    steer = topics["/steering_angles"][-1][1]
    assert dict(zip(steer["names"], steer["angles"], strict=True)) == pytest.approx(
        {wheel_name(c): a for c, a in summary["steer_rad"].items()}, abs=1e-12)
    q = [m["pose"]["pose"]["orientation"] for _, m in topics["/odom"]]
    yaw = [2.0 * math.atan2(o["z"], o["w"]) for o in (q[0], q[-1])]  # small roll and pitch
    assert (yaw[1] - yaw[0]) / 2.0 == pytest.approx(summary["mean_yaw_rate_rad_s"], abs=0.01)


DEMO = REPO / "scripts" / "demo.py"


@pytest.mark.dds
def test_the_bag_make_run_records(tmp_path):
    env = {**os.environ, "MPLBACKEND": "Agg"}
    p = subprocess.run([str(VENV / "bin" / "python"), str(DEMO), "--duration", "3", "--out", str(tmp_path / "demo"),
                        "--record", str(tmp_path / "run")], capture_output=True, text=True, timeout=300, cwd=REPO,
                       env=env)
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
    topics = read_bag(tmp_path / "run" / "bag")
    assert TOPICS | {"/terrain_markers", "/contact_markers"} <= set(topics)
    surface = topics["/terrain_markers"][0][1]["markers"][0]
    assert surface["header"]["frame_id"] == "odom" and len(surface["points"]) >= 6
    errors = bag_wheel_errors(topics, plant_wheel_centres, every=5)
    assert len(errors) > 100 and max(errors) < 1e-3



DEMO3D = REPO / "scripts" / "demo3d.py"


@pytest.mark.dds
def test_the_spatial_bag_make_run_records(tmp_path):
    """The 3D demo's recording, read by the independent reader, has the scene, the commands and a steered
    turn, and the plots are made from it."""
    env = {**os.environ, "MPLBACKEND": "Agg"}
    p = subprocess.run([str(VENV / "bin" / "python"), str(DEMO3D), "--duration", "5", "--out", str(tmp_path / "demo"),
                        "--record", str(tmp_path / "run"), "--no-gif"], capture_output=True, text=True, timeout=300,
                       cwd=REPO, env=env)
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
    topics = read_bag(tmp_path / "run" / "bag")
    assert TOPICS | {"/terrain_markers", "/contact_markers", "/steering_angles", "/cmd_vel", "/imu"} <= set(topics)
    assert 'joint name="steer_front_left"' in topics["/robot_description"][0][1]["data"]  # the spatial URDF
    errors = bag_wheel_errors(topics, plant_wheel_centres3d, every=10)
    assert len(errors) > 100 and max(errors) < 1e-3
    # the script's left turn from 4 s: the controller steered the front left wheel left, the plant followed
    steer = [m for _, m in topics["/steering_angles"]]
    front_left = [dict(zip(m["names"], m["angles"], strict=True))["front_left"] for m in steer]
    assert max(front_left) > 0.3
    joints = [dict(zip(m["name"], m["position"], strict=True)) for _, m in topics["/joint_states"]]
    assert max(q["steer_front_left"] for q in joints) > 0.3
    assert (tmp_path / "demo" / "track.png").stat().st_size > 20_000

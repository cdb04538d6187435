"""`rocker-bogie simulate --model spatial` and `graph --model spatial` as a user runs them."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

from rocker_bogie_sim.cli.spatial import columns
from rocker_bogie_sim.physics.spatial.run3d import RUN_MAX_STEP_S, RUN_RTOL

from .test_cli_sim import run


def test_spatial_turn_writes_every_output(tmp_path: Path):
    out = tmp_path / "turn"
    p = run("simulate", "--model", "spatial", "--terrain", "flat", "--yaw-rate", "0.1", "--duration", "3",
            "--out", str(out))
    assert p.returncode == 0, p.stderr
    with (out / "trajectory.csv").open() as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == columns()
    data = {k: np.array([float(r[i]) for r in rows[1:]]) for i, k in enumerate(rows[0])}
    summary = json.loads((out / "summary.json").read_text())
    assert summary["model"] == "spatial" and summary["error"] is None
    assert summary["rtol"] == RUN_RTOL and summary["max_step_s"] == RUN_MAX_STEP_S  # the whole runs' setting
    # Every wheel carries its share of the weight; the rover turns left at about the commanded rate.
    total = sum(data[f"N_{w}"][-1] for w in ("AL", "AR", "BL", "BR", "CL", "CR"))
    assert math.isclose(total, 17.5 * 9.81, rel_tol=1e-3)
    late = data["t"] > 1.5
    rate = np.polyfit(data["t"][late], np.unwrap(data["yaw"][late]), 1)[0]
    assert abs(rate - 0.1) < 0.01
    assert data["y_G"][-1] > 0.0
    assert math.isclose(data["steer_AL"][-1], summary["steer_rad"]["AL"], abs_tol=1e-3)
    for png in ("track.png", "heights.png", "forces.png"):
        assert (out / png).stat().st_size > 1000


@pytest.mark.parametrize(("args", "match"), [
    (["--steer", "95"], "--steer 95.0 is out of range"),
    (["--yaw-rate", "nan"], "--yaw-rate: must be finite"),
    (["--terrain", "rock:x=1,y=0,height=0.1"], "terrain 'rock' needs radius="),
    (["--terrain", "heightmap:nan.csv,resolution=0.1"], "cell (row 0, column 1) is nan"),
    (["--steer", "10", "--yaw-rate", "0.1"], "give --steer or --yaw-rate, not both"),
])
def test_bad_spatial_input_is_one_line_and_exit_2(tmp_path: Path, args, match):
    (tmp_path / "nan.csv").write_text("0,nan\n0,0\n")
    args = [a.replace("nan.csv", str(tmp_path / "nan.csv")) for a in args]
    p = run("simulate", "--model", "spatial", *args, "--duration", "0.1", "--out", str(tmp_path / "o"))
    assert p.returncode == 2
    assert match in p.stderr and len(p.stderr.strip().splitlines()) == 1, p.stderr


def test_steering_options_need_the_spatial_model(tmp_path: Path):
    p = run("simulate", "flat", "--steer", "10", "--out", str(tmp_path / "o"))
    assert p.returncode == 2 and "--steer, --yaw-rate and --config3d need --model spatial" in p.stderr


def test_spatial_graph_is_drawn(tmp_path: Path):
    p = run("graph", "--model", "spatial", "--out", str(tmp_path / "g.dot"))
    assert p.returncode == 0, p.stderr
    text = (tmp_path / "g.dot").read_text()
    assert "MGY_x" in text and "MTF_q0x" in text and "R_trlAL" in text


def test_spatial_gif(tmp_path: Path):
    from PIL import Image

    out = tmp_path / "gif"
    p = run("simulate", "--model", "spatial", "--terrain", "flat+rock:x=0.9,y=0.25,height=0.04,radius=0.2",
            "--duration", "0.5", "--gif", "--out", str(out))
    assert p.returncode == 0, p.stderr
    with Image.open(out / "animation.gif") as im:
        assert im.format == "GIF" and im.n_frames >= 5


def test_spatial_runs_a_planar_scenario_by_name(tmp_path: Path):
    out = tmp_path / "step"
    p = run("simulate", "step", "--model", "spatial", "--duration", "0.5", "--rtol", "1e-6", "--out", str(out))
    assert p.returncode == 0, p.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["rtol"] == 1e-6  # --rtol overrides the whole runs' tolerance
    assert summary["scenario"] == "step" and summary["terrain"] == "step:height=0.1,start=0.962"
    assert summary["voltage_v"] == 9.5 and summary["control"] == "open" and summary["error"] is None


def test_spatial_speed_control_holds_the_commanded_speed(tmp_path: Path):
    # Six wheel PI loops towards v / r: after the start the body moves at v (slip on flat ground is
    # far below 1 %), whatever voltage that takes.
    out = tmp_path / "speed"
    p = run("simulate", "--model", "spatial", "--terrain", "flat", "--control", "speed", "--speed", "0.1",
            "--duration", "2", "--out", str(out))
    assert p.returncode == 0, p.stderr
    with (out / "trajectory.csv").open() as fh:
        rows = list(csv.reader(fh))
    data = {k: np.array([float(r[i]) for r in rows[1:]]) for i, k in enumerate(rows[0])}
    late = data["t"] > 1.0
    speed = np.polyfit(data["t"][late], data["x_G"][late], 1)[0]
    assert abs(speed - 0.1) < 0.002
    summary = json.loads((out / "summary.json").read_text())
    assert summary["control"] == "speed" and summary["voltage_v"] is None


@pytest.mark.parametrize(("args", "match"), [
    (["--control", "climb"], "--control 'climb' is not available with --model spatial: use open or speed"),
    (["--control", "speed", "--voltage", "5"], "--voltage is the constant-voltage run"),
    (["step", "--terrain", "flat"], "give a scenario or --terrain, not both"),
    (["nosuch"], "unknown scenario 'nosuch'"),
    (["--friction", "0"], "--friction 0.0 is out of range"),
])
def test_bad_spatial_scenario_and_control_input_is_one_line_and_exit_2(tmp_path: Path, capsys, args, match):
    # In process (the same main() as the command; the subprocess tests above cover the entry point).
    from rocker_bogie_sim.cli import main

    assert main(["simulate", "--model", "spatial", *args, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert match in err and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "o").exists()


def test_spatial_graph_is_rendered_as_a_picture(tmp_path: Path, capsys):
    # Graphviz' dot when installed, else matplotlib: a picture either way, no DOT left instead.
    from rocker_bogie_sim.cli import main

    out = tmp_path / "g.png"
    assert main(["graph", "--model", "spatial", "--out", str(out)]) == 0
    data = out.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 50_000
    assert not out.with_suffix(".dot").exists()
    assert f"wrote {out}" in capsys.readouterr().out

"""`rocker-bogie simulate`, `graph` and `bench` as a user runs them (subprocesses of the source tree)."""

from __future__ import annotations

import csv
import json
import math
import re
import subprocess
import sys
from pathlib import Path

import pytest

from rocker_bogie_sim.physics.simulate import COLUMNS

from .conftest import REPO


def run(*args: str, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "rocker_bogie_sim.cli", *args], capture_output=True, text=True,
                          timeout=timeout, cwd=REPO)


def test_simulate_flat_writes_every_output(tmp_path: Path):
    out = tmp_path / "flat"
    p = run("simulate", "flat", "--duration", "1.5", "--out", str(out))
    assert p.returncode == 0, p.stderr
    with (out / "trajectory.csv").open() as fh:
        rows = list(csv.reader(fh))
    assert tuple(rows[0]) == COLUMNS
    assert len(rows) > 100
    last = dict(zip(rows[0], map(float, rows[-1]), strict=True))
    assert math.isclose(last["v_G"], 0.16, rel_tol=0.02)
    assert math.isclose(last["N_A"] + last["N_B"] + last["N_C"], 17.5 * 9.81, rel_tol=1e-3)
    summary = json.loads((out / "summary.json").read_text())
    for key in ("distance_m", "mean_speed_m_s", "final_x_G", "stalled", "stall_time", "events"):
        assert key in summary
    assert summary["stalled"] is False and summary["events"] == []
    for png in ("trajectories.png", "velocity.png", "forces.png"):
        assert (out / png).read_bytes()[:4] == b"\x89PNG"


def test_simulate_slope_reports_each_wheel_meeting_it(tmp_path: Path):
    out = tmp_path / "slope"
    p = run("simulate", "--terrain", "slope:angle=20,start=0.8", "--duration", "4", "--friction", "0.7",
            "--out", str(out))
    assert p.returncode == 0, p.stderr
    events = json.loads((out / "summary.json").read_text())["events"]
    met = [e["wheel"] for e in events if e["what"] == "meets the obstacle"]
    assert met[:2] == ["front", "middle"]


@pytest.mark.parametrize(("args", "match"), [
    (["simulate", "moon"], "unknown scenario 'moon'"),
    (["simulate", "flat", "--friction", "-1"], "--friction -1.0 is out of range"),
    (["simulate", "flat", "--duration", "nan"], "--duration: must be finite"),
    (["simulate", "--terrain", "bump"], "unknown terrain kind 'bump'"),
    (["simulate"], "name a scenario"),
    (["graph", "--out", "g.pdf"], "use a .svg, .png or .dot"),
])
def test_bad_input_is_one_line_and_status_2(args, match):
    p = run(*args)
    assert p.returncode == 2, p.stdout + p.stderr
    assert len(p.stderr.strip().splitlines()) == 1 and match in p.stderr, p.stderr


def test_bad_scenario_file_is_named(tmp_path: Path):
    sc = tmp_path / "bad.yaml"
    sc.write_text("terrain: flat\nduration_s: -3\nvoltage_v: 9\nx_rear_m: 0\n")
    p = run("simulate", str(sc), "--out", str(tmp_path / "o"))
    assert p.returncode == 2 and "field 'duration_s' = -3 is out of range" in p.stderr


def test_graph_dot_has_every_element_and_causal_strokes(tmp_path: Path):
    out = tmp_path / "rover.dot"
    p = run("graph", "--out", str(out))
    assert p.returncode == 0, p.stderr
    text = out.read_text()
    assert text.startswith("digraph rover {")
    for name in ("I_mx", "I_J", "I_bogie", "GY_kA", "TF_nB", "C_groundC1", "R_tractionA2", "MTF_Ax",
                 "Se_weight", "0_beta"):
        assert f'"{name}"' in text, name
    assert text.count("tee") >= 100  # every bond carries a causal stroke


def stopped_run(tmp_path: Path, *args: str) -> tuple[str, dict, dict[str, list[float]]]:
    """A simulate run that must stop early: exit 2 with one line on stderr naming the time, the
    error in summary.json, the trajectory up to the stop and every plot written."""
    out = tmp_path / "out"
    p = run("simulate", *args, "--out", str(out))
    assert p.returncode == 2, p.stdout + p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("rocker-bogie simulate: error: "), p.stderr
    assert "Traceback" not in p.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["error"] and summary["error"] in lines[0]
    with (out / "trajectory.csv").open() as fh:
        rows = list(csv.reader(fh))
    cols = {name: [float(r[k]) for r in rows[1:]] for k, name in enumerate(rows[0])}
    t_stop = float(re.search(r"at t = ([0-9.]+) s", summary["error"]).group(1))  # type: ignore[union-attr]
    assert t_stop == pytest.approx(cols["t"][-1], abs=1e-3) == pytest.approx(summary["duration_s"], abs=1e-3)
    for png in ("trajectories.png", "velocity.png", "forces.png"):
        assert (out / png).read_bytes()[:4] == b"\x89PNG", png
    return summary["error"], summary, cols


def test_a_2_m_drop_flips_the_rover_and_stops_the_run(tmp_path: Path):
    error, _, cols = stopped_run(tmp_path, "--terrain", "step:height=-2,start=1")
    assert "physically impossible" in error and "the rover flipped: its pitch rho = " in error
    assert abs(cols["rho"][-1]) > math.pi / 2 and max(map(abs, cols["rho"][:-1])) <= math.pi / 2


def test_a_60_degree_slope_rears_the_rover_over_and_stops_the_run(tmp_path: Path):
    error, _, cols = stopped_run(tmp_path, "--terrain", "slope:angle=60", "--duration", "12")
    assert "the rover flipped" in error and cols["rho"][-1] > math.pi / 2
    assert min(y - max(0.0, math.tan(math.radians(60)) * (x - 1.0)) for x, y in zip(cols["x_G"], cols["y_G"],
                                                                                   strict=True)) > 0.1


@pytest.mark.parametrize("duration", ["60", "120"])
def test_down_a_60_degree_slope_the_run_stops_before_any_runaway(tmp_path: Path, duration: str):
    error, summary, cols = stopped_run(tmp_path, "--terrain", "slope:angle=-60", "--duration", duration)
    assert "physically impossible" in error and "flipped" in error
    assert summary["duration_s"] < 10.0 and abs(summary["distance_m"]) < 5.0
    assert max(map(abs, cols["v_G"])) < 5.0  # m/s: no 72 m/s slide, no 852 m/s after the terrain's end


def test_the_end_of_the_terrain_is_an_event_and_stops_the_run(tmp_path: Path):
    csv_path = tmp_path / "short.csv"
    csv_path.write_text("x,y\n-10000,0\n-9999,0\n")  # the last ray ends at x = 1 m
    error, summary, cols = stopped_run(tmp_path, "--terrain", f"profile:{csv_path}")
    assert error.startswith("the front wheel reached the end of the terrain at t = ")
    assert "the terrain ends at x = 1 m" in error
    assert summary["events"][-1] == {"time": summary["duration_s"], "wheel": "front",
                                     "what": "reaches the end of the terrain"}
    assert cols["x_A"][-1] >= 0.9 > cols["x_A"][-2]


def test_a_wheel_beyond_its_motors_rating_stops_the_run(tmp_path: Path):
    error, _, cols = stopped_run(tmp_path, "flat", "--voltage", "40")
    assert "beyond its motor's rated maximum of 6.25 rad/s (1.5 x the no-load speed at the 24 V supply)" in error
    assert max(abs(cols[f"omega_{w}"][-1]) for w in "ABC") > 6.25


def test_a_body_driven_into_the_ground_stops_the_run(tmp_path: Path):
    """A rover whose body hangs 3 cm above the ground (G 7 cm below the axles) drives its CoM
    into the step's face."""
    text = (REPO / "config" / "rover.yaml").read_text()
    low = text.replace("body_com_G: [0.344, 0.220]", "body_com_G: [0.344, -0.07]")
    assert low != text
    config = tmp_path / "low.yaml"
    config.write_text(low)
    error, _, _ = stopped_run(tmp_path, "step", "--config", str(config))
    assert re.search(r"physically impossible at t = [0-9.]+ s: the body's CoM G is [0-9.]+ mm inside the ground", error)


def test_simulate_with_a_control_law_adds_its_figures(tmp_path: Path):
    out = tmp_path / "traction"
    p = run("simulate", "flat", "--duration", "2", "--control", "traction", "--speed", "0.2", "--out", str(out))
    assert p.returncode == 0, p.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["control"] == "traction" and s["oracle"] is False and s["speed_m_s"] == 0.2
    assert s["crossed"] is None  # flat ground has no obstacle
    assert math.isclose(s["mean_speed_m_s"] * 2.0, s["distance_m"], rel_tol=1e-9)
    assert s["distance_m"] > 0.3  # most of 2 s at 0.2 m/s after the start
    # Energy: more than the rolling resistance's work c m g per metre, and finite per metre.
    assert s["energy_per_m_j"] > 0.05 * 17.5 * 9.81
    assert set(s["mean_slip_m_s"]) == set(s["peak_current_a"]) == set(s["wheel_events"]) == {"front", "middle", "rear"}
    assert all(0.0 < i < 4.0 + 1e-6 + 24.0 / 2.32 for i in s["peak_current_a"].values())
    assert "control traction: not crossed" not in p.stdout and "control traction:" in p.stdout


@pytest.mark.parametrize("args, match", [
    (("--control", "fast"), "--control 'fast' is unknown: use one of open, speed, coordinated, traction, climb"),
    (("--control", "open", "--voltage", "9"), "--voltage is the constant-voltage run"),
    (("--oracle",), "--oracle needs --control LAW"),
    (("--control", "open", "--voltage-limit", "0"), "--voltage-limit"),
])
def test_bad_control_options_are_one_line(tmp_path: Path, args, match):
    p = run("simulate", "flat", "--duration", "0.5", "--out", str(tmp_path / "x"), *args)
    assert p.returncode == 2
    assert match in p.stderr and len(p.stderr.strip().splitlines()) == 1, p.stderr

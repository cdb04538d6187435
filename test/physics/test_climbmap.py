"""Slow climbing agrees with the statics; the stall detector; the climb map's cells and files."""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys

import numpy as np
import pytest

from rocker_bogie_sim.physics.climb import WHEEL_KEYS, climb
from rocker_bogie_sim.physics.climbmap import parse_range, run_cell
from rocker_bogie_sim.physics.motor import wheel_speed_closed_form
from rocker_bogie_sim.physics.params import load_params
from rocker_bogie_sim.physics.simulate import held_wheel, stall_time

PARAMS = load_params()
MARGIN = 0.03
SLOW_V = 6.0
"""Slow (about 10 cm/s) yet friction-limited. At 3 V the drives are torque-limited instead: a
stalled wheel slips at v_slip ~ 0.01 m/s (r omega with omega = 0.1 rad/s), where the 3 V motor
law gives i = (3 - k_e n omega) / R = 1.05 A, n eta k_t i / r = 36 N at the rim, and the
regularised traction mu N tanh(v_slip / v_eps) then balances at T/N = 0.46 < mu = 0.6: no
friction-limited climb to compare with the statics. 6 V leaves every motor the torque to slip
its wheel at the thresholds tested (checked below)."""


@pytest.fixture(scope="module")
def limits():
    return {h: {w: climb(PARAMS, h, w).min_friction for w in WHEEL_KEYS} for h in (0.05, 0.09, 0.12)}


def test_slow_voltage_can_slip_a_loaded_wheel():
    m = PARAMS.motor
    r = PARAMS.wheel_radius_m
    v_slip = 3.0 * PARAMS.ground.slip_velocity_m_s  # tanh(3) = 0.995 of mu N
    i = (SLOW_V - m.back_emf_v_s_per_rad * m.gear_ratio * v_slip / r) / m.resistance_ohm
    rim_force = (m.gear_efficiency * m.gear_ratio * m.torque_constant_nm_per_a * i
                 - m.gear_ratio * m.coulomb_friction_nm) / r
    assert rim_force > 0.6 * 0.5 * PARAMS.weight_n  # mu = 0.6 on a wheel carrying half the weight


@pytest.mark.parametrize("height", [0.05, 0.09, 0.12])
@pytest.mark.parametrize("mu", [0.4, 0.5, 0.6])
def test_slow_climbing_follows_the_quasi_static_thresholds(limits, height, mu):
    """Front, middle, rear in turn: a wheel whose threshold is more than 0.03 below mu climbs, one
    more than 0.03 above it stalls the rover; within 0.03 either may happen."""
    cell = run_cell(PARAMS, "step", height, mu, SLOW_V)
    assert cell.outcome in ("crossed", "stalled"), cell
    order = list(WHEEL_KEYS)
    for k, wheel in enumerate(order):
        thr = limits[height][wheel]
        assert thr is not None
        if thr > mu + MARGIN:
            assert cell.outcome == "stalled" and cell.wheel == wheel, (wheel, thr, cell)
            return
        if thr >= mu - MARGIN:  # too close to call: it climbs or stalls here, never earlier
            assert cell.outcome == "crossed" or cell.wheel in order[k:], (wheel, thr, cell)
            return
    assert cell.outcome == "crossed", cell


def _chatter(t: np.ndarray, stuck_from: float) -> dict[str, np.ndarray]:
    """x_G advancing at 0.1 m/s, then held within +-0.32 mm while v_G swings +-5 cm/s at 25 Hz."""
    w = 2 * math.pi * 25.0
    amp = 0.05 / w
    x = np.where(t < stuck_from, 0.1 * t, 0.1 * stuck_from + amp * np.sin(w * (t - stuck_from)))
    v = np.where(t < stuck_from, 0.1, 0.05 * np.cos(w * (t - stuck_from)))
    return {"t": t, "x_G": x, "v_G": v}


def test_a_chattering_stuck_rover_is_stalled():
    t = np.arange(0.0, 6.0 + 1e-9, 0.005)
    tr = _chatter(t, 2.0)
    assert np.ptp(tr["x_G"][t > 2.0]) < 0.0007 and np.abs(tr["v_G"][t > 2.0]).max() > 0.04
    st = stall_time(tr)
    assert st is not None and abs(st - 2.0) < 0.05


def test_a_pause_the_rover_drives_on_from_is_no_stall():
    t = np.arange(0.0, 6.0 + 1e-9, 0.005)
    x = np.where(t < 2.0, 0.1 * t, np.where(t < 3.5, 0.2, 0.2 + 0.1 * (t - 3.5)))
    assert stall_time({"t": t, "x_G": x}) is None


def test_the_holding_wheel_is_the_one_against_the_obstacle():
    t = np.arange(0.0, 3.0, 0.01)
    alpha = {"A": np.zeros_like(t), "B": np.full_like(t, math.radians(60.0)), "C": np.zeros_like(t)}
    assert held_wheel({"t": t}, alpha, 1.0) == "middle"
    uniform = {w: np.full_like(t, math.radians(30.0)) for w in "ABC"}
    assert held_wheel({"t": t}, uniform, 1.0) is None


def test_a_real_stall_names_its_wheel():
    """0.12 m at mu = 0.5 and the nominal voltage: the front wheel climbs (threshold 0.51 is
    within the margin, 0.59 for the middle is not), so the middle wheel holds the rover."""
    cell = run_cell(PARAMS, "step", 0.12, 0.5, PARAMS.motor.nominal_voltage_v)
    assert cell.outcome == "stalled" and cell.wheel == "middle"
    assert cell.stall_time_s is not None


def test_ranges_are_parsed_and_checked():
    assert parse_range("0.3:0.5:0.1", "--frictions", 0.0, 5.0) == [0.3, 0.4, 0.5]
    assert parse_range("0.05", "--heights", 0.0, 0.25) == [0.05]
    for bad in ("1:0:0.1", "0:1:0", "a:b:c", "0.1:0.2", "nan", "0.1:9:0.1"):
        with pytest.raises(Exception, match="--frictions"):
            parse_range(bad, "--frictions", 0.0, 5.0)


def test_climbmap_command_writes_the_map(tmp_path):
    out = tmp_path / "map"
    proc = subprocess.run([sys.executable, "-m", "rocker_bogie_sim.cli", "climbmap", "--heights", "0.04:0.12:0.08",
                           "--frictions", "0.4:0.6:0.2", "--workers", "2", "--out", str(out)],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    with (out / "climbmap.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert [(float(r["height_m"]), float(r["friction"])) for r in rows] == [(0.04, 0.4), (0.04, 0.6), (0.12, 0.4),
                                                                            (0.12, 0.6)]
    by = {(float(r["height_m"]), float(r["friction"])): r for r in rows}
    assert by[(0.04, 0.6)]["outcome"] == "crossed"
    assert by[(0.12, 0.4)]["outcome"] == "stalled" and by[(0.12, 0.4)]["wheel"] == "front"
    summary = json.loads((out / "climbmap.json").read_text())
    assert set(summary["quasi_static_limits"]) == {"front", "middle", "rear"}
    assert (out / "climbmap.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # The command runs on the sweep engine (its rows kept in DIR/.sweep-<digest>): the same cell as run_cell.
    assert len(list(out.glob(".sweep-*/parts/part-*.parquet"))) >= 1
    cell = run_cell(PARAMS, "step", 0.04, 0.6, PARAMS.motor.nominal_voltage_v)
    got = by[(0.04, 0.6)]
    assert (got["outcome"], got["final_x_rear_m"]) == (cell.outcome, f"{cell.final_x_rear_m:.4f}")


def test_climbmap_refuses_bad_options(tmp_path):
    for args in (["--heights", "0.5"], ["--frictions", "0:1:0"], ["--voltage", "0.01"], ["--workers", "0"],
                 ["--terrain", "cliff"]):
        proc = subprocess.run([sys.executable, "-m", "rocker_bogie_sim.cli", "climbmap", *args, "--out",
                               str(tmp_path / "x")], capture_output=True, text=True, timeout=120)
        assert proc.returncode == 2, (args, proc.stderr)
        assert "Traceback" not in proc.stderr and len(proc.stderr.strip().splitlines()) == 1, proc.stderr


def test_closed_form_speed_is_positive_at_the_slow_voltage():
    load = PARAMS.ground.rolling_resistance * PARAMS.wheel_radius_m * PARAMS.weight_n / 3
    assert wheel_speed_closed_form(PARAMS, SLOW_V, load) * PARAMS.wheel_radius_m > 0.05


def test_climbmap_with_control_laws_writes_one_map_per_law(tmp_path):
    out = tmp_path / "laws"
    proc = subprocess.run([sys.executable, "-m", "rocker_bogie_sim.cli", "climbmap", "--control", "open,traction",
                           "--heights", "0.04", "--frictions", "0.6", "--workers", "2", "--out", str(out)],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((out / "climbmap.json").read_text())
    assert set(summary["laws"]) == {"open", "traction"} and summary["speed_m_s"] == 0.16
    for law in ("open", "traction"):
        with (out / f"climbmap_{law}.csv").open() as fh:
            rows = list(csv.DictReader(fh))
        assert [(r["height_m"], r["friction"], r["outcome"]) for r in rows] == [("0.04", "0.6", "crossed")]
        assert summary["laws"][law]["largest_crossed_m"] == {"0.6": 0.04}
        assert (out / f"climbmap_{law}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_climbmap_control_refuses_bad_laws(tmp_path):
    for args, match in ((["--control", "open,fly"], "--control 'fly' is unknown"),
                        (["--control", "open,open"], "a law repeats"),
                        (["--control", "open", "--voltage", "9"], "--voltage is the constant-voltage map"),
                        (["--oracle"], "--oracle needs --control")):
        proc = subprocess.run([sys.executable, "-m", "rocker_bogie_sim.cli", "climbmap", *args, "--out",
                               str(tmp_path / "x")], capture_output=True, text=True, timeout=120)
        assert proc.returncode == 2, (args, proc.stderr)
        assert match in proc.stderr and len(proc.stderr.strip().splitlines()) == 1, proc.stderr

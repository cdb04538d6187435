"""``rocker-bogie simulate --bag`` and ``analyze``: offline bags like live ones, plots, CSVs, bad input."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from rocker_bogie_sim.bag.types import PLANT_TOPICS
from rocker_bogie_sim.cli import main

from ..independent import read_bag_dir

SIM_KEYS = {"scenario", "terrain", "voltage_v", "friction_coefficient", "duration_s", "distance_m", "mean_speed_m_s",
            "final_x_G", "stalled", "stall_time", "events", "error", "real_time_factor"}
PLOTS = ("trajectories.png", "velocity.png", "forces.png", "motors.png", "slip.png")


@pytest.fixture(scope="module")
def sim_run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("sim") / "step"
    assert main(["simulate", "step", "--duration", "3", "--out", str(out), "--bag"]) == 0
    return out


def test_simulate_bag_has_the_live_topics_and_types(sim_run):
    from rosbags.highlevel import AnyReader

    with AnyReader([sim_run / "bag"]) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
    assert types == {t: PLANT_TOPICS[t] for t in types}
    assert set(types) >= {"/joint_states", "/odom", "/contact_forces", "/motor_states", "/plant_status",
                          "/diagnostics", "/wheel_voltages"}
    other = read_bag_dir(sim_run / "bag")
    with (sim_run / "trajectory.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    odom = other["/odom"]
    assert len(odom) == len(rows)
    for (_, m), r in zip(odom, rows, strict=True):
        assert m["pose"]["pose"]["position"]["x"] == pytest.approx(float(r["x_G"]), abs=1e-8)
    wheels = other["/contact_forces"][-1][1]["wheels"]
    assert [w["wheel"] for w in wheels] == ["front", "middle", "rear"]
    assert wheels[0]["normal_force"] == pytest.approx(float(rows[-1]["N_A"]), rel=1e-6)


def test_analyze_an_offline_bag_gives_simulates_summary(sim_run, tmp_path, capsys):
    out = tmp_path / "an"
    assert main(["analyze", str(sim_run / "bag"), "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert SIM_KEYS <= set(summary)
    sim = json.loads((sim_run / "summary.json").read_text())
    for key in ("distance_m", "final_x_G", "duration_s", "mean_speed_m_s"):
        assert summary[key] == pytest.approx(sim[key], abs=1e-6), key
    assert summary["scenario"] == "step" and summary["terrain"] == sim["terrain"]
    assert summary["voltage_v"] == sim["voltage_v"] and summary["read"]["complete"]
    for name in PLOTS:
        assert (out / name).stat().st_size > 10_000, name
    for topic in ("joint_states", "odom", "contact_forces", "motor_states", "plant_status", "diagnostics"):
        with (out / f"{topic}.csv").open() as fh:
            rows = list(csv.DictReader(fh))
        assert rows, topic
    with (out / "contact_forces.csv").open() as fh:
        row = next(csv.DictReader(fh))
    assert "wheels.front.normal_force" in row and "wheels.rear.slip" in row
    assert "wrote" in capsys.readouterr().out


def test_analyze_a_simulate_folder_and_compare(sim_run, tmp_path):
    out = tmp_path / "cmp"
    assert main(["analyze", str(sim_run), "--out", str(out), "--compare", str(sim_run / "bag")]) == 0
    for name in ("compare_trajectories.png", "compare_velocity.png", "compare_forces.png", "compare_motors.png"):
        assert (out / name).stat().st_size > 10_000, name
    summary = json.loads((out / "summary.json").read_text())
    assert summary["compare"]["distance_m"] == pytest.approx(summary["distance_m"], abs=1e-6)
    assert any("slip" in n for n in summary["notes"])


def test_a_truncated_bag_is_an_error_that_says_how_much_and_is_still_analysed(sim_run, tmp_path, capsys):
    bag = tmp_path / "bag"
    bag.mkdir()
    src = sim_run / "bag" / "bag_0.mcap"
    data = src.read_bytes()
    (bag / "bag_0.mcap").write_bytes(data[: len(data) // 2])
    out = tmp_path / "an"
    assert main(["analyze", str(bag), "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert "incomplete or corrupt" in err and "read " in err and f"of {len(data) // 2} bytes" in err
    summary = json.loads((out / "summary.json").read_text())
    assert not summary["read"]["complete"]
    assert 0.5 < summary["duration_s"] < 3.0  # the part that was read
    assert (out / "trajectories.png").is_file()


def test_garbage_is_a_one_line_error(tmp_path, capsys):
    (tmp_path / "x.mcap").write_bytes(b"\x00" * 100)
    assert main(["analyze", str(tmp_path / "x.mcap"), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "not an MCAP file" in err and "Traceback" not in err


def test_missing_topics_are_skipped_with_a_note(sim_run, tmp_path, capsys):
    from rocker_bogie_sim.bag.reader import read_bag
    from rocker_bogie_sim.bag.writer import BagWriter

    msgs, types, _ = read_bag(sim_run / "bag", topics={"/joint_states"})
    w = BagWriter(tmp_path / "only")
    w.add_topic("/joint_states", types["/joint_states"])
    for ts, m in msgs["/joint_states"]:
        w.write("/joint_states", ts, m)
    w.close()
    out = tmp_path / "an"
    assert main(["analyze", str(tmp_path / "only"), "--out", str(out)]) == 0
    assert "note: no /odom, /contact_forces, /motor_states in the bag" in capsys.readouterr().out
    assert (out / "joint_states.csv").is_file() and not (out / "trajectories.png").exists()
    summary = json.loads((out / "summary.json").read_text())
    assert SIM_KEYS <= set(summary) and summary["distance_m"] is None


def test_sqlite3_offline_bag(tmp_path):
    out = tmp_path / "flat"
    assert main(["simulate", "flat", "--duration", "1", "--out", str(out), "--bag", "--storage", "sqlite3"]) == 0
    assert (out / "bag" / "bag_0.db3").is_file()
    assert main(["analyze", str(out / "bag"), "--out", str(tmp_path / "an")]) == 0
    assert read_bag_dir(out / "bag")["/joint_states"]


def test_a_run_folder_holding_one_bag_is_analysed_into_run_analysis(sim_run, tmp_path):
    import shutil

    run = tmp_path / "runs" / "20260101-000000"
    shutil.copytree(sim_run / "bag", run / "bag")
    assert main(["analyze", str(run)]) == 0
    assert (run / "analysis" / "summary.json").is_file()
    assert not (run / "bag" / "analysis").exists()
    assert main(["analyze", str(run / "bag"), "--compare", str(sim_run)]) == 0  # a bag folder named bag: beside it
    assert (run / "analysis" / "compare_velocity.png").is_file()

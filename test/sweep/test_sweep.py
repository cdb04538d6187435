"""rocker-bogie sweep: the SPEC's checks, the designs, the rows (bit for bit the same on every
engine, --limit, resumed after SIGINT), and a real Dask cluster on 127.0.0.1 that loses a worker."""

from __future__ import annotations

import dataclasses
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from rocker_bogie_sim.cli import main
from rocker_bogie_sim.sweep.engine import run_sweep
from rocker_bogie_sim.sweep.run import run_batch
from rocker_bogie_sim.sweep.spec import METRICS, SweepError, load_spec

from ..conftest import REPO, VENV

STEP_SPEC = """
terrain: {kind: step, height_m: 0.08, start_m: 0.9}
duration_s: DURATION
sample_hz: 20
axes:
  friction: {range: [0.4, 0.9], count: NF}
  voltage_v: {values: [8.0, 9.0, 10.0, 11.0]}
design: {kind: grid}
"""
KEYS = ["index", "friction", "voltage_v", *[m for m in METRICS]]


def write_spec(folder: Path, text: str, name: str = "spec.yaml") -> Path:
    path = folder / name
    path.write_text(text)
    return path


def step_spec(folder: Path, duration_s: float, n_friction: int) -> Path:
    return write_spec(folder, STEP_SPEC.replace("DURATION", repr(duration_s)).replace("NF", str(n_friction)))


def rows(path: Path) -> list[dict]:
    table = pq.read_table(path)
    return [{k: r[k] for k in KEYS} for r in table.to_pylist()]


def same(a: list[dict], b: list[dict]) -> bool:
    """Row for row, bit for bit (NaN equals NaN)."""
    if len(a) != len(b):
        return False
    for ra, rb in zip(a, b, strict=True):
        for k in KEYS:
            x, y = ra[k], rb[k]
            if isinstance(x, float) and isinstance(y, float):
                if not (np.float64(x).tobytes() == np.float64(y).tobytes()):
                    return False
            elif x != y:
                return False
    return True


@pytest.mark.parametrize(("text", "named"), [
    ("terrain: {kind: step}\nduration_s: 1\naxes: {friction: {values: [0.5]}}\nspeed: 3\n", "unknown field 'speed'"),
    ("terrain: {kind: step}\nduration_s: 1\naxes: {friction: {range: [0.8, 0.3], count: 3}}\n",
     "axis 'friction': empty range"),
    ("terrain: {kind: step}\nduration_s: 1\naxes: {friction: {values: []}}\n", "axis 'friction': empty range"),
    ("terrain: {kind: step}\nduration_s: 1\naxes: {wheel_count: {values: [4]}}\n", "unknown axis 'wheel_count'"),
    ("terrain: {kind: step}\nduration_s: 1\naxes: {'geometry.pivot_K[0]': {values: [0.5, 0.7]}}\n",
     "design point 1 (geometry.pivot_K[0] = 0.7): geometry does not close: pivot_K"),
    ("terrain: {kind: flat}\nduration_s: 1\naxes: {step_height_m: {values: [0.1]}}\n",
     "axis 'step_height_m' needs terrain kind step"),
    ("terrain: {kind: step}\nduration_s: 1\ndesign: {kind: lhs}\naxes: {friction: {range: [0.3, 0.5]}}\n",
     "design lhs needs n"),
    ("terrain: {kind: step}\nduration_s: 1\naxes: {terrain_seed: {values: [1, 2]}}\n",
     "axis 'terrain_seed' needs terrain kind rough"),
    ("terrain: {kind: rough}\nduration_s: 1\naxes: {terrain_seed: {values: [1, 2.5]}}\n",
     "axis 'terrain_seed': 2.5 is not a whole number"),
    ("terrain: {kind: rough, correlation_m: 0.001}\nduration_s: 1\naxes: {terrain_seed: {values: [1]}}\n",
     "terrain.correlation_m = 0.001 is out of range"),
])
def test_a_bad_spec_is_one_line_naming_it_and_exit_2_before_any_run(tmp_path, capsys, text, named):
    spec = write_spec(tmp_path, text)
    out = tmp_path / "out"
    assert main(["sweep", str(spec), "--out", str(out), "--workers", "1"]) == 2
    err = capsys.readouterr().err.strip()
    assert named in err and len(err.splitlines()) == 1, err
    assert not (out / "parts").exists()


@pytest.mark.parametrize("address", ["127.0.0.1:8786", "tcp://127.0.0.1", "tcp://127.0.0.1:99999", "http://h:1"])
def test_a_bad_scheduler_address_is_refused_before_any_run(tmp_path, capsys, address):
    spec = step_spec(tmp_path, 1.0, 2)
    assert main(["sweep", str(spec), "--out", str(tmp_path / "out"), "--scheduler", address]) == 2
    err = capsys.readouterr().err.strip()
    assert "--scheduler" in err and "tcp://HOST:PORT" in err and len(err.splitlines()) == 1
    assert not (tmp_path / "out").exists()


def test_designs_are_seeded_within_their_bounds_and_the_grid_in_order(tmp_path):
    for kind in ("random", "lhs", "sobol"):
        text = (f"terrain: {{kind: step}}\nduration_s: 1\ndesign: {{kind: {kind}, n: 16, seed: 3}}\naxes:\n"
                "  friction: {range: [0.3, 0.9]}\n  step_height_m: {values: [0.05, 0.1]}\n")
        a = load_spec(write_spec(tmp_path, text)).points()
        b = load_spec(write_spec(tmp_path, text, "again.yaml")).points()
        assert a == b and len(a) == 16
        mu = np.array([p["friction"] for p in a])
        assert np.all((mu >= 0.3) & (mu <= 0.9)) and {p["step_height_m"] for p in a} == {0.05, 0.1}
        if kind == "lhs":  # one point in each of the 16 strata
            assert sorted(np.floor((mu - 0.3) / 0.6 * 16).astype(int).tolist()) == list(range(16))
    grid = load_spec(step_spec(tmp_path, 1.0, 2)).points()
    assert [(p["friction"], p["voltage_v"]) for p in grid[:5]] == [
        (0.4, 8.0), (0.4, 9.0), (0.4, 10.0), (0.4, 11.0), (0.9, 8.0)]


def test_a_run_is_a_pure_function_and_a_failing_one_is_recorded(tmp_path):
    spec = load_spec(step_spec(tmp_path, 1.0, 2))
    p = spec.points()[0]
    a, b = run_batch(spec.base, [(0, p)]), run_batch(spec.base, [(0, p)])
    assert {k: a[0][k] for k in KEYS} == {k: b[0][k] for k in KEYS}
    assert a[0]["error"] == "" and a[0]["compiles"] == 0
    # In 1 s the rover has not reached the step, 15 cm ahead: at 8 V it drives about at its flat-ground speed.
    from rocker_bogie_sim.physics.motor import wheel_speed_closed_form
    from rocker_bogie_sim.physics.params import load_params

    params = load_params()
    load = params.ground.rolling_resistance * params.wheel_radius_m * params.weight_n / 3.0
    v_flat = params.wheel_radius_m * wheel_speed_closed_form(params, 8.0, load)
    assert p["voltage_v"] == 8.0 and 0.5 * v_flat < a[0]["mean_speed_m_s"] < v_flat and not a[0]["crossed"]
    # Duration auto at 0 V: no flat-ground speed to size the run by; the error is the row's, no exception.
    bad = run_batch(dataclasses.replace(spec.base, duration_s=None), [(0, {**p, "voltage_v": 0.0})])
    assert "does not drive the rover" in bad[0]["error"] and np.isnan(bad[0]["distance_m"])


def test_limit_gives_the_full_sweeps_first_rows_and_resumes_to_it(tmp_path):
    spec = load_spec(step_spec(tmp_path, 1.0, 2))
    first = tmp_path / "first"
    run_sweep(spec, first, workers=1, limit=3)
    assert len(spec.points()) == 8
    full = tmp_path / "full"
    run_sweep(spec, full, workers=1)
    out = run_sweep(spec, first, workers=1)  # the same folder: resumes
    assert out.skipped == 3 and out.done == 5
    from rocker_bogie_sim.sweep.engine import Store

    a = [{k: r[k] for k in KEYS} for r in Store(first, spec).merged().to_pylist()]
    b = [{k: r[k] for k in KEYS} for r in Store(full, spec).merged().to_pylist()]
    assert same(a, b)


def test_a_climb_map_sweep_draws_the_quasi_static_limits(tmp_path):
    text = ("terrain: {kind: step}\nduration_s: 1\nsample_hz: 20\naxes:\n  friction: {values: [0.5, 0.9]}\n"
            "  step_height_m: {values: [0.1]}\n")
    out = tmp_path / "out"
    assert main(["sweep", str(write_spec(tmp_path, text)), "--out", str(out), "--workers", "1"]) == 0
    names = sorted(p.name for p in out.glob("*.png"))
    assert names == ["climbmap.png", "heatmap_friction__step_height_m.png", "main_effects.png"]
    import json

    summary = json.loads((out / "summary.json").read_text())
    assert summary["runs"] == 2 and summary["failed"] == 0
    assert pq.read_table(out / "results.parquet").num_rows == 2


def _cli(*args: str) -> list[str]:
    return [sys.executable, "-m", "rocker_bogie_sim.cli", *args]


ENV = {**os.environ, "PYTHONPATH": str(REPO)}


def test_sigint_then_rerun_gives_the_uninterrupted_table(tmp_path):
    # 100 runs: at 200-350 runs/s the interrupt, sent once the first part is written, lands mid-sweep
    # (with 20 runs the sweep could end first).
    n = 100
    spec = step_spec(tmp_path, 3.0, 25)
    ref = tmp_path / "ref"
    assert main(["sweep", str(spec), "--out", str(ref), "--workers", "1"]) == 0  # uninterrupted, in this process
    out = tmp_path / "out"
    proc = subprocess.Popen(_cli("sweep", str(spec), "--out", str(out), "--workers", "2"), env=ENV, cwd=REPO,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while not list((out / "parts").glob("part-*.parquet")) and time.monotonic() < deadline:
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "rerun the same command to resume" in err
    kept = sum(pq.read_table(p).num_rows for p in (out / "parts").glob("part-*.parquet"))
    assert 0 < kept < n
    p = subprocess.run(_cli("sweep", str(spec), "--out", str(out), "--workers", "2"), env=ENV, cwd=REPO,
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    assert f"{n - kept} now" in p.stdout and f"{kept} done before" in p.stdout
    # No run twice: the parts hold each index once.
    written = sum(pq.read_table(q).num_rows for q in (out / "parts").glob("part-*.parquet"))
    assert written == n
    assert same(rows(out / "results.parquet"), rows(ref / "results.parquet"))


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


DASK = VENV / "bin" / "dask"


@pytest.mark.skipif(not DASK.exists(), reason="run `make setup` first")
def test_a_dask_cluster_gives_the_local_rows_bit_for_bit_and_survives_a_lost_worker(tmp_path):
    spec = step_spec(tmp_path, 3.0, 10)  # 40 runs
    local = tmp_path / "local"
    p = subprocess.run(_cli("sweep", str(spec), "--out", str(local), "--workers", "2"), env=ENV, cwd=REPO,
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    procs = [subprocess.Popen([str(DASK), "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
                              env=ENV, cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                              start_new_session=True)]
    try:
        for _ in range(2):
            procs.append(subprocess.Popen([str(DASK), "worker", address, "--nthreads", "1", "--no-dashboard"],
                                          env=ENV, cwd=tmp_path, stdout=subprocess.DEVNULL,
                                          stderr=subprocess.DEVNULL, start_new_session=True))
        from distributed import Client

        with Client(address, timeout="60s") as client:
            client.wait_for_workers(2, timeout=120)
        out = tmp_path / "dask"
        sweep = subprocess.Popen(_cli("sweep", str(spec), "--out", str(out), "--scheduler", address), env=ENV,
                                 cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        deadline = time.monotonic() + 120
        while (not list((out / "parts").glob("part-*.parquet")) and sweep.poll() is None
               and time.monotonic() < deadline):
            time.sleep(0.05)
        assert sweep.poll() is None, "the sweep ended before a worker could be killed"
        os.killpg(procs[1].pid, signal.SIGKILL)  # one worker (and its nanny) dies mid-sweep
        assert sum(pq.read_table(q).num_rows for q in (out / "parts").glob("part-*.parquet")) < 40
        _, stderr = sweep.communicate(timeout=300)
        assert sweep.returncode == 0, stderr
        got = rows(out / "results.parquet")
        assert len(got) == 40 and [r["index"] for r in got] == list(range(40))
        assert same(got, rows(local / "results.parquet"))
        workers = set(pq.read_table(out / "results.parquet").column("worker").to_pylist())
        assert len(workers) >= 1
    finally:
        for proc in reversed(procs):
            try:
                os.killpg(proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            proc.wait(timeout=30)


def test_optimize_keeps_the_best_design_as_a_rover_yaml_that_loads(tmp_path):
    from rocker_bogie_sim.physics.params import load_params
    from rocker_bogie_sim.sweep.optimize import load_search, optimize, save_outputs

    text = ("terrain: {kind: step, start_m: 0.8}\nduration_s: 1.0\nsample_hz: 20\naxes:\n"
            "  geometry.pivot_K[1]: {range: [0.04, 0.14]}\n"
            "objective: {kind: largest_step, heights_m: [0.02], maxiter: 1, popsize: 3, seed: 1}\n")
    search = load_search(write_spec(tmp_path, text))
    result, history = optimize(search, lambda f, xs: list(map(f, xs)))
    assert len(history) >= 3 and result.fun == min(f for _, f in history)
    info = save_outputs(search, result, history, tmp_path / "out")
    best = load_params(tmp_path / "out" / "best_rover.yaml")
    assert best.geometry.K[1] == pytest.approx(info["best"]["geometry.pivot_K[1]"], abs=0.0)
    assert 0.04 <= best.geometry.K[1] <= 0.14
    assert pq.read_table(tmp_path / "out" / "history.parquet").num_rows == len(history)
    bad = write_spec(tmp_path, text.replace("{range: [0.04, 0.14]}", "{values: [0.05]}"), "bad.yaml")
    with pytest.raises(SweepError, match="optimize needs range"):
        load_search(bad)


def test_a_rough_terrain_sweep_runs_one_seeded_ground_per_seed(tmp_path):
    """terrain kind rough with a terrain_seed axis: each seed its own reproducible ground (the profile of
    physics.terrain.rough), the same seed the same row bit for bit; sampled designs draw whole seeds."""
    text = ("terrain: {kind: rough, rms_m: 0.03, correlation_m: 0.25, length_m: 2}\nduration_s: 1\nsample_hz: 20\n"
            "axes: {terrain_seed: {range: [0, 2], count: 3}}\ndesign: {kind: grid}\n")
    spec = load_spec(write_spec(tmp_path, text))
    pts = spec.points()
    assert [p["terrain_seed"] for p in pts] == [0.0, 1.0, 2.0]
    out = run_batch(spec.base, [(k, p) for k, p in enumerate(pts)] + [(3, pts[1])])
    assert all(r["error"] == "" for r in out), [r["error"] for r in out]
    assert len({r["min_normal_force_n"] for r in out[:3]}) == 3  # three grounds
    same_keys = [m for m in METRICS if m != "error"]
    assert {k: out[1][k] for k in same_keys} == {k: out[3][k] for k in same_keys}
    from rocker_bogie_sim.physics.terrain import rough
    from rocker_bogie_sim.sweep.run import scenario

    assert np.array_equal(scenario(spec.base, pts[2])[1].vertices, rough(0.03, 0.25, 2, 2.0).vertices)
    lhs = load_spec(write_spec(tmp_path, text.replace("{range: [0, 2], count: 3}", "{range: [0, 199]}")
                               .replace("{kind: grid}", "{kind: lhs, n: 50, seed: 1}"), "lhs.yaml")).points()
    seeds = [p["terrain_seed"] for p in lhs]
    assert all(v == int(v) and 0 <= v <= 199 for v in seeds) and len(set(seeds)) > 40


def test_a_profile_path_in_a_spec_is_relative_to_the_spec_file(tmp_path, monkeypatch):
    folder = tmp_path / "study"
    folder.mkdir()
    (folder / "ground.csv").write_text("x,y\n-2,0\n0.9,0\n1.2,0.03\n5,0.03\n")
    spec_path = write_spec(folder, "terrain: {kind: spec, spec: 'profile:ground.csv'}\nduration_s: 0.5\n"
                                   "sample_hz: 20\naxes: {friction: {values: [0.6]}}\n")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    spec = load_spec(Path("..") / "study" / "spec.yaml")
    assert Path(spec.base.terrain.spec.partition(":")[2]).resolve() == (folder / "ground.csv").resolve()
    row = run_batch(spec.base, [(0, spec.points()[0])])[0]
    assert row["error"] == "" and row["distance_m"] > 0.0
    assert spec_path.exists()


def test_a_closed_loop_law_drives_the_runs_at_the_commanded_speed(tmp_path):
    """control: speed (control/laws.py, in closed loop with the fixed-step plant): on flat ground the mean
    speed of each run follows its speed_m_s axis value."""
    text = ("control: speed\nterrain: {kind: flat}\nduration_s: 1.5\naxes: {speed_m_s: {values: [0.08, 0.16]}}\n")
    spec = load_spec(write_spec(tmp_path, text))
    slow, fast = run_batch(spec.base, list(enumerate(spec.points())))
    for row, target in ((slow, 0.08), (fast, 0.16)):
        assert row["error"] == "" and 0.6 * target < row["mean_speed_m_s"] < 1.05 * target, row
        assert row["energy_per_m_j"] > 0.0 and not row["stalled"]


@pytest.mark.parametrize(("text", "named"), [
    ("model: spatial\nterrain: {kind: flat}\nduration_s: 1\nmetrics: [crossed, stalled_wheel]\n"
     "axes: {friction: {values: [0.5]}}\n", "metric stalled_wheel is not available with model spatial"),
    ("model: spatial\ncontrol: traction\nterrain: {kind: flat}\nduration_s: 1\naxes: {friction: {values: [0.5]}}\n",
     "control law traction is planar only"),
    ("model: spatial\ncontrol: speed\noracle: true\nterrain: {kind: flat}\nduration_s: 1\n"
     "axes: {friction: {values: [0.5]}}\n", "field 'oracle' is planar only"),
    ("control: open\nterrain: {kind: flat}\nduration_s: 1\naxes: {speed_m_s: {values: [0.1]}}\n",
     "axis 'speed_m_s' needs a closed-loop control law"),
    ("control: speed\nterrain: {kind: flat}\nduration_s: 1\naxes: {voltage_v: {values: [8]}}\n",
     "axis 'voltage_v' is the open-loop drive"),
])
def test_what_a_model_or_law_cannot_do_is_refused_in_one_line(tmp_path, text, named):
    with pytest.raises(SweepError, match=named):
        load_spec(write_spec(tmp_path, text))


def test_the_spatial_model_runs_a_small_sweep(tmp_path):
    """model: spatial: the 3D rover (its planar half the SPEC's rover) on the 2.5D extrusion of the terrain."""
    text = ("model: spatial\nterrain: {kind: flat}\nduration_s: 0.4\nsample_hz: 20\n"
            "axes: {voltage_v: {values: [6.0, 12.0]}}\n")
    spec = load_spec(write_spec(tmp_path, text))
    assert "stalled_wheel" not in spec.metrics
    out = run_sweep(spec, tmp_path / "out", workers=1)
    assert out.done == 2 and out.failed == 0
    from rocker_bogie_sim.sweep.engine import Store

    low, high = Store(tmp_path / "out", spec).merged().to_pylist()
    assert 0.0 < low["distance_m"] < high["distance_m"]  # more voltage, farther
    assert low["min_normal_force_n"] > 0.0 and "stalled_wheel" not in low


def test_a_folder_of_another_sweep_is_refused_naming_it_and_the_way_on(tmp_path):
    from rocker_bogie_sim.sweep.engine import Store

    one = load_spec(write_spec(tmp_path, "terrain: {kind: flat}\nduration_s: 1\naxes: {friction: {values: [0.5]}}\n"))
    other = load_spec(write_spec(tmp_path, "terrain: {kind: flat}\nduration_s: 1\naxes: {friction: {values: [0.6]}}\n"))
    out = tmp_path / "out"
    Store(out, one)
    Store(out, one)  # the same sweep resumes there
    with pytest.raises(SweepError) as err:
        Store(out, other)
    message = str(err.value)
    assert "\n" not in message and f"--out {out} holds the rows of another sweep" in message
    assert f"give another --out, or delete {out}" in message and one.digest in message and other.digest in message


def test_the_spatial_model_sweeps_the_speed_law(tmp_path):
    """model: spatial, control: speed: the six wheel speed loops drive each run towards its speed_m_s."""
    text = ("model: spatial\ncontrol: speed\nterrain: {kind: flat}\nduration_s: 1.5\n"
            "axes: {speed_m_s: {values: [0.08, 0.16]}}\n")
    spec = load_spec(write_spec(tmp_path, text))
    slow, fast = run_batch(spec.base, list(enumerate(spec.points())))
    for row, target in ((slow, 0.08), (fast, 0.16)):
        assert row["error"] == "" and 0.6 * target < row["mean_speed_m_s"] < 1.05 * target, row
        assert row["energy_per_m_j"] > 0.0 and not row["stalled"]
    assert fast["distance_m"] > 1.6 * slow["distance_m"]


def test_every_sweep_preset_loads():
    presets = sorted((REPO / "config" / "sweeps").glob("*.yaml"))
    assert {p.name for p in presets} >= {"climbmap_step.yaml", "climbmap_ditch.yaml", "rough_montecarlo.yaml",
                                          "pivot_design.yaml"}
    for path in presets:
        if "objective:" not in path.read_text():  # the optimize presets have their own loader
            spec = load_spec(path)
            assert spec.points()
    rough = load_spec(REPO / "config" / "sweeps" / "rough_montecarlo.yaml")
    assert len(rough.points()) == 200 and {p["terrain_seed"] for p in rough.points()} == set(map(float, range(200)))

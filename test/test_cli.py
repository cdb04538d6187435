"""The installed `rocker-bogie` command, run as a user runs it (a real subprocess)."""

from __future__ import annotations

import json
import math
import os
import subprocess
from pathlib import Path

import pytest

from .conftest import REPO, VENV

CLI = VENV / "bin" / "rocker-bogie"
KEYS = {"points", "rho", "beta", "phi", "contact_angles", "in_contact", "normal_forces", "tangential_forces",
        "min_friction", "wheel_radius", "mass", "gravity"}

pytestmark = pytest.mark.skipif(not CLI.exists(), reason="run `make setup` first")


def run(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(CLI), *args], capture_output=True, text=True, timeout=120, env=env, cwd=REPO)


def test_statics_json_on_flat_ground():
    p = run("statics", "--terrain", "flat", "--x-rear", "0", "--json")
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    assert KEYS <= set(out)
    assert set(out["points"]) == {"A", "B", "C", "K", "D", "G"}
    assert math.isclose(sum(out["normal_forces"].values()), out["mass"] * out["gravity"], rel_tol=1e-8)
    assert out["min_friction"] == 0.0
    assert out["in_contact"] == {"A": True, "B": True, "C": True}


def test_statics_json_on_the_slope_is_tan_30():
    p = run("statics", "--terrain", "slope:angle=30,start=0", "--x-rear", "0.5", "--json")
    out = json.loads(p.stdout)
    assert math.isclose(out["min_friction"], math.tan(math.radians(30)), rel_tol=1e-7)
    assert all(math.isclose(a, math.radians(30), rel_tol=1e-7) for a in out["contact_angles"].values())


def test_statics_table_and_help():
    p = run("statics", "--terrain", "step:height=0.1,start=1.0", "--x-rear", "0.25")
    assert p.returncode == 0, p.stderr
    assert "minimum friction coefficient" in p.stdout and "front" in p.stdout
    for sub in ([], ["statics"], ["climb"]):
        h = run(*sub, "--help")
        assert h.returncode == 0 and "usage:" in h.stdout


def test_no_equilibrium_is_null_in_json():
    p = run("statics", "--terrain", "flat", "--x-rear", "0", "--fy", "500", "--json")
    assert p.returncode == 0
    assert json.loads(p.stdout)["min_friction"] is None


def test_climb_json_single_height():
    p = run("climb", "--height", "0.05", "--wheel", "middle", "--points", "8", "--json")
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    assert set(out) == {"height", "wheel", "min_friction", "onset_contact_angle"}
    assert out["wheel"] == "middle" and out["height"] == 0.05
    assert math.isclose(out["onset_contact_angle"], math.acos(0.5), rel_tol=1e-9)
    assert 0.0 < out["min_friction"] < 2.0


def test_climb_table_covers_h_over_r_quarter_to_two():
    p = run("climb", "--wheel", "front", "--points", "4")
    assert p.returncode == 0, p.stderr
    rows = [line for line in p.stdout.splitlines() if line.strip() and line.split()[0].replace(".", "").isdigit()]
    assert [float(r.split()[1]) for r in rows] == [0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0]


@pytest.mark.parametrize(("args", "match"), [
    (["statics", "--terrain", "bump", "--x-rear", "0"], "unknown terrain kind 'bump'"),
    (["statics", "--terrain", "step:hieght=0.1", "--x-rear", "0"], "no key 'hieght'"),
    (["statics", "--terrain", "step:height=x", "--x-rear", "0"], "height='x' is not a number"),
    (["statics", "--terrain", "rough:correlation=0.001", "--x-rear", "0"], "correlation=0.001 is out of range"),
    (["statics", "--terrain", "flat", "--x-rear", "nan"], "--x-rear: must be finite"),
    (["statics", "--terrain", "flat", "--x-rear", "0", "--fx", "inf"], "--fx: must be finite"),
    (["statics", "--terrain", "flat"], "--x-rear"),
    (["climb", "--height", "-1"], "out of range"),
    (["climb", "--wheel", "left"], "invalid choice: 'left'"),
    (["statics", "--terrain", "profile:/nonexistent.csv", "--x-rear", "0"], "cannot read terrain profile"),
])
def test_bad_input_is_one_line_and_status_2(args, match):
    p = run(*args)
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1, p.stderr
    assert match in lines[0]
    assert "Traceback" not in p.stderr


@pytest.mark.parametrize(("edit", "match"), [
    (lambda t: t.replace("  mass_kg: 17.5", ""), "missing config field 'body.mass_kg'"),
    (lambda t: t.replace("mass_kg: 17.5", "mass_kg: -3"), "'body.mass_kg' must be > 0"),
    (lambda t: t.replace("pivot_K: [0.5185, 0.08]", "pivot_K: [0.1, 0.08]"), "geometry does not close"),
    (lambda t: t + "\nbody: [", "not valid YAML"),
])
def test_bad_config_is_one_line_and_status_2(tmp_path: Path, edit, match):
    cfg = tmp_path / "rover.yaml"
    cfg.write_text(edit((REPO / "config" / "rover.yaml").read_text()))
    p = run("statics", "--terrain", "flat", "--x-rear", "0", "--config", str(cfg))
    assert p.returncode == 2
    assert len(p.stderr.strip().splitlines()) == 1 and match in p.stderr, p.stderr


def test_executable_under_lib_runs_with_a_bare_environment():
    exe = VENV / "lib" / "rocker_bogie_sim" / "rocker_bogie"
    assert os.access(exe, os.X_OK)
    p = subprocess.run([str(exe), "statics", "--terrain", "flat", "--x-rear", "0", "--json"], capture_output=True,
                       text=True, timeout=60, env={"PATH": "/usr/bin:/bin"}, cwd="/")
    assert p.returncode == 0, p.stderr
    assert json.loads(p.stdout)["min_friction"] == 0.0

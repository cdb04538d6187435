"""The C engine's source and build: golden generated code, no compiler warnings, the fallback
when the compiler fails, the cache, and the C files installed with the package.

The golden files under test/physics/golden/ hold the generated part of the C source
(:func:`generated_c`) of two small graphs. After a deliberate change of the code generation,
regenerate them with ``ROCKER_BOGIE_REGEN_GOLDEN=1 bash scripts/test.sh test/physics/test_native_source.py``
and review the diff.
"""

from __future__ import annotations

import os
import subprocess
import warnings
from pathlib import Path

import numpy as np
import pytest

from rocker_bogie_sim.physics.bondgraph import BondGraph, native
from rocker_bogie_sim.physics.bondgraph.codegen import Assign, CompiledModel, ModelSpec, generate
from rocker_bogie_sim.physics.bondgraph.native import CFLAGS, build_native, c_source, compile_c, compiler, generated_c
from rocker_bogie_sim.physics.params import load_params
from rocker_bogie_sim.physics.rover_model import (
    build_model,
    terrain_contact_c,
    terrain_contact_function,
    terrain_segments,
)
from rocker_bogie_sim.physics.terrain import flat, step

from ..conftest import VENV
from .test_bondgraph import motor_graph

pytestmark = pytest.mark.skipif(compiler() is None, reason="no C compiler")
GOLDEN = Path(__file__).parent / "golden"
CONTACT = ("dist1", "nx1", "ny1", "dist2", "nx2", "ny2")


def ball_model() -> CompiledModel:
    """A ball on the terrain: weight, an input force, a ground spring and damper on the penetration
    from the terrain contact (a multi-output call), and a geometry that the Jacobian reuses."""
    g = BondGraph()
    g.add("1v", "1")
    g.add("m", "I", inertia=2.0)
    g.add("w", "Se", law="-19.6")
    g.add("push", "Se", law="F")
    g.add("k", "C", law="-10000.0 * pen", energy="0.5 * 10000.0 * pen * pen")
    g.add("c", "R", law="50.0 * pen * f")
    for a, b in (("w", "1v"), ("push", "1v"), ("1v", "m"), ("1v", "k"), ("1v", "c")):
        g.bond(a, b)
    g.integrate("y", "1v")
    signals = [Assign(CONTACT, "", "terrain contact", call=("terrain_contact", ("x_ball", "y"))),
               Assign(("pen",), "fmax(0.1 - dist1, 0.0)", "penetration")]
    spec = ModelSpec(inputs=["F"], signals=signals, parameters={"x_ball": 0.5},
                     probes={"pen": "pen", "ny": "ny1"},
                     externals={"terrain_contact": terrain_contact_function(step(0.1, 0.55))})
    return generate(g, spec)


def _motor_model() -> CompiledModel:
    return generate(motor_graph(), ModelSpec(inputs=["V"]))


@pytest.mark.parametrize(("name", "make"), [("motor", _motor_model), ("ball_on_terrain", ball_model)])
def test_generated_c_matches_its_golden_file(name, make):
    m = make()
    text = generated_c(m.equations, m.states, m.inputs, m.parameters)
    golden = GOLDEN / f"{name}.c"
    if os.environ.get("ROCKER_BOGIE_REGEN_GOLDEN") == "1":
        golden.write_text(text)
    assert text == golden.read_text(), f"generated C differs from {golden} (see this file's docstring)"


def test_the_source_is_the_fixed_files_around_the_generated_part():
    m = ball_model()
    helpers = terrain_contact_c()
    source = c_source(m.equations, m.states, m.inputs, m.parameters, helpers)
    gen = generated_c(m.equations, m.states, m.inputs, m.parameters)
    header, steps, ros, row = (native.fixed_c(n) for n in ("rbs.h", "rbs_steps.c", "rbs_ros.c", "rbs_row.c"))
    assert source.index(header) < source.index(helpers) < source.index(gen)
    assert source.index(gen) < source.index(steps.split('#include "rbs.h"\n')[1])
    assert source.endswith("\n".join(f.replace('#include "rbs.h"\n', "") for f in (ros, row)))
    assert '#include "rbs.h"' not in source  # one translation unit, compiled from the cache folder
    assert helpers.startswith("#define SECOND_CONTACT_COS 0.9396926207859")


def _sources() -> dict[str, str]:
    rover = build_model(load_params(), flat(), native=False).compiled
    ball, motor = ball_model(), _motor_model()
    return {"rover": c_source(rover.equations, rover.states, rover.inputs, rover.parameters, terrain_contact_c()),
            "ball": c_source(ball.equations, ball.states, ball.inputs, ball.parameters, terrain_contact_c()),
            "motor": c_source(motor.equations, motor.states, motor.inputs, motor.parameters, "")}


def test_every_source_compiles_without_a_warning(tmp_path: Path):
    cc = compiler()
    assert cc is not None
    assert {"-Wall", "-Wextra"} <= set(CFLAGS)
    for name, source in _sources().items():
        src = tmp_path / f"{name}.c"
        src.write_text(source)
        proc = compile_c(cc, src, tmp_path / f"{name}.so", (*CFLAGS, "-Werror"))
        assert proc.returncode == 0 and proc.stderr == "", f"{name}: {proc.stderr}"


def test_the_ball_runs_the_same_in_c_and_python(tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    monkeypatch.setenv("ROCKER_BOGIE_CACHE", str(tmp_path / "rocker_bogie_sim"))
    m = ball_model()
    lib = build_native(c_source(m.equations, m.states, m.inputs, m.parameters, terrain_contact_c()),
                       terrain_segments(step(0.1, 0.55)), list(m.parameters.values()))
    assert lib is not None
    for y in (0.3, 0.199, 0.195, 0.15):  # in the air, touching, pressed in, on the step's edge
        x = np.array([0.4, y])
        d_py, d_c, p_py, p_c = np.empty(2), np.empty(2), np.empty(len(m.probes)), np.empty(len(m.probes))
        m.rhs(0.0, x, np.array([3.0]), d_py, p_py)
        lib.rhs(0.0, x, np.array([3.0]), d_c, p_c)
        assert np.array_equal(d_c, d_py) and np.array_equal(p_c, p_py)
    assert p_c[m.probes.index("pen")] > 0.0


def _failing_compiler(tmp_path: Path, message: str) -> Path:
    cc = tmp_path / "bad-cc"
    cc.write_text(f"#!/bin/sh\necho '{message}' >&2\nexit 1\n")
    cc.chmod(0o755)
    return cc


def test_a_failing_compiler_falls_back_to_python_and_warns_once_with_its_messages(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    monkeypatch.setenv("ROCKER_BOGIE_CACHE", str(tmp_path / "rocker_bogie_sim"))
    monkeypatch.setenv("CC", str(_failing_compiler(tmp_path, "cc: error: no such flag -Wnope")))
    monkeypatch.setattr(native, "_warned", False)
    with pytest.warns(RuntimeWarning, match=r"(?s)bad-cc failed .*exit status 1.*Python.*no such flag -Wnope"):
        model = build_model(load_params(), flat())
    assert model.engine == "python"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert build_model(load_params(), step(0.1, 1.0)).engine == "python"  # not reported again
    assert not list(tmp_path.glob("rocker_bogie_sim/*.so"))


def test_a_compiler_that_does_not_run_falls_back_to_python(tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    monkeypatch.setenv("ROCKER_BOGIE_CACHE", str(tmp_path / "rocker_bogie_sim"))
    monkeypatch.setenv("CC", str(tmp_path / "missing-cc"))
    monkeypatch.setattr(native, "_warned", False)
    m = _motor_model()
    with pytest.warns(RuntimeWarning, match="missing-cc did not run"):
        assert build_native(c_source(m.equations, m.states, m.inputs, m.parameters, ""), np.zeros(7)) is None


def test_the_cache_key_is_the_source_the_compiler_and_the_flags(tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    monkeypatch.setenv("ROCKER_BOGIE_CACHE", str(tmp_path / "rocker_bogie_sim"))
    m = _motor_model()
    source = c_source(m.equations, m.states, m.inputs, m.parameters, "")
    folder = tmp_path / "rocker_bogie_sim"
    assert build_native(source, np.zeros(7)) is not None
    assert build_native(source, np.zeros(7)) is not None
    (lib,) = folder.glob("*.so")
    assert lib.with_suffix(".c").read_text() == source  # the source it was compiled from, kept beside it
    wrapper = tmp_path / "cc-wrapper"
    wrapper.write_text(f"#!/bin/sh\nexec {compiler()} \"$@\"\n")
    wrapper.chmod(0o755)
    monkeypatch.setenv("CC", str(wrapper))
    assert build_native(source, np.zeros(7)) is not None
    assert len(list(folder.glob("*.so"))) == 2
    monkeypatch.setattr(native, "CFLAGS", (*CFLAGS, "-DRBS_UNUSED_FLAG"))
    assert build_native(source, np.zeros(7)) is not None
    assert len(list(folder.glob("*.so"))) == 3


@pytest.mark.skipif(not (VENV / "bin" / "python").exists(), reason="run `make setup` first")
def test_the_installed_package_ships_its_c_files(tmp_path: Path):
    """`make setup` installs the package with pip: the C files come with it (package data)."""
    code = ("import rocker_bogie_sim, sys; from rocker_bogie_sim.physics.params import load_params; "
            "from rocker_bogie_sim.physics.rover_model import build_model; "
            "from rocker_bogie_sim.physics.terrain import flat; "
            "print(rocker_bogie_sim.__file__); print(build_model(load_params(), flat()).engine)")
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "CC")}
    env["ROCKER_BOGIE_CACHE"] = str(tmp_path / "rocker_bogie_sim")  # compiled anew, from the installed files
    p = subprocess.run([str(VENV / "bin" / "python"), "-W", "error::RuntimeWarning", "-c", code],
                       capture_output=True, text=True, cwd=tmp_path, env=env, timeout=300)
    assert p.returncode == 0, p.stderr
    where, backend = p.stdout.split()
    assert "site-packages" in where and backend == "c"
    assert list((tmp_path / "rocker_bogie_sim").glob("model_*.so"))


def test_the_cache_is_bounded_least_recently_used_first(tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    """Three models in a cache bounded to a little more than two: the one used least recently goes."""
    import os

    monkeypatch.setenv("ROCKER_BOGIE_CACHE", str(tmp_path / "cache"))
    m = _motor_model()
    sources = [c_source(m.equations, m.states, m.inputs, m.parameters, f"/* variant {k} */") for k in range(3)]
    assert build_native(sources[0], np.zeros(7)) is not None
    assert build_native(sources[1], np.zeros(7)) is not None
    libs = sorted((tmp_path / "cache").glob("model_*.so"), key=lambda p: p.stat().st_mtime)
    size = max(lib.stat().st_size + lib.with_suffix(".c").stat().st_size for lib in libs)
    first = next(lib for lib in libs if lib.with_suffix(".c").read_text() == sources[0])
    second = next(lib for lib in libs if lib.with_suffix(".c").read_text() == sources[1])
    os.utime(first, (1e9, 1e9))  # used long ago
    os.utime(second, (2e9, 2e9))
    monkeypatch.setenv("ROCKER_BOGIE_CACHE_MAX_MB", repr(2.5 * size / 2**20))
    assert build_native(sources[2], np.zeros(7)) is not None
    kept = {lib.with_suffix(".c").read_text() for lib in (tmp_path / "cache").glob("model_*.so")}
    assert kept == {sources[1], sources[2]}
    info = native.cache_info()
    assert info["models"] == 2 and int(info["bytes"]) <= 2.5 * size


def test_cache_info_and_clear_from_the_command_line(tmp_path: Path):
    import json
    import os
    import subprocess
    import sys

    env = dict(os.environ, ROCKER_BOGIE_CACHE=str(tmp_path / "cache"))
    m = _motor_model()
    os.environ["ROCKER_BOGIE_CACHE"] = env["ROCKER_BOGIE_CACHE"]
    try:
        assert build_native(c_source(m.equations, m.states, m.inputs, m.parameters, ""), np.zeros(7)) is not None
    finally:
        del os.environ["ROCKER_BOGIE_CACHE"]
    cli = [sys.executable, "-m", "rocker_bogie_sim.cli", "cache"]
    info = json.loads(subprocess.run([*cli, "info", "--json"], env=env, capture_output=True, text=True, check=True,
                                     timeout=60).stdout)
    assert info["folder"] == str(tmp_path / "cache") and info["models"] == 1 and info["bytes"] > 0
    out = subprocess.run([*cli, "clear"], env=env, capture_output=True, text=True, check=True, timeout=60).stdout
    assert "removed 1" in out and not list((tmp_path / "cache").glob("model_*"))
    bad = subprocess.run([*cli, "purge"], env=env, capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1

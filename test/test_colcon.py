"""colcon build from the PyPI ROS wheels, and `ros2 run` emulated against the colcon install.

The repo is copied into a fresh workspace (ws/src/rocker_bogie_sim) and built with the venv's
colcon. rocker_bogie_msgs is a second base path: colcon stops descending once it found the
package.xml at the repo root. The checks then use the environment that sourcing
install/setup.sh gives, on top of the venv as underlay (what /opt/ros/jazzy is on a ROS machine).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import textwrap
from dataclasses import dataclass
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow

REPO = Path(__file__).resolve().parents[1]
VENV = REPO / ".venv"
COLCON = VENV / "bin" / "colcon"
PKG = "rocker_bogie_sim"
MSGS = "rocker_bogie_msgs"
EXE = "rocker_bogie"

# Not copied into the workspace: at the repo root only, and anywhere.
_IGNORE_TOP = {".venv", "build", "install", "log", ".git", "out"}
_IGNORE_ANY = ("__pycache__", "*.egg-info", ".pytest_cache", ".mypy_cache", ".ruff_cache", ".hypothesis")
# Dropped from the inherited environment so that only the venv and setup.sh decide.
# _ROS_WHEELS_BOOTSTRAP_COMPLETE: the wheels' .pth re-execs Python with their LD_LIBRARY_PATH
# unless it is set; LD_LIBRARY_PATH is dropped, so the guard must go too.
_SCRUB = ("AMENT_PREFIX_PATH", "CMAKE_PREFIX_PATH", "COLCON_PREFIX_PATH", "PYTHONPATH", "PYTHONHOME",
          "LD_LIBRARY_PATH", "_ROS_WHEELS_BOOTSTRAP_COMPLETE", "VIRTUAL_ENV", "COLCON_HOME")


@dataclass
class ColconInstall:
    ws: Path
    install: Path
    env: dict[str, str]  # the environment after `. install/setup.sh`
    build_output: str


def _tail(text: str, lines: int = 60) -> str:
    return "\n".join(text.splitlines()[-lines:])


def _base_env() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in _SCRUB}
    env["PATH"] = os.pathsep.join([str(VENV / "bin"), env.get("PATH", "/usr/bin:/bin")])
    return env


def _copy_source(dst: Path) -> None:
    any_ignore = shutil.ignore_patterns(*_IGNORE_ANY)

    def ignore(directory: str, names: list[str]) -> set[str]:
        out = set(any_ignore(directory, names))
        if Path(directory).resolve() == REPO:
            out |= _IGNORE_TOP & set(names)
        return out

    shutil.copytree(REPO, dst, ignore=ignore)


def _colcon_failure_report(ws: Path, proc: subprocess.CompletedProcess[str]) -> str:
    parts = [f"colcon build failed (exit {proc.returncode}) in {ws}",
             "--- colcon stdout (tail) ---", _tail(proc.stdout),
             "--- colcon stderr (tail) ---", _tail(proc.stderr)]
    for log in sorted((ws / "log" / "latest_build").glob("*/stdout_stderr.log")):
        parts += [f"--- {log.relative_to(ws)} (tail) ---", _tail(log.read_text(errors="replace"))]
    return "\n".join(parts)


def _underlay_env() -> dict[str, str]:
    """The venv as underlay, set up the way /opt/ros/jazzy/setup.sh sets up a ROS install.

    The wheels' .pth bootstrapper would add the venv's library dirs itself, but through a set:
    their order against setup.sh's LD_LIBRARY_PATH is random (hash seed), and the venv holds its
    own rocker_bogie_msgs libraries (scripts/setup.sh). Doing its job here, with its guard set,
    gives the ROS order: overlay first, then underlay.
    """
    env = _base_env()
    env["AMENT_PREFIX_PATH"] = str(VENV)
    libs = [VENV / "lib", *sorted(VENV.glob("lib/python3*/site-packages/ros_*.libs"))]
    env["LD_LIBRARY_PATH"] = os.pathsep.join(str(p) for p in libs)
    env["_ROS_WHEELS_BOOTSTRAP_COMPLETE"] = "1"
    return env


def _sourced_env(install: Path, underlay: dict[str, str]) -> dict[str, str]:
    proc = subprocess.run(["sh", "-c", '. "$1/setup.sh" && env -0', "sh", str(install)],
                          env=underlay, capture_output=True, text=True, timeout=60, check=False)
    assert proc.returncode == 0, f"sourcing install/setup.sh failed:\n{proc.stderr}"
    env = dict(item.split("=", 1) for item in proc.stdout.split("\0") if "=" in item)
    for noise in ("PWD", "OLDPWD", "SHLVL", "_"):
        env.pop(noise, None)
    return env


@pytest.fixture(scope="module")
def colcon_install(tmp_path_factory: pytest.TempPathFactory) -> ColconInstall:
    if not COLCON.is_file():
        pytest.skip(f"no colcon in {VENV} (run `bash scripts/setup.sh` first)")
    ws = tmp_path_factory.mktemp("colcon") / "ws"
    _copy_source(ws / "src" / PKG)
    env = _base_env()
    env.update(CMAKE_PREFIX_PATH=str(VENV), AMENT_PREFIX_PATH=str(VENV), VIRTUAL_ENV=str(VENV),
               COLCON_HOME=str(ws / ".colcon_home"))  # no ~/.colcon/defaults.yaml
    cmd = [str(COLCON), "build", "--base-paths", f"src/{PKG}", f"src/{PKG}/{MSGS}",
           "--cmake-args", "-DBUILD_TESTING=OFF"]
    try:
        proc = subprocess.run(cmd, cwd=ws, env=env, capture_output=True, text=True, timeout=180, check=False)
    except subprocess.TimeoutExpired as exc:
        pytest.fail(f"colcon build timed out after {exc.timeout} s in {ws}")
    if proc.returncode != 0:
        pytest.fail(_colcon_failure_report(ws, proc))
    install = ws / "install"
    return ColconInstall(ws=ws, install=install, env=_sourced_env(install, _underlay_env()),
                         build_output=proc.stdout)


def _run(args: list[str], inst: ColconInstall, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    # cwd: an empty directory, so that `python -m` cannot pick up a source tree from the cwd.
    run_dir = inst.ws.parent / "run"
    run_dir.mkdir(exist_ok=True)
    return subprocess.run(args, cwd=run_dir, env=env or inst.env, capture_output=True, text=True, timeout=60,
                          check=False)


def test_both_packages_built(colcon_install: ColconInstall) -> None:
    inst = colcon_install
    for pkg in (PKG, MSGS):
        marker = inst.install / pkg / "share" / "colcon-core" / "packages" / pkg
        assert marker.is_file(), f"{pkg} not installed by colcon\n{_tail(inst.build_output)}"
        assert f"Finished <<< {pkg}" in inst.build_output
    assert "Summary: 2 packages finished" in inst.build_output, inst.build_output


def test_install_layout_for_ros2_run(colcon_install: ColconInstall) -> None:
    prefix = colcon_install.install / PKG
    exe = prefix / "lib" / PKG / EXE
    assert exe.is_file(), sorted(p.name for p in (prefix / "lib").rglob("*"))
    assert os.access(exe, os.X_OK), f"{exe} is not executable"
    for node in ("plant", "controller", "teleop", "recorder"):
        assert os.access(prefix / "lib" / PKG / node, os.X_OK), f"{node} is not installed where ros2 run looks"
    share = prefix / "share"
    for path in (share / "ament_index" / "resource_index" / "packages" / PKG,
                 share / PKG / "package.xml",
                 share / PKG / "config" / "rover.yaml",
                 share / PKG / "config" / "plant.yaml",
                 share / PKG / "config" / "scenarios" / "slope30.yaml"):
        assert path.is_file(), f"missing {path.relative_to(colcon_install.install)}"


def test_sourced_environment(colcon_install: ColconInstall) -> None:
    env, install = colcon_install.env, colcon_install.install
    ament = env.get("AMENT_PREFIX_PATH", "").split(os.pathsep)
    assert str(install / PKG) in ament and str(install / MSGS) in ament, ament
    assert ament.index(str(install / PKG)) < ament.index(str(VENV)), "the overlay must come before the underlay"
    assert any(p.startswith(str(install / MSGS / "lib" / "python3")) for p in env["PYTHONPATH"].split(os.pathsep))
    assert str(install / MSGS / "lib") in env.get("LD_LIBRARY_PATH", "").split(os.pathsep)


# What `ros2 run PKG EXE` does (ros2run.api.get_executable_path + ros2pkg.api.get_executable_paths):
# prefix from the ament index, then the executable files under <prefix>/lib/<PKG> named EXE.
_ROS2_RUN_LOOKUP = textwrap.dedent("""
    import json, os, sys
    from ament_index_python.packages import get_package_prefix
    pkg, exe = sys.argv[1:3]
    prefix = get_package_prefix(pkg)
    found = []
    for root, dirs, files in os.walk(os.path.join(prefix, 'lib', pkg)):
        dirs[:] = [d for d in dirs if not d.startswith('.')]
        found += [os.path.join(root, f) for f in files if os.access(os.path.join(root, f), os.X_OK)]
    print(json.dumps({'prefix': prefix, 'matches': [p for p in found if os.path.basename(p) == exe]}))
""")


def test_ros2_run_statics_flat(colcon_install: ColconInstall) -> None:
    inst = colcon_install
    lookup = _run(["python3", "-c", _ROS2_RUN_LOOKUP, PKG, EXE], inst)
    assert lookup.returncode == 0, lookup.stderr
    found = json.loads(lookup.stdout)
    assert found["prefix"] == str(inst.install / PKG), "ament index must resolve to the colcon install"
    assert len(found["matches"]) == 1, found
    proc = _run([found["matches"][0], "statics", "--terrain", "flat", "--x-rear", "0", "--json"], inst)
    assert proc.returncode == 0, f"exit {proc.returncode}\nstdout:\n{proc.stdout}\nstderr:\n{proc.stderr}"
    report = json.loads(proc.stdout)
    assert report["min_friction"] == 0.0
    weight = report["mass"] * report["gravity"]
    assert sum(report["normal_forces"][w] for w in "ABC") == pytest.approx(weight, rel=1e-6)


_MSGS_CHECK = textwrap.dedent("""
    import json
    import rocker_bogie_msgs, rocker_bogie_sim
    from rocker_bogie_msgs.msg import WheelVoltages
    msg = WheelVoltages(names=['front'], volts=[1.0])
    assert list(msg.names) == ['front'] and list(msg.volts) == [1.0], msg
    WheelVoltages.__class__.__import_type_support__()  # loads the C type support (no DDS)
    assert WheelVoltages.__class__._TYPE_SUPPORT is not None, 'type support not loaded'
    with open('/proc/self/maps') as maps:
        libs = sorted({line.split()[-1] for line in maps if 'rocker_bogie_msgs' in line and '.so' in line})
    print(json.dumps({'msgs': rocker_bogie_msgs.__file__, 'sim': rocker_bogie_sim.__file__, 'libs': libs}))
""")


def test_msgs_import_from_install(colcon_install: ColconInstall) -> None:
    inst = colcon_install
    proc = _run(["python3", "-c", _MSGS_CHECK], inst)
    assert proc.returncode == 0, f"stdout:\n{proc.stdout}\nstderr:\n{proc.stderr}"
    info = json.loads(proc.stdout)
    # The venv holds its own copies (scripts/setup.sh); the overlay must win.
    assert info["msgs"].startswith(str(inst.install / MSGS)), info
    assert info["sim"].startswith(str(inst.install / PKG)), info
    assert info["libs"] and all(lib.startswith(str(inst.install / MSGS)) for lib in info["libs"]), info



def test_msgs_import_with_wheel_bootstrapper(colcon_install: ColconInstall) -> None:
    """As a user of this venv gets it: venv on AMENT_PREFIX_PATH only, the .pth does the rest.

    Only the import is checked: which copy of the msgs C libraries loads (overlay or venv) depends
    on the bootstrapper's set order (see _underlay_env).
    """
    inst = colcon_install
    underlay = _base_env()
    underlay["AMENT_PREFIX_PATH"] = str(VENV)
    proc = _run(["python3", "-c", _MSGS_CHECK], inst, env=_sourced_env(inst.install, underlay))
    assert proc.returncode == 0, f"stdout:\n{proc.stdout}\nstderr:\n{proc.stderr}"
    assert json.loads(proc.stdout)["msgs"].startswith(str(inst.install / MSGS))

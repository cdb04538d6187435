"""Layers: the physics core imports no ROS and no CAN; rclpy lives only in rocker_bogie_sim.ros; no import cycle."""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

import pytest

from .conftest import REPO

PACKAGE = REPO / "rocker_bogie_sim"
FORBIDDEN = ("rclpy", "rocker_bogie_msgs", "can", "std_msgs", "sensor_msgs", "nav_msgs")


def test_importing_physics_and_cli_loads_no_ros_or_can():
    code = ("import sys, rocker_bogie_sim.cli, rocker_bogie_sim.physics.climb, rocker_bogie_sim.physics.statics, "
            "rocker_bogie_sim.physics.settle, rocker_bogie_sim.physics.kinematics, rocker_bogie_sim.physics.terrain; "
            f"bad = [m for m in sys.modules if m.split('.')[0] in {FORBIDDEN!r}]; "
            "print(bad); sys.exit(1 if bad else 0)")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO, timeout=60)
    assert p.returncode == 0, p.stdout + p.stderr


def absolute_imports(path: Path) -> list[str]:
    """The top-level package of every absolute import in a source file."""
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out += [a.name.split(".")[0] for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            out.append(node.module.split(".")[0])
    return out


@pytest.mark.parametrize("path", sorted((PACKAGE / "physics").rglob("*.py")), ids=lambda p: f"{p.parent.name}/{p.name}")
def test_physics_sources_import_only_numpy_scipy_yaml(path: Path):
    bad = [name for name in absolute_imports(path) if name in FORBIDDEN]
    assert not bad, f"{path.name} imports {bad}"


def test_rclpy_only_in_the_ros_layer():
    for path in PACKAGE.rglob("*.py"):
        if "ros" in path.relative_to(PACKAGE).parts[:1]:
            continue
        text = path.read_text()
        assert "import rclpy" not in text and "from rclpy" not in text, path


ROS_ONLY = ("rclpy", "rocker_bogie_msgs", "std_msgs", "sensor_msgs", "nav_msgs", "geometry_msgs", "diagnostic_msgs")


@pytest.mark.parametrize("path", sorted((PACKAGE / "hal").rglob("*.py")) + sorted((PACKAGE / "analysis").rglob("*.py"))
                         + sorted((PACKAGE / "bag").rglob("*.py")) + sorted((PACKAGE / "cli").rglob("*.py"))
                         + sorted((PACKAGE / "control").rglob("*.py")) + [PACKAGE / "params_schema.py"],
                         ids=lambda p: f"{p.parent.name}/{p.name}")
def test_hal_and_analysis_import_no_ros(path: Path):
    bad = [name for name in absolute_imports(path) if name in ROS_ONLY]
    assert not bad, f"{path.name} imports {bad}"


def loaded_modules(*modules: str) -> list[str]:
    """Every module a fresh interpreter holds after importing ``modules``."""
    code = ("import importlib, json, sys; [importlib.import_module(m) for m in sys.argv[1:]]; "
            "print(json.dumps(sorted(sys.modules)))")
    p = subprocess.run([sys.executable, "-c", code, *modules], capture_output=True, text=True, cwd=REPO, timeout=60)
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout)


def test_the_plant_and_controller_cores_load_no_ros():
    loaded = loaded_modules("rocker_bogie_sim.hal.plant_core", "rocker_bogie_sim.hal.checks",
                            "rocker_bogie_sim.hal.outputs", "rocker_bogie_sim.hal.ticks",
                            "rocker_bogie_sim.control.wheel", "rocker_bogie_sim.params_schema")
    assert not [m for m in loaded if m.split(".")[0] in ROS_ONLY]


def test_analyze_and_simulate_bag_load_no_ros():
    code = ("import sys, rocker_bogie_sim.cli.bag, rocker_bogie_sim.analysis.report, "
            "rocker_bogie_sim.analysis.run_data, "
            "rocker_bogie_sim.bag.offline, rocker_bogie_sim.bag.reader, rocker_bogie_sim.bag.writer; "
            f"bad = [m for m in sys.modules if m.split('.')[0] in {ROS_ONLY!r}]; "
            "print(bad); sys.exit(1 if bad else 0)")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO, timeout=60)
    assert p.returncode == 0, p.stdout + p.stderr



def _module(path: Path) -> str:
    parts = path.relative_to(REPO).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {_module(p): p for p in PACKAGE.rglob("*.py")}


def package_imports(name: str) -> set[str]:
    """The package's modules that module ``name`` imports, lazy imports included, ``if TYPE_CHECKING:`` not."""
    path = MODULES[name]
    tree = ast.parse(path.read_text())
    typing_only = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            typing_only |= {id(n) for stmt in node.body for n in ast.walk(stmt)}
    package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    out = set()
    for node in ast.walk(tree):
        if id(node) in typing_only:
            continue
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:  # relative: from the package, one level up per extra dot
                base = ".".join([*package[:len(package) - node.level + 1], base]).strip(".")
            targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in MODULES else base for a in node.names]
        else:
            continue
        out.update(t for t in targets if t in MODULES and t != name)
    return out


def test_the_imports_are_resolved():
    assert package_imports("rocker_bogie_sim.hal.emulator.core") >= {
        "rocker_bogie_sim.hal.can_bus", "rocker_bogie_sim.hal.can_angle", "rocker_bogie_sim.hal.emulator.vesc",
        "rocker_bogie_sim.physics.plant"}
    assert "rocker_bogie_sim.hal.emulator.run" in package_imports("rocker_bogie_sim.hal.can_cli")  # a lazy import


def test_the_package_has_no_import_cycle():
    graph = {name: package_imports(name) for name in MODULES}
    done: set[str] = set()

    def visit(name: str, path: list[str]) -> None:
        if name in path:
            raise AssertionError("import cycle: " + " -> ".join([*path[path.index(name):], name]))
        if name in done:
            return
        for other in sorted(graph[name]):
            visit(other, [*path, name])
        done.add(name)

    for name in sorted(graph):
        visit(name, [])

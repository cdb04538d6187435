"""The launch file (for ROS installs; launch_ros is not on PyPI) names real executables and parameters."""

from __future__ import annotations

import ast

from rocker_bogie_sim.params_schema import CONTROLLER, PLANT

from .conftest import REPO

LAUNCH = REPO / "launch" / "rover.launch.py"


def _node_calls() -> list[ast.Call]:
    tree = ast.parse(LAUNCH.read_text())
    return [n for n in ast.walk(tree) if isinstance(n, ast.Call) and getattr(n.func, "id", None) == "Node"]


def _kw(call: ast.Call, name: str) -> ast.expr:
    return next(k.value for k in call.keywords if k.arg == name)


def test_launch_nodes_are_installed_executables():
    calls = _node_calls()
    assert len(calls) >= 2
    for call in calls:
        exe = _kw(call, "executable")
        assert isinstance(exe, ast.Constant)
        pkg = _kw(call, "package")
        assert isinstance(pkg, ast.Constant)
        if pkg.value == "robot_state_publisher":
            assert exe.value == "robot_state_publisher"
            continue
        assert pkg.value == "rocker_bogie_sim"
        assert (REPO / "scripts" / "lib" / exe.value).is_file(), f"no executable {exe.value}"


def test_robot_state_publisher_gets_the_shipped_urdf_and_the_plant_leaves_the_links_to_it():
    calls = _node_calls()
    rsp = [c for c in calls if getattr(_kw(c, "package"), "value", "") == "robot_state_publisher"]
    assert len(rsp) == 1
    params = [d for d in ast.walk(_kw(rsp[0], "parameters")) if isinstance(d, ast.Dict)]
    assert [k.value for d in params for k in d.keys if isinstance(k, ast.Constant)] == ["robot_description"]
    assert '"urdf" / URDFS[model]' in LAUNCH.read_text()
    plant = next(c for c in calls if getattr(_kw(c, "executable"), "value", "") == "plant")
    overrides = {k.value: v for d in ast.walk(_kw(plant, "parameters")) if isinstance(d, ast.Dict)
                 for k, v in zip(d.keys, d.values, strict=True) if isinstance(k, ast.Constant)}
    assert isinstance(overrides["publish_link_tf"], ast.Constant) and overrides["publish_link_tf"].value is False


def test_launch_parameters_are_declared_by_the_plant():
    plant = next(c for c in _node_calls() if getattr(_kw(c, "executable"), "value", "") == "plant")
    overrides = [d for d in ast.walk(_kw(plant, "parameters")) if isinstance(d, ast.Dict)]
    keys = [k.value for d in overrides for k in d.keys if isinstance(k, ast.Constant)]
    assert keys, "the plant gets no parameter overrides"
    for key in keys:
        assert key in PLANT, f"plant declares no parameter {key}"


def _urdfs() -> dict[str, str]:
    tree = ast.parse(LAUNCH.read_text())
    node = next(n for n in tree.body if isinstance(n, ast.Assign) and getattr(n.targets[0], "id", "") == "URDFS")
    return ast.literal_eval(node.value)


def _launch_arguments() -> dict[str, str]:
    calls = [n for n in ast.walk(ast.parse(LAUNCH.read_text())) if isinstance(n, ast.Call)
             and getattr(n.func, "id", None) == "DeclareLaunchArgument"]
    return {c.args[0].value: _kw(c, "default_value").value for c in calls}  # type: ignore[attr-defined]


def test_the_model_argument_picks_the_shipped_urdf_and_reaches_the_plant_and_the_controller():
    urdfs = _urdfs()
    assert urdfs == {"planar": "rover.urdf", "spatial": "rover3d.urdf"}
    assert all((REPO / "urdf" / name).is_file() for name in urdfs.values())
    args = _launch_arguments()
    assert args["model"] == PLANT["model"].default == CONTROLLER["model"].default == "planar"
    assert {"model", "backend", "terrain"} == set(args)
    assert 'LaunchConfiguration("model").perform(context)' in LAUNCH.read_text()
    for exe, schema in (("plant", PLANT), ("controller", CONTROLLER)):
        call = next(c for c in _node_calls() if getattr(_kw(c, "executable"), "value", "") == exe)
        overrides = {k.value: v for d in ast.walk(_kw(call, "parameters")) if isinstance(d, ast.Dict)
                     for k, v in zip(d.keys, d.values, strict=True) if isinstance(k, ast.Constant)}
        assert isinstance(overrides["model"], ast.Name) and overrides["model"].id == "model", exe
        assert set(overrides) <= set(schema), exe


def test_launch_file_is_installed():
    assert 'glob("launch/*.launch.py")' in (REPO / "setup.py").read_text()

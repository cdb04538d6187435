"""The sim backend through the backend interface: lifecycle, input checks, readings, the registry."""

from __future__ import annotations

import math
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from rocker_bogie_sim.hal import (
    BackendConfigError,
    LifecycleError,
    State,
    UnknownBackendError,
    available,
    backend_class,
    create_backend,
)
from rocker_bogie_sim.hal.sim import SimBackend
from rocker_bogie_sim.physics.params import RoverParams

from ..conftest import REPO


def make(params: RoverParams, **options: object) -> SimBackend:
    backend = create_backend("sim", params, options)
    assert isinstance(backend, SimBackend)
    return backend


def test_lifecycle_goes_configure_activate_deactivate_close(params):
    b = make(params)
    assert b.state is State.UNCONFIGURED
    b.configure()
    assert b.state is State.INACTIVE
    b.activate()
    assert b.state is State.ACTIVE
    b.deactivate()
    assert b.state is State.INACTIVE
    b.activate()
    b.close()
    assert b.state is State.CLOSED


def test_write_before_activate_is_a_lifecycle_error(params):
    b = make(params)
    with pytest.raises(LifecycleError, match=r"write\(\) needs state active, but the state is unconfigured"):
        b.write([1.0, 1.0, 1.0])
    b.configure()
    with pytest.raises(LifecycleError, match="but the state is inactive"):
        b.write([1.0, 1.0, 1.0])
    with pytest.raises(LifecycleError, match=r"configure\(\)"):
        b.configure()


def test_read_and_update_need_configure_and_nothing_works_after_close(params):
    b = make(params)
    with pytest.raises(LifecycleError, match=r"read\(\)"):
        b.read()
    with pytest.raises(LifecycleError, match=r"update\(\)"):
        b.update(0.1, 10)
    b.configure()
    b.update(0.01, 100)  # inactive: readable, integrates with 0 V
    assert b.read().commanded_v == (0.0, 0.0, 0.0)
    b.close()
    for call in (b.read, lambda: b.update(0.1, 10), lambda: b.write([0.0, 0.0, 0.0]), b.activate):
        with pytest.raises(LifecycleError, match="the state is closed"):
            call()


@pytest.mark.parametrize(("volts", "match"), [
    ([1.0, 2.0], r"^volts has 2 entries, expected 3 \(front, middle, rear\)$"),
    ([1.0, 2.0, 3.0, 4.0], r"^volts has 4 entries, expected 3"),
    ([1.0, math.nan, 3.0], r"^volts\[1\] \(middle\) = nan is not finite$"),
    ([1.0, 2.0, -math.inf], r"^volts\[2\] \(rear\) = -inf is not finite$"),
])
def test_bad_voltages_are_one_line_value_errors_and_change_nothing(params, volts, match):
    b = make(params)
    b.configure()
    b.activate()
    b.write([2.0, 2.0, 2.0])
    with pytest.raises(ValueError, match=match):
        b.write(volts)
    b.update(0.002, 10)
    assert b.read().commanded_v == (2.0, 2.0, 2.0)


def test_close_is_idempotent_and_the_context_manager_zeroes_the_outputs(params):
    with make(params) as b:
        b.configure()
        b.activate()
        b.write([9.5, 9.5, 9.5])
        b.update(0.01, 100)
        assert b.read().commanded_v == (9.5, 9.5, 9.5)
    assert b.state is State.CLOSED
    assert list(b.plant.u[:3]) == [0.0, 0.0, 0.0]
    b.close()
    b.close()
    assert b.state is State.CLOSED


def test_deactivate_zeroes_the_outputs_and_refuses_commands(params):
    b = make(params)
    b.configure()
    b.activate()
    b.write([5.0, -5.0, 5.0])
    b.deactivate()
    b.update(0.002, 10)
    assert b.read().commanded_v == (0.0, 0.0, 0.0)
    with pytest.raises(LifecycleError):
        b.write([1.0, 1.0, 1.0])


def test_readings_follow_the_motor_law_at_steady_state(params):
    """At steady speed L di/dt = 0, so V = R i + k n omega for every wheel (gear ratio n).

    The plant's motor is a gyrator of modulus k_t (in SI units k_e = k_t; the datasheet's two
    rounded values differ by 0.04 %), so k = k_t here.
    """
    m = params.motor
    v = m.nominal_voltage_v
    b = make(params, supply_v=12.0)
    b.configure()
    b.activate()
    b.write([v, v, v])
    b.update(4.0, 10 ** 6)
    fb = b.read()
    assert fb.t_s == pytest.approx(4.0, abs=1e-9)
    assert fb.snapshot is not None and fb.fault is None
    for w in fb.wheels:
        assert w.velocity_rad_s > 1.0
        assert m.resistance_ohm * w.current_a + m.torque_constant_nm_per_a * m.gear_ratio * w.velocity_rad_s \
            == pytest.approx(v, rel=1e-4)
        assert w.bus_voltage_v == 12.0
        assert math.isnan(w.temperature_c)
        assert w.age_s == 0.0 and w.fault_flags == ()
    # The rover moves at r omega (rolling without slip at steady state, v = omega r).
    assert fb.snapshot.v_Gx == pytest.approx(params.wheel_radius_m * fb.wheels[0].velocity_rad_s, rel=1e-3)
    assert fb.rocker_rad == pytest.approx(0.0, abs=1e-3) and fb.bogie_rad == pytest.approx(0.0, abs=1e-3)


def test_update_is_capped_by_max_steps_and_reset_puts_the_rover_back(params):
    b = make(params, physics_rate_hz=1000.0, x_rear_m=0.5)
    b.configure()
    b.activate()
    x0 = b.read().snapshot.x_G
    assert x0 == pytest.approx(0.5 + params.geometry.G[0], abs=1e-3)
    b.write([9.5, 9.5, 9.5])
    assert b.update(1.0, 100) is True  # 1000 steps wanted, 100 allowed
    assert b.time_s == pytest.approx(0.1)
    assert b.update(1.0, 10 ** 6) is False
    assert b.read().snapshot.x_G > x0 + 0.05
    b.reset()
    assert b.time_s == 0.0
    assert b.read().snapshot.x_G == pytest.approx(x0, abs=1e-12)


def test_the_sim_backend_never_faults(params):
    b = make(params)
    b.configure()
    b.activate()
    assert b.fault is None and b.reset_fault() is True and b.healthy()


@pytest.mark.parametrize(("options", "match"), [
    ({"speed": 1.0}, r"^sim option 'speed' is unknown; allowed: terrain, physics_rate_hz, x_rear_m, supply_v$"),
    ({"physics_rate_hz": 5.0}, r"^sim option 'physics_rate_hz' = 5.0 must be a number in \[100, 10000\]$"),
    ({"x_rear_m": math.nan}, "sim option 'x_rear_m' = nan"),
    ({"supply_v": "12"}, "sim option 'supply_v' = '12'"),
    ({"terrain": "bump"}, "unknown terrain kind 'bump'"),
    ({"terrain": 3}, "sim option 'terrain' = 3 must be a terrain spec string"),
])
def test_bad_options_name_the_option(params, options, match):
    with pytest.raises(BackendConfigError, match=match):
        create_backend("sim", params, options)


# ----------------------------------------------------------------- registry
def test_registry_names_the_builtin_backends_and_imports_lazily():
    table = available()
    assert {"sim", "vesc", "odrive"} <= set(table)
    assert table["sim"] == "rocker_bogie_sim.hal.sim:SimBackend"
    assert backend_class("sim") is SimBackend
    code = "import sys, rocker_bogie_sim.hal; print(any(m.endswith(('hal.sim', 'hal.vesc')) for m in sys.modules))"
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO, timeout=60)
    assert p.stdout.strip() == "False", p.stdout + p.stderr


def test_an_unknown_backend_lists_the_available_ones(params):
    with pytest.raises(UnknownBackendError, match=r"^backend 'warp' is unknown; available: odrive, sim, vesc"):
        create_backend("warp", params, {})


def write_dist(site: Path, dist: str, entry_points: dict[str, str]) -> None:
    """A minimal installed distribution: a .dist-info with METADATA and entry_points.txt."""
    info = site / f"{dist}-0.1.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {dist}\nVersion: 0.1\n")
    lines = "\n".join(f"{name} = {target}" for name, target in entry_points.items())
    (info / "entry_points.txt").write_text(f"[rocker_bogie_sim.backends]\n{lines}\n")


def test_a_backend_from_an_entry_point_is_found_and_built(tmp_path):
    site = tmp_path / "site"
    (site / "extra_backend").mkdir(parents=True)
    (site / "extra_backend" / "__init__.py").write_text(textwrap.dedent('''
        from rocker_bogie_sim.hal.sim import SimBackend

        class FlatOnly(SimBackend):
            name = "flatonly"
    '''))
    write_dist(site, "extra_backend", {"flatonly": "extra_backend:FlatOnly", "sim": "extra_backend:FlatOnly"})
    code = textwrap.dedent('''
        from rocker_bogie_sim.hal import available, create_backend
        from rocker_bogie_sim.physics.params import load_params
        table = available()
        b = create_backend("flatonly", load_params(), {"terrain": "flat"})
        b.configure(); b.activate(); b.write([1.0, 1.0, 1.0]); b.close()
        print(table["flatonly"], table["sim"], type(b).__name__, b.state.value)
    ''')
    env = {"PYTHONPATH": f"{site}:{REPO}", "PATH": "/usr/bin:/bin"}
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path, timeout=120,
                       env=env)
    assert p.returncode == 0, p.stderr
    # The entry point adds a name; it cannot replace a built-in one.
    assert p.stdout.split() == ["extra_backend:FlatOnly", "rocker_bogie_sim.hal.sim:SimBackend", "FlatOnly", "closed"]


def test_a_registered_backend_that_cannot_be_loaded_is_named(monkeypatch):
    from rocker_bogie_sim.hal import registry
    from rocker_bogie_sim.hal.errors import UnknownBackendError

    monkeypatch.setitem(registry.BUILTIN, "broken", "rocker_bogie_sim.hal.sim:NoSuchClass")
    with pytest.raises(UnknownBackendError, match="broken"):
        registry.backend_class("broken")


def test_project_errors_share_one_root():
    from rocker_bogie_sim.errors import RockerBogieError
    from rocker_bogie_sim.hal.emulator import EmulatorError

    assert issubclass(EmulatorError, RockerBogieError)

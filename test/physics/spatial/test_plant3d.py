"""The spatial plant: SCAP causality, C = Python, the planar model, power balance, a steady turn, a lateral slope."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rocker_bogie_sim.physics.simulate import run_offline
from rocker_bogie_sim.physics.spatial.kinematics3d import WHEELS3D
from rocker_bogie_sim.physics.spatial.params3d import load_params3d
from rocker_bogie_sim.physics.spatial.plant3d import build_graph3d, build_model3d
from rocker_bogie_sim.physics.spatial.run3d import inputs3d, run_spatial, start_state3d
from rocker_bogie_sim.physics.spatial.steering import corner_steering, yaw_rate_for_radius
from rocker_bogie_sim.physics.spatial.terrain25d import parse_terrain25d
from rocker_bogie_sim.physics.terrain import flat, parse_terrain

from .energy import power_residual
from .native_check import assert_c_equals_python

P3 = load_params3d()
V = 9.5


@pytest.fixture(scope="module")
def flat_model():
    model = build_model3d(P3, parse_terrain25d("flat"))
    if model.native is None:
        pytest.skip("no C compiler")
    return model


def test_graph_has_integral_causality_and_the_euler_junction_structure():
    g = build_graph3d(P3)
    g.assign_causality()  # SCAP: raises on derivative causality or a conflict
    gyrators = {n: e for n, e in g.elements.items() if n.startswith("MGY_")}
    assert sorted(e.modulus for e in gyrators.values()) == ["p_I_Jx", "p_I_Jy", "p_I_Jz"]
    # The ring: each gyrator joins the two other axes' junctions.
    for name in gyrators:
        ends = {b.src if b.dst == name else b.dst for b in g.bonds_of(name)}
        assert ends == {f"1_w{a}" for a in "xyz" if a != name[-1]}
    assert {"q0", "q1", "q2", "q3", "x_G", "y_G", "z_G", "delta", "psi_L", "psi_R"} <= set(g.integrators)


def test_c_and_python_agree_bit_for_bit_on_random_states(flat_model):
    terrain = parse_terrain25d("flat+rock:x=0.9,y=0.25,height=0.05,radius=0.25")
    assert_c_equals_python(P3, terrain, seed=3, samples=20)  # flat_model: skipped without a C compiler


@pytest.fixture(scope="module")
def straight_runs(flat_model):
    x0 = start_state3d(flat_model, 0.0)
    spatial = run_spatial(flat_model, inputs3d(V), 6.0, x0)
    planar = run_offline(P3.side_params(), flat(), V, 6.0)
    assert not spatial.error and not planar.error
    return spatial, planar


def test_flat_ground_reduces_to_the_planar_rover_at_half_the_mass(straight_runs):
    spatial, planar = straight_runs
    t = planar.traj["t"]
    assert np.allclose(spatial.t, t)
    x3 = spatial.state("x_G")
    x2 = planar.traj["x_G"]
    assert abs(x3[-1] - x2[-1]) < 0.5e-3  # 0.5 mm after 6 s
    travelled = x2 - x2[0]
    assert np.all(np.abs((x3 - x3[0]) - travelled) <= 0.01 * np.maximum(travelled, 1e-3))
    v3 = spatial.state("p_I_mx") / P3.body.mass_kg
    steady = t > 1.0
    v_ss = float(np.mean(planar.traj["v_G"][steady]))
    assert np.max(np.abs(v3[steady] - planar.traj["v_G"][steady])) < 0.01 * v_ss
    # Normal forces per wheel: each side's wheel is the planar wheel.
    for w in ("A", "B", "C"):
        n2 = float(np.mean(planar.traj[f"N_{w}"][steady]))
        for side in "LR":
            n3 = float(np.mean(spatial.probe(f"N_{w}{side}")[steady]))
            assert abs(n3 - n2) < 0.02 * n2
    rpy = spatial.rpy()
    assert np.max(np.abs(rpy[:, 0])) < 1e-6 and np.max(np.abs(rpy[:, 2])) < 1e-6
    assert np.max(np.abs(spatial.state("y_G"))) < 1e-6
    assert np.max(np.abs(spatial.state("delta"))) < 1e-6


def test_quaternion_stays_a_unit_quaternion(flat_model):
    cmd = corner_steering(P3, 0.16, yaw_rate_for_radius(0.16, 1.0))
    run = run_spatial(flat_model, inputs3d(V, cmd.steer_rad), 60.0, start_state3d(flat_model, 0.0), sample_hz=20.0)
    assert not run.error
    norm = np.sqrt(sum(run.state(f"q{k}") ** 2 for k in range(4)))
    assert np.max(np.abs(norm - 1.0)) < 1e-9
    assert np.ptp(np.unwrap(run.rpy()[:, 2])) > 2 * math.pi  # it turned more than a full circle


def _power_residual(model, duration_s: float) -> tuple[float, float]:
    """(residual, supplied) of the power balance over a turn of radius 1.5 m (:func:`.energy.power_residual`)."""
    cmd = corner_steering(P3, 0.16, yaw_rate_for_radius(0.16, 1.5))
    residual, supplied, _ = power_residual(model, duration_s, V, cmd.steer_rad)
    return residual, supplied


def test_power_balance_while_turning_on_flat_ground(flat_model):
    residual, supplied = _power_residual(flat_model, 5.0)
    assert supplied > 10.0
    assert residual < 1e-4 * supplied


def test_power_balance_while_turning_over_rocks():
    # Curved ground: the contact point is the fixed point of the lowest rim point under the normal
    # there (CONTACT_PASSES), so that the spring's energy follows the normal velocity.
    model = build_model3d(P3, parse_terrain25d("rock:x=0.75,y=0.25,height=0.05,radius=0.25"
                                               "+rock:x=0.3,y=-0.3,height=0.03,radius=0.3"))
    residual, supplied = _power_residual(model, 3.0)
    assert supplied > 10.0
    assert residual < 1e-4 * supplied


def test_steady_turn_follows_the_steering_kinematics(flat_model):
    # Radius 1.5 m at about 0.16 m/s: each wheel's voltage in proportion to its inverse-kinematics
    # speed. The yaw rate is v / R (v measured) within 2 %, the servos hold the commanded angles.
    radius = 1.5
    cmd = corner_steering(P3, 0.16, yaw_rate_for_radius(0.16, radius))
    w_ref = 0.16 / P3.planar.wheel_radius_m
    volts = np.array([V * cmd.wheel_speed_rad_s[w] / w_ref for w in WHEELS3D])
    run = run_spatial(flat_model, inputs3d(volts, cmd.steer_rad), 8.0, start_state3d(flat_model, 0.0))
    assert not run.error
    late = run.t > 4.0
    yaw = np.unwrap(run.rpy()[:, 2])
    rate = np.polyfit(run.t[late], yaw[late], 1)[0]
    # Speed of the middle axle's midpoint M (the reference point of the kinematics), from the body's
    # velocity and yaw rate: |v_G + w x (M - G)| along the heading.
    vx, vy = run.state("p_I_mx") / P3.body.mass_kg, run.state("p_I_my") / P3.body.mass_kg
    speed = float(np.mean(np.hypot(vx, vy)[late]))
    g = P3.planar.geometry
    # In the body frame v_M = (v, 0) and v_G = v_M + w z x (G - M) = (v, w d), d = x_G - x_B.
    v_m = math.sqrt(max(speed * speed - (rate * (g.G[0] - g.B[0])) ** 2, 0.0))
    assert abs(rate - v_m / radius) < 0.02 * abs(v_m / radius)
    for corner, angle in cmd.steer_rad.items():
        assert abs(run.state(f"sigma_{corner}")[-1] - angle) < 1e-3


def test_uniform_slope_reduces_to_the_planar_rover():
    # The whole rover on a 30 degree incline (no kink under it): each side is the planar rover.
    spec = "slope:angle=30,start=-5"
    model = build_model3d(P3, parse_terrain25d(spec))
    spatial = run_spatial(model, inputs3d(V), 4.0, start_state3d(model, 0.0))
    planar = run_offline(P3.side_params(), parse_terrain(spec), V, 4.0)
    assert not spatial.error and not planar.error
    travelled = planar.traj["x_G"][-1] - planar.traj["x_G"][0]
    assert travelled > 0.2
    assert abs(spatial.state("x_G")[-1] - planar.traj["x_G"][-1]) < 0.01 * travelled
    steady = planar.traj["t"] > 1.0
    for w in ("A", "B", "C"):
        n2 = float(np.mean(planar.traj[f"N_{w}"][steady]))
        n3 = float(np.mean(spatial.probe(f"N_{w}L")[steady]))
        assert abs(n3 - n2) < 0.02 * max(n2, 1.0)


def test_lateral_slope_loads_follow_the_two_support_lines(tmp_path):
    # Terrain tilted about X by gamma, rover at rest (0 V): a rigid body on two support lines w apart
    # with its CoM h above the ground midway between them. Moments about the downhill line:
    # N_up = W (cos g / 2 - sin g h / w), N_down = W (cos g / 2 + sin g h / w).
    g = math.radians(15.0)
    i = np.arange(101) * 0.1 - 5.0
    np.save(tmp_path / "plane.npy", math.tan(g) * i[:, None] + 0.0 * i[None, :])
    model = build_model3d(P3, parse_terrain25d(f"heightmap:{tmp_path / 'plane.npy'},resolution=0.1,origin_x=-5,"
                                               "origin_y=-5"))
    run = run_spatial(model, inputs3d(0.0), 3.0, start_state3d(model, -0.3))
    assert not run.error
    geom = P3.planar.geometry
    h = geom.G[1] - geom.C[1] + P3.planar.wheel_radius_m
    w = P3.track_width_m
    weight = P3.weight_n
    up = sum(float(run.probe(f"N_{k}L")[-1]) for k in "ABC")  # the left side is uphill
    down = sum(float(run.probe(f"N_{k}R")[-1]) for k in "ABC")
    assert abs(up - weight * (math.cos(g) / 2 - math.sin(g) * h / w)) < 0.02 * up
    assert abs(down - weight * (math.cos(g) / 2 + math.sin(g) * h / w)) < 0.02 * down


def test_fixed_step_stepper_at_1khz_follows_the_adaptive_run(flat_model):
    from rocker_bogie_sim.physics.simulate import Stepper

    x0 = start_state3d(flat_model, 0.0)
    u = inputs3d(V)
    stepper = Stepper(flat_model, x0, 1e-3)  # type: ignore[arg-type]
    stepper.advance(3000, u)
    ref = run_spatial(flat_model, u, 3.0, x0)
    i = flat_model.index("x_G")
    travelled = ref.state("x_G")[-1] - x0[i]
    assert travelled > 0.3
    assert abs(stepper.x[i] - ref.state("x_G")[-1]) < 0.01 * travelled


def test_rock_under_the_front_left_wheel_works_the_differential_while_driving():
    # Driving straight over a 5 cm rock under the left wheels: the differential turns (+d), the
    # body rolls left side up, every wheel stays loaded after the start; the same rock under the
    # right wheels mirrors the differential and the roll.
    runs = {}
    for side, y in (("L", 0.25), ("R", -0.25)):
        model = build_model3d(P3, parse_terrain25d(f"rock:x=1.0,y={y},height=0.05,radius=0.3"))
        runs[side] = run_spatial(model, inputs3d(V), 5.0, start_state3d(model, 0.0))
        assert not runs[side].error
    left, right = runs["L"], runs["R"]
    d = left.state("delta")
    k = int(np.argmax(d))
    assert d[k] > 0.02
    assert left.rpy()[k, 0] > 0.0
    after_start = left.t > 0.1
    for w in WHEELS3D:
        assert np.min(left.probe(f"N_{w}")[after_start]) > 1.0
    assert np.allclose(right.state("delta"), -d, atol=1e-5)
    assert np.allclose(right.rpy()[:, 0], -left.rpy()[:, 0], atol=1e-5)

"""The simulated IMU: gravity at rest, the body-frame acceleration, noise and bias, the ROS fields."""

from __future__ import annotations

import math

import pytest

from rocker_bogie_sim.hal.imu import ImuModel, ImuReading, planar_from_ros, ros_imu_fields

G = 9.81


def test_imu_model_reads_gravity_at_rest_and_the_acceleration_in_the_body_frame():
    imu = ImuModel(G)
    pitch = math.radians(20.0)
    r0 = imu.read(0.0, pitch, 0.0, (0.0, 0.0))
    assert r0.specific_force_m_s2 == pytest.approx((G * math.sin(pitch), G * math.cos(pitch)), abs=1e-12)
    r1 = imu.read(0.1, pitch, 0.0, (0.1 * math.cos(pitch), 0.1 * math.sin(pitch)))  # 1 m/s^2 along the body
    assert r1.specific_force_m_s2 == pytest.approx((1.0 + G * math.sin(pitch), G * math.cos(pitch)), abs=1e-9)
    noisy = ImuModel(G, accel_noise_m_s2=0.5, accel_bias_m_s2=0.1)
    xs = [noisy.read(0.01 * k, 0.0, 0.0, (0.0, 0.0)).specific_force_m_s2[0] for k in range(4000)]
    mean = sum(xs) / len(xs)
    sd = math.sqrt(sum((x - mean) ** 2 for x in xs) / len(xs))
    assert mean == pytest.approx(0.1, abs=0.03) and sd == pytest.approx(0.5, rel=0.05)


def test_ros_fields_round_trip_and_nan_stays_nan():
    r = ImuReading(0.0, 0.3, -0.2, (1.0, 9.0))
    q, rate_y, acc = ros_imu_fields(r)
    assert q[1] == pytest.approx(math.sin(-0.15)) and rate_y == 0.2  # nose-up: negative about y (REP-103)
    assert planar_from_ros(q, rate_y, acc) == pytest.approx((0.3, -0.2, 1.0, 9.0), abs=1e-12)
    assert math.isnan(planar_from_ros((0.0, math.nan, 0.0, 1.0), 0.0, (0.0, 0.0, 0.0))[0])


def _rotation_vectors(noisy: list[tuple[float, ...]], q_true: tuple[float, ...]):
    """The body-frame rotation vectors R_true^T R_measured (scipy, not the code under test)."""
    import numpy as np
    from scipy.spatial.transform import Rotation

    true = Rotation.from_quat(q_true)  # scipy takes x, y, z, w
    return np.array([(true.inv() * Rotation.from_quat(q)).as_rotvec() for q in noisy])


@pytest.mark.parametrize("sigma, bias", [(0.02, 0.0), (0.005, 0.01)])
def test_spatial_imu_orientation_noise_has_the_parameters_std_and_bias_per_body_axis(sigma, bias):
    import numpy as np

    from rocker_bogie_sim.hal.imu import SpatialImu
    from rocker_bogie_sim.hal.outputs import Odometry3D

    half = 0.5 * 0.7  # a pose turned 0.7 rad about a tilted axis, at rest
    axis = np.array([0.3, -0.2, 0.93]) / np.linalg.norm([0.3, -0.2, 0.93])
    q_true = (*(float(a) * math.sin(half) for a in axis), math.cos(half))
    o = Odometry3D((1.0, 2.0, 0.3), q_true, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    imu = SpatialImu(G, orientation_noise_rad=sigma, orientation_bias_rad=bias)
    readings = [imu.read(0.01 * k, o) for k in range(3000)]
    assert all(math.isclose(sum(c * c for c in q), 1.0, abs_tol=1e-12) for q, _, _ in readings)  # unit quaternions
    rv = _rotation_vectors([q for q, _, _ in readings], q_true)
    # n = 3000: the sample std's own std is sigma / sqrt(2n) = 1.3 % of sigma, the mean's sigma / sqrt(n)
    assert rv.std(axis=0, ddof=1) == pytest.approx([sigma] * 3, rel=0.06)
    assert rv.mean(axis=0) == pytest.approx([bias] * 3, abs=5 * sigma / math.sqrt(len(rv)))
    assert imu.orientation_covariance()[::4] == pytest.approx([sigma ** 2] * 3)
    # the rates and the accelerations are still exact (no noise asked for), gravity along the body's axes
    _, rates, accel = readings[-1]
    assert rates == (0.0, 0.0, 0.0)
    R = np.array(_rotation_matrix(q_true))
    assert accel == pytest.approx(tuple(R.T @ np.array([0.0, 0.0, G])), abs=1e-12)


def test_spatial_imu_without_orientation_noise_reads_the_true_orientation():
    from rocker_bogie_sim.hal.imu import SpatialImu
    from rocker_bogie_sim.hal.outputs import Odometry3D

    q = (0.1, -0.2, 0.3, math.sqrt(1 - 0.14))
    o = Odometry3D((0.0, 0.0, 0.0), q, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    assert SpatialImu(G, rate_noise_rad_s=0.1).read(0.0, o)[0] == q


def _rotation_matrix(q: tuple[float, ...]) -> list[list[float]]:
    from scipy.spatial.transform import Rotation

    return Rotation.from_quat(q).as_matrix().tolist()

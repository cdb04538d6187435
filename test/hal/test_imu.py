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

"""runtime/link/frames.py: the NED/FRD <-> tiltmrac maps are one consistent change of frame."""
import math

import numpy as np
import pytest

from tiltmrac.runtime.link.frames import (
    C,
    attitude_from_mavlink,
    attitude_to_mavlink,
    ned_to_ours,
    ours_to_ned,
    quaternion_from_euler,
    rotation_from_quaternion,
    rotation_zyx,
    wrap_angle,
)

RNG = np.random.default_rng(20240611)


def random_attitudes(n=200):
    """(roll, pitch, yaw) in MAVLink's ranges, rad."""
    return np.column_stack([RNG.uniform(-math.pi, math.pi, n), RNG.uniform(-1.5, 1.5, n),
                            RNG.uniform(-math.pi, math.pi, n)])


def skew(w):
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def test_attitude_map_is_the_change_of_frame_C_R_C():
    """R_ours(euler_ours) = C R_ned(roll, pitch, yaw) C for random angles."""
    for roll, pitch, yaw in random_attitudes():
        euler, _ = attitude_from_mavlink(roll, pitch, yaw, 0.0, 0.0, 0.0)
        np.testing.assert_allclose(rotation_zyx(*euler), C @ rotation_zyx(roll, pitch, yaw) @ C, atol=1e-12)


def test_vectors_transform_with_the_attitude():
    """A body vector mapped then rotated equals it rotated then mapped: R_ours C b = C R_ned b."""
    for roll, pitch, yaw in random_attitudes(50):
        euler, _ = attitude_from_mavlink(roll, pitch, yaw, 0.0, 0.0, 0.0)
        b = RNG.standard_normal(3)
        np.testing.assert_allclose(rotation_zyx(*euler) @ ned_to_ours(b), ned_to_ours(rotation_zyx(roll, pitch, yaw) @ b),
                                   atol=1e-12)


def test_body_rates_map_is_consistent_with_the_attitude_map():
    """R_dot = R [w]x in both frames: with R_ours = C R_ned C, [w_ours]x = C [w_ned]x C, i.e. w_ours = C w_ned."""
    for _ in range(50):
        w_ned = RNG.standard_normal(3)
        _, w_ours = attitude_from_mavlink(0.0, 0.0, 0.0, *w_ned)
        np.testing.assert_allclose(skew(w_ours), C @ skew(w_ned) @ C, atol=1e-15)
        np.testing.assert_allclose(w_ours, [w_ned[0], -w_ned[1], -w_ned[2]])


def test_rates_integrate_to_the_mapped_attitude():
    """Integrating R_dot = R [w]x in NED and in ours for a short time stays C R C apart."""
    roll, pitch, yaw = 0.3, -0.4, 2.0
    w_ned = np.array([0.7, -1.1, 0.4])
    euler, w_ours = attitude_from_mavlink(roll, pitch, yaw, *w_ned)
    R_ned, R_ours, dt = rotation_zyx(roll, pitch, yaw), rotation_zyx(*euler), 1e-4
    for _ in range(1000):
        R_ned = R_ned @ (np.eye(3) + skew(w_ned) * dt)
        R_ours = R_ours @ (np.eye(3) + skew(w_ours) * dt)
    np.testing.assert_allclose(R_ours, C @ R_ned @ C, atol=1e-9)


def test_to_mavlink_inverts_from_mavlink():
    for roll, pitch, yaw in random_attitudes(100):
        rates = RNG.standard_normal(3)
        euler, omega = attitude_from_mavlink(roll, pitch, yaw, *rates)
        back = attitude_to_mavlink(euler, omega)
        np.testing.assert_allclose(back[:3], wrap_angle([roll, pitch, yaw]), atol=1e-12)
        np.testing.assert_allclose(back[3:], rates, atol=1e-15)


def test_position_velocity_map_and_its_inverse():
    v = RNG.standard_normal((7, 3))
    np.testing.assert_array_equal(ned_to_ours(v), v * [1.0, -1.0, -1.0])
    np.testing.assert_array_equal(ours_to_ned(ned_to_ours(v)), v)
    np.testing.assert_array_equal(ned_to_ours([1.0, 2.0, 3.0]), [1.0, -2.0, -3.0])   # 3 m down is z = -3 up


def test_wrap_angle_range():
    a = np.array([-3 * math.pi, -math.pi, -0.1, 0.0, math.pi, 3 * math.pi, 7.0, -7.0])
    w = wrap_angle(a)
    assert np.all(w > -math.pi) and np.all(w <= math.pi)
    np.testing.assert_allclose(np.sin(w), np.sin(a), atol=1e-12)
    np.testing.assert_allclose(np.cos(w), np.cos(a), atol=1e-12)
    assert wrap_angle(-math.pi) == pytest.approx(math.pi)
    assert wrap_angle(math.pi) == pytest.approx(math.pi)


def test_yaw_is_wrapped_after_the_sign_flip():
    euler, _ = attitude_from_mavlink(0.0, 0.0, -math.pi, 0.0, 0.0, 0.0)
    assert euler[2] == pytest.approx(math.pi)
    euler, _ = attitude_from_mavlink(0.0, 0.0, math.pi, 0.0, 0.0, 0.0)
    assert euler[2] == pytest.approx(math.pi)


def test_quaternion_matches_the_rotation():
    for roll, pitch, yaw in random_attitudes(50):
        q = quaternion_from_euler(roll, pitch, yaw)
        assert np.linalg.norm(q) == pytest.approx(1.0)
        np.testing.assert_allclose(rotation_from_quaternion(q), rotation_zyx(roll, pitch, yaw), atol=1e-12)

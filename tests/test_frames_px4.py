"""runtime/link/frames.py, PX4's side: VehicleAttitude's quaternion (FRD -> NED) and
VehicleAngularVelocity (FRD) give the same attitude and rates as MAVLink's ATTITUDE of the same rotation."""
import math

import numpy as np

from tiltmrac.runtime.link.frames import (attitude_from_mavlink, attitude_from_px4, attitude_to_px4,
                                            quaternion_from_euler, rotation_from_quaternion, rotation_zyx,
                                            wrap_angle)

RNG = np.random.default_rng(20261217)


def random_attitudes(n=300):
    """(roll, pitch, yaw) rad, pitch away from the +-90 deg singularity of the Euler angles."""
    return np.column_stack([RNG.uniform(-math.pi, math.pi, n), RNG.uniform(-1.5, 1.5, n),
                            RNG.uniform(-math.pi, math.pi, n)])


def test_quaternion_attitude_matches_the_mavlink_euler_conversion():
    for roll, pitch, yaw in random_attitudes():
        pqr = RNG.uniform(-5.0, 5.0, 3)
        q = quaternion_from_euler(roll, pitch, yaw)
        assert np.allclose(rotation_from_quaternion(q), rotation_zyx(roll, pitch, yaw), atol=1e-12)
        euler_m, omega_m = attitude_from_mavlink(roll, pitch, yaw, *pqr)
        # as on the wire: float32 components
        euler_p, omega_p = attitude_from_px4(q.astype(np.float32), pqr.astype(np.float32))
        assert np.allclose(wrap_angle(euler_p - euler_m), 0.0, atol=2e-5)   # float32 q, pitch up to 86 deg
        assert np.allclose(omega_p, omega_m, atol=1e-6)


def test_a_known_rotation():
    """Nose 30 deg right of north in NED (yaw +30 deg) is psi = -30 deg in ours (z up); a right roll
    (NED roll +10 deg) stays phi = +10 deg; FRD rates (p, q, r) are (p, -q, -r) in ours."""
    q = quaternion_from_euler(math.radians(10), 0.0, math.radians(30))
    euler, omega = attitude_from_px4(q, [0.1, 0.2, 0.3])
    assert np.allclose(np.degrees(euler), [10.0, 0.0, -30.0], atol=1e-9)
    assert np.allclose(omega, [0.1, -0.2, -0.3])


def test_to_px4_and_back_is_the_identity():
    for roll, pitch, yaw in random_attitudes(100):
        euler, omega = attitude_from_mavlink(roll, pitch, yaw, 0.3, -0.2, 0.1)
        q, w = attitude_to_px4(euler, omega)
        euler2, omega2 = attitude_from_px4(q, w)
        assert np.allclose(wrap_angle(euler2 - euler), 0.0, atol=1e-9)
        assert np.allclose(omega2, omega)

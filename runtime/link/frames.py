"""The one place where MAVLink's frames meet tiltmrac's (docs/flying.md, docs/conventions.md).

MAVLink uses NED for the inertial frame and FRD for the body frame; tiltmrac uses an
inertial frame with Z up (x north, y west, z up) and a body frame x forward, y left,
z up. Both maps are the rotation by pi about x, ``C = diag(1, -1, -1)``:

- vectors (position m, velocity m/s, body rates rad/s): ``v_ours = C v_mavlink``;
- attitude: ``R_ours = C R_ned C`` with ``R = Rz(psi) Ry(theta) Rx(phi)``, which is
  ``(phi, theta, psi)_ours = (roll, -pitch, -yaw)`` because ``C Rx(a) C = Rx(a)``,
  ``C Ry(a) C = Ry(-a)`` and ``C Rz(a) C = Rz(-a)``.

``C`` is its own inverse, so each map and its reverse are the same arithmetic; they keep
separate names so that a reader sees the direction.
"""
from __future__ import annotations

import math

import numpy as np

C = np.diag([1.0, -1.0, -1.0])       # NED <-> ours and FRD <-> ours; C @ C = 1
_FLIP = np.array([1.0, -1.0, -1.0])


def wrap_angle(a):
    """Angle(s) a (rad) wrapped to (-pi, pi]; vectorized."""
    a = np.asarray(a, float)
    return a - 2.0 * np.pi * np.ceil((a - np.pi) / (2.0 * np.pi))


def ned_to_ours(v) -> np.ndarray:
    """A NED (or FRD) vector, or an (..., 3) stack of them, in tiltmrac's frame: (x, -y, -z)."""
    return np.asarray(v, float) * _FLIP


def ours_to_ned(v) -> np.ndarray:
    """A vector in tiltmrac's inertial (or body) frame in NED (or FRD): (x, -y, -z)."""
    return np.asarray(v, float) * _FLIP


def attitude_from_mavlink(roll, pitch, yaw, p, q, r) -> tuple[np.ndarray, np.ndarray]:
    """MAVLink ATTITUDE (NED/FRD, rad, rad/s) -> (euler (3,) [phi, theta, psi] rad, omega (3,) rad/s) in ours.

    Angles are wrapped to (-pi, pi]; omega is the body angular velocity in J (x forward, z up).
    """
    euler = wrap_angle(np.array([roll, -pitch, -yaw], float))
    omega = np.array([p, -q, -r], float)
    return euler, omega


def attitude_to_mavlink(euler, omega) -> tuple[float, float, float, float, float, float]:
    """tiltmrac's (euler (3,) rad, omega (3,) rad/s) -> MAVLink (roll, pitch, yaw, p, q, r), angles in (-pi, pi]."""
    phi, theta, psi = np.asarray(euler, float)
    wx, wy, wz = np.asarray(omega, float)
    roll, pitch, yaw = wrap_angle(np.array([phi, -theta, -psi]))
    return float(roll), float(pitch), float(yaw), float(wx), float(-wy), float(-wz)


def rotation_zyx(phi: float, theta: float, psi: float) -> np.ndarray:
    """R = Rz(psi) Ry(theta) Rx(phi) (3x3): body components to inertial ones, in either convention."""
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    return np.array([
        [cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf],
        [sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf],
        [-st, ct * sf, ct * cf],
    ])


def quaternion_from_euler(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Unit quaternion [w, x, y, z] of Rz(yaw) Ry(pitch) Rx(roll) (MAVLink's q for NED/FRD angles)."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return np.array([cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
                     cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy])


def rotation_from_quaternion(qwxyz) -> np.ndarray:
    """3x3 rotation of a quaternion [w, x, y, z] (normalized here); body components to inertial ones."""
    w, x, y, z = np.asarray(qwxyz, float) / np.linalg.norm(qwxyz)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def euler_zyx_from_rotation(R) -> np.ndarray:
    """[phi, theta, psi] (rad) of R = Rz(psi) Ry(theta) Rx(phi) (3x3), theta in [-pi/2, pi/2]."""
    R = np.asarray(R, float)
    theta = -math.asin(max(-1.0, min(1.0, R[2, 0])))
    return np.array([math.atan2(R[2, 1], R[2, 2]), theta, math.atan2(R[1, 0], R[0, 0])])


def attitude_from_px4(q_frd_to_ned, omega_frd) -> tuple[np.ndarray, np.ndarray]:
    """PX4's VehicleAttitude q ([w, x, y, z], FRD body -> NED) and VehicleAngularVelocity xyz (FRD, rad/s)
    -> (euler (3,) [phi, theta, psi] rad in (-pi, pi], omega (3,) rad/s) in ours, as attitude_from_mavlink.

    R_ours = C R_ned C (module docstring), its Z-Y-X angles; omega = C omega_frd.
    """
    R_ours = C @ rotation_from_quaternion(q_frd_to_ned) @ C
    return wrap_angle(euler_zyx_from_rotation(R_ours)), ned_to_ours(omega_frd)


def attitude_to_px4(euler, omega) -> tuple[np.ndarray, np.ndarray]:
    """tiltmrac's (euler (3,) rad, omega (3,) rad/s) -> PX4's (q [w, x, y, z] FRD -> NED, omega FRD (3,) rad/s)."""
    roll, pitch, yaw, p, q, r = attitude_to_mavlink(euler, omega)
    return quaternion_from_euler(roll, pitch, yaw), np.array([p, q, r])

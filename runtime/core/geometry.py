"""The vehicle's geometry (docs/conventions.md): rotor corners, spin directions, the frame's inertia.

Propellers 1..4 sit at r_i = (+-Lx, +-Ly, Lz) from the point A in the body frame, in the order of
``CORNERS`` (decision D-7), and spin about their axes n_i in the directions ``SPIN_SIGNS``.
``frame_properties`` splits a true vehicle into the Kane model's frame and its four spinning
groups; the scenario loader checks the frame it leaves, the simulator flies it.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["CORNERS", "SPIN_SIGNS", "rotor_positions", "point_mass_inertia", "frame_properties"]

#: Rotor centres from A in units of (Lx, Ly, Lz), propellers 1..4 (docs/conventions.md, D-7).
CORNERS = np.array([(1, 1, 1), (-1, 1, 1), (-1, -1, 1), (1, -1, 1)], dtype=float)
CORNERS.flags.writeable = False

#: Spin direction of propellers 1..4 about their spin axes n_i (docs/conventions.md): by (27),
#: Omega_dot_i = SPIN_SIGNS[i] sqrt(T_i / k).
SPIN_SIGNS = np.array([-1.0, 1.0, -1.0, 1.0])
SPIN_SIGNS.flags.writeable = False


def rotor_positions(Lx: float, Ly: float, Lz: float) -> np.ndarray:
    """(4, 3) m: the rotor centres r_i from A, body frame, rows in propeller order 1..4."""
    return CORNERS * np.array([Lx, Ly, Lz])


def point_mass_inertia(d: ArrayLike) -> np.ndarray:
    """Inertia (3, 3) of a unit point mass at offset d (3,) m: |d|^2 1 - d d^T."""
    d = np.asarray(d, dtype=float)
    return np.dot(d, d) * np.eye(3) - np.outer(d, d)


def frame_properties(vehicle: dict) -> tuple[float, np.ndarray, np.ndarray]:
    """Split the true vehicle into the Kane model's frame: (m_f kg, r_f (3,) m, I_f (3, 3) kg m^2).

    vehicle: a scenario's [vehicle] section; mass and r_C are the whole vehicle's, inertia is
    about its centre of mass with the four spinning groups as point masses propeller_mass at the
    rotor centres. The frame's mass m_f = m - 4 m_p sits at r_f = (m r_C - m_p sum r_i) / m_f and,
    by parallel axes, I_C = I_f + m_f S(r_f - r_C) + m_p sum S(r_i - r_C) with S = point_mass_inertia.
    The frame's central inertia I_f must stay positive definite (the scenario loader checks it).
    """
    m, m_p = vehicle["mass"], vehicle["propeller_mass"]
    rotors = rotor_positions(vehicle["Lx"], vehicle["Ly"], vehicle["Lz"])
    m_f = m - 4.0 * m_p
    r_C = np.asarray(vehicle["r_C"], dtype=float)
    r_f = (m * r_C - m_p * rotors.sum(axis=0)) / m_f
    I_f = np.asarray(vehicle["inertia"], dtype=float) - m_f * point_mass_inertia(r_f - r_C)
    for r in rotors:
        I_f = I_f - m_p * point_mass_inertia(r - r_C)
    return m_f, r_f, I_f

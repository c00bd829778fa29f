"""Equations of motion (2)-(6): M(q) [v_dot_A^I; omega_dot] = f_dyn + G(q) u.

The rotational forcing (5) keeps its propeller terms as separately named
expressions: the inertial counter-torque, the tilt-rotor gyroscopic effect, the
gyroscopic effect and the inertia-rate term. In all of them I_Pi is the central
inertia of the propeller (docs/decisions.md, D-1b).
"""
from __future__ import annotations

import sympy as sp

from . import propellers as pr
from .kinematics import body_rates, rotation
from .operators import cross
from .symbols import N_PROP_STATE

E1 = sp.Matrix([1, 0, 0])
E3 = sp.Matrix([0, 0, 1])


def mass_matrix(q, r_C, I, m) -> sp.Matrix:
    """(3) generalized mass matrix (6, 6) in [v_A^I (inertial); omega (J)] coordinates."""
    R = rotation(q)
    return sp.Matrix.vstack(
        sp.Matrix.hstack(m * sp.eye(3), -m * R * cross(r_C)),
        sp.Matrix.hstack(m * cross(r_C) * R.T, I),
    )


def translational_forcing(q, qdot, r_C, m, g) -> sp.Matrix:
    """(4) f_dyn,tran (3,), N, inertial; r_C is fixed in J so r_C_dot = r_C_ddot = 0."""
    W = cross(body_rates(q, qdot))
    return -m * rotation(q) * W * W * r_C - m * g * E3


def inertial_counter_torque(prop, J) -> sp.Matrix:
    """Sum_i I_Pi omega_dot_Pi (3,), N m, J: torque to spin and tilt-accelerate the rotors."""
    total = sp.zeros(3, 1)
    for a, ad, add, O, Od, Odd in pr.columns(prop):
        total += pr.central_inertia(a, O, J) * pr.angular_acceleration(a, ad, add, Od, Odd)
    return total


def tilt_rotor_gyroscopic(prop, J) -> sp.Matrix:
    """Sum_i omega_Pi^× I_Pi omega_Pi (3,), N m: zero when spin axes never tilt."""
    total = sp.zeros(3, 1)
    for a, ad, _, O, Od, _ in pr.columns(prop):
        w = pr.angular_velocity(a, ad, Od)
        total += cross(w) * pr.central_inertia(a, O, J) * w
    return total


def rotor_momentum(prop, J) -> sp.Matrix:
    """Sum_i I_Pi omega_Pi (3,), N m s: the rotors' angular momentum relative to J."""
    total = sp.zeros(3, 1)
    for a, ad, _, O, Od, _ in pr.columns(prop):
        total += pr.central_inertia(a, O, J) * pr.angular_velocity(a, ad, Od)
    return total


def gyroscopic(q, qdot, prop, J) -> sp.Matrix:
    """omega^× Sum_i I_Pi omega_Pi (3,), N m: the classic multirotor gyroscopic effect."""
    return cross(body_rates(q, qdot)) * rotor_momentum(prop, J)


def inertia_rate_torque(q, qdot, prop, J) -> sp.Matrix:
    """I_dot omega (3,), N m, with I_dot of (11)."""
    return pr.inertia_rate(prop, J) * body_rates(q, qdot)


def rotor_terms(q, qdot, prop, J) -> sp.Matrix:
    """The propeller terms of (5), one per row (4, 3), N m: inertial counter-torque,
    tilt-rotor gyroscopic, gyroscopic and I_dot omega (each as a row, body axes)."""
    rows = [inertial_counter_torque(prop, J), tilt_rotor_gyroscopic(prop, J),
            gyroscopic(q, qdot, prop, J), inertia_rate_torque(q, qdot, prop, J)]
    return sp.Matrix.hstack(*rows).T


def rotational_forcing(q, qdot, r_C, I, m, g, prop, J) -> sp.Matrix:
    """(5) f_dyn,rot (3,), N m about A, J axes."""
    w = body_rates(q, qdot)
    return (-cross(w) * I * w
            - inertia_rate_torque(q, qdot, prop, J)
            - inertial_counter_torque(prop, J)
            - tilt_rotor_gyroscopic(prop, J)
            - gyroscopic(q, qdot, prop, J)
            - m * g * cross(r_C) * rotation(q).T * E3)


def rigid_forcing(q, qdot, r_C, I, m, g) -> sp.Matrix:
    """(4)-(5) without the propeller terms (6,): forcing(...) with every propeller at rest
    and massless (prop = 0, J = 0)."""
    return forcing(q, qdot, r_C, I, m, g, sp.zeros(N_PROP_STATE, 4), sp.zeros(3, 1))


def propeller_torque(col, J, omega) -> sp.Matrix:
    """One propeller's share (3,), N m, J, of the four propeller terms of (5), summed:
    col is its (6, 1) state (alpha, alpha_dot, alpha_ddot, Omega, Omega_dot, Omega_ddot),
    omega (3,) the body rates. forcing = rigid_forcing - [0; sum_i propeller_torque_i]."""
    return (inertial_counter_torque(col, J) + tilt_rotor_gyroscopic(col, J)
            + cross(omega) * rotor_momentum(col, J) + pr.inertia_rate(col, J) * omega)


def forcing(q, qdot, r_C, I, m, g, prop, J) -> sp.Matrix:
    """[f_dyn,tran; f_dyn,rot] (6,) of (4)-(5)."""
    return sp.Matrix.vstack(translational_forcing(q, qdot, r_C, m, g),
                            rotational_forcing(q, qdot, r_C, I, m, g, prop, J))


def input_matrix(q) -> sp.Matrix:
    """(6) G(q) (6, 5): maps u = [u5, u1, u2, u3, u4] to generalized forces."""
    top = sp.Matrix.hstack(rotation(q) * sp.Matrix.hstack(E1, E3), sp.zeros(3, 3))
    bottom = sp.Matrix.hstack(sp.zeros(3, 2), sp.eye(3))
    return sp.Matrix.vstack(top, bottom)

"""The reference roll angle (12)-(15) and the feedback-linearizing law beta (18).

Errata 5: beta cannot use the unknown Theta; its bracket holds the known estimate
-Theta_bar^T Phi plus w, and with w = -(Theta_hat - Theta_bar)^T Phi of (36) it
holds -Theta_hat^T Phi. w and Theta^T Phi are generalized accelerations (m/s²,
rad/s²); the closed loop (25) is derived in tests/test_closed_loop.py.
Errata 9: phi_ref is implicit; this module gives phi_ref as a function of v_tran,
and the control step breaks the loop (docs/decisions.md, D-9).
"""
from __future__ import annotations

import sympy as sp

from .dynamics import forcing, mass_matrix
from .kinematics import Ry, Rz, body_rates, euler_rates_matrix_dot, euler_rates_matrix_inv, rotation
from .regressor import regressor


def mu_kappa(x, kappa):
    """mu_kappa (Section II): kappa sign(x) for |x| <= kappa, else x; sign(0) = +1 (thrust up)."""
    # evaluate=False: SymPy would otherwise try to decide the sign of a large x.
    outside = sp.StrictGreaterThan(sp.Abs(x, evaluate=False), kappa, evaluate=False)
    upward = sp.GreaterThan(x, 0, evaluate=False)
    return sp.Piecewise((x, outside), (kappa, upward), (-kappa, True), evaluate=False)


def guard_component(x: sp.Matrix, i: int, kappa) -> sp.Matrix:
    """I_{i,n}(x) (Section II): x with mu_kappa applied to component i (1-based)."""
    y = sp.Matrix(x)
    y[i - 1] = mu_kappa(x[i - 1], kappa)
    return y


def guarded_thrust_direction(v_tran, theta_ref, psi_ref, kappa) -> sp.Matrix:
    """(13) v~_tran (3,) = I_{3,3}(Ry^T(theta_ref) Rz^T(psi_ref) v_tran)."""
    return guard_component(Ry(theta_ref).T * Rz(psi_ref).T * v_tran, 3, kappa)


def phi_ref(v_tran, theta_ref, psi_ref, kappa):
    """(12) phi_ref = -atan(v~_2 / v~_3), rad, in (-pi/2, pi/2); v~_3 != 0 by I_{3,3}."""
    vt = guarded_thrust_direction(v_tran, theta_ref, psi_ref, kappa)
    return -sp.atan(vt[1] / vt[2])


def rate_map(q) -> sp.Matrix:
    """blockdiag(1_3, Gamma^-1(q)) (6, 6): qddot to [v_dot; omega_dot] up to the Gamma_dot term."""
    return sp.diag(sp.eye(3), euler_rates_matrix_inv(q))


def beta_given(q, qdot, q_ref, qdot_ref, qddot_ref, a_hat, r_C, I, m, g, prop, J, KP, KD, kappa):
    """(18) v (6,) given the estimated term a_hat = Theta_bar^T Phi - w (6,), m/s², rad/s²
    (with w of (36) it is Theta_hat^T Phi): [inertial force (N); body moment about A (N m)].

    M_bar, f_bar are (3)-(5) with the estimates r_C, I; the propeller terms are
    known from measurements. I_{3,6} keeps the vertical force away from zero.
    """
    Gdot_w = euler_rates_matrix_dot(q, qdot) * body_rates(q, qdot)
    acc = (qddot_ref - sp.Matrix.vstack(sp.zeros(3, 1), Gdot_w)
           - KP * (q - q_ref) - KD * (qdot - qdot_ref) - a_hat)
    # M (B acc), not (M B) acc: a matrix-vector product less in the generated C
    v = mass_matrix(q, r_C, I, m) * (rate_map(q) * acc) - forcing(q, qdot, r_C, I, m, g, prop, J)
    return guard_component(v, 3, kappa)


def beta(q, qdot, q_ref, qdot_ref, qddot_ref, w, theta_bar, r_C, I, m, g, prop, J, KP, KD, kappa):
    """(18) v = beta (6,) in the paper's arguments: beta_given with a_hat = Theta_bar^T Phi(q, qdot) - w."""
    a_hat = theta_bar.T * regressor(q, qdot, m, g) - w
    return beta_given(q, qdot, q_ref, qdot_ref, qddot_ref, a_hat, r_C, I, m, g, prop, J, KP, KD, kappa)


def control_input(v, q_ref) -> sp.Matrix:
    """(14), (16): u = [u5, u1, u2, u3, u4] (5,) from v; [u5, ., u1] = R^T(q_ref) v_tran."""
    body = rotation(q_ref).T * v[0:3, 0]
    return sp.Matrix([body[0], body[2], v[3], v[4], v[5]])

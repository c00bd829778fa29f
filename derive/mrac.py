"""The adaptive laws: P of (40), h (38), V (39), eta (44), (46), (47) and RK4.

Errata 4: Theta_hat is (39, 6) and (46) reads
dTheta_hat/dt = Gamma [Phi eta - sigma |e^T P B|^p dTheta] / (1 + V);
(47) reads dTheta_hat/dt = Gamma [Phi e^T P B - sigma |e^T P B| Theta_hat].
The weight of dTheta in h is Gamma^-1, as in V, so that (46) cancels the cross
term of dV/dt exactly; tests/test_adaptive_laws.py::test_lyapunov_derivative_has_no_cross_term
checks dV/dt along (25).
Gamma = diag(gamma).
"""
from __future__ import annotations

import sympy as sp

from .symbols import N_PHI_TRAN


def reference_matrices(kp, kd):
    """A_ref (12, 12) and B (12, 6) of (25) for K_P = diag(kp), K_D = diag(kd)."""
    A = sp.Matrix.vstack(sp.Matrix.hstack(sp.zeros(6, 6), sp.eye(6)),
                         sp.Matrix.hstack(-sp.diag(*kp), -sp.diag(*kd)))
    B = sp.Matrix.vstack(sp.zeros(6, 6), sp.eye(6))
    return A, B


def lyapunov_axis(kp, kd, q_pos, q_vel) -> sp.Matrix:
    """P (2, 2) solving (40) for one axis: A = [[0, 1], [-kp, -kd]], Q_1 = diag(q_pos, q_vel)."""
    p12 = q_pos / (2 * kp)
    p22 = (p12 + q_vel / 2) / kd
    p11 = kp * p22 + kd * p12
    return sp.Matrix([[p11, p12], [p12, p22]])


def lyapunov_p(kp, kd, q1) -> sp.Matrix:
    """(40) P (12, 12) for diagonal K_P, K_D, Q_1 (q1 (12,) = [position weights; rate weights])."""
    P = sp.zeros(12, 12)
    for j in range(6):
        Pj = lyapunov_axis(kp[j], kd[j], q1[j], q1[6 + j])
        for a in range(2):
            for b in range(2):
                P[6 * a + j, 6 * b + j] = Pj[a, b]
    return P


def error_weight(e, P) -> sp.Matrix:
    """e^T P B (1, 6) = (P e)[6:12]^T."""
    return (P * e)[6:12, 0].T


def gain_weight(dtheta, gamma):
    """tr(dTheta^T Gamma^-1 dTheta) = sum_ij dTheta_ij² / gamma_i."""
    return sum(dtheta[i, j] ** 2 / gamma[i] for i in range(dtheta.shape[0]) for j in range(dtheta.shape[1]))


def constraint_h(e, dtheta, M, gamma, h_max):
    """(38) h = h_max - e^T M e - |dTheta|²_{F, Gamma^-1}."""
    return h_max - (e.T * M * e)[0, 0] - gain_weight(dtheta, gamma)


def barrier_v(e, dtheta, P, M, gamma, h_max):
    """(39) V = (e^T P e + tr(dTheta^T Gamma^-1 dTheta)) / h, defined where h > 0."""
    return ((e.T * P * e)[0, 0] + gain_weight(dtheta, gamma)) / constraint_h(e, dtheta, M, gamma, h_max)


def eta(e, dtheta, P, M, gamma, h_max) -> sp.Matrix:
    """(44) eta = e^T [P + V M] B (1, 6)."""
    V = barrier_v(e, dtheta, P, M, gamma, h_max)
    return ((P + V * M) * e)[6:12, 0].T


def norm(row: sp.Matrix):
    """Euclidean norm of a vector."""
    return sp.sqrt(sum(x ** 2 for x in row))


def adaptive_w(theta_hat, theta_bar, phi) -> sp.Matrix:
    """(36) w = -(Theta_hat - Theta_bar)^T Phi (6,), generalized acceleration."""
    return -(theta_hat - theta_bar).T * phi


def constrained_rhs(theta_hat, e, phi, theta_bar, P, M, gamma, h_max, sigma, p) -> sp.Matrix:
    """(46) dTheta_hat/dt (39, 6), constrained robust MRAC with the barrier V."""
    dtheta = theta_hat - theta_bar
    V = barrier_v(e, dtheta, P, M, gamma, h_max)
    inner = phi * eta(e, dtheta, P, M, gamma, h_max) - sigma * norm(error_weight(e, P)) ** p * dtheta
    return sp.diag(*gamma) * inner / (1 + V)


def emod_rhs(theta_hat, e, phi, P, gamma, sigma) -> sp.Matrix:
    """(47) dTheta_hat/dt (39, 6), the e-modification of MRAC."""
    ePB = error_weight(e, P)
    return sp.diag(*gamma) * (phi * ePB - sigma * norm(ePB) * theta_hat)


def rk4_step(f, x, dt):
    """One classic RK4 step of x' = f(x) over dt; returns (x_next, [the four stage states]).

    Works on any type with + and scalar * (SymPy or CasADi matrices): the code
    generator applies it to the CasADi form of (46) and (47).
    """
    s1 = x
    k1 = f(s1)
    s2 = x + dt / 2 * k1
    k2 = f(s2)
    s3 = x + dt / 2 * k2
    k3 = f(s3)
    s4 = x + dt * k3
    k4 = f(s4)
    return x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4), [s1, s2, s3, s4]


def step_invariants(e, P, M, sigma, p):
    """The parts of (46) that one RK4 step leaves fixed (e is sampled), for the structured C.

    Returns (ePe, eMe, a = e^T P B (1, 6), b = e^T M B (1, 6), c = sigma |e^T P B|^p):
    then eta = a + V b and (46) is, element by element,
    dTheta_ij = gamma_i (Phi_i eta_j - c dTheta_ij) / (1 + V),
    V = (ePe + s) / (h_max - eMe - s), s = sum_ij dTheta_ij² / gamma_i.
    cpp/tr_mrac_step.c writes these as loops (tr_mrac_step_invariants);
    tests/test_mrac_invariants.py evaluates this function over RK4 steps and
    checks the C against it, so the two cannot drift apart unnoticed.
    """
    a = error_weight(e, P)
    return ((e.T * P * e)[0, 0], (e.T * M * e)[0, 0], a, (M * e)[6:12, 0].T, sigma * norm(a) ** p)


def constrained_rhs_structured(theta_hat, e, phi, theta_bar, P, M, gamma, h_max, sigma, p) -> sp.Matrix:
    """(46) rebuilt from step_invariants; equal to constrained_rhs (tests/test_mrac_structured.py).

    This is the form cpp/tr_mrac_step.c evaluates with loops: 39 x 6 element
    updates around one scalar reduction s per RK4 stage.
    """
    ePe, eMe, a, b, c = step_invariants(e, P, M, sigma, p)
    d = theta_hat - theta_bar
    s = gain_weight(d, gamma)
    return structured_update(d, phi, a, b, c, gamma, barrier_of_weight(s, ePe, eMe, h_max))


def barrier_of_weight(s, ePe, eMe, h_max):
    """(39) V = (ePe + s) / (h_max - eMe - s) from the gain weight s (the step's only moving scalar)."""
    return (ePe + s) / (h_max - eMe - s)


def structured_update(d, phi, a, b, c, gamma, V) -> sp.Matrix:
    """(46) element by element at dTheta = d for a given V: gamma_i (Phi_i eta_j - c d_ij) / (1 + V),
    eta = a + V b (39, 6)."""
    eta_row = a + V * b
    return sp.Matrix(d.shape[0], d.shape[1],
                     lambda i, j: gamma[i] * (phi[i] * eta_row[j] - c * d[i, j]) / (1 + V))


def emod_invariants(e, P, sigma):
    """(47)'s fixed parts over a step: a = e^T P B (1, 6) and c = sigma |e^T P B|
    (tr_mrac_step_invariants' a and c_emod; tests/test_mrac_invariants.py)."""
    a = error_weight(e, P)
    return a, sigma * norm(a)


# ---------------------------------------------------------------------------------------------
# The span of one RK4 step under a uniform Gamma = gamma 1_39 (decision D-35)
# ---------------------------------------------------------------------------------------------
def span_mask(block: bool, rows: int, cols: int):
    """The 0/1 pattern (rows, cols) of the adapted entries: all, or with block the D-19 blocks
    (rows < N_PHI_TRAN in columns 0..2, the other rows in columns 3..5)."""
    return sp.Matrix(rows, cols, lambda i, j: 1 if not block or ((i < N_PHI_TRAN) == (j < 3)) else 0)


def span_basis(d0, phi, a, b, mask):
    """E0 = dTheta(t_k), E1 = mask o Phi a^T, E2 = mask o Phi b^T (each (39, 6)).

    Within one step of (46) e and Phi are held, so with Gamma = gamma 1 and dTheta zero off the
    mask (D-19) every stage state is c0 E0 + c1 E1 + c2 E2; (47) needs E0 = Theta_hat(t_k), E1."""
    rows, cols = d0.shape
    E1 = sp.Matrix(rows, cols, lambda i, j: mask[i, j] * phi[i] * a[j])
    E2 = sp.Matrix(rows, cols, lambda i, j: mask[i, j] * phi[i] * b[j])
    return d0, E1, E2


def span_element(c, basis):
    """sum_k c_k E_k."""
    out = c[0] * basis[0]
    for ck, Ek in zip(c[1:], basis[1:]):
        out = out + ck * Ek
    return out


def span_gram(basis, gamma):
    """G_kl = <E_k, E_l>_F / gamma (3, 3): the gain weight s of sum_k c_k E_k is c^T G c."""
    n = len(basis)
    return sp.Matrix(n, n, lambda k, l: sum(x * y for x, y in zip(basis[k], basis[l])) / gamma)


def span_weight(c, G):
    """s = c^T G c for the coordinates c (the gain weight tr(dTheta^T Gamma^-1 dTheta))."""
    n = len(c)
    return sum(c[k] * G[k, l] * c[l] for k in range(n) for l in range(n))


def span_rates_46(c, V, csig, gamma):
    """(46) in the span coordinates: dc/dt (3,) at c, where V is (39) at the gain weight s = c^T G c
    (barrier_of_weight). dTheta' = gamma (Phi (a + V b)^T - csig dTheta) / (1 + V) on the mask, so
    c0' = -gamma csig c0 / (1 + V), c1' = gamma (1 - csig c1) / (1 + V), c2' = gamma (V - csig c2) / (1 + V).
    The coefficient map of the step, written once: the C (cpp/tr_mrac_step.c, tr_mrac_span_rates_46)
    is its transcription, tests/test_mrac_span.py checks both. Plain arithmetic: works on SymPy
    expressions and on floats."""
    g = gamma / (1 + V)
    return [-g * csig * c[0], g * (1 - csig * c[1]), g * (V - csig * c[2])]


def span_rates_47(c, c_emod, gamma):
    """(47) in the coordinates of Theta_hat = c0 Theta_hat(t_k) + c1 mask o Phi a^T:
    c0' = -gamma c_emod c0, c1' = gamma (1 - c_emod c1) (linear, no barrier)."""
    return [-gamma * c_emod * c[0], gamma * (1 - c_emod * c[1])]


def emod_update(x, phi, a, c_emod, gamma) -> sp.Matrix:
    """(47) in its invariants (emod_invariants): gamma_i (Phi_i a_j - c_emod x_ij) (39, 6)."""
    return sp.Matrix(x.shape[0], x.shape[1], lambda i, j: gamma[i] * (phi[i] * a[j] - c_emod * x[i, j]))


def span_claim_46(d0, phi, a, b, csig, gamma, V, block, c):
    """The span claim of (46), as a residual: structured_update at the span element sum_k c_k E_k,
    masked as D-19 projects it, minus sum_k c_k' E_k with c' = span_rates_46(c, V), times (1 + V).

    Zero for every d0 (zero off the mask), Phi, a, b, csig, gamma, V and c when the claim holds,
    so it is checked with all of them symbols (tests/test_mrac_span.py). Also returns the Gram
    matrix G and the basis, for the companion identity gain_weight(sum c_k E_k) = c^T G c."""
    rows, cols = d0.shape
    mask = span_mask(block, rows, cols)
    basis = span_basis(d0.multiply_elementwise(mask), phi, a, b, mask)
    x = span_element(c, basis)
    rhs = structured_update(x, phi, a, b, csig, [gamma] * rows, V).multiply_elementwise(mask)
    rates = span_rates_46(c, V, csig, gamma)
    return (rhs - span_element(rates, basis)) * (1 + V), span_gram(basis, gamma), basis


def span_claim_47(theta0, phi, a, c_emod, gamma, block, c):
    """The span claim of (47): emod_update at sum_k c_k E_k (E0 = Theta_hat(t_k) on the mask,
    E1 = mask o Phi a^T), masked, minus sum_k c_k' E_k with c' = span_rates_47: zero for all symbols."""
    rows, cols = theta0.shape
    mask = span_mask(block, rows, cols)
    basis = span_basis(theta0.multiply_elementwise(mask), phi, a, a, mask)[:2]
    x = span_element(c, basis)
    rhs = emod_update(x, phi, a, c_emod, [gamma] * rows).multiply_elementwise(mask)
    return rhs - span_element(span_rates_47(c, c_emod, gamma), basis)

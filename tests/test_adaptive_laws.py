"""The adaptive laws (46), (47): signs, weights and reductions (errata 4, 6, 10).

dV/dt of the barrier Lyapunov function (39) along the error dynamics (25) with
(46) must equal [-e^T Q_1 e + V e^T (A^T M + M A) e - 2 sigma |e^T P B|^p |dTheta|_F^2] / h
(no cross term left): that fixes the sign of (46), its Gamma weighting and the
Gamma^-1 weight of dTheta in h.
"""
import numpy as np
import pytest
from sampling import mrac_point, regressor_vec

from tiltmrac import kernels

RNG_SEEDS = range(20)


def reference_matrix(kp, kd):
    A = np.zeros((12, 12))
    A[:6, 6:] = np.eye(6)
    A[6:, :6], A[6:, 6:] = -np.diag(kp), -np.diag(kd)
    return A


def laws_point(seed):
    rng = np.random.default_rng(seed)
    kp, kd, q1 = rng.uniform(1, 60, 6), rng.uniform(1, 10, 6), rng.uniform(0.5, 2, 12)
    P = kernels.lyapunov_p(kp, kd, q1)
    e, dtheta, _, M, gamma, h_max = mrac_point(rng)
    theta_bar = rng.uniform(-0.5, 0.5, (39, 6))
    return dict(kp=kp, kd=kd, q1=q1, P=P, e=e, theta_hat=theta_bar + dtheta, theta_bar=theta_bar,
                M=M, gamma=gamma, h_max=h_max, phi=regressor_vec(rng), sigma=rng.uniform(0, 1e-2),
                p=float(rng.integers(1, 4)))


def vdot_along_flow(s, rhs_sign=1.0, h_weight=None):
    """Central difference of V along (25) (Theta = Theta_bar, xi = 0) and (46)."""
    A = reference_matrix(s["kp"], s["kd"])
    w = kernels.adaptive_w(s["theta_hat"], s["theta_bar"], s["phi"])
    e_dot = A @ s["e"] + np.r_[np.zeros(6), w]
    th_dot = rhs_sign * kernels.mrac_rhs(s["theta_hat"], s["e"], s["phi"], s["theta_bar"], s["P"], s["M"],
                                         s["gamma"], s["h_max"], s["sigma"], s["p"])
    V = (lambda e, th: kernels.barrier_v(e, th - s["theta_bar"], s["P"], s["M"], s["gamma"], s["h_max"])) \
        if h_weight is None else (lambda e, th: barrier_v_printed_weight(s, e, th))
    eps = 1e-6
    return (V(s["e"] + eps * e_dot, s["theta_hat"] + eps * th_dot)
            - V(s["e"] - eps * e_dot, s["theta_hat"] - eps * th_dot)) / (2 * eps)


def barrier_v_printed_weight(s, e, th):
    """V with h weighted by Gamma (the printed |dTheta|_{F,Gamma}) instead of Gamma^-1."""
    d = th - s["theta_bar"]
    h = s["h_max"] - e @ s["M"] @ e - np.sum(s["gamma"][:, None] * d ** 2)
    return (e @ s["P"] @ e + np.sum(d ** 2 / s["gamma"][:, None])) / h


def vdot_predicted(s):
    A = reference_matrix(s["kp"], s["kd"])
    d = s["theta_hat"] - s["theta_bar"]
    e, M = s["e"], s["M"]
    h = kernels.constraint_h(e, d, M, s["gamma"], s["h_max"])
    V = kernels.barrier_v(e, d, s["P"], M, s["gamma"], s["h_max"])
    ePB = (s["P"] @ e)[6:]
    num = -e @ np.diag(s["q1"]) @ e + V * e @ (A.T @ M + M @ A) @ e \
        - 2 * s["sigma"] * np.linalg.norm(ePB) ** s["p"] * np.sum(d ** 2)
    return num / h


@pytest.mark.parametrize("seed", RNG_SEEDS)
def test_lyapunov_derivative_has_no_cross_term(seed):
    s = laws_point(seed)
    want = vdot_predicted(s)
    assert abs(vdot_along_flow(s) - want) < 1e-5 * max(1.0, abs(want))


def test_wrong_sign_or_weight_leaves_a_cross_term():
    """The check can fail: flipping (46) or weighting h by Gamma breaks the identity."""
    s = laws_point(0)
    s["gamma"] = np.full(39, 2.0)           # the flight-test Gamma = 2 * 1_39
    want = vdot_predicted(s)
    assert abs(vdot_along_flow(s, rhs_sign=-1.0) - want) > 1e-3 * abs(want)
    assert abs(vdot_along_flow(s, h_weight="printed") - want) > 1e-3 * abs(want)


def test_constrained_law_reduces_to_e_modification():
    """Before Theorem 5.2: with Theta_bar = 0, p = 1 and h_max -> inf, (46) becomes (47)."""
    s = laws_point(3)
    zero = np.zeros((39, 6))
    big = 1e14
    a = kernels.mrac_rhs(s["theta_hat"], s["e"], s["phi"], zero, s["P"], s["M"], s["gamma"], big, s["sigma"], 1.0)
    b = kernels.emod_rhs(s["theta_hat"], s["e"], s["phi"], s["P"], s["gamma"], s["sigma"])
    assert np.max(np.abs(a - b)) < 1e-9 * np.max(np.abs(b))


def test_rk4_is_fourth_order():
    """One fixed step of (46) against two half steps: the error falls by ~2^4 when dt halves."""
    s = laws_point(5)
    args = (s["e"], s["phi"], s["theta_bar"], s["P"], s["M"], s["gamma"], s["h_max"], s["sigma"], s["p"])

    def step(th, dt, n):
        for _ in range(n):
            th, _ = kernels.mrac_rk4(th, *args, dt / n)
        return th

    dt = 0.05
    ref = step(s["theta_hat"], dt, 64)
    e1 = np.max(np.abs(step(s["theta_hat"], dt, 1) - ref))
    e2 = np.max(np.abs(step(s["theta_hat"], dt, 2) - ref))
    assert 10 < e1 / e2 < 24, e1 / e2


def test_rk4_reports_a_step_across_the_barrier():
    """Errata 10: (46) is stiff near h = 0 and a fixed step can cross it; h_min says so."""
    s = laws_point(7)
    d = s["theta_hat"] - s["theta_bar"]
    h0 = kernels.constraint_h(s["e"], d, s["M"], s["gamma"], s["h_max"])
    _, h_min = kernels.mrac_rk4(s["theta_hat"], s["e"], s["phi"] * 1e3, s["theta_bar"], s["P"], s["M"],
                                s["gamma"], s["h_max"], s["sigma"], s["p"], 1.0)
    assert h0 > 0 and h_min < 0
    _, h_small = kernels.mrac_rk4(s["theta_hat"], s["e"], s["phi"], s["theta_bar"], s["P"], s["M"],
                                  s["gamma"], s["h_max"], s["sigma"], s["p"], 1e-4)
    assert 0 < h_small <= h0 + 1e-12


def test_theta_hat_has_234_states():
    """Errata 6: Theta_hat is 39 x 6."""
    s = laws_point(1)
    out = kernels.mrac_rhs(s["theta_hat"], s["e"], s["phi"], s["theta_bar"], s["P"], s["M"], s["gamma"],
                           s["h_max"], s["sigma"], s["p"])
    assert out.shape == (39, 6) and out.size == 234

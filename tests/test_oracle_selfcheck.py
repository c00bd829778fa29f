"""Self-checks of the NumPy oracle (tests/oracle/paper.py) against the paper's
own identities and the conventions; nothing else is imported."""
import pathlib
import sys

import numpy as np
import pytest

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))  # repo root
from tests.oracle import paper as P  # noqa: E402

RNG = np.random.default_rng(20240517)
G = 9.81


def rand_q(rng=RNG):
    return np.concatenate([rng.normal(size=3), rng.uniform(-1.0, 1.0, size=3)])


def rand_spd(n, rng=RNG):
    A = rng.normal(size=(n, n))
    return A @ A.T + n * np.eye(n)


def prop_state(t, rng_coeffs):
    """Smooth propeller trajectory (6,4) at time t from fixed coefficients."""
    a0, a1, w0, w1, th0 = rng_coeffs
    alpha = a0 + a1 * np.sin(t)
    alpha_d = a1 * np.cos(t)
    alpha_dd = -a1 * np.sin(t)
    Omega = th0 + w0 * t + 0.5 * w1 * t**2
    Omega_d = w0 + w1 * t
    Omega_dd = w1 * np.ones(4)
    return np.vstack([alpha, alpha_d, alpha_dd, Omega, Omega_d, Omega_dd])


COEFFS = (RNG.uniform(-0.5, 0.5, 4), RNG.uniform(-0.8, 0.8, 4),
          np.array([-300.0, 310.0, -290.0, 305.0]), RNG.uniform(-50, 50, 4),
          RNG.uniform(0, 2 * np.pi, 4))
JP = np.array([2e-6, 8e-5, 8.2e-5])


def test_mw_wm_identity():
    for n, m in [(3, 3), (3, 9), (4, 2), (1, 5)]:
        A = RNG.normal(size=(n, m))
        b = RNG.normal(size=m)
        assert P.M_W(b, n).shape == (n, n * m)
        assert P.W_M(A).shape == (n * m,)
        np.testing.assert_allclose(P.M_W(b, n) @ P.W_M(A), A @ b, atol=1e-12)


def test_rotation_and_gamma_kinematics():
    q = rand_q()
    qd = RNG.normal(size=6)
    R = P.rotation(q)
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.isclose(np.linalg.det(R), 1.0)
    # omega^x = R^T R_dot (body rates), by central differences along qdot
    eps = 1e-6
    Rd = (P.rotation(q + eps * qd) - P.rotation(q - eps * qd)) / (2 * eps)
    W = R.T @ Rd
    w = P.body_rates(q, qd)
    np.testing.assert_allclose(W, P.cross(w), atol=1e-7)
    np.testing.assert_allclose(P.euler_rates_matrix(q) @ w, qd[3:6], atol=1e-12)
    # Gamma_dot by central differences
    Gd = (P.euler_rates_matrix(q + eps * qd) - P.euler_rates_matrix(q - eps * qd)) / (2 * eps)
    np.testing.assert_allclose(P.euler_rates_matrix_dot(q, qd), Gd, atol=1e-7)


def test_theta_phi_reproduce_parametric_forces():
    """Proof of Th. 4.1: Theta^T Phi = [-m R w^x w^x r_C; -w^x I w - m g r_C^x R^T e3]."""
    q, qd = rand_q(), RNG.normal(size=6)
    r_C, I, m = RNG.normal(size=3) * 0.1, rand_spd(3), 2.3
    Th, Ph = P.theta(r_C, I), P.regressor(q, qd, m, G)
    assert Th.shape == (39, 6) and Ph.shape == (39,)
    R, w = P.rotation(q), P.body_rates(q, qd)
    wx = P.cross(w)
    expect = np.concatenate([-m * R @ wx @ wx @ r_C,
                             -wx @ I @ w - m * G * P.cross(r_C) @ R.T @ P.E3])
    np.testing.assert_allclose(Th.T @ Ph, expect, atol=1e-10)
    # block structure of Theta^T
    assert np.all(Th.T[:3, 9:] == 0) and np.all(Th.T[3:, :9] == 0)


def test_allocation_matrix_matches_geometry():
    """Printed Q (29) equals r_i x F + d_i kT T n_i with the conv. numbering."""
    Lx, Ly, Lz, kT = 0.2, 0.25, 0.05, 0.016
    r = P.prop_positions(Lx, Ly, Lz)
    d = [1, -1, 1, -1]
    Qg = np.zeros((5, 8))
    for i in range(4):
        for col, f in ((2 * i, P.E3), (2 * i + 1, P.E1)):   # z force, x force
            Qg[0:2, col] = [f[0], f[2]]
            Qg[2:5, col] = np.cross(r[i], f) + d[i] * kT * f
    np.testing.assert_allclose(P.allocation_matrix(Lx, Ly, Lz, kT), Qg, atol=1e-15)


@pytest.mark.parametrize("seed", range(5))
def test_theorem_4_2_exact(seed):
    rng = np.random.default_rng(seed)
    Lx, Ly, Lz, kT = 0.2, 0.25, 0.05, 0.016
    u = np.array([rng.normal(), 19.6 + rng.normal(), *rng.normal(size=3) * 0.3])
    T, a = P.allocate(u, Lx, Ly, Lz, kT, equal_tilt=False)
    Q = P.allocation_matrix(Lx, Ly, Lz, kT)
    assert np.all(T >= 0)
    np.testing.assert_allclose(Q @ P.tilt_matrix(a) @ T, u, atol=1e-10)


def test_theorem_4_3_is_projection_of_pinv():
    Lx, Ly, Lz, kT = 0.2, 0.25, 0.05, 0.016
    u = np.array([1.5, 19.6, 0.1, -0.2, 0.05])
    T, a = P.allocate(u, Lx, Ly, Lz, kT, equal_tilt=True)
    assert np.allclose(a, np.arctan2(u[0], u[1]))
    That = P.pinv_Q(P.allocation_matrix(Lx, Ly, Lz, kT)) @ u
    # (34) minimizes ||A(alpha) T - That|| (errata 11); A T = T ⊗ [c, s]
    A = P.tilt_matrix(a)
    np.testing.assert_allclose(A @ T, np.kron(T, [np.cos(a[0]), np.sin(a[0])]), atol=1e-14)
    Tls = np.linalg.lstsq(A, That, rcond=None)[0]
    np.testing.assert_allclose(T, Tls, atol=1e-12)


def test_allocate_bounded():
    Lx, Ly, Lz, kT, Tmax = 0.2, 0.25, 0.05, 0.016, 8.0
    Q = P.allocation_matrix(Lx, Ly, Lz, kT)
    # feasible u: realized by an equal-tilt interior thrust -> zero residual
    a0 = 0.1
    T0 = np.array([4.0, 5.0, 4.5, 5.5])
    u = Q @ P.tilt_matrix(np.full(4, a0)) @ T0
    T, a = P.allocate_bounded(u, Lx, Ly, Lz, kT, Tmax)
    np.testing.assert_allclose(a, a0, atol=1e-12)
    np.testing.assert_allclose(T, T0, atol=1e-8)
    # infeasible u: bounds hold, and KKT of the box-constrained LS holds
    u = np.array([0.5, 30.0, 2.0, -1.0, 0.3])
    T, a = P.allocate_bounded(u, Lx, Ly, Lz, kT, Tmax)
    assert np.all(T >= 0) and np.all(T <= Tmax)
    C = Q @ P.tilt_matrix(a)
    grad = C.T @ (C @ T - u)
    for Ti, gi in zip(T, grad):
        if 1e-9 < Ti < Tmax - 1e-9:
            assert abs(gi) < 1e-7
        elif Ti <= 1e-9:
            assert gi > -1e-7
        else:
            assert gi < 1e-7


def test_lyapunov_p():
    kp = np.array([4.0, 7.0, 5.5, 35, 20, 60])
    kd = np.array([2.2, 2.0, 3.0, 9.0, 4.5, 10])
    q1 = RNG.uniform(0.5, 2.0, 12)
    Pm = P.lyapunov_p(kp, kd, q1)
    A = P.A_ref(kp, kd)
    np.testing.assert_allclose(A.T @ Pm + Pm @ A + np.diag(q1), 0, atol=1e-10)
    np.testing.assert_allclose(Pm, Pm.T, atol=1e-14)
    assert np.all(np.linalg.eigvalsh(Pm) > 0)


def vehicle():
    m, r_C, I = P.vehicle_inertia(np.zeros(4), np.zeros(4), 1.8, np.array([0.01, 0.0, -0.02]),
                                  np.diag([0.02, 0.045, 0.03]), 0.05, JP, 0.2, 0.25, 0.05)
    return m, r_C, I


def test_vehicle_inertia_basic():
    m, r_C, I = vehicle()
    assert np.isclose(m, 2.0)
    np.testing.assert_allclose(r_C, (1.8 * np.array([0.01, 0, -0.02]) + 0.05 * 4 * np.array([0, 0, 0.05])) / 2.0)
    np.testing.assert_allclose(I, I.T)
    assert np.all(np.linalg.eigvalsh(I) > 0)


def test_rotor_terms_against_finite_differences():
    """rows 0+1 = d/dt sum I_Pi omega_Pi (in J); row 3 = (dI/dt) omega, with
    dI/dt from vehicle_inertia along the propeller trajectory."""
    q, qd = rand_q(), RNG.normal(size=6)
    t, eps = 0.3, 1e-6
    rt = P.rotor_terms(q, qd, prop_state(t, COEFFS), JP)
    assert rt.shape == (4, 3)

    def h_rel(s):
        pr = prop_state(s, COEFFS)
        return sum(P.prop_inertia(pr[0, i], pr[3, i], JP)
                   @ P.prop_omega(pr[0, i], pr[1, i], pr[4, i]) for i in range(4))

    def I_of(s):
        pr = prop_state(s, COEFFS)
        return P.vehicle_inertia(pr[0], pr[3], 1.8, np.zeros(3), np.eye(3) * 0.02,
                                 0.05, JP, 0.2, 0.25, 0.05)[2]

    def omega_P(s):
        pr = prop_state(s, COEFFS)
        return np.array([P.prop_omega(pr[0, i], pr[1, i], pr[4, i]) for i in range(4)])

    pr = prop_state(t, COEFFS)
    dwP = (omega_P(t + eps) - omega_P(t - eps)) / (2 * eps)
    for i in range(4):
        np.testing.assert_allclose(P.prop_omega_dot(pr[0, i], pr[1, i], pr[2, i], pr[4, i], pr[5, i]),
                                   dwP[i], rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(rt[0], sum(P.prop_inertia(pr[0, i], pr[3, i], JP) @ dwP[i]
                                          for i in range(4)), rtol=1e-6, atol=1e-9)
    dh = (h_rel(t + eps) - h_rel(t - eps)) / (2 * eps)
    np.testing.assert_allclose(rt[0] + rt[1], dh, rtol=1e-6, atol=1e-9)
    dI = (I_of(t + eps) - I_of(t - eps)) / (2 * eps)
    w = P.body_rates(q, qd)
    np.testing.assert_allclose(rt[3], dI @ w, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(rt[2], np.cross(w, h_rel(t)), atol=1e-12)


def test_dynamics_forces_structure():
    m, r_C, I = vehicle()
    q, qd = rand_q(), RNG.normal(size=6)
    pr = prop_state(0.7, COEFFS)
    f = P.dynamics_forces(q, qd, r_C, I, m, G, pr, JP)
    rt = P.rotor_terms(q, qd, pr, JP)
    f0 = P.dynamics_forces(q, qd, r_C, I, m, G, np.zeros((6, 4)), JP)
    # Theta^T Phi is f_dyn without gravity-on-A and without propeller terms
    ThPh = P.theta(r_C, I).T @ P.regressor(q, qd, m, G)
    np.testing.assert_allclose(f0, ThPh + np.r_[0, 0, -m * G, 0, 0, 0], atol=1e-10)
    np.testing.assert_allclose(f - f0, np.r_[0, 0, 0, -rt.sum(axis=0)], atol=1e-10)
    G6 = P.input_matrix(q)
    assert G6.shape == (6, 5)
    np.testing.assert_allclose(G6[:3, :2], P.rotation(q)[:, [0, 2]])


def test_hover_beta():
    m, r_C, I = vehicle()
    kp = np.array([4.0, 7.0, 5.5, 35, 20, 60])
    kd = np.array([2.2, 2.0, 3.0, 9.0, 4.5, 10])
    q = np.array([0.3, -0.2, 1.0, 0.0, 0.0, 0.4])
    z6 = np.zeros(6)
    pr = np.zeros((6, 4))
    pr[4] = [-300.0, 300.0, -300.0, 300.0]    # steady spin, no tilt motion
    args = dict(qdot=z6, q_ref=q, qdot_ref=z6, qddot_ref=z6, w=z6, g=G, prop=pr, J=JP,
                KP=np.diag(kp), KD=np.diag(kd), kappa=0.1)
    # r_C = 0: exactly [0, 0, m g, 0, 0, 0] whatever Theta_bar
    v = P.beta(q, theta_bar=P.theta(np.zeros(3), I), r_C=np.zeros(3), I=I, m=m, **args)
    np.testing.assert_allclose(v, [0, 0, m * G, 0, 0, 0], atol=1e-9)
    # Theta_bar = 0, r_C != 0: weight plus the static moment m g r_C x e3
    v = P.beta(q, theta_bar=np.zeros((39, 6)), r_C=r_C, I=I, m=m, **args)
    R = P.rotation(q)
    np.testing.assert_allclose(v, np.r_[0, 0, m * G, m * G * np.cross(r_C, R.T @ P.E3)], atol=1e-9)
    u = P.control_input(v, q)
    np.testing.assert_allclose(u[:2], [0.0, m * G], atol=1e-9)
    # I_{3,6}: zero vertical force is pushed to +kappa
    v = P.beta(q, theta_bar=np.zeros((39, 6)), r_C=np.zeros(3), I=I, m=m,
               **{**args, "g": 0.0})
    assert np.isclose(v[2], 0.1)


def test_phi_ref_and_control_input_roundtrip():
    for _ in range(5):
        phi, th, psi = RNG.uniform(-0.6, 0.6), RNG.uniform(-0.6, 0.6), RNG.uniform(0, 6)
        q_ref = np.r_[RNG.normal(size=3), phi, th, psi]
        u5, u1 = RNG.normal(), 15 + RNG.uniform(0, 10)
        v_tran = P.rotation(q_ref) @ np.array([u5, 0.0, u1])
        assert np.isclose(P.phi_ref(v_tran, th, psi, 0.1), phi, atol=1e-12)
        u = P.control_input(np.r_[v_tran, 1.0, 2.0, 3.0], q_ref)
        np.testing.assert_allclose(u, [u5, u1, 1.0, 2.0, 3.0], atol=1e-12)
    # I_{3,3}: zero vertical component -> kappa, sign(0) = +1
    assert np.isclose(P.phi_ref(np.array([0.0, 1.0, 0.0]), 0.0, 0.0, 0.5), -np.arctan(2.0))


def mrac_setup(rng=RNG):
    kp = np.array([4.0, 7.0, 5.5, 35, 20, 60])
    kd = np.array([2.2, 2.0, 3.0, 9.0, 4.5, 10])
    Pm = P.lyapunov_p(kp, kd, np.ones(12))
    e = rng.normal(size=12) * 0.3
    phi = rng.normal(size=39)
    tbar = rng.normal(size=(39, 6)) * 0.1
    that = tbar + rng.normal(size=(39, 6)) * 0.05
    gamma = rng.uniform(1.0, 3.0, 39)
    return kp, kd, Pm, e, phi, tbar, that, gamma


def test_barrier_quantities():
    kp, kd, Pm, e, phi, tbar, that, gamma = mrac_setup()
    M = np.eye(12)
    d = that - tbar
    h = P.constraint_h(e, d, M, gamma, 185.5)
    tr = np.sum(d**2 / gamma[:, None])
    assert np.isclose(h, 185.5 - e @ e - tr)
    V = P.barrier_v(e, d, Pm, M, gamma, 185.5)
    assert np.isclose(V, (e @ Pm @ e + tr) / h)
    np.testing.assert_allclose(P.eta(e, d, Pm, M, gamma, 185.5), ((Pm + V * M) @ e)[6:])
    np.testing.assert_allclose(P.adaptive_w(that, tbar, phi), -d.T @ phi)


def test_mrac_lyapunov_derivative_cancels_cross_term():
    """Along e_dot = A_ref e - B dTheta^T Phi (Theta_bar = Theta, xi = 0) and (46)
    with sigma = 0: dV/dt = [-e^T Q1 e + V e^T (A^T M + M A) e] / h."""
    kp, kd, Pm, e, phi, tbar, that, gamma = mrac_setup()
    M, hmax = np.eye(12), 185.5
    A, B = P.A_ref(kp, kd), P.B_mat()
    edot = A @ e - B @ (that - tbar).T @ phi
    thdot = P.mrac_rhs(that, e, phi, tbar, Pm, M, gamma, hmax, 0.0, 1)
    V = lambda s: P.barrier_v(e + s * edot, that + s * thdot - tbar, Pm, M, gamma, hmax)
    eps = 1e-6
    dV = (V(eps) - V(-eps)) / (2 * eps)
    h = P.constraint_h(e, that - tbar, M, gamma, hmax)
    expect = (-e @ e + V(0) * e @ (A.T @ M + M @ A) @ e) / h
    assert np.isclose(dV, expect, rtol=1e-6, atol=1e-9)


def test_mrac_reduces_to_emod():
    """Theta_bar = 0, p = 1, h_max -> inf: (46) -> (47)."""
    kp, kd, Pm, e, phi, _, that, gamma = mrac_setup()
    z = np.zeros((39, 6))
    a = P.mrac_rhs(that, e, phi, z, Pm, np.eye(12), gamma, 1e14, 0.3, 1)
    b = P.emod_rhs(that, e, phi, Pm, gamma, 0.3)
    np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-12)


def test_emod_rk4_against_closed_form():
    """With e, Phi fixed (47) is linear, dTheta/dt = Gamma(a - s Theta): exact exponential."""
    kp, kd, Pm, e, phi, _, that, gamma = mrac_setup()
    sigma, dt = 0.5, 1e-2
    ePB = (Pm @ e)[6:]
    n = np.linalg.norm(ePB)
    a = np.outer(phi, ePB)
    lam = gamma[:, None] * sigma * n
    exact = a / (sigma * n) + (that - a / (sigma * n)) * np.exp(-lam * dt)
    got = P.emod_rk4(that, e, phi, Pm, gamma, sigma, dt)
    err = np.max(np.abs(got - exact))
    assert err < 1e-8 * max(1.0, np.max(np.abs(exact)))
    # sigma = 0: constant right-hand side, RK4 exact
    got0 = P.emod_rk4(that, e, phi, Pm, gamma, 0.0, dt)
    np.testing.assert_allclose(got0, that + dt * gamma[:, None] * a, atol=1e-13)


def test_mrac_rk4_convergence_and_hmin():
    kp, kd, Pm, e, phi, tbar, that, gamma = mrac_setup()
    M, hmax, sigma, p = np.eye(12), 185.5, 1e-2, 1
    args = (e, phi, tbar, Pm, M, gamma, hmax, sigma, p)
    dt = 2e-2
    one, hmin = P.mrac_rk4(that, *args, dt)
    half, _ = P.mrac_rk4(that, *args, dt / 2)
    two, _ = P.mrac_rk4(half, *args, dt / 2)
    # local error O(dt^5): one step and two half steps agree closely
    assert np.max(np.abs(one - two)) < 1e-7
    # h_min: smallest h over the stage states, never above h at the start
    h0 = P.constraint_h(e, that - tbar, M, gamma, hmax)
    assert hmin <= h0 + 1e-12
    f = lambda th: P.mrac_rhs(th, *args)
    k1 = f(that)
    k2 = f(that + dt / 2 * k1)
    k3 = f(that + dt / 2 * k2)
    stages = [that, that + dt / 2 * k1, that + dt / 2 * k2, that + dt * k3]
    hs = [P.constraint_h(e, s - tbar, M, gamma, hmax) for s in stages]
    assert np.isclose(hmin, min(hs))

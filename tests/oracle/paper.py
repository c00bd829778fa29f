"""Independent NumPy transcription ("oracle") of Anderson, Marshall, L'Afflitto,
"Constrained Robust Model Reference Adaptive Control of a Tilt-Rotor Quadcopter
Pulling an Unmodeled Cart" (IEEE TAES).

Written from the paper's text, docs/paper-errata (shared notes) and
docs/conventions.md only; it shares no code with derive/ or generated/.
Function names, argument order and return shapes mirror docs/kernels.md.
No input validation: the oracle is called by tests with good data.

Equation numbers refer to the paper; "conv." to docs/conventions.md; "errata N"
to the shared errata note.
"""
import numpy as np
from scipy.linalg import solve_continuous_lyapunov
from scipy.optimize import lsq_linear

E1 = np.array([1.0, 0.0, 0.0])
E2 = np.array([0.0, 1.0, 0.0])
E3 = np.array([0.0, 0.0, 1.0])


# ----------------------------------------------------------------------------
# Notation (Section II) and operators (23), (24)
# ----------------------------------------------------------------------------
def cross(x):
    """Cross-product matrix x^x, with x^x y = x × y (Section II)."""
    return np.array([[0.0, -x[2], x[1]],
                     [x[2], 0.0, -x[0]],
                     [-x[1], x[0], 0.0]])


def M_W(b, n):
    """(23) as read by errata 2: M_W(b, n) = b^T ⊗ 1_n, shape (n, n*len(b))."""
    b = np.asarray(b, dtype=float).reshape(1, -1)
    return np.kron(b, np.eye(n))


def W_M(A):
    """(24): W_M(A) = vec(A), the columns of A stacked (Fortran order)."""
    return np.asarray(A, dtype=float).reshape(-1, order="F")


def mu_kappa(x, kappa):
    """mu_kappa of Section II; sign(0) = +1 (conv.); |x| <= kappa is guarded."""
    if abs(x) <= kappa:
        return kappa * (1.0 if x >= 0.0 else -1.0)
    return x


def I_in(x, i, kappa):
    """I_{i,n} of Section II: mu_kappa applied to component i (1-based) of x."""
    y = np.array(x, dtype=float)
    y[i - 1] = mu_kappa(y[i - 1], kappa)
    return y


def Rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def Ry(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def Rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


# ----------------------------------------------------------------------------
# Kinematics, Section III-A/B, (1)
# ----------------------------------------------------------------------------
def rotation(q):
    """R(q) = Rz(psi) Ry(theta) Rx(phi), body -> inertial (Section III-A)."""
    phi, theta, psi = q[3], q[4], q[5]
    return Rz(psi) @ Ry(theta) @ Rx(phi)


def euler_rates_matrix(q):
    """Gamma(q) printed under (1): qdot[3:6] = Gamma(q) omega."""
    phi, theta = q[3], q[4]
    sf, cf = np.sin(phi), np.cos(phi)
    tt, ct = np.tan(theta), np.cos(theta)
    return np.array([[1.0, sf * tt, cf * tt],
                     [0.0, cf, -sf],
                     [0.0, sf / ct, cf / ct]])


def euler_rates_matrix_dot(q, qdot):
    """dGamma/dt along qdot (used in (17), (18)); chain rule by hand:
    Gamma_dot = dGamma/dphi * phi_dot + dGamma/dtheta * theta_dot."""
    phi, theta = q[3], q[4]
    phid, thetad = qdot[3], qdot[4]
    sf, cf = np.sin(phi), np.cos(phi)
    st, ct, tt = np.sin(theta), np.cos(theta), np.tan(theta)
    sec2 = 1.0 / ct**2
    dG_dphi = np.array([[0.0, cf * tt, -sf * tt],
                        [0.0, -sf, -cf],
                        [0.0, cf / ct, -sf / ct]])
    dG_dtheta = np.array([[0.0, sf * sec2, cf * sec2],
                          [0.0, 0.0, 0.0],
                          [0.0, sf * st * sec2, cf * st * sec2]])
    return dG_dphi * phid + dG_dtheta * thetad


def body_rates(q, qdot):
    """omega = Gamma(q)^-1 qdot[3:6], from (1); body frame J."""
    return np.linalg.solve(euler_rates_matrix(q), np.asarray(qdot[3:6], dtype=float))


# ----------------------------------------------------------------------------
# Propellers (Section III-C is missing: built from conv. "Propellers")
# ----------------------------------------------------------------------------
def prop_positions(Lx, Ly, Lz):
    """r_1..r_4 in J, numbering of errata 7 / conv.; shape (4, 3)."""
    return np.array([[Lx, Ly, Lz], [-Lx, Ly, Lz], [-Lx, -Ly, Lz], [Lx, -Ly, Lz]],
                    dtype=float)


def prop_axis(alpha_i):
    """Spin axis n_i = Ry(alpha_i) e3 (conv.)."""
    return Ry(alpha_i) @ E3


def prop_inertia(alpha_i, Omega_i, J):
    """Central inertia of propeller i in J: R_Pi diag(J) R_Pi^T,
    R_Pi = Ry(alpha_i) Rz(Omega_i) (conv.)."""
    RP = Ry(alpha_i) @ Rz(Omega_i)
    return RP @ np.diag(J) @ RP.T


def prop_omega(alpha_i, alpha_d, Omega_d):
    """omega_Pi = alpha_dot e2 + Omega_dot n_i (conv.)."""
    return alpha_d * E2 + Omega_d * prop_axis(alpha_i)


def prop_omega_dot(alpha_i, alpha_d, alpha_dd, Omega_d, Omega_dd):
    """omega_dot_Pi = alpha_ddot e2 + Omega_ddot n_i + Omega_dot alpha_dot (e2 x n_i)."""
    n = prop_axis(alpha_i)
    return alpha_dd * E2 + Omega_dd * n + Omega_d * alpha_d * np.cross(E2, n)


def vehicle_inertia(alpha, Omega, m_f, r_f, I_f, m_p, J, Lx, Ly, Lz):
    """(7)-(11) replaced by conv. "The vehicle as one body about A":
    m = m_f + 4 m_p, r_C = (m_f r_f + m_p sum r_i)/m,
    I = I_f + m_f(|r_f|^2 1 - r_f r_f^T) + sum[I_Pi + m_p(|r_i|^2 1 - r_i r_i^T)].
    Returns (m, r_C (3,), I (3,3))."""
    r_f = np.asarray(r_f, dtype=float)
    r = prop_positions(Lx, Ly, Lz)
    m = m_f + 4.0 * m_p
    r_C = (m_f * r_f + m_p * r.sum(axis=0)) / m
    I = np.asarray(I_f, dtype=float) + m_f * (r_f @ r_f * np.eye(3) - np.outer(r_f, r_f))
    for i in range(4):
        I = I + prop_inertia(alpha[i], Omega[i], J) \
              + m_p * (r[i] @ r[i] * np.eye(3) - np.outer(r[i], r[i]))
    return m, r_C, I


def rotor_terms(q, qdot, prop, J):
    """Propeller terms of (5), rows:
    [sum I_Pi omega_dot_Pi, sum omega_Pi^x I_Pi omega_Pi,
     omega^x sum I_Pi omega_Pi, I_dot omega] with
    I_dot = sum(omega_Pi^x I_Pi - I_Pi omega_Pi^x) (conv.). Shape (4, 3)."""
    omega = body_rates(q, qdot)
    counter = np.zeros(3)
    tilt_gyro = np.zeros(3)
    h_rel = np.zeros(3)
    I_dot = np.zeros((3, 3))
    for i in range(4):
        a, ad, add, Om, Omd, Omdd = prop[:, i]
        IP = prop_inertia(a, Om, J)
        wP = prop_omega(a, ad, Omd)
        wPd = prop_omega_dot(a, ad, add, Omd, Omdd)
        counter += IP @ wPd
        tilt_gyro += cross(wP) @ IP @ wP
        h_rel += IP @ wP
        I_dot += cross(wP) @ IP - IP @ cross(wP)
    gyro = cross(omega) @ h_rel
    return np.vstack([counter, tilt_gyro, gyro, I_dot @ omega])


# ----------------------------------------------------------------------------
# Equations of motion (2)-(6)
# ----------------------------------------------------------------------------
def mass_matrix(q, r_C, I, m):
    """(3): [[m 1_3, -m R r_C^x], [m r_C^x R^T, I]]."""
    R = rotation(q)
    rx = cross(r_C)
    return np.block([[m * np.eye(3), -m * R @ rx],
                     [m * rx @ R.T, np.asarray(I, dtype=float)]])


def dynamics_forces(q, qdot, r_C, I, m, g, prop, J):
    """(4), (5) with r_C fixed in J (r_C_dot = r_C_ddot = 0):
    f_tran = -m R omega^x omega^x r_C - m g e3,
    f_rot  = -omega^x I omega - I_dot omega - sum[I_Pi omega_dot_Pi + omega_Pi^x I_Pi omega_Pi]
             - omega^x sum I_Pi omega_Pi - m g r_C^x R^T e3.  Shape (6,)."""
    R = rotation(q)
    w = body_rates(q, qdot)
    wx = cross(w)
    I = np.asarray(I, dtype=float)
    counter, tilt_gyro, gyro, Idot_w = rotor_terms(q, qdot, prop, J)
    f_tran = -m * R @ (wx @ wx @ r_C) - m * g * E3
    f_rot = (-wx @ I @ w - Idot_w - (counter + tilt_gyro) - gyro
             - m * g * cross(r_C) @ R.T @ E3)
    return np.concatenate([f_tran, f_rot])


def input_matrix(q):
    """(6): G = [[R [e1 e3], 0_3x3], [0_3x2, 1_3]], shape (6, 5)."""
    R = rotation(q)
    return np.block([[R @ np.column_stack([E1, E3]), np.zeros((3, 3))],
                     [np.zeros((3, 2)), np.eye(3)]])


# ----------------------------------------------------------------------------
# Regressor and parameters (19)-(24)
# ----------------------------------------------------------------------------
def regressor(q, qdot, m, g):
    """Phi = [Phi_tran (9); Phi_rot (30)], (21), (22):
    Phi_tran = -m W_M(R omega^x omega^x),
    Phi_rot  = [-W_M(omega^x M_W(omega, 3)) (27); -m g R^T e3 (3)]."""
    R = rotation(q)
    w = body_rates(q, qdot)
    wx = cross(w)
    phi_tran = -m * W_M(R @ wx @ wx)
    phi_rot = np.concatenate([-W_M(wx @ M_W(w, 3)), -m * g * (E3 @ R)])
    return np.concatenate([phi_tran, phi_rot])


def theta(r_C, I):
    """Theta (39, 6), Theta^T = [[Theta_tran, 0_3x30], [0_3x9, Theta_rot]] with
    Theta_tran = M_W(r_C, 3) (19), Theta_rot = [M_W(W_M(I), 3), r_C^x] (20)
    (errata 3: r_C^x, not r_C^T)."""
    th_tran = M_W(r_C, 3)                                   # 3 x 9
    th_rot = np.hstack([M_W(W_M(I), 3), cross(r_C)])        # 3 x 30
    ThetaT = np.block([[th_tran, np.zeros((3, 30))],
                       [np.zeros((3, 9)), th_rot]])
    return ThetaT.T


# ----------------------------------------------------------------------------
# Control (12)-(18)
# ----------------------------------------------------------------------------
def phi_ref(v_tran, theta_ref, psi_ref, kappa):
    """(12), (13): v~ = I_{3,3}(Ry^T(theta_ref) Rz^T(psi_ref) v_tran),
    phi_ref = -atan(v~_2 / v~_3) (single-argument atan, conv.)."""
    vt = I_in(Ry(theta_ref).T @ Rz(psi_ref).T @ np.asarray(v_tran, dtype=float), 3, kappa)
    return float(-np.arctan(vt[1] / vt[2]))


def beta(q, qdot, q_ref, qdot_ref, qddot_ref, w, theta_bar, r_C, I, m, g, prop, J,
         KP, KD, kappa):
    """(18) with errata 5: v = I_{3,6}( Mbar blockdiag(1_3, Gamma^-1)
    [qddot_ref - [0; Gamma_dot omega] - KP (q - q_ref) - KD (qdot - qdot_ref)
     - Theta_bar^T Phi + w] - fbar_dyn ), Mbar, fbar_dyn = (3)-(5) with r_C, I."""
    a_hat = theta_bar.T @ regressor(q, qdot, m, g) - w
    return beta_given(q, qdot, q_ref, qdot_ref, qddot_ref, a_hat, r_C, I, m, g, prop, J, KP, KD, kappa)


def beta_given(q, qdot, q_ref, qdot_ref, qddot_ref, a_hat, r_C, I, m, g, prop, J, KP, KD, kappa):
    """(18) with the bracket's estimated term a_hat = Theta_bar^T Phi - w given (6,)."""
    q = np.asarray(q, dtype=float)
    qdot = np.asarray(qdot, dtype=float)
    Gam = euler_rates_matrix(q)
    Gam_dot = euler_rates_matrix_dot(q, qdot)
    omega = body_rates(q, qdot)
    Mbar = mass_matrix(q, r_C, I, m)
    fbar = dynamics_forces(q, qdot, r_C, I, m, g, prop, J)
    blk = np.block([[np.eye(3), np.zeros((3, 3))],
                    [np.zeros((3, 3)), np.linalg.inv(Gam)]])
    bracket = (qddot_ref - np.concatenate([np.zeros(3), Gam_dot @ omega])
               - KP @ (q - q_ref) - KD @ (qdot - qdot_ref) - a_hat)
    return I_in(Mbar @ blk @ bracket - fbar, 3, kappa)


def control_input(v, q_ref):
    """(14), (16): u5 = e1^T R(q_ref)^T v[0:3], u1 = e3^T R(q_ref)^T v[0:3],
    u = [u5, u1, v[3], v[4], v[5]]."""
    RT = rotation(q_ref).T
    vt = np.asarray(v[0:3], dtype=float)
    return np.concatenate([[E1 @ RT @ vt, E3 @ RT @ vt], np.asarray(v[3:6], dtype=float)])


# ----------------------------------------------------------------------------
# Allocation (27)-(35)
# ----------------------------------------------------------------------------
def allocation_matrix(Lx, Ly, Lz, kT):
    """Q of (29), typed as printed; shape (5, 8)."""
    return np.array([
        [0.0, 1.0, 0.0, 1.0, 0.0, 1.0, 0.0, 1.0],
        [1.0, 0.0, 1.0, 0.0, 1.0, 0.0, 1.0, 0.0],
        [Ly, kT, Ly, -kT, -Ly, kT, -Ly, -kT],
        [-Lx, Lz, Lx, Lz, Lx, Lz, -Lx, Lz],
        [kT, -Ly, -kT, -Ly, kT, Ly, -kT, Ly],
    ], dtype=float)


def tilt_matrix(alpha):
    """A(alpha) (8, 4) of (29): row 2i-1 (1-based) cos alpha_i, row 2i sin alpha_i."""
    A = np.zeros((8, 4))
    for i in range(4):
        A[2 * i, i] = np.cos(alpha[i])
        A[2 * i + 1, i] = np.sin(alpha[i])
    return A


def pinv_Q(Q):
    """Q^+ = Q^T (Q Q^T)^-1 (text before (30))."""
    return Q.T @ np.linalg.inv(Q @ Q.T)


def allocate(u, Lx, Ly, Lz, kT, equal_tilt):
    """Theorem 4.2 ((30)-(32)) or, if equal_tilt, Theorem 4.3 ((34), (35)),
    with the two-argument arctangent (errata 10). Returns (T (4,), alpha (4,))."""
    u = np.asarray(u, dtype=float)
    That = pinv_Q(allocation_matrix(Lx, Ly, Lz, kT)) @ u          # (30)
    Tz, Tx = That[0::2], That[1::2]                                # T_hat_{2i-1}, T_hat_{2i}
    if not equal_tilt:
        T = np.sqrt(Tz**2 + Tx**2)                                 # (31)
        alpha = np.arctan2(Tx, Tz)                                 # (32)
    else:
        alpha = np.full(4, np.arctan2(u[0], u[1]))                 # (35)
        T = Tz * np.cos(alpha) + Tx * np.sin(alpha)                # (34)
    return T, alpha


def allocate_bounded(u, Lx, Ly, Lz, kT, T_max):
    """Errata 11: equal tilt alpha = atan2(u5, u1) and
    T = argmin ||Q A(alpha) T - u|| s.t. 0 <= T <= T_max (bounded least squares).
    Returns (T (4,), alpha (4,))."""
    u = np.asarray(u, dtype=float)
    alpha = np.full(4, np.arctan2(u[0], u[1]))
    C = allocation_matrix(Lx, Ly, Lz, kT) @ tilt_matrix(alpha)
    res = lsq_linear(C, u, bounds=(0.0, T_max), method="bvls", tol=1e-14)
    return np.clip(res.x, 0.0, T_max), alpha


# ----------------------------------------------------------------------------
# Robust MRAC (25), (36)-(47)
# ----------------------------------------------------------------------------
def A_ref(kp, kd):
    """A_ref of (25): [[0_6, 1_6], [-K_P, -K_D]]."""
    return np.block([[np.zeros((6, 6)), np.eye(6)],
                     [-np.diag(kp), -np.diag(kd)]])


def B_mat():
    """B of (25): [0_6x6; 1_6]."""
    return np.vstack([np.zeros((6, 6)), np.eye(6)])


def lyapunov_p(kp, kd, q1):
    """P of (40): 0 = A_ref^T P + P A_ref + Q_1, Q_1 = diag(q1)."""
    A = A_ref(kp, kd)
    P = solve_continuous_lyapunov(A.T, -np.diag(q1))
    return 0.5 * (P + P.T)


def _weighted_trace(dtheta, gamma):
    """tr(dTheta^T Gamma^-1 dTheta), Gamma = diag(gamma)."""
    return float(np.trace(dtheta.T @ np.linalg.inv(np.diag(gamma)) @ dtheta))


def constraint_h(e, dtheta, M, gamma, h_max):
    """(38) as fixed by conv./errata 4: h = h_max - e^T M e - tr(dTheta^T Gamma^-1 dTheta)."""
    return float(h_max - e @ M @ e - _weighted_trace(dtheta, gamma))


def barrier_v(e, dtheta, P, M, gamma, h_max):
    """(39): V = (e^T P e + tr(dTheta^T Gamma^-1 dTheta)) / h."""
    return float((e @ P @ e + _weighted_trace(dtheta, gamma))
                 / constraint_h(e, dtheta, M, gamma, h_max))


def eta(e, dtheta, P, M, gamma, h_max):
    """(44): eta = e^T (P + V M) B, shape (6,)."""
    V = barrier_v(e, dtheta, P, M, gamma, h_max)
    return e @ (P + V * M) @ B_mat()


def adaptive_w(theta_hat, theta_bar, phi):
    """(36): w = -(Theta_hat - Theta_bar)^T Phi, shape (6,)."""
    return -(theta_hat - theta_bar).T @ phi


def mrac_rhs(theta_hat, e, phi, theta_bar, P, M, gamma, h_max, sigma, p):
    """(46) as read by errata 4:
    dTheta_hat/dt = Gamma [Phi eta - sigma ||e^T P B||^p dTheta] / (1 + V)."""
    dth = theta_hat - theta_bar
    Gam = np.diag(gamma)
    V = barrier_v(e, dth, P, M, gamma, h_max)
    et = eta(e, dth, P, M, gamma, h_max)
    ePB = e @ P @ B_mat()
    return Gam @ (np.outer(phi, et) - sigma * np.linalg.norm(ePB) ** p * dth) / (1.0 + V)


def emod_rhs(theta_hat, e, phi, P, gamma, sigma):
    """(47): dTheta_hat/dt = Gamma [Phi e^T P B - sigma ||e^T P B|| Theta_hat]."""
    ePB = e @ P @ B_mat()
    return np.diag(gamma) @ (np.outer(phi, ePB) - sigma * np.linalg.norm(ePB) * theta_hat)


def _rk4(f, x, dt):
    """Classic RK4 step; returns (x_next, the four stage states)."""
    s1 = x
    k1 = f(s1)
    s2 = x + 0.5 * dt * k1
    k2 = f(s2)
    s3 = x + 0.5 * dt * k2
    k3 = f(s3)
    s4 = x + dt * k3
    k4 = f(s4)
    return x + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4), (s1, s2, s3, s4)


def mrac_rk4(theta_hat, e, phi, theta_bar, P, M, gamma, h_max, sigma, p, dt):
    """One RK4 step of (46), e and Phi held fixed (conv.).
    Returns (Theta_hat (39,6), h_min): h_min = min h over the four stage states."""
    f = lambda th: mrac_rhs(th, e, phi, theta_bar, P, M, gamma, h_max, sigma, p)
    nxt, stages = _rk4(f, np.asarray(theta_hat, dtype=float), dt)
    h_min = min(constraint_h(e, s - theta_bar, M, gamma, h_max) for s in stages)
    return nxt, float(h_min)


def emod_rk4(theta_hat, e, phi, P, gamma, sigma, dt):
    """One RK4 step of (47), e and Phi held fixed (conv.). Returns Theta_hat (39,6)."""
    f = lambda th: emod_rhs(th, e, phi, P, gamma, sigma)
    nxt, _ = _rk4(f, np.asarray(theta_hat, dtype=float), dt)
    return nxt

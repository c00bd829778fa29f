"""Random points over the whole domain of every kernel, for the cross-checks.

Domain (issue: |phi|, |theta| up to 85 deg, any psi, body rates up to 10 rad/s,
tilts ±90 deg, arbitrary r_C and positive-definite I). Each sampler returns the
argument tuple of the kernel of the same name in docs/kernels.md.
"""
from __future__ import annotations

import numpy as np

DEG = np.pi / 180


def spd(rng, n, scale=1.0, floor=0.1):
    """Random symmetric positive-definite (n, n) matrix."""
    A = rng.normal(size=(n, n))
    return scale * (A @ A.T / n + floor * np.eye(n))


def gamma_matrix(q):
    phi, th = q[3], q[4]
    s, c, t = np.sin, np.cos, np.tan
    return np.array([[1, s(phi) * t(th), c(phi) * t(th)], [0, c(phi), -s(phi)],
                     [0, s(phi) / c(th), c(phi) / c(th)]])


def pose(rng):
    return np.r_[rng.uniform(-10, 10, 3), rng.uniform(-85, 85, 2) * DEG, rng.uniform(0, 2 * np.pi)]


def pose_rate(rng, q):
    """qdot with body rates up to 10 rad/s (qdot[3:6] = Gamma(q) omega)."""
    omega = rng.uniform(-10, 10, 3)
    return np.r_[rng.uniform(-5, 5, 3), gamma_matrix(q) @ omega]


def propellers(rng):
    spin = np.array([-1, 1, -1, 1]) * rng.uniform(100, 1000, 4)
    return np.vstack([rng.uniform(-90, 90, 4) * DEG, rng.uniform(-5, 5, 4), rng.uniform(-50, 50, 4),
                      rng.uniform(0, 2 * np.pi, 4), spin, rng.uniform(-500, 500, 4)])


def prop_inertia(rng):
    return np.array([rng.uniform(1e-7, 2e-6), rng.uniform(1e-5, 6e-5), rng.uniform(1e-5, 6e-5)])


def geometry(rng):
    return (rng.uniform(0.1, 0.4), rng.uniform(0.1, 0.4), rng.uniform(0.0, 0.1), rng.uniform(0.005, 0.05))


def mass(rng):
    return rng.uniform(0.5, 10.0)


def mrac_point(rng):
    """(e, dtheta, P, M, gamma, h_max) with h in [0.2, 0.8] h_max."""
    e = rng.uniform(-0.5, 0.5, 12)
    dtheta = rng.uniform(-0.3, 0.3, (39, 6))
    kp, kd, q1 = rng.uniform(1, 60, 6), rng.uniform(1, 10, 6), rng.uniform(0.5, 2, 12)
    from oracle import paper
    P = paper.lyapunov_p(kp, kd, q1)
    M = spd(rng, 12, 1.0)
    gamma = rng.uniform(0.5, 5, 39)
    used = e @ M @ e + np.sum(dtheta ** 2 / gamma[:, None])
    h_max = used / rng.uniform(0.2, 0.8)
    return e, dtheta, P, M, gamma, h_max


def regressor_vec(rng):
    return rng.uniform(-20, 20, 39)


def sample(name: str, rng):
    """Arguments for kernel `name` at one random point."""
    q = pose(rng)
    qd = pose_rate(rng, q)
    if name in ("rotation", "euler_rates_matrix", "input_matrix"):
        return (q,)
    if name in ("euler_rates_matrix_dot", "body_rates"):
        return (q, qd)
    if name == "mass_matrix":
        return (q, rng.uniform(-0.2, 0.2, 3), spd(rng, 3, 0.05), mass(rng))
    if name == "vehicle_inertia":
        return (rng.uniform(-90, 90, 4) * DEG, rng.uniform(0, 2 * np.pi, 4), rng.uniform(0.5, 8),
                rng.uniform(-0.1, 0.1, 3), spd(rng, 3, 0.03), rng.uniform(0.005, 0.05), prop_inertia(rng),
                *geometry(rng)[:3])
    if name == "rotor_terms":
        return (q, qd, propellers(rng), prop_inertia(rng))
    if name == "dynamics_forces":
        return (q, qd, rng.uniform(-0.2, 0.2, 3), spd(rng, 3, 0.05), mass(rng), rng.uniform(9.7, 9.9),
                propellers(rng), prop_inertia(rng))
    if name == "regressor":
        return (q, qd, mass(rng), rng.uniform(9.7, 9.9))
    if name == "theta":
        return (rng.uniform(-0.2, 0.2, 3), spd(rng, 3, 0.05))
    if name == "phi_ref":
        v = rng.uniform(-30, 30, 3)
        if rng.uniform() < 0.2:
            v[2] = rng.uniform(-0.05, 0.05)  # exercise the mu_kappa guard
        return (v, rng.uniform(-85, 85) * DEG, rng.uniform(0, 2 * np.pi), rng.uniform(0.01, 1.0))
    if name == "beta":
        q_ref = pose(rng)
        return (q, qd, q_ref, pose_rate(rng, q_ref), rng.uniform(-5, 5, 6), rng.uniform(-5, 5, 6),
                rng.uniform(-0.5, 0.5, (39, 6)), rng.uniform(-0.2, 0.2, 3), spd(rng, 3, 0.05), mass(rng),
                rng.uniform(9.7, 9.9), propellers(rng), prop_inertia(rng), spd(rng, 6, 20), spd(rng, 6, 5),
                rng.uniform(0.01, 1.0))
    if name == "beta_given":
        # beta's domain, with a_hat = Theta_bar^T Phi - w as the control step forms it
        from oracle import paper
        args = sample("beta", rng)
        (q, qd, q_ref, qd_ref, qdd_ref, w, theta_bar), rest = args[:7], args[7:]
        a_hat = theta_bar.T @ paper.regressor(q, qd, rest[2], rest[3]) - w
        return (q, qd, q_ref, qd_ref, qdd_ref, a_hat, *rest)
    if name == "control_input":
        return (rng.uniform(-30, 30, 6), pose(rng))
    if name == "allocation_matrix":
        return geometry(rng)
    if name == "allocate":
        return (allocation_input(rng), *geometry(rng), bool(rng.uniform() < 0.5))
    if name == "allocate_bounded":
        return (allocation_input(rng), *geometry(rng), rng.uniform(5, 30))
    if name == "lyapunov_p":
        return (rng.uniform(1, 60, 6), rng.uniform(1, 10, 6), rng.uniform(0.5, 2, 12))
    e, dth, P, M, gamma, h_max = mrac_point(rng)
    if name == "constraint_h":
        return (e, dth, M, gamma, h_max)
    if name in ("barrier_v", "eta"):
        return (e, dth, P, M, gamma, h_max)
    theta_bar = rng.uniform(-0.5, 0.5, (39, 6))
    phi = regressor_vec(rng)
    sigma, p, dt = rng.uniform(1e-6, 1e-2), float(rng.integers(1, 4)), rng.uniform(1e-3, 1e-2)
    if name == "adaptive_w":
        return (theta_bar + dth, theta_bar, phi)
    if name == "mrac_rhs":
        return (theta_bar + dth, e, phi, theta_bar, P, M, gamma, h_max, sigma, p)
    if name == "mrac_rk4":
        return (theta_bar + dth, e, phi, theta_bar, P, M, gamma, h_max, sigma, p, dt)
    if name == "emod_rhs":
        return (dth, e, phi, P, gamma, sigma)
    if name == "emod_rk4":
        return (dth, e, phi, P, gamma, sigma, dt)
    raise KeyError(name)


def allocation_input(rng):
    return np.r_[rng.uniform(-10, 10), rng.uniform(0, 40), rng.uniform(-2, 2, 3)]


KERNEL_NAMES = ("rotation", "euler_rates_matrix", "euler_rates_matrix_dot", "body_rates", "mass_matrix",
                "vehicle_inertia", "rotor_terms", "dynamics_forces", "input_matrix", "regressor", "theta",
                "phi_ref", "beta", "beta_given", "control_input", "allocation_matrix", "allocate", "allocate_bounded",
                "lyapunov_p", "constraint_h", "barrier_v", "eta", "adaptive_w", "mrac_rhs", "emod_rhs",
                "mrac_rk4", "emod_rk4")

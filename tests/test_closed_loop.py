"""The closed loop of beta (18) with the plant (17): the form (25) and its units (errata 5).

With v = beta, (17) gives
  e_ddot = -K_P e - K_D e_dot + w - Theta_bar^T Phi + xi_dyn,
  xi_dyn = (M_bar B_q)^-1 [Delta f - Delta M B_q (q_ddot - [0; Gamma_dot omega])],
B_q = blockdiag(1, Gamma^-1): w and Theta^T Phi are generalized accelerations.
The printed (26) lacks the Gamma_dot omega part of the Delta M term.
"""
import numpy as np
import pytest
from sampling import pose, pose_rate, prop_inertia, propellers, spd

from tiltmrac import kernels


def rate_map(q):
    B = np.eye(6)
    B[3:, 3:] = np.linalg.inv(kernels.euler_rates_matrix(q))
    return B


def scenario(seed, same_attitude=True):
    rng = np.random.default_rng(seed)
    q = pose(rng)
    q_ref = q.copy()
    q_ref[:3] += rng.uniform(-0.5, 0.5, 3)
    if not same_attitude:
        q_ref[3:] += rng.uniform(-0.1, 0.1, 3)
    m, g = 2.0, 9.81
    s = dict(q=q, qdot=pose_rate(rng, q), q_ref=q_ref, qdot_ref=pose_rate(rng, q_ref),
             qddot_ref=rng.uniform(-2, 2, 6), w=rng.uniform(-1, 1, 6), theta_bar=rng.uniform(-0.2, 0.2, (39, 6)),
             r_C=rng.uniform(-0.05, 0.05, 3), I=spd(rng, 3, 0.03), m=m, g=g, prop=propellers(rng),
             J=prop_inertia(rng), KP=np.diag([4.0, 7.0, 5.5, 35, 20, 60]), KD=np.diag([2.2, 2.0, 3.0, 9.0, 4.5, 10]),
             kappa=1e-3)
    s["v"] = control(s)
    return s


def control(s):
    """v = beta (18) at scenario s."""
    return kernels.beta(*[s[k] for k in ("q", "qdot", "q_ref", "qdot_ref", "qddot_ref", "w", "theta_bar", "r_C",
                                         "I", "m", "g", "prop", "J", "KP", "KD", "kappa")])


def plant_qddot(s, r_C, I, v):
    """(17) solved for q_ddot with v as the input and Delta G u = 0."""
    q, qd = s["q"], s["qdot"]
    M = kernels.mass_matrix(q, r_C, I, s["m"])
    f = kernels.dynamics_forces(q, qd, r_C, I, s["m"], s["g"], s["prop"], s["J"])
    gdot_w = np.r_[np.zeros(3), kernels.euler_rates_matrix_dot(q, qd) @ kernels.body_rates(q, qd)]
    B = rate_map(q)
    return np.linalg.solve(M @ B, f + M @ B @ gdot_w + v), gdot_w


def error_accel_model(s):
    """-K_P e - K_D e_dot + w - Theta_bar^T Phi."""
    phi = kernels.regressor(s["q"], s["qdot"], s["m"], s["g"])
    return (-s["KP"] @ (s["q"] - s["q_ref"]) - s["KD"] @ (s["qdot"] - s["qdot_ref"]) + s["w"]
            - s["theta_bar"].T @ phi)


@pytest.mark.parametrize("seed", range(10))
def test_known_model_is_feedback_linearized(seed):
    s = scenario(seed)
    assert abs(s["v"][2]) > s["kappa"]
    qdd, _ = plant_qddot(s, s["r_C"], s["I"], s["v"])
    want = error_accel_model(s)
    assert np.allclose(qdd - s["qddot_ref"], want, rtol=0, atol=1e-9 * np.max(np.abs(want)))


@pytest.mark.parametrize("seed", range(10))
def test_parametric_error_enters_as_xi(seed):
    s = scenario(seed)
    rng = np.random.default_rng(100 + seed)
    r_true, I_true = s["r_C"] + rng.uniform(-0.03, 0.03, 3), s["I"] + spd(rng, 3, 0.01)
    qdd, gdot_w = plant_qddot(s, r_true, I_true, s["v"])
    q, qd, B = s["q"], s["qdot"], rate_map(s["q"])
    M_bar = kernels.mass_matrix(q, s["r_C"], s["I"], s["m"])
    dM = kernels.mass_matrix(q, r_true, I_true, s["m"]) - M_bar
    df = (kernels.dynamics_forces(q, qd, r_true, I_true, s["m"], s["g"], s["prop"], s["J"])
          - kernels.dynamics_forces(q, qd, s["r_C"], s["I"], s["m"], s["g"], s["prop"], s["J"]))
    xi = np.linalg.solve(M_bar @ B, df - dM @ B @ (qdd - gdot_w))
    lhs = qdd - s["qddot_ref"]
    assert np.allclose(lhs, error_accel_model(s) + xi, rtol=0, atol=1e-9 * np.max(np.abs(lhs)))
    xi_printed = np.linalg.solve(M_bar @ B, df - dM @ B @ qdd)   # (26) as printed
    assert np.max(np.abs(lhs - error_accel_model(s) - xi_printed)) > 1e-6 * np.max(np.abs(lhs))


def test_matched_acceleration_uncertainty_is_cancelled_by_theta_bar():
    """(25) with Theta_bar = Theta and w = 0 gives e_ddot = -K_P e - K_D e_dot: the matched
    uncertainty Theta^T Phi is an acceleration, entering the plant as M_bar B_q Theta^T Phi."""
    s = scenario(3)
    s["w"] = np.zeros(6)
    s["v"] = control(s)
    theta_true = s["theta_bar"]
    phi = kernels.regressor(s["q"], s["qdot"], s["m"], s["g"])
    M_bar = kernels.mass_matrix(s["q"], s["r_C"], s["I"], s["m"])
    matched = M_bar @ rate_map(s["q"]) @ (theta_true.T @ phi)
    qdd, _ = plant_qddot(s, s["r_C"], s["I"], s["v"] + matched)
    pd = -s["KP"] @ (s["q"] - s["q_ref"]) - s["KD"] @ (s["qdot"] - s["qdot_ref"])
    assert np.allclose(qdd - s["qddot_ref"], pd, rtol=0, atol=1e-9 * np.max(np.abs(pd)))


HOVER = dict(q=np.array([0, 0, 1.0, 0, 0, 0]), qdot=np.zeros(6), qddot_ref=np.zeros(6), w=np.zeros(6),
             theta_bar=np.zeros((39, 6)), r_C=np.zeros(3), I=np.diag([0.0208, 0.0468, 0.0303]), g=9.81,
             prop=np.zeros((6, 4)), J=np.full(3, 1e-5), KP=np.diag([4.0, 7.0, 5.5, 35, 20, 60]),
             KD=np.diag([2.2, 2.0, 3.0, 9.0, 4.5, 10]), kappa=1e-3)


def hover_beta(m, **change):
    s = dict(HOVER, m=m, q_ref=HOVER["q"], qdot_ref=np.zeros(6), **change)
    return control(s)


def test_hover_trim_carries_the_uav_weight_only():
    """Errata 12, decision D-12: m in (3)-(5), (21), (22) is the UAV's 2.0 kg; the cart rolls on the
    ground and acts through xi (25) and the adaptive law, so hover asks for 2.0 g, not 8.2 g."""
    v = hover_beta(2.0)
    assert np.allclose(v, [0, 0, 2.0 * 9.81, 0, 0, 0], atol=1e-12)
    T, alpha = kernels.allocate(kernels.control_input(v, HOVER["q"]), 0.2, 0.25, 0.05, 0.016, False)
    assert np.allclose(T, 2.0 * 9.81 / 4) and np.allclose(alpha, 0)


def test_free_fall_reference_keeps_vertical_force_up():
    """Errata 10: I_{3,6} keeps the inertial Z force at +kappa when the reference asks for free fall."""
    v = hover_beta(2.0, qddot_ref=np.array([0, 0, -9.81, 0, 0, 0]))
    assert v[2] == pytest.approx(HOVER["kappa"])
    v = hover_beta(2.0, qddot_ref=np.array([0, 0, -9.81 - 1e-4, 0, 0, 0]))
    assert v[2] == pytest.approx(-HOVER["kappa"])   # mu_kappa keeps the sign of a (small) downward demand

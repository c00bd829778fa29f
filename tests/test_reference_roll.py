"""The reference roll angle (12)-(15) and its implicit loop (errata 9, 10)."""
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tiltmrac import kernels

finite = dict(allow_nan=False, allow_infinity=False)


def R_ref(phi, theta, psi):
    return kernels.rotation(np.array([0, 0, 0, phi, theta, psi], float))


@settings(max_examples=500, deadline=None, derandomize=True)
@given(v=st.lists(st.floats(-50, 50, **finite), min_size=3, max_size=3),
       theta=st.floats(-1.48, 1.48), psi=st.floats(0, 2 * np.pi), kappa=st.floats(1e-3, 1.0))
def test_phi_ref_makes_v_tran_realizable(v, theta, psi, kappa):
    """With phi_ref, the y component of R(q_ref)^T v_tran vanishes, so the H frame's x-z thrust
    plane contains v_tran and control_input reproduces it (when v~_3 is outside the guard band)."""
    v = np.array(v)
    body = (kernels.rotation(np.array([0, 0, 0, 0, theta, psi], float)).T @ v)
    phi = kernels.phi_ref(v, theta, psi, kappa)
    assert abs(phi) < np.pi / 2
    if abs(body[2]) > kappa:
        R = R_ref(phi, theta, psi)
        assert abs((R.T @ v)[1]) <= 1e-9 * max(1.0, np.linalg.norm(v))
        u = kernels.control_input(np.r_[v, 0.0, 0.0, 0.0], np.array([0, 0, 0, phi, theta, psi]))
        assert np.allclose(R @ np.array([u[0], 0.0, u[1]]), v, atol=1e-9 * max(1.0, np.linalg.norm(v)))


def test_guard_band_keeps_phi_ref_defined():
    """Errata 10: v~_3 inside (-kappa, kappa), even exactly 0, gives a finite phi_ref."""
    for z in (0.0, 1e-9, -1e-9, 0.5e-3):
        phi = kernels.phi_ref(np.array([0.0, 3.0, z]), 0.0, 0.0, 1e-3)
        want = -np.arctan(3.0 / (1e-3 if z >= 0 else -1e-3))
        assert np.isfinite(phi) and phi == pytest.approx(want)


def beta_at(phi_ref, s):
    q_ref = s["q_ref"].copy()
    q_ref[3] = phi_ref
    return kernels.beta(s["q"], s["qdot"], q_ref, s["qdot_ref"], s["qddot_ref"], np.zeros(6),
                        np.zeros((39, 6)), s["r_C"], s["I"], 2.0, 9.81, np.zeros((6, 4)), np.full(3, 1e-5),
                        np.diag([4.0, 7.0, 5.5, 35, 20, 60]), np.diag([2.2, 2.0, 3.0, 9.0, 4.5, 10]), 1e-3)


@pytest.mark.parametrize("seed", range(10))
def test_previous_sample_loop_converges(seed):
    """Errata 9, decision D-9: phi_ref is taken from the previous sample's v_tran. That is one
    fixed-point step phi <- phi_ref(beta(phi)) per control step; near hover the map contracts,
    so the lagged loop settles on the implicit solution of (12)-(15)."""
    rng = np.random.default_rng(seed)
    q = np.r_[rng.uniform(-1, 1, 3), rng.uniform(-0.2, 0.2, 3)]
    s = dict(q=q, qdot=rng.uniform(-0.5, 0.5, 6), q_ref=np.r_[q[:3] + rng.uniform(-0.5, 0.5, 3), 0, 0, q[5]],
             qdot_ref=np.zeros(6), qddot_ref=rng.uniform(-1, 1, 6), r_C=np.array([0.0, 0.0, -0.02]),
             I=np.diag([0.0208, 0.0468, 0.0303]))
    phi, steps = 0.0, []
    for _ in range(30):
        new = kernels.phi_ref(beta_at(phi, s)[:3], s["q_ref"][4], s["q_ref"][5], 1e-3)
        steps.append(abs(new - phi))
        phi = new
    assert steps[-1] < 1e-12 and steps[5] < 1e-2 * max(steps[0], 1e-12) + 1e-12

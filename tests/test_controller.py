"""The control step's wiring: each stage equals the generated kernel it calls."""
import numpy as np
import pytest
from controller_fixtures import paper_params, spin_rates

import tiltmrac
from tiltmrac import kernels


def first_step(par, q, qdot, r, psi_ref=0.0):
    ctrl = tiltmrac.Controller(par)
    meas = tiltmrac.Measurement(q=q, qdot=qdot, alpha=np.zeros(4), alpha_dot=np.zeros(4), Omega=np.zeros(4),
                                Omega_dot=spin_rates(np.full(4, 4.9)))
    ref = tiltmrac.Reference(r=r, psi=psi_ref)
    return ctrl, meas, ref, ctrl.step(0.0, meas, ref).copy()


def stage_inputs(par, meas, cmd, psi_ref_unwrapped):
    q_ref = np.r_[0.3, -0.2, 1.1, cmd.phi_ref, 0.0, psi_ref_unwrapped]
    e = np.r_[np.asarray(meas.q) - q_ref, np.asarray(meas.qdot)]
    prop = np.zeros((6, 4))
    prop[4] = meas.Omega_dot
    return q_ref, e, prop


def test_first_step_equals_the_kernels():
    par = paper_params(adapt="full")   # the flat kernel adapts all 234 entries
    q, qdot = np.array([0.1, 0.0, 1.0, 0.02, -0.01, 0.05]), np.array([0.1, -0.2, 0.0, 0.1, 0.0, -0.1])
    ctrl, meas, ref, cmd = first_step(par, q, qdot, [0.3, -0.2, 1.1])
    q_ref, e, prop = stage_inputs(par, meas, cmd, 0.0)
    assert cmd.phi_ref == pytest.approx(kernels.phi_ref(np.array([0, 0, par["m"] * par["g"]]), 0.0, 0.0, par["kappa"]))
    phi = kernels.regressor(q, qdot, par["m"], par["g"])
    v = kernels.beta(q, qdot, q_ref, np.zeros(6), np.zeros(6), np.zeros(6), par["theta_bar"], par["r_C"], par["I"],
                     par["m"], par["g"], prop, par["J"], par["KP"], par["KD"], par["kappa"])
    np.testing.assert_allclose(cmd.v, v, rtol=1e-12, atol=1e-12)
    u = kernels.control_input(v, q_ref)
    np.testing.assert_allclose(cmd.u, u, rtol=1e-12, atol=1e-12)
    T, alpha = kernels.allocate(u, par["Lx"], par["Ly"], par["Lz"], par["kT"], False)
    np.testing.assert_allclose(cmd.T, np.clip(T, 0, par["T_max"]), rtol=1e-12)
    np.testing.assert_allclose(cmd.alpha, alpha, atol=1e-12)
    theta, h_min = kernels.mrac_rk4(par["theta0"], e, phi, par["theta_bar"], par["P"], par["M"], par["gamma"],
                                    par["h_max"], par["sigma"], par["p"], par["dt"])
    np.testing.assert_allclose(ctrl.theta_hat, theta, rtol=1e-12, atol=1e-15)
    assert cmd.h == pytest.approx(kernels.constraint_h(e, np.zeros((39, 6)), par["M"], par["gamma"], par["h_max"]))
    assert cmd.V == pytest.approx(kernels.barrier_v(e, np.zeros((39, 6)), par["P"], par["M"], par["gamma"], par["h_max"]))


def test_yaw_reference_is_unwrapped_to_the_nearest_turn():
    par = paper_params()
    q = np.array([0.3, -0.2, 1.1, 0.0, 0.0, 0.1])
    _, _, _, a = first_step(par, q, np.zeros(6), [0.3, -0.2, 1.1], psi_ref=0.05 + 2 * np.pi)
    _, _, _, b = first_step(par, q, np.zeros(6), [0.3, -0.2, 1.1], psi_ref=0.05)
    np.testing.assert_allclose(a.v, b.v, rtol=1e-9, atol=1e-9)


def test_init_computes_p_for_diagonal_gains():
    par = paper_params()
    want = par.pop("P")
    np.testing.assert_allclose(tiltmrac.Controller(par).P, want, rtol=1e-12)


@pytest.mark.parametrize("field,value", [("KP", np.diag([4.0, 7, 5.5, 35, 20, -1])), ("h_max", -1.0), ("dt", 0.0),
                                         ("gamma", np.r_[np.full(38, 2.0), 0.0]), ("I", np.diag([1.0, 1, 1]) + np.eye(3, k=1)),
                                         ("P", np.eye(12)), ("alpha_max", 2.0), ("theta0", np.full((39, 6), 10.0))])
def test_init_rejects_and_names_the_field(field, value):
    with pytest.raises(ValueError, match=f"'{field}'"):
        tiltmrac.Controller(paper_params(**{field: value}))


def test_binding_rejects_unknown_keys_and_wrong_shapes():
    with pytest.raises(ValueError, match="unknown key 'Kp'"):
        tiltmrac.Controller(dict(paper_params(), Kp=1.0))
    with pytest.raises(ValueError, match=r"'r_C' must have shape \(3,\)"):
        tiltmrac.Controller(paper_params(r_C=np.zeros(4)))
    with pytest.raises(ValueError, match="'law' must be one of"):
        tiltmrac.Controller(paper_params(law="sliding"))


def test_steps_are_deterministic_and_pd_baseline_keeps_theta():
    outs = []
    for _ in range(2):
        ctrl, meas, ref, _ = first_step(paper_params(law="none"), np.array([0, 0, 1.0, 0, 0, 0]), np.zeros(6), [0.5, 0, 1])
        for i in range(1, 50):
            meas.q[0] = 0.01 * i
            outs.append(ctrl.step(i / 150, meas, ref).copy())
        assert np.all(ctrl.theta_hat == 0)
    n = len(outs) // 2
    assert all(np.array_equal(a.T, b.T) and a.status == b.status for a, b in zip(outs[:n], outs[n:]))


def test_block_adaptation_keeps_the_structure_of_theta():
    """D-19: with adapt = "blocks" the entries outside Theta^T = blockdiag(Theta_tran, Theta_rot) stay 0."""
    ctrl, meas, ref, _ = first_step(paper_params(), np.array([0.1, 0.2, 1.0, 0.05, -0.02, 0.1]),
                                    np.array([0.3, -0.2, 0.1, 0.2, 0.1, -0.3]), [0.3, -0.2, 1.1])
    rows, cols = np.indices((39, 6))
    off = (rows < 9) != (cols < 3)
    assert np.all(ctrl.theta_hat[off] == 0) and np.any(ctrl.theta_hat[~off] != 0)
    with pytest.raises(ValueError, match="'theta0'"):
        tiltmrac.Controller(paper_params(theta0=np.where(off, 0.1, 0.0)))

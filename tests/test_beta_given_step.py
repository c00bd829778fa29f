"""The control step's v is beta (18) of the paper's arguments: a_hat = Theta_bar^T Phi - w is formed in
the pass that forms w (cpp/tr_mrac_step.c) and handed to tr_beta_given (decision D-36).

At the first step (phi_ref's rates still zero, so q_ref, its rates are known) with Theta_bar = Theta(r_C, I)
and Theta_hat(t0) away from it, cmd.v equals the bound paper-signature kernel beta of
w = adaptive_w(Theta_hat, Theta_bar, Phi) to 1e-12, for each law (w = 0 without one), for the span path
(uniform Gamma) and the general one, adapting in blocks (D-19) or in full.
"""
from __future__ import annotations

import numpy as np
import pytest
from controller_fixtures import paper_params
from test_controller import first_step, stage_inputs

from tiltmrac import kernels
from tiltmrac.interface import N_PHI_TRAN


def estimate_params(law: str, adapt: str, uniform: bool) -> dict:
    """The paper's parameters with Theta_bar = Theta(r_C, I) and Theta_hat(t0) = Theta_bar + a perturbation
    (zero off the blocks under adapt = blocks), inside the constraint set (37)."""
    par = paper_params(law=law, adapt=adapt)
    theta_bar = np.asarray(kernels.theta(par["r_C"], par["I"]), dtype=float)
    rng = np.random.default_rng(14)
    d = rng.uniform(-0.5, 0.5, theta_bar.shape)
    if adapt == "blocks":
        d[N_PHI_TRAN:, :3] = 0.0
        d[:N_PHI_TRAN, 3:] = 0.0
    par.update(theta_bar=theta_bar, theta0=theta_bar + d)
    if not uniform:
        par["gamma"] = np.linspace(1.5, 2.5, 39)
    return par


@pytest.mark.parametrize("uniform", [True, False], ids=["span", "general"])
@pytest.mark.parametrize("adapt", ["blocks", "full"])
@pytest.mark.parametrize("law", ["mrac", "emod", "none"])
def test_first_step_v_is_beta_of_w(law, adapt, uniform):
    par = estimate_params(law, adapt, uniform)
    q, qdot = np.array([0.1, 0.0, 1.0, 0.02, -0.01, 0.05]), np.array([0.1, -0.2, 0.0, 0.1, 0.0, -0.1])
    ctrl, meas, ref, cmd = first_step(par, q, qdot, [0.3, -0.2, 1.1])
    q_ref, _, prop = stage_inputs(par, meas, cmd, 0.0)
    phi = np.asarray(kernels.regressor(q, qdot, par["m"], par["g"]), dtype=float)
    w = np.zeros(6) if law == "none" else np.asarray(kernels.adaptive_w(par["theta0"], par["theta_bar"], phi))
    assert law == "none" or np.max(np.abs(w)) > 1e-2   # the estimate is away from Theta_bar
    v = np.asarray(kernels.beta(q, qdot, q_ref, np.zeros(6), np.zeros(6), w, par["theta_bar"], par["r_C"], par["I"],
                                par["m"], par["g"], prop, par["J"], par["KP"], par["KD"], par["kappa"]))
    np.testing.assert_allclose(cmd.v, v, rtol=1e-12, atol=1e-12 * np.max(np.abs(v)))

"""beta (18) assembled from its parts is the fully expanded (18), to rounding.

The generated tr_beta is an MX kernel (derive/codegen/manifest.py, _beta): it calls the
mass matrix, the rigid forcing, one propeller's torque (once per propeller), the regressor
and the Euler-rate kernels, and forms the products as loops. This checks it, over the
oracle's domain (tests/sampling.py), against the fully expanded SX of control.beta, the
form it replaced, evaluated by CasADi from the same SymPy derivation: 1e-12 relative in
the double build. (The oracle's cross-check, tests/test_cross_oracle.py, is unchanged.)

The control step calls tr_beta_given instead (decision D-36): (18) given the estimated term
a_hat = Theta_bar^T Phi - w, generated as one SX graph composed from the parts with common
subexpressions merged. It is checked here against the same expanded form and the bound beta
(1e-12, double build) and the float build against the expanded form (a tenth of the float
build's tolerance of tests/test_cross_oracle.py); the oracle's cross-check of beta_given is
tests/test_cross_oracle.py and tests/test_float_margin.py.
"""
from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import numpy as np
import pytest
from crosscheck import round_to_float32
from sampling import sample

from tiltmrac import kernels, kernels_f32

N_POINTS = 500
GENERATED = Path(__file__).resolve().parents[1] / "generated"
FLOAT_TOLERANCE = 1e-4   # tests/test_cross_oracle.py, the float build


@pytest.fixture(scope="module")
def expanded():
    """The CasADi SX Function of control.beta, every call inlined (the former tr_beta)."""
    from derive.codegen import casadi_c, generate

    reg = generate.Registry()
    flat = dataclasses.replace(reg.by_name["beta"], compose=None, composes=(), symbolic="SX")
    return casadi_c.casadi_function(flat, reg)


def test_beta_is_composed_in_mx():
    from derive.codegen.manifest import KERNELS

    beta = next(k for k in KERNELS if k.name == "beta")
    assert beta.symbolic == "MX" and beta.compose is not None


def test_composed_beta_matches_the_expanded_form(expanded):
    rng = np.random.default_rng(18)
    worst = 0.0
    for _ in range(N_POINTS):
        args = sample("beta", rng)
        got = np.asarray(kernels.beta(*args), dtype=float).ravel()
        want = np.asarray(expanded(*args), dtype=float).ravel()
        worst = max(worst, float(np.linalg.norm(got - want) / np.linalg.norm(want)))
    assert worst < 1e-12, worst


def given_args(args):
    """beta's arguments -> beta_given's: a_hat = Theta_bar^T Phi - w in place of (w, Theta_bar)."""
    q, qd, q_ref, qd_ref, qdd_ref, w, theta_bar, r_C, I, m, g, *rest = args
    a_hat = theta_bar.T @ np.asarray(kernels.regressor(q, qd, m, g), dtype=float).ravel() - w
    return (q, qd, q_ref, qd_ref, qdd_ref, a_hat, r_C, I, m, g, *rest)


def test_beta_given_is_one_sx_graph_with_the_trig_of_q_once():
    """One SX Function: no other kernel copied into its C (two static functions: the body and
    the propeller torque it calls four times), and sin, cos of the three angles of q once each."""
    import casadi as ca

    from derive.codegen import generate

    fn = generate.Registry()("beta_given")
    assert fn.is_a("SXFunction")
    ops = [fn.instruction_id(k) for k in range(fn.n_instructions())]
    assert ops.count(ca.OP_SIN) == 3 and ops.count(ca.OP_COS) == 3, (ops.count(ca.OP_SIN), ops.count(ca.OP_COS))
    assert ops.count(ca.OP_CALL) == 4
    text = (GENERATED / "tr_beta_given.c").read_text()
    assert len(re.findall(r"^static int casadi_f\d+\(", text, re.M)) == 2
    assert "casadi_mtimes" not in text and "casadi_copy" not in text


def test_beta_given_matches_the_expanded_form_and_beta(expanded):
    rng = np.random.default_rng(36)
    worst_expanded = worst_beta = 0.0
    for _ in range(N_POINTS):
        args = sample("beta", rng)
        got = np.asarray(kernels.beta_given(*given_args(args)), dtype=float).ravel()
        want = np.asarray(expanded(*args), dtype=float).ravel()
        bound = np.asarray(kernels.beta(*args), dtype=float).ravel()
        worst_expanded = max(worst_expanded, float(np.linalg.norm(got - want) / np.linalg.norm(want)))
        worst_beta = max(worst_beta, float(np.linalg.norm(got - bound) / np.linalg.norm(bound)))
    assert worst_expanded < 1e-12 and worst_beta < 1e-12, (worst_expanded, worst_beta)


def test_float_beta_given_within_a_tenth_of_the_float_tolerance():
    """The float build against the double build (itself 1e-12 from the expanded form, above) on the
    same float32-rounded inputs, relative as tests/crosscheck.py measures it."""
    rng = np.random.default_rng(37)
    worst = 0.0
    for _ in range(N_POINTS):
        given = round_to_float32(given_args(sample("beta", rng)))
        got = np.asarray(kernels_f32.beta_given(*given), dtype=float).ravel()
        want = np.asarray(kernels.beta_given(*given), dtype=float).ravel()
        worst = max(worst, float(np.max(np.abs(got - want)) / max(np.max(np.abs(want)), 1e-3)))
    assert worst < FLOAT_TOLERANCE / 10, worst

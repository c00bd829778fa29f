"""beta (18) assembled from its parts is the fully expanded (18), to rounding.

The generated tr_beta is an MX kernel (derive/codegen/manifest.py, _beta): it calls the
mass matrix, the rigid forcing, one propeller's torque (once per propeller), the regressor
and the Euler-rate kernels, and forms the products as loops. This checks it, over the
oracle's domain (tests/sampling.py), against the fully expanded SX of control.beta, the
form it replaced, evaluated by CasADi from the same SymPy derivation: 1e-12 relative in
the double build. (The oracle's cross-check, tests/test_cross_oracle.py, is unchanged.)
"""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from sampling import sample

from tiltmrac import kernels

N_POINTS = 500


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

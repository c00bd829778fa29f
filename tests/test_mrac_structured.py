"""The structured RK4 of (46)/(47) that the controller runs equals the flat derivation.

derive.mrac.constrained_rhs_structured (per-step invariants + element updates) is
checked against derive.mrac.constrained_rhs in SymPy at exact rational points, and
the hand-written C loops (cpp/tr_mrac_step.c) against the flat
CasADi kernels mrac_rk4 / emod_rk4 and the oracle.
"""
import numpy as np
import pytest
import sympy as sp
from oracle import paper
from sampling import sample

from derive import mrac
from tiltmrac import kernels


def test_structured_rhs_equals_flat_rhs_exactly():
    rng = np.random.default_rng(0)
    rat = lambda *shape: sp.Matrix(*shape, [sp.Rational(int(x), 97) for x in rng.integers(-90, 90, np.prod(shape))])
    args = dict(theta_hat=rat(39, 6), e=rat(12, 1), phi=rat(39, 1), theta_bar=rat(39, 6))
    A = rat(12, 12)
    P, M = A * A.T + 12 * sp.eye(12), A.T * A + 12 * sp.eye(12)
    gamma = [sp.Rational(int(x), 7) for x in rng.integers(1, 20, 39)]
    flat = mrac.constrained_rhs(args["theta_hat"], args["e"], args["phi"], args["theta_bar"], P, M, gamma,
                                sp.Integer(10**6), sp.Rational(1, 1000), 2)
    structured = mrac.constrained_rhs_structured(args["theta_hat"], args["e"], args["phi"], args["theta_bar"], P, M,
                                                 gamma, sp.Integer(10**6), sp.Rational(1, 1000), 2)
    assert (flat - structured).applyfunc(sp.nsimplify) == sp.zeros(39, 6)


@pytest.mark.parametrize("seed", range(200))
def test_structured_c_matches_flat_kernel(seed):
    rng = np.random.default_rng(seed)
    args = sample("mrac_rk4", rng)
    flat, h_flat = kernels.mrac_rk4(*args)
    fast, h_fast = kernels.mrac_rk4_structured(*args)
    assert np.max(np.abs(fast - flat)) <= 1e-12 * np.max(np.abs(flat))
    assert h_fast == pytest.approx(h_flat, rel=1e-12)
    e_args = sample("emod_rk4", rng)
    e_flat, e_fast = kernels.emod_rk4(*e_args), kernels.emod_rk4_structured(*e_args)
    assert np.max(np.abs(e_fast - e_flat)) <= 1e-12 * np.max(np.abs(e_flat))


def test_structured_c_matches_oracle():
    rng = np.random.default_rng(42)
    args = sample("mrac_rk4", rng)
    fast, h_fast = kernels.mrac_rk4_structured(*args)
    want, h_want = paper.mrac_rk4(*args)
    assert np.max(np.abs(fast - want)) <= 1e-11 * np.max(np.abs(want)) and h_fast == pytest.approx(h_want)

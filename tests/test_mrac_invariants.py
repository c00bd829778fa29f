"""The C of cpp/tr_mrac_step.c computes what derive.mrac's step invariants say.

The template writes the invariants of one RK4 step (e^T P e, e^T M e, a = e^T P B, b = e^T M B,
c = sigma |a|^p for (46); a and c = sigma |a| for (47)) as C loops, by hand. Here the derivation
itself -- derive.mrac.step_invariants inside constrained_rhs_structured, and emod_invariants -- is
evaluated in SymPy floating point over one RK4 step (derive.mrac.rk4_step) and compared with the C
(kernels.mrac_rk4_structured, emod_rk4_structured): a change to either side that the other does not
follow fails here, not only in a symbolic identity. sigma is raised to 0.3 so that the damping
invariant c moves the step well above rounding.
"""
import numpy as np
import pytest
import sympy as sp
from sampling import sample

from derive import mrac
from tiltmrac import kernels


def matrix(a):
    """A SymPy Float matrix of a numpy array ((n,) -> (n, 1))."""
    a = np.asarray(a, float)
    return sp.Matrix(a.reshape(a.shape[0], -1).tolist())


def floats(a):
    return np.array(a.tolist(), float)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_structured_46_step_is_the_derivations_step(seed):
    th, e, phi, tb, P, M, gamma, h_max, sigma, p, dt = sample("mrac_rk4", np.random.default_rng(seed))
    sigma, p = 0.3, float(seed + 1)                                     # p = 1, 2, 3
    E, PHI, TB, PP, MM = matrix(e), matrix(phi), matrix(tb), matrix(P), matrix(M)
    g = [sp.Float(x) for x in gamma]

    def rhs(x):
        return mrac.constrained_rhs_structured(x, E, PHI, TB, PP, MM, g, sp.Float(h_max), sp.Float(sigma),
                                               sp.Float(p))

    want = floats(mrac.rk4_step(rhs, matrix(th), sp.Float(dt))[0])
    got, _ = kernels.mrac_rk4_structured(th, e, phi, tb, P, M, gamma, h_max, sigma, p, dt)
    assert np.max(np.abs(want - th)) > 1e-6 * np.max(np.abs(th))      # the step moved Theta_hat
    assert np.max(np.abs(got - want)) <= 1e-12 * np.max(np.abs(want))
    # the invariants themselves, against the flat law (46) they stand for
    ePe, eMe, a, b, c = mrac.step_invariants(E, PP, MM, sp.Float(sigma), sp.Float(p))
    assert float(ePe) == pytest.approx(e @ P @ e, rel=1e-12) and float(eMe) == pytest.approx(e @ M @ e, rel=1e-12)
    np.testing.assert_allclose(floats(a).ravel(), (P @ e)[6:], rtol=1e-12)
    np.testing.assert_allclose(floats(b).ravel(), (M @ e)[6:], rtol=1e-12)
    assert float(c) == pytest.approx(sigma * np.linalg.norm((P @ e)[6:]) ** p, rel=1e-12)


@pytest.mark.parametrize("seed", [0, 1])
def test_structured_47_step_is_the_derivations_step(seed):
    th, e, phi, P, gamma, sigma, dt = sample("emod_rk4", np.random.default_rng(seed))
    sigma = 0.3
    E, PHI, PP = matrix(e), matrix(phi), matrix(P)
    g = [sp.Float(x) for x in gamma]
    a, c = mrac.emod_invariants(E, PP, sp.Float(sigma))
    G = sp.diag(*g)

    def rhs(x):
        return G * (PHI * a - c * x)                                   # (47) in its invariants

    x0 = matrix(th)
    assert floats(rhs(x0) - mrac.emod_rhs(x0, E, PHI, PP, g, sp.Float(sigma))) == pytest.approx(0.0, abs=1e-9)
    want = floats(mrac.rk4_step(rhs, x0, sp.Float(dt))[0])
    got = kernels.emod_rk4_structured(th, e, phi, P, gamma, sigma, dt)
    assert np.max(np.abs(got - want)) <= 1e-12 * np.max(np.abs(want))

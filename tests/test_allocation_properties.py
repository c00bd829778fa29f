"""Property tests of the control allocation kernels (Section IV-B, errata 10, 11).

kernels.allocate(u, Lx, Ly, Lz, kT, equal_tilt) and kernels.allocate_bounded are
checked against their defining properties, with Q from kernels.allocation_matrix and
A(alpha) (8, 4) built here from docs/conventions.md (row 2i-1 = cos alpha_i, row
2i = sin alpha_i in column i, 1-based):

* Theorem 4.2 (equal_tilt=False) reproduces any u: Q A(alpha*) T* = Q Q^+ u = u,
  T* >= 0, and A(alpha*) T* = Q^+ u (the construction (30)-(32)).
* Theorem 4.3 (equal_tilt=True): alpha_i = atan2(u5, u1) and T is the least-squares
  solution of A(alpha) T = Q^+ u, which is what (34) minimizes (errata 11). It is not
  the minimizer of ||Q A(alpha) T - u|| (a deterministic counterexample below), so its
  residual is only bounded below by the least-squares one.
* allocate_bounded: equal tilts atan2(u5, u1), 0 <= T <= T_max and the residual of the
  bounded least-squares problem equals scipy's BVLS residual.

Hypothesis runs derandomized (reproducible in CI) with a fixed budget of examples:
1000 + 600 + 400 + 600 + 600 = 3200 allocation examples in total.

Perturbation check (done once by hand on a copy of this file, not part of the suite):
with the sign of the sin entry of tilt_matrix below flipped (A[2i+1, i] = -sin alpha_i)
test_theorem_4_2_reproduces_u fails at once (hypothesis' shrunk example has |u| = 1
and residual 1.99: the x force and the Lz, kT moment terms come out mirrored); with the
cos entry flipped instead it fails as well (shrunk example: residual 7.8e-3 against a
tolerance of 1e-9). So the residual check does see the convention of A and is not
satisfied vacuously.
"""
import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from oracle.paper import tilt_matrix  # A(alpha) (8, 4) of (29)
from scipy.optimize import lsq_linear

from tiltmrac import kernels

# ---------------------------------------------------------------------------
# helpers
# ---------------------------------------------------------------------------



def residual(Q, alpha, T, u):
    return float(np.linalg.norm(Q @ tilt_matrix(alpha) @ T - u))


def scale(u):
    return max(1.0, float(np.linalg.norm(u)))


# ---------------------------------------------------------------------------
# strategies: |forces| <= 50 N, |moments| <= 5 N m, geometry as in the brief
# ---------------------------------------------------------------------------

_force = st.floats(-50.0, 50.0, allow_nan=False, allow_infinity=False, allow_subnormal=False)
_moment = st.floats(-5.0, 5.0, allow_nan=False, allow_infinity=False, allow_subnormal=False)
wrenches = st.tuples(_force, _force, _moment, _moment, _moment).map(lambda t: np.array(t, dtype=float))
geometries = st.tuples(
    st.floats(0.05, 0.5),   # Lx
    st.floats(0.05, 0.5),   # Ly
    st.floats(0.0, 0.15),   # Lz
    st.floats(0.002, 0.05),  # kT
)


def prop_settings(n):
    return settings(max_examples=n, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])


# ---------------------------------------------------------------------------
# Theorem 4.2: independent tilts reproduce u exactly
# ---------------------------------------------------------------------------


@prop_settings(1000)
@given(u=wrenches, geom=geometries)
def test_theorem_4_2_reproduces_u(u, geom):
    Q = kernels.allocation_matrix(*geom)
    T, alpha = kernels.allocate(u, *geom, False)
    assert T.shape == (4,) and alpha.shape == (4,)
    assert np.all(np.isfinite(T)) and np.all(np.isfinite(alpha))
    assert np.all(T >= 0.0)
    assert np.all(np.abs(alpha) <= np.pi)
    norm_u = float(np.linalg.norm(u))
    # 1e-9 relative to |u|; the 1e-15 floor only matters for |u| < 1e-6
    assert residual(Q, alpha, T, u) <= 1e-9 * norm_u + 1e-15
    # and it is the construction of (30)-(32): A(alpha*) T* = Q^+ u
    T_hat = np.linalg.pinv(Q) @ u
    np.testing.assert_allclose(tilt_matrix(alpha) @ T, T_hat, rtol=0,
                               atol=1e-9 * max(float(np.linalg.norm(T_hat)), 1e-6))


# ---------------------------------------------------------------------------
# Theorem 4.3: equal tilts, what (34) really minimizes
# ---------------------------------------------------------------------------


@prop_settings(600)
@given(u=wrenches, geom=geometries)
def test_theorem_4_3_is_least_squares_to_pseudo_inverse(u, geom):
    Q = kernels.allocation_matrix(*geom)
    T, alpha = kernels.allocate(u, *geom, True)
    assert T.shape == (4,) and alpha.shape == (4,)
    assert np.all(np.isfinite(T))
    # (35) with the two-argument arctangent (errata 10), all four tilts equal
    a = np.arctan2(u[0], u[1])
    np.testing.assert_allclose(alpha, np.full(4, a), rtol=0, atol=1e-15)
    # (34) = argmin_T ||A(alpha) T - Q^+ u||  (errata 11)
    T_hat = np.linalg.pinv(Q) @ u
    T_ls = np.linalg.lstsq(tilt_matrix(alpha), T_hat, rcond=None)[0]
    np.testing.assert_allclose(T, T_ls, rtol=0,
                               atol=1e-9 * max(1.0, float(np.linalg.norm(T_hat))))


@prop_settings(400)
@given(u=wrenches, geom=geometries)
def test_theorem_4_3_residual_not_below_least_squares(u, geom):
    """||Q A T_(34) - u|| >= min_T ||Q A(alpha) T - u||: (34) is a feasible T, no more."""
    Q = kernels.allocation_matrix(*geom)
    T, alpha = kernels.allocate(u, *geom, True)
    QA = Q @ tilt_matrix(alpha)
    T_min = np.linalg.lstsq(QA, u, rcond=None)[0]
    r_34 = float(np.linalg.norm(QA @ T - u))
    r_min = float(np.linalg.norm(QA @ T_min - u))
    assert r_34 >= r_min - 1e-9 * scale(u)


# Errata 11, deterministic: Lx = 0.2, Ly = 0.25, Lz = 0.05, kT = 0.016, hover-like u
# (weight of a 2 kg vehicle, small moments). With u5 = 0, alpha = 0 and
# Q A(0) T = u is four equations (rows u1..u4; the u5 row of Q A(0) is zero) in four
# unknowns whose exact solution exists. (34) leaves ||Q A T - u|| = 0.996 |u4|: it
# throws away the x components of Q^+ u, which carry part of the yaw moment.
# With u4 = 0.3 N m the residual is 0.2988 and the exact solution wants a negative
# thrust (T4 = -0.11 N) while (34) keeps all four positive, which is the errata's claim
# (residual 0.2-0.5); with the brief's u4 = 0.1 N m the residual is 0.0996.
ERRATA_GEOM = (0.2, 0.25, 0.05, 0.016)


@pytest.mark.parametrize("u, r_expected, exact_has_negative", [
    ([0.0, 19.6, 0.2, 0.1, 0.3], 0.29880, True),
    ([0.0, 19.6, 0.3, -0.2, 0.1], 0.09960, False),
])
def test_theorem_4_3_does_not_minimize_wrench_residual(u, r_expected, exact_has_negative):
    u = np.array(u)
    Q = kernels.allocation_matrix(*ERRATA_GEOM)
    T, alpha = kernels.allocate(u, *ERRATA_GEOM, True)
    np.testing.assert_array_equal(alpha, np.zeros(4))
    QA = Q @ tilt_matrix(alpha)
    assert np.all(QA[0] == 0.0)  # the u5 row vanishes at alpha = 0
    r_34 = float(np.linalg.norm(QA @ T - u))
    T_exact = np.linalg.solve(QA[1:], u[1:])  # the 4x4 system of rows u1..u4
    r_exact = float(np.linalg.norm(QA @ T_exact - u))
    assert r_34 == pytest.approx(r_expected, abs=1e-4)
    assert r_34 > 0.05
    assert r_exact < 1e-12
    assert np.all(T > 0)
    assert bool(np.any(T_exact < 0)) == exact_has_negative


# ---------------------------------------------------------------------------
# bounded allocation (errata 11): 0 <= T <= T_max, BVLS residual
# ---------------------------------------------------------------------------


def _check_bounded(u, geom, T_max):
    Q = kernels.allocation_matrix(*geom)
    T, alpha = kernels.allocate_bounded(u, *geom, T_max)
    assert T.shape == (4,) and alpha.shape == (4,)
    assert np.all(np.isfinite(T))
    assert np.all(T >= 0.0) and np.all(T <= T_max)
    a = np.arctan2(u[0], u[1])
    np.testing.assert_allclose(alpha, np.full(4, a), rtol=0, atol=1e-15)
    QA = Q @ tilt_matrix(np.full(4, a))
    ref = lsq_linear(QA, u, bounds=(np.zeros(4), np.full(4, T_max)), method="bvls", tol=1e-14)
    x_ref = np.clip(ref.x, 0.0, T_max)
    r_c = float(np.linalg.norm(QA @ T - u))
    r_ref = float(np.linalg.norm(QA @ x_ref - u))
    # never worse than SciPy's BVLS; it may be better where Q A is nearly singular
    # (u = [1, 1e-12, 0, 1, 1], geom (0.5, 0.5, 0, 0.03125): 1.0954451 against SciPy's 1.0954507)
    assert r_c <= r_ref + 1e-9 * scale(u), (r_c, r_ref)
    if np.linalg.svd(QA, compute_uv=False)[-1] > 1e-6 * np.linalg.norm(QA, 2):
        assert abs(r_c - r_ref) <= 1e-9 * scale(u), (r_c, r_ref)
    return T


@prop_settings(600)
@given(u=wrenches, geom=geometries, T_max=st.floats(0.05, 60.0))
def test_bounded_matches_bvls(u, geom, T_max):
    _check_bounded(u, geom, T_max)


@prop_settings(600)
@given(u=wrenches, geom=geometries, frac=st.floats(0.05, 0.95))
def test_bounded_matches_bvls_with_active_upper_bounds(u, geom, frac):
    """T_max below the largest unconstrained thrust, so the upper bound binds."""
    a = np.arctan2(u[0], u[1])
    QA = kernels.allocation_matrix(*geom) @ tilt_matrix(np.full(4, a))
    T_free = np.linalg.lstsq(QA, u, rcond=None)[0]
    assume(T_free.max() > 1e-3)
    T_max = frac * float(T_free.max())
    T = _check_bounded(u, geom, T_max)
    # the unconstrained minimizer is infeasible; where it is unique (Q A of full column
    # rank) the bounded one therefore sits on a bound: the bounds are active
    if np.linalg.matrix_rank(QA, tol=1e-8 * np.linalg.norm(QA, 2)) == 4:
        assert np.any(T == 0.0) or np.any(np.isclose(T, T_max, rtol=1e-12, atol=0))


@pytest.mark.parametrize("T_max, active", [(20.0, "lower"), (8.0, "upper"), (4.0, "upper")])
def test_bounded_hover_bounds_active(T_max, active):
    """Errata example: the exact equal-tilt solution is T = [9.66, 0.54, 9.51, -0.11] N.

    T_max = 20: only T4 >= 0 binds; T_max = 8: T1 <= 8 binds; T_max = 4: all four at 4 N
    (16 N < 19.6 N of weight: saturated)."""
    u = np.array([0.0, 19.6, 0.2, 0.1, 0.3])
    T = _check_bounded(u, ERRATA_GEOM, T_max)
    if active == "lower":
        assert T.min() == 0.0 and T.max() < T_max
    else:
        assert T.max() == T_max
    if T_max == 4.0:
        np.testing.assert_array_equal(T, np.full(4, 4.0))


# ---------------------------------------------------------------------------
# Theorem 4.3 at u1 = u5 = 0 (pure moments): alpha = atan2(0, 0) = 0, T finite
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("u", [
    [0.0, 0.0, 0.0, 0.0, 0.0],        # zero wrench
    [0.0, 0.0, 0.1, -0.05, 0.02],     # pure moments
    [0.0, 1e-170, 0.0, 0.0, 0.0],     # nonzero but u1^2 underflows
])
def test_equal_tilt_zero_force_is_finite(u):
    u = np.array(u)
    Q = kernels.allocation_matrix(*ERRATA_GEOM)
    T, alpha = kernels.allocate(u, *ERRATA_GEOM, True)
    a = np.arctan2(u[0], u[1])  # = 0
    T_expected = np.linalg.lstsq(tilt_matrix(np.full(4, a)), np.linalg.pinv(Q) @ u, rcond=None)[0]
    assert np.all(np.isfinite(T))
    np.testing.assert_allclose(T, T_expected, rtol=0, atol=1e-12)

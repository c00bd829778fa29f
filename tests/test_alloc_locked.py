"""The locked allocation (alloc "locked", decision D-22): every tilt held at 0, the
conventional quadcopter the paper's video shows failing, kept as a baseline.

At alpha = 0 the F_x row of Q A(0) (5 x 4, (29)) is zero and the rows [F_z, M_x, M_y, M_z]
form a 4 x 4 system for the thrusts (orthogonal rows of norms 2, 2 Ly, 2 Lx, 2 kT, so it is
regular exactly when Lx, Ly, kT > 0, which init already requires). Checked here:

* kernels.allocate_locked reproduces those four rows of the paper's Q (the oracle's
  transcription, not the generated kernel) to 1e-12 for any u with alpha == 0 exactly, and
  gives back T for every reachable u = Q A(0) T (hypothesis, derandomized);
* the control step: F_x demands beyond 1 % of |u| + 1 mN raise UNREALIZED, smaller ones do
  not (the rule of tr_unrealized); thrusts are clipped to [0, T_max] with the same bits as
  the other modes; the tilts never move and never saturate;
* the float build (tiltmrac.kernels_f32) agrees to float rounding;
* tr_locked_factor (cpp/tr_allocation.c, compiled here in both precisions) refuses a
  singular Q A(0), which is how init guards the mode.

Perturbation check (done once by hand on a separate build, not part of the suite): with the
forward substitution of tr_allocate_locked adding l y_j instead of subtracting it, 8 tests
here fail: the four-row test at once (hypothesis' shrunk example: u = [0, 0, 0, 1, 0], Lx =
Ly = 0.5 m, a residual of 0.125), the reachable and errata ones, the controller's hover and
the F_x threshold cases. tests/test_controller_properties.py does not see it: its model
calls the same C.
"""
import ctypes
import math
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from controller_fixtures import paper_params, spin_rates
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from oracle.paper import allocation_matrix, tilt_matrix

import tiltmrac
from tiltmrac import kernels, kernels_f32
from tiltmrac.runtime import params as runtime_params

ROOT = Path(__file__).resolve().parents[1]
GEOM = (0.2, 0.25, 0.05, 0.016)          # Lx, Ly, Lz, kT of the paper's vehicle
UNREALIZED = kernels.STATUS_UNREALIZED
THRUST_SAT = kernels.STATUS_THRUST_SATURATED
LOW_THRUST = kernels.STATUS_LOW_THRUST


def untilted(geom):
    """Q A(0) (5, 4) from the oracle's printed Q."""
    return allocation_matrix(*geom) @ tilt_matrix(np.zeros(4))


def prop_settings(n):
    return settings(max_examples=n, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.too_slow])


_force = st.floats(-50.0, 50.0, allow_nan=False, allow_subnormal=False)
_moment = st.floats(-5.0, 5.0, allow_nan=False, allow_subnormal=False)
geometries = st.tuples(st.floats(0.05, 0.5), st.floats(0.05, 0.5), st.floats(0.0, 0.15), st.floats(0.002, 0.05))


# ---------------------------------------------------------------------------
# the allocation alone
# ---------------------------------------------------------------------------


@prop_settings(1000)
@given(fz=_force, m=st.tuples(_moment, _moment, _moment), geom=geometries)
def test_reproduces_the_four_rows(fz, m, geom):
    u = np.array([0.0, fz, *m])
    T, alpha = kernels.allocate_locked(u, *geom)
    assert np.array_equal(alpha, np.zeros(4)) and not np.any(np.signbit(alpha))
    miss = untilted(geom) @ T - u
    assert np.max(np.abs(miss)) <= 1e-12 * max(1.0, float(np.linalg.norm(u))), miss


@prop_settings(600)
@given(T=st.lists(st.floats(0.0, 15.0), min_size=4, max_size=4), geom=geometries)
def test_reachable_demand_gives_back_its_thrusts(T, geom):
    T = np.array(T)
    u = untilted(geom) @ T
    assert u[0] == 0.0                     # nothing untilted pushes along body x
    T_l, _ = kernels.allocate_locked(u, *geom)
    np.testing.assert_allclose(T_l, T, rtol=0, atol=1e-12 * max(1.0, float(np.linalg.norm(T))))


@prop_settings(300)
@given(fx=_force.filter(lambda x: x != 0.0), fz=_force, geom=geometries)
def test_body_x_demand_is_ignored(fx, fz, geom):
    """u5 cannot be realized untilted: the thrusts are those of the same u with u5 = 0."""
    u = np.array([fx, fz, 0.1, -0.2, 0.05])
    T, alpha = kernels.allocate_locked(u, *geom)
    T0, _ = kernels.allocate_locked(np.r_[0.0, u[1:]], *geom)
    np.testing.assert_array_equal(T, T0)
    np.testing.assert_array_equal(alpha, 0.0)


def test_errata_example_asks_a_negative_thrust():
    """D-11's hover-like u: the exact 4 x 4 solve wants T4 = -0.11 N, which saturation clips."""
    u = np.array([0.0, 19.6, 0.2, 0.1, 0.3])
    T, _ = kernels.allocate_locked(u, *GEOM)
    np.testing.assert_allclose(T, np.linalg.solve(untilted(GEOM)[1:], u[1:]), rtol=0, atol=1e-12)
    assert T[3] == pytest.approx((19.6 - 0.2 / 0.25 - 0.1 / 0.2 - 0.3 / 0.016) / 4, abs=1e-12)   # -0.1125 N


def test_float_build_agrees():
    rng = np.random.default_rng(7)
    for _ in range(200):
        u = np.r_[0.0, rng.uniform(0, 40), rng.uniform(-2, 2, 3)]
        T64, _ = kernels.allocate_locked(u, *GEOM)
        T32, a32 = kernels_f32.allocate_locked(u, *GEOM)
        np.testing.assert_array_equal(a32, 0.0)
        # float rounding of inputs and a 4-term substitution: a few eps of the largest term
        scale = abs(u[1]) / 4 + abs(u[2]) / (4 * GEOM[1]) + abs(u[3]) / (4 * GEOM[0]) + abs(u[4]) / (4 * GEOM[3])
        np.testing.assert_allclose(T32, T64, rtol=0, atol=1e-6 * scale)


# ---------------------------------------------------------------------------
# tr_locked_factor: the init guard against a singular geometry, both precisions
# ---------------------------------------------------------------------------


@pytest.fixture(scope="module", params=["double", "float"])
def locked_lib(request, tmp_path_factory):
    if shutil.which("gcc") is None:
        pytest.skip("needs gcc")
    flags = ["-DTR_REAL_FLOAT"] if request.param == "float" else []
    lib = tmp_path_factory.mktemp("locked") / f"tr_alloc_{request.param}.so"
    subprocess.run(["gcc", "-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-O2", "-shared", "-fPIC",
                    *flags, "-I", str(ROOT / "cpp"), str(ROOT / "cpp" / "tr_allocation.c"),
                    str(ROOT / "cpp" / "tr_bvls.c"), "-lm", "-o", str(lib)], check=True, capture_output=True)
    return ctypes.CDLL(str(lib)), (np.float32 if request.param == "float" else np.float64)


def factor(locked_lib, Q):
    lib, real = locked_lib
    q = np.asfortranarray(Q, dtype=real).ravel(order="F")   # column-major 5 x 8
    lu, perm = np.zeros(16, dtype=real), np.zeros(4, dtype=np.intc)
    rc = lib.tr_locked_factor(q.ctypes.data_as(ctypes.c_void_p), lu.ctypes.data_as(ctypes.c_void_p),
                              perm.ctypes.data_as(ctypes.c_void_p))
    return rc, lu.reshape(4, 4, order="F"), perm


def test_factor_of_the_paper_geometry(locked_lib):
    rc, lu, perm = factor(locked_lib, allocation_matrix(*GEOM))
    assert rc == 0 and sorted(perm) == [0, 1, 2, 3]
    L, U = np.tril(lu, -1) + np.eye(4), np.triu(lu)
    B = untilted(GEOM)[1:]
    np.testing.assert_allclose(L @ U, B[perm], rtol=0, atol=1e-6)


@pytest.mark.parametrize("Lx, Ly, kT", [(0.2, 0.0, 0.016), (0.0, 0.25, 0.016), (0.2, 0.25, 0.0)])
def test_factor_refuses_a_singular_geometry(locked_lib, Lx, Ly, kT):
    """A zero arm or drag ratio leaves a zero row in Q A(0): no thrusts solve it."""
    rc, _, _ = factor(locked_lib, allocation_matrix(Lx, Ly, 0.05, kT))
    assert rc == -1


def test_factor_refuses_dependent_rows(locked_lib):
    """Rows equal to rounding (M_z a multiple of F_z): refused although none is zero."""
    Q = allocation_matrix(*GEOM)
    Q[4, 0::2] = 0.5 * Q[1, 0::2]
    assert factor(locked_lib, Q)[0] == -1


def test_factor_accepts_a_tiny_but_regular_row(locked_lib):
    """The pivot test is relative to its row: kT = 1e-30 m is odd but regular."""
    assert factor(locked_lib, allocation_matrix(0.2, 0.25, 0.05, 1e-30))[0] == 0


# ---------------------------------------------------------------------------
# the control step with alloc = "locked"
# ---------------------------------------------------------------------------


PARAMS = paper_params(alloc="locked")


def step(mod=tiltmrac, par=PARAMS, meas=None, **ref):
    """One first step at the hover (e = 0 unless meas changes it) with the given reference fields."""
    ctrl = mod.Controller(par)
    m = mod.Measurement(q=np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0]), qdot=np.zeros(6), alpha=np.zeros(4),
                        alpha_dot=np.zeros(4), Omega=np.zeros(4), Omega_dot=spin_rates(np.full(4, 4.905)))
    for k, v in (meas or {}).items():
        setattr(m, k, v)
    return ctrl.step(0.0, m, mod.Reference(r=[0.0, 0.0, 1.0], **ref)).copy()


def expected_T(cmd, mod=kernels):
    return np.clip(mod.allocate_locked(np.asarray(cmd.u), *GEOM)[0], 0.0, PARAMS["T_max"])


def test_hover_is_nominal_and_untilted():
    cmd = step()
    assert cmd.status == 0, cmd.flags()
    np.testing.assert_allclose(cmd.T, PARAMS["m"] * PARAMS["g"] / 4, rtol=1e-12)
    assert np.array_equal(cmd.alpha, np.zeros(4))


def fx_threshold_accel(ratio):
    """r_ddot_x whose F_x demand is `ratio` times the UNREALIZED threshold 1 % |u| + 1 mN
    (at e = 0 the step asks u = [m a, m g, 0, 0, 0])."""
    m, g = PARAMS["m"], PARAMS["g"]
    # solve m a = ratio (0.01 sqrt((m a)^2 + (m g)^2) + 1e-3) for a by fixed point
    fx = 0.0
    for _ in range(50):
        fx = ratio * (0.01 * math.hypot(fx, m * g) + 1e-3)
    return fx / m


@pytest.mark.parametrize("ratio, unrealized", [(0.5, False), (0.95, False), (1.05, True), (20.0, True)])
def test_body_x_demand_beyond_one_percent_is_unrealized(ratio, unrealized):
    cmd = step(r_ddot=[fx_threshold_accel(ratio), 0.0, 0.0])
    u = np.asarray(cmd.u)
    assert u[0] > 0
    assert bool(cmd.status & UNREALIZED) == unrealized, (ratio, cmd.flags(), u)
    assert (abs(u[0]) > 0.01 * np.linalg.norm(u) + 1e-3) == unrealized    # the rule, on the actual u
    np.testing.assert_array_equal(cmd.T, expected_T(cmd))
    assert np.array_equal(cmd.alpha, np.zeros(4))
    # the rest of u is realized: the miss is the F_x demand alone
    miss = untilted(GEOM) @ np.asarray(cmd.T) - u
    np.testing.assert_allclose(miss[1:], 0.0, atol=1e-12)


def test_position_error_asks_for_no_tilt():
    """The independent mode answers an x error with tilts; locked keeps them at 0 and
    reports the missing F_x."""
    cmd = step(meas={"q": np.array([0.3, 0.0, 1.0, 0.0, 0.0, 0.0])})
    assert cmd.status & UNREALIZED and not cmd.status & kernels.STATUS_TILT_SATURATED, cmd.flags()
    assert np.array_equal(cmd.alpha, np.zeros(4))


@pytest.mark.parametrize("ref, bits", [
    ({"r_ddot": [0.0, 0.0, 1e3]}, THRUST_SAT | UNREALIZED),                 # u1 far beyond 4 T_max
    ({"r_ddot": [0.0, 0.0, -20.0]}, THRUST_SAT | UNREALIZED | LOW_THRUST),  # negative thrust asked
    ({"psi_ddot": 1e4}, THRUST_SAT | UNREALIZED),                           # yaw beyond the drag moment
])
def test_saturation_has_the_same_bits_as_the_other_modes(ref, bits):
    cmd = step(**ref)
    assert cmd.status == bits, cmd.flags()
    T = np.asarray(cmd.T)
    assert np.all((T >= 0) & (T <= PARAMS["T_max"]))
    np.testing.assert_array_equal(T, expected_T(cmd))
    assert np.array_equal(cmd.alpha, np.zeros(4))


def test_tilt_limit_never_binds():
    """alpha_max = 1e-6 rad with a sideways demand: the other modes clip their tilts, locked has none."""
    cmd = step(par=paper_params(alloc="locked", alpha_max=1e-6), r_ddot=[2.0, 0.0, 0.0])
    assert not cmd.status & kernels.STATUS_TILT_SATURATED and cmd.status & UNREALIZED, cmd.flags()
    assert np.array_equal(cmd.alpha, np.zeros(4))


def test_float_controller_agrees():
    for ref in ({}, {"r_ddot": [0.5, 0.0, 0.3]}, {"psi_ddot": 2.0}):
        a, b = step(**ref), step(mod=kernels_f32, **ref)
        assert a.status == b.status, (a.flags(), b.flags())
        np.testing.assert_allclose(b.T, a.T, rtol=1e-5, atol=1e-5)
        assert np.array_equal(b.alpha, np.zeros(4))


@pytest.mark.filterwarnings("ignore::tiltmrac.runtime.params.ParameterWarning")   # the paper's M = 1_12
def test_toml_accepts_locked(tmp_path):
    text = (ROOT / "configs" / "paper.toml").read_text()
    assert 'alloc = "independent"' in text
    toml = tmp_path / "locked.toml"
    toml.write_text(text.replace('alloc = "independent"', 'alloc = "locked"'))
    par = runtime_params.load(toml)
    assert par["alloc"] == "locked" and runtime_params.ALLOCS.index("locked") == 3   # TR_ALLOC_LOCKED
    cmd = tiltmrac.Controller(par).step(0.0, tiltmrac.Measurement(q=[0, 0, 1.0, 0, 0, 0]), tiltmrac.Reference(r=[0, 0, 1.0]))
    assert cmd.ok and np.array_equal(cmd.alpha, np.zeros(4))

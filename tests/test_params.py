"""The parameter file and its loader (runtime/params.py, configs/paper.toml).

configs/paper.toml loads, holds the paper's Section VI values and gives a P that
solves (40); every rejection rule raises ParameterError naming the field (and
the file); random symmetric PD gains load, random non-symmetric ones do not.
"""
import copy
import math
import subprocess
import sys
import tomllib
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.linalg import solve_continuous_lyapunov

from runtime import params
from runtime.params import ParameterError, ParameterWarning

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "configs" / "paper.toml"

# M = 1_12 (the paper's) always triggers the Theorem 5.1 warning; test_paper_m_warns checks it.
pytestmark = pytest.mark.filterwarnings("ignore::runtime.params.ParameterWarning")


def raw_paper():
    with open(PAPER, "rb") as f:
        return tomllib.load(f)


def with_(**changes):
    raw = copy.deepcopy(raw_paper())
    for key, value in changes.items():
        if value is DELETE:
            del raw[key]
        else:
            raw[key] = value
    return raw


DELETE = object()


def rejects(raw, field, *also):
    with pytest.raises(ParameterError) as err:
        params.validate(raw)
    assert f"'{field}'" in str(err.value), str(err.value)
    assert err.value.field == field
    for text in also:
        assert text in str(err.value), str(err.value)
    return err.value


def residual_40(P, KP, KD, Q1):
    A = params.reference_matrix(KP, KD)
    return float(np.max(np.abs(A.T @ P + P @ A + Q1)))


# ----------------------------------------------------------------- the paper's file

def test_paper_file_loads_with_section_vi_values():
    d = params.load(PAPER)
    assert tuple(d) == params.FIELDS
    for name, shape in params._SHAPES.items():
        assert d[name].shape == shape and d[name].dtype == np.float64, name
        assert d[name].flags.c_contiguous, name
    for name in params._SCALARS:
        assert type(d[name]) is float, name
    np.testing.assert_array_equal(d["KP"], np.diag([4.0, 7.0, 5.5, 35, 20, 60]))
    np.testing.assert_array_equal(d["KD"], np.diag([2.2, 2.0, 3.0, 9.0, 4.5, 10]))
    np.testing.assert_array_equal(d["I"], np.diag([0.0208, 0.0468, 0.0303]))
    np.testing.assert_array_equal(d["M"], np.eye(12))
    np.testing.assert_array_equal(d["Q1"], np.eye(12))
    np.testing.assert_array_equal(d["gamma"], np.full(39, 2.0))
    np.testing.assert_array_equal(d["theta_bar"], np.zeros((39, 6)))
    np.testing.assert_array_equal(d["theta0"], np.zeros((39, 6)))
    assert (d["m"], d["h_max"], d["p"], d["sigma"]) == (2.0, 185.50, 1.0, 1e-5)
    assert d["dt"] == pytest.approx(1 / 150, rel=1e-15)
    assert (d["law"], d["alloc"]) == ("mrac", "independent")
    # hover needs ~50 % of the available thrust (the Pixhawk linearization of Section VI)
    assert 0.45 <= d["m"] * d["g"] / 4 / d["T_max"] <= 0.55
    # a physical propeller inertia (triangle inequality) and the mission's ~29 deg of tilt
    Jx, Jy, Jz = d["J"]
    assert Jx + Jy >= Jz and Jx + Jz >= Jy and Jy + Jz >= Jx
    assert d["alpha_max"] > math.atan(10.76 / (d["m"] * d["g"]))


def test_paper_p_solves_equation_40():
    d = params.load(PAPER)
    assert residual_40(d["P"], d["KP"], d["KD"], d["Q1"]) < 1e-10
    np.testing.assert_array_equal(d["P"], d["P"].T)
    assert np.all(np.linalg.eigvalsh(d["P"]) > 0)


def test_scipy_sign_convention_matters():
    """The transposed call solves A P + P A^T + Q1 = 0 instead, which misses (40)."""
    d = params.load(PAPER)
    A = params.reference_matrix(d["KP"], d["KD"])
    wrong = solve_continuous_lyapunov(A, -d["Q1"])
    assert residual_40(wrong, d["KP"], d["KD"], d["Q1"]) > 1e-2


def test_paper_p_matches_generated_kernel():
    kernels = pytest.importorskip("tiltmrac.kernels")
    d = params.load(PAPER)
    P = kernels.lyapunov_p(np.diag(d["KP"]).copy(), np.diag(d["KD"]).copy(), np.diag(d["Q1"]).copy())
    np.testing.assert_allclose(d["P"], P, rtol=0, atol=1e-12)


def test_paper_m_warns_about_theorem_5_1():
    with pytest.warns(ParameterWarning, match=r"(?s)'M'.*Theorem 5.1.*M = 1_12"):
        params.load(PAPER)


def test_lyapunov_m_does_not_warn():
    """M = P satisfies A^T M + M A = -Q1 <= 0: no warning."""
    P = params.load(PAPER)["P"]
    with warnings.catch_warnings():
        warnings.simplefilter("error", ParameterWarning)
        params.validate(with_(M=P.tolist()))


def test_validate_is_idempotent_and_does_not_mutate():
    raw = raw_paper()
    before = copy.deepcopy(raw)
    d = params.validate(raw)
    assert raw == before
    again = params.validate(d)
    for name in params.FIELDS:
        np.testing.assert_array_equal(again[name], d[name])


def test_matrix_forms_agree():
    nested = with_(KP=np.diag([4.0, 7.0, 5.5, 35, 20, 60]).tolist(), theta0=np.zeros((39, 6)).tolist())
    del nested["theta_bar"]
    a, b = params.validate(nested), params.validate(raw_paper())
    for name in params.FIELDS:
        np.testing.assert_array_equal(a[name], b[name])


def test_runtime_params_imports_no_derivation_tools():
    code = ("import sys; sys.path.insert(0, %r); import runtime.params as p; p.load(%r)\n"
            "bad = sorted(m for m in ('sympy', 'casadi') if m in sys.modules)\n"
            "assert not bad, bad") % (str(ROOT), str(PAPER))
    subprocess.run([sys.executable, "-W", "ignore", "-c", code], check=True, cwd="/")


# ----------------------------------------------------------------- keys

def test_unknown_key_suggests_closest():
    raw = with_(K_P=raw_paper()["KP"])
    err = rejects(raw, "K_P", "did you mean 'KP'")
    assert err.field == "K_P"
    rejects(with_(hmax=1.0), "hmax", "did you mean 'h_max'")
    rejects(with_(kd=1.0), "kd", "did you mean 'KD'")


@pytest.mark.parametrize("field", [f for f in params.FIELDS if f not in ("P", "theta_bar", "theta0")])
def test_missing_key(field):
    rejects(with_(**{field: DELETE}), field, "missing")


def test_theta_defaults_to_zeros_when_omitted():
    d = params.validate(with_(theta_bar=DELETE, theta0=DELETE))
    np.testing.assert_array_equal(d["theta0"], np.zeros((39, 6)))


# ----------------------------------------------------------------- shapes and types

@pytest.mark.parametrize("field, value", [
    ("r_C", [0.0, 0.0]),
    ("J", [[1e-6, 1e-5, 1e-5]]),
    ("I", [[0.02, 0.0], [0.0, 0.04]]),
    ("I", {"diag": [0.02, 0.04]}),
    ("KP", {"diag": [1.0] * 5}),
    ("KD", np.eye(7).tolist()),
    ("Q1", {"diag": [1.0] * 13}),
    ("M", np.eye(12)[:11].tolist()),
    ("gamma", [2.0] * 38),
    ("theta_bar", np.zeros((6, 39)).tolist()),
    ("theta0", np.zeros((39, 5)).tolist()),
    ("P", np.eye(11).tolist()),
])
def test_wrong_shape(field, value):
    rejects(with_(**{field: value}), field, "shape" if not isinstance(value, dict) else "entries")


@pytest.mark.parametrize("field, value", [
    ("Lx", "0.2"), ("m", True), ("p", [1]), ("KP", "eye"), ("gamma", {"diag": [2.0] * 39}),
    ("KP", {"scale": 1.0}), ("KD", [[1.0, 0.0], [0.0]] ), ("r_C", [0.0, True, 0.0]),
    ("r_C", "zeros"), ("law", 1), ("alloc", None),
])
def test_wrong_type(field, value):
    rejects(with_(**{field: value}), field)


@pytest.mark.parametrize("field, value", [
    ("Lx", float("nan")), ("k", float("inf")), ("h_max", float("inf")), ("dt", float("nan")),
    ("r_C", [0.0, float("nan"), 0.0]), ("J", [1e-6, float("inf"), 1e-5]),
    ("KP", {"diag": [4.0, 7.0, float("nan"), 35, 20, 60]}),
    ("gamma", [2.0] * 38 + [float("inf")]),
    ("theta_bar", np.where(np.arange(234).reshape(39, 6) == 17, np.nan, 0.0).tolist()),
    ("theta0", np.full((39, 6), -np.inf).tolist()),
])
def test_non_finite(field, value):
    rejects(with_(**{field: value}), field, "finite")


# ----------------------------------------------------------------- symmetric PD matrices

def _nonsymmetric(n, scale):
    A = np.diag(np.linspace(1.0, 2.0, n)) * scale
    A[0, n - 1] += 1e-6 * scale
    return A.tolist()


def _indefinite(n, scale):
    d = np.linspace(1.0, 2.0, n) * scale
    d[-1] = -d[-1]
    return np.diag(d).tolist()


SPD_SCALES = {"I": 0.03, "KP": 20.0, "KD": 5.0, "Q1": 1.0, "M": 1.0}


@pytest.mark.parametrize("field", sorted(SPD_SCALES))
def test_non_symmetric_rejected(field):
    n = 3 if field == "I" else 6 if field in ("KP", "KD") else 12
    rejects(with_(**{field: _nonsymmetric(n, SPD_SCALES[field])}), field, "symmetric")


@pytest.mark.parametrize("field", sorted(SPD_SCALES))
def test_non_positive_definite_rejected(field):
    n = 3 if field == "I" else 6 if field in ("KP", "KD") else 12
    rejects(with_(**{field: _indefinite(n, SPD_SCALES[field])}), field, "positive definite")
    rejects(with_(**{field: np.zeros((n, n)).tolist()}), field, "positive definite")


def test_symmetry_tolerance_is_1e_12_relative():
    KP = np.diag([4.0, 7.0, 5.5, 35, 20, 60])
    ok, bad = KP.copy(), KP.copy()
    ok[0, 1] = 60 * 1e-13         # 1e-13 relative to max |KP| = 60
    bad[0, 1] = 60 * 1e-11
    params.validate(with_(KP=ok.tolist()))
    rejects(with_(KP=bad.tolist()), "KP", "symmetric")


def test_non_hurwitz_reference_rejected():
    """Unreachable with symmetric PD gains (A_ref is then Hurwitz), so the check is tested directly."""
    A = params.reference_matrix(np.eye(6), -np.eye(6))
    with pytest.raises(ParameterError, match="Hurwitz") as err:
        params._require_hurwitz(A, "x.toml")
    assert "'KP, KD'" in str(err.value) and "x.toml" in str(err.value)
    params._require_hurwitz(params.reference_matrix(np.eye(6), np.eye(6)), None)


def test_given_p_must_solve_40():
    P = params.load(PAPER)["P"]
    params.validate(with_(P=P.tolist()))
    rejects(with_(P=(P * 1.01).tolist()), "P", "(40)")


# ----------------------------------------------------------------- scalar and vector rules

@pytest.mark.parametrize("field, value", [
    ("gamma", [2.0] * 38 + [0.0]), ("gamma", [-2.0] + [2.0] * 38),
    ("h_max", 0.0), ("h_max", -185.5),
    ("dt", 0.0), ("dt", -1 / 150),
    ("m", 0.0), ("m", -2.0),
    ("g", 0.0), ("g", -9.81),
    ("kappa", 0.0), ("kappa", -1.0),
    ("T_max", 0.0), ("T_max", -10.0),
    ("alpha_max", 0.0), ("alpha_max", -0.5), ("alpha_max", math.pi / 2 + 1e-9), ("alpha_max", 3.0),
    ("theta_max", 0.0), ("theta_max", math.pi / 2), ("theta_max", -0.1), ("theta_max", 2.0),
    ("sigma", -1e-12), ("sigma", -1.0),
    ("p", 0), ("p", 0.5), ("p", 1.5), ("p", -1),
    ("Lx", 0.0), ("Lx", -0.2), ("Ly", 0.0), ("Ly", -0.15),
    ("k", 0.0), ("k", -1e-5), ("kT", 0.0), ("kT", -0.016),
    ("Lz", -0.01),
    ("phi_filter_hz", 0.0), ("J", [-1e-6, 8e-5, 8e-5]),
])
def test_value_rules(field, value):
    rejects(with_(**{field: value}), field)


@pytest.mark.parametrize("field, value", [
    ("alpha_max", math.pi / 2), ("sigma", 0.0), ("p", 2), ("p", 3.0), ("Lz", 0.0),
    ("theta_max", math.pi / 2 - 1e-9), ("J", [0.0, 0.0, 0.0]),
])
def test_boundary_values_accepted(field, value):
    params.validate(with_(**{field: value}))


@pytest.mark.parametrize("field, value, suggestion", [
    ("law", "MRAC", "mrac"), ("law", "e-mod", "emod"), ("law", "barrier", None),
    ("alloc", "bounde", "bounded"), ("alloc", "Theorem 4.2", None),
])
def test_unknown_law_or_alloc(field, value, suggestion):
    err = rejects(with_(**{field: value}), field, "expected one of")
    if suggestion:
        assert f"did you mean '{suggestion}'" in str(err)


# ----------------------------------------------------------------- file errors name the file

def test_errors_from_a_file_name_the_file(tmp_path):
    text = PAPER.read_text().replace("h_max = 185.50", "h_max = -1.0")
    bad = tmp_path / "bad_hmax.toml"
    bad.write_text(text)
    with pytest.raises(ParameterError) as err:
        params.load(bad)
    assert str(bad) in str(err.value) and "'h_max'" in str(err.value)
    assert err.value.source == str(bad)


def test_unknown_key_in_file_names_file_and_suggests(tmp_path):
    bad = tmp_path / "typo.toml"
    bad.write_text(PAPER.read_text().replace("\nsigma = ", "\nsgima = "))
    with pytest.raises(ParameterError, match=r"typo\.toml: parameter 'sgima'.*did you mean 'sigma'"):
        params.load(bad)


def test_invalid_toml_names_the_file(tmp_path):
    bad = tmp_path / "broken.toml"
    bad.write_text("Lx = [0.2\n")
    with pytest.raises(ParameterError, match=r"broken\.toml: not valid TOML"):
        params.load(bad)


# ----------------------------------------------------------------- the initial point and (37)

def test_initial_error_inside_constraint_set():
    d = params.load(PAPER)
    params.check_initial_error(d, np.zeros(12))
    params.check_initial_error(d, np.r_[0.5, 0.0, -1.0, np.zeros(9)])   # 1 m below the 1 m reference


def test_initial_error_outside_names_e0():
    d = params.load(PAPER)
    with pytest.raises(ParameterError, match=r"'e0'.*\(37\)"):
        params.check_initial_error(d, np.r_[14.0, np.zeros(11)])         # 196 > 185.5


def test_initial_error_on_the_boundary_is_rejected():
    d = dict(params.load(PAPER), h_max=2.0)
    with pytest.raises(ParameterError, match="'e0'"):
        params.check_initial_error(d, np.r_[1.0, 1.0, np.zeros(10)])     # h = 2 - 2 = 0


def test_initial_gains_outside_name_theta0():
    outside = np.full((39, 6), 1.3)                                  # 234 * 1.69 / 2 = 197.7 > 185.5
    with pytest.raises(ParameterError, match="'theta0'.*inside the set \\(37\\)"):   # the controller's init rule
        params.validate(with_(adapt="full", theta0=outside.tolist()))
    d = dict(params.validate(with_(adapt="full")), theta0=outside)
    with pytest.raises(ParameterError, match="'theta0'"):
        params.check_initial_error(d, np.zeros(12))


def test_initial_point_uses_gamma_inverse_weight():
    """D-4: the gains' share is sum dTheta^2 / gamma; with gamma = 2 a share of 0.5 * 370 fits."""
    d = dict(params.load(PAPER), gamma=np.full(39, 2.0))
    theta0 = np.zeros((39, 6))
    theta0[0, 0] = math.sqrt(2 * 185.0)                                  # share 185.0 < 185.5
    params.check_initial_error(dict(d, theta0=theta0), np.zeros(12))
    with pytest.raises(ParameterError, match="'theta0'"):
        params.check_initial_error(dict(d, theta0=theta0, gamma=np.full(39, 0.5)), np.zeros(12))


def test_gains_and_error_together_name_e0_and_the_share():
    d = params.validate(with_(adapt="full", theta0=np.full((39, 6), 1.0).tolist()))   # share 117
    with pytest.raises(ParameterError, match=r"'e0'.*theta0"):
        params.check_initial_error(d, np.r_[9.0, np.zeros(11)])          # 81 + 117 > 185.5


@pytest.mark.parametrize("e0", [np.zeros(11), np.zeros((12, 1)), np.r_[np.nan, np.zeros(11)], "zero"])
def test_bad_e0_named(e0):
    with pytest.raises(ParameterError, match="'e0'"):
        params.check_initial_error(params.load(PAPER), e0)


# ----------------------------------------------------------------- random gains

def _spd(x, shift):
    return x @ x.T + shift * np.eye(x.shape[0])


gain_factor = arrays(np.float64, (6, 6), elements=st.floats(-3, 3, allow_nan=False))


@settings(max_examples=60, deadline=None)
@given(gain_factor, gain_factor, st.floats(0.5, 20), st.floats(0.5, 20))
def test_random_symmetric_pd_gains_load(xp, xd, sp, sd):
    KP, KD = _spd(xp, sp), _spd(xd, sd)
    d = params.validate(with_(KP=KP.tolist(), KD=KD.tolist()))
    np.testing.assert_array_equal(d["KP"], KP)
    A = params.reference_matrix(KP, KD)
    assert np.max(np.linalg.eigvals(A).real) < 0
    scale = max(1.0, np.max(np.abs(d["P"])) * np.max(np.abs(A)))
    assert residual_40(d["P"], KP, KD, d["Q1"]) <= 1e-10 * scale
    assert np.all(np.linalg.eigvalsh(d["P"]) > 0)


@settings(max_examples=60, deadline=None)
@given(gain_factor, st.floats(0.5, 20), st.integers(0, 5), st.integers(1, 5),
       st.floats(1e-9, 1.0), st.sampled_from(["KP", "KD"]))
def test_random_non_symmetric_gains_rejected(x, shift, i, offset, rel, field):
    K = _spd(x, shift)
    j = (i + offset) % 6
    K[i, j] += rel * np.max(np.abs(K))
    rejects(with_(**{field: K.tolist()}), field, "symmetric")


def test_block_adaptation_rejects_off_block_thetas():
    """D-19: adapt = "blocks" keeps Theta_hat in the structure of (18)."""
    theta0 = np.zeros((39, 6))
    theta0[20, 1] = 0.1                       # a rotational row in a translational column
    with pytest.raises(ParameterError, match="'theta0'.*block structure"):
        params.validate(with_(theta0=theta0.tolist()))
    with pytest.raises(ParameterError, match="'adapt'"):
        params.validate(with_(adapt="some"))

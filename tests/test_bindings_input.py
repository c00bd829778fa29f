"""Input validation of the pybind11 bindings (docs/kernels.md): bad input never
crashes and never broadcasts.

For every function of the table in docs/kernels.md (the table below is checked
against the docs and against the module), in both builds (tiltmrac.kernels and the
float build tiltmrac.kernels_f32):

(a) a valid call works, positionally and by keyword, does not touch its inputs, and
    returns new float64 arrays of the documented shapes (Python floats for scalars);
(b) every array argument given a wrong shape (one more element, a transposed 2-D
    array, a column instead of a vector, a flattened matrix, a 0-d array, an extra
    leading axis of 1), a wrong dtype (float32, int64, complex128, object), a list,
    or a NaN / +Inf / -Inf entry raises ValueError naming the argument (and, for
    shape and dtype errors, the expected shape "(6,)", "(39, 6)", ...);
(c) every scalar argument given NaN, +-Inf, a string, None, a bool, a 1-element or
    0-d array raises ValueError or TypeError naming the argument (ValueError for
    non-finite values);
(d) allocate's equal_tilt accepts only a bool;
(e) non-contiguous valid arrays (strided, reversed, Fortran-ordered, read-only)
    give bit-for-bit the results of contiguous copies.

Defects this file found, now fixed and kept as regression tests at the end: an int
too large for a double leaked a RuntimeError naming no argument; kernels_f32
accepted finite float64 values beyond the float range.
"""
import math
import pathlib
import re

import numpy as np
import pytest

from tiltmrac import kernels, kernels_f32

ROOT = pathlib.Path(__file__).resolve().parents[1]
MODULES = {"kernels": kernels, "kernels_f32": kernels_f32}

# ---------------------------------------------------------------------------
# valid example arguments (SI units, a 2 kg H-frame near hover)
# ---------------------------------------------------------------------------
_q = np.array([0.1, -0.2, 1.0, 0.05, -0.1, 0.3])
_qdot = np.array([0.2, 0.1, -0.3, 0.05, 0.02, -0.1])
_r_C = np.array([0.01, -0.005, -0.02])
_I = np.array([[0.0208, 0.0004, -0.0002],
               [0.0004, 0.0468, 0.0003],
               [-0.0002, 0.0003, 0.0303]])
_J = np.array([2e-6, 8e-5, 8.2e-5])
_prop = np.array([
    [0.05, -0.02, 0.03, -0.04],       # alpha
    [0.1, 0.2, -0.1, 0.05],           # alpha_dot
    [1.0, -2.0, 0.5, 0.3],            # alpha_ddot
    [0.3, 1.2, 2.5, -0.7],            # Omega
    [-600.0, 610.0, -590.0, 605.0],   # Omega_dot (spins s = [-1, +1, -1, +1])
    [10.0, -20.0, 5.0, 15.0],         # Omega_ddot
])
_KP = np.diag([4.0, 7.0, 5.5, 35.0, 20.0, 60.0])
_KD = np.diag([2.2, 2.0, 3.0, 9.0, 4.5, 10.0])
_kp, _kd, _q1 = np.diag(_KP).copy(), np.diag(_KD).copy(), np.ones(12)
_P = kernels.lyapunov_p(_kp, _kd, _q1)
_M = np.eye(12)
_gamma = np.full(39, 2.0)
_theta_bar = kernels.theta(_r_C, _I)
_rng = np.random.default_rng(7)
_theta_hat = _theta_bar + 0.01 * _rng.standard_normal((39, 6))
_dtheta = _theta_hat - _theta_bar
_e = 0.05 * _rng.standard_normal(12)
_phi = kernels.regressor(_q, _qdot, 2.0, 9.81)
_u = np.array([0.5, 19.6, 0.2, 0.1, 0.3])
_v = np.array([0.3, -0.2, 19.8, 0.1, -0.05, 0.02])
_geom = [("Lx", 0.2), ("Ly", 0.25), ("Lz", 0.05)]

# name -> ([(argument, valid value), ...], returned shapes: a shape, or a tuple of shapes)
FUNCTIONS = {
    "rotation": ([("q", _q)], (3, 3)),
    "euler_rates_matrix": ([("q", _q)], (3, 3)),
    "euler_rates_matrix_dot": ([("q", _q), ("qdot", _qdot)], (3, 3)),
    "body_rates": ([("q", _q), ("qdot", _qdot)], (3,)),
    "mass_matrix": ([("q", _q), ("r_C", _r_C), ("I", _I), ("m", 2.0)], (6, 6)),
    "vehicle_inertia": ([("alpha", _prop[0].copy()), ("Omega", _prop[3].copy()), ("m_f", 1.8),
                         ("r_f", np.array([0.005, 0.0, -0.03])), ("I_f", _I), ("m_p", 0.012),
                         ("J", _J), *_geom], ((), (3,), (3, 3))),
    "rotor_terms": ([("q", _q), ("qdot", _qdot), ("prop", _prop), ("J", _J)], (4, 3)),
    "dynamics_forces": ([("q", _q), ("qdot", _qdot), ("r_C", _r_C), ("I", _I), ("m", 2.0),
                         ("g", 9.81), ("prop", _prop), ("J", _J)], (6,)),
    "input_matrix": ([("q", _q)], (6, 5)),
    "regressor": ([("q", _q), ("qdot", _qdot), ("m", 2.0), ("g", 9.81)], (39,)),
    "theta": ([("r_C", _r_C), ("I", _I)], (39, 6)),
    "phi_ref": ([("v_tran", np.array([0.5, -0.3, 19.6])), ("theta_ref", 0.0), ("psi_ref", 0.1),
                 ("kappa", 0.1)], ()),
    "beta": ([("q", _q), ("qdot", _qdot), ("q_ref", np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.2])),
              ("qdot_ref", np.zeros(6) + 0.01), ("qddot_ref", np.zeros(6) - 0.02),
              ("w", np.array([0.01, -0.02, 0.03, 0.0, 0.01, -0.01])), ("theta_bar", _theta_bar),
              ("r_C", _r_C), ("I", _I), ("m", 2.0), ("g", 9.81), ("prop", _prop), ("J", _J),
              ("KP", _KP), ("KD", _KD), ("kappa", 0.1)], (6,)),
    "beta_given": ([("q", _q), ("qdot", _qdot), ("q_ref", np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.2])),
                    ("qdot_ref", np.zeros(6) + 0.01), ("qddot_ref", np.zeros(6) - 0.02),
                    ("a_hat", np.array([0.01, -0.02, 9.8, 0.0, 0.01, -0.01])), ("r_C", _r_C), ("I", _I),
                    ("m", 2.0), ("g", 9.81), ("prop", _prop), ("J", _J), ("KP", _KP), ("KD", _KD),
                    ("kappa", 0.1)], (6,)),
    "control_input": ([("v", _v), ("q_ref", np.array([0.0, 0.0, 1.0, 0.02, 0.0, 0.2]))], (5,)),
    "allocation_matrix": ([*_geom, ("kT", 0.016)], (5, 8)),
    "allocate": ([("u", _u), *_geom, ("kT", 0.016), ("equal_tilt", False)], ((4,), (4,))),
    "allocate_bounded": ([("u", _u), *_geom, ("kT", 0.016), ("T_max", 8.0)], ((4,), (4,))),
    "allocate_locked": ([("u", _u), *_geom, ("kT", 0.016)], ((4,), (4,))),
    "lyapunov_p": ([("kp", _kp), ("kd", _kd), ("q1", _q1)], (12, 12)),
    "constraint_h": ([("e", _e), ("dtheta", _dtheta), ("M", _M), ("gamma", _gamma),
                      ("h_max", 185.5)], ()),
    "barrier_v": ([("e", _e), ("dtheta", _dtheta), ("P", _P), ("M", _M), ("gamma", _gamma),
                   ("h_max", 185.5)], ()),
    "eta": ([("e", _e), ("dtheta", _dtheta), ("P", _P), ("M", _M), ("gamma", _gamma),
             ("h_max", 185.5)], (6,)),
    "adaptive_w": ([("theta_hat", _theta_hat), ("theta_bar", _theta_bar), ("phi", _phi)], (6,)),
    "mrac_rhs": ([("theta_hat", _theta_hat), ("e", _e), ("phi", _phi), ("theta_bar", _theta_bar),
                  ("P", _P), ("M", _M), ("gamma", _gamma), ("h_max", 185.5), ("sigma", 1e-5),
                  ("p", 1.0)], (39, 6)),
    "emod_rhs": ([("theta_hat", _theta_hat), ("e", _e), ("phi", _phi), ("P", _P),
                  ("gamma", _gamma), ("sigma", 1e-5)], (39, 6)),
    "mrac_rk4": ([("theta_hat", _theta_hat), ("e", _e), ("phi", _phi), ("theta_bar", _theta_bar),
                  ("P", _P), ("M", _M), ("gamma", _gamma), ("h_max", 185.5), ("sigma", 1e-5),
                  ("p", 1.0), ("dt", 1.0 / 150)], ((39, 6), ())),
    "emod_rk4": ([("theta_hat", _theta_hat), ("e", _e), ("phi", _phi), ("P", _P),
                  ("gamma", _gamma), ("sigma", 1e-5), ("dt", 1.0 / 150)], (39, 6)),
    "plant_dynamics": ([("q", _q), ("u", np.r_[_qdot[:3], 0.1, -0.2, 0.3]), ("m_f", 1.8),
                        ("r_f", np.array([0.005, 0.0, -0.03])), ("I_f", _I), ("m_p", 0.012), ("J", _J),
                        *_geom, ("kT", 0.016), ("g", 9.81), ("prop", _prop),
                        ("T", np.array([4.0, 5.0, 4.5, 5.5])), ("F_ext", np.array([1.0, 0.0, -2.0])),
                        ("r_ext", np.array([0.22, 0.0, -0.03]))], ((6, 6), (6,))),
}


def _is_array_arg(value):
    return isinstance(value, np.ndarray)


def _valid_args(fname):
    return [(n, v.copy() if _is_array_arg(v) else v) for n, v in FUNCTIONS[fname][0]]


def _shape_text(shape):
    return "(" + (f"{shape[0]}," if len(shape) == 1 else ", ".join(map(str, shape))) + ")"


def _call(mod, fname, args):
    return getattr(mod, fname)(*[v for _, v in args])


def _replace(args, name, value):
    return [(n, value if n == name else v) for n, v in args]


def _as_tuple(result, shapes):
    multi = isinstance(shapes[0], tuple) if shapes else False
    return (tuple(result), shapes) if multi else ((result,), (shapes,))


def _assert_same(r1, r2):
    for a, b in zip(r1 if isinstance(r1, tuple) else (r1,), r2 if isinstance(r2, tuple) else (r2,)):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))


ARRAY_ARGS = [(f, n) for f, (args, _) in FUNCTIONS.items() for n, v in args if _is_array_arg(v)]
SCALAR_ARGS = [(f, n) for f, (args, _) in FUNCTIONS.items() for n, v in args
               if not _is_array_arg(v) and not isinstance(v, bool)]
mod_param = pytest.mark.parametrize("modname", list(MODULES))


# ---------------------------------------------------------------------------
# the table is the documented API, all of it
# ---------------------------------------------------------------------------


def _documented_signatures():
    text = (ROOT / "docs" / "kernels.md").read_text()
    sigs = {}
    for m in re.finditer(r"^\| `(\w+)\(([^)]*)\)` \|", text, flags=re.M):
        sigs[m.group(1)] = [a.strip() for a in m.group(2).split(",") if a.strip()]
    return sigs


def test_table_covers_docs_and_module():
    docs = _documented_signatures()
    assert len(docs) >= 25
    assert set(FUNCTIONS) == set(docs)
    for fname, names in docs.items():
        assert [n for n, _ in FUNCTIONS[fname][0]] == names, fname
    for mod in MODULES.values():
        # classes (the controller) and the structured RK4 of the controller are tested elsewhere
        # (tests/test_controller*.py, tests/test_mrac_structured.py, its span path in
        # tests/test_mrac_span.py), and check_params, the controller's parameter ranges, in
        # tests/test_param_ranges.py
        extra = {"mrac_rk4_structured", "emod_rk4_structured", "mrac_rk4_span", "emod_rk4_span", "check_params"}
        public = {n for n in dir(mod) if not n.startswith("_") and callable(getattr(mod, n))
                  and not isinstance(getattr(mod, n), type)} - extra
        assert public == set(docs), mod.__name__


# ---------------------------------------------------------------------------
# (a) valid calls
# ---------------------------------------------------------------------------


@mod_param
@pytest.mark.parametrize("fname", list(FUNCTIONS))
def test_valid_call(modname, fname):
    mod = MODULES[modname]
    args = _valid_args(fname)
    before = [(n, v.copy()) for n, v in args if _is_array_arg(v)]
    result = _call(mod, fname, args)
    results, shapes = _as_tuple(result, FUNCTIONS[fname][1])
    assert len(results) == len(shapes)
    for r, shape in zip(results, shapes):
        if shape == ():
            assert isinstance(r, float) and math.isfinite(r)
        else:
            assert type(r) is np.ndarray
            assert r.dtype == np.float64
            assert r.shape == shape
            assert np.all(np.isfinite(r))
            for _, v in args:  # new arrays, not views of an input
                if _is_array_arg(v):
                    assert not np.shares_memory(r, v)
    for (n, v0), (_, v1) in zip(before, [(n, v) for n, v in args if _is_array_arg(v)]):
        np.testing.assert_array_equal(v0, v1, err_msg=f"{fname} modified its argument {n}")
    # by keyword, same result; Python ints and NumPy float64 scalars are real scalars too
    _assert_same(getattr(mod, fname)(**dict(args)), result)
    kw = {n: (np.float64(v) if isinstance(v, float) else v) for n, v in args}
    _assert_same(getattr(mod, fname)(**kw), result)


def test_int_scalars_accepted():
    for mod in MODULES.values():
        a = mod.regressor(_q, _qdot, 2, 9.81)
        np.testing.assert_array_equal(a, mod.regressor(_q, _qdot, 2.0, 9.81))


def test_float_build_is_float():
    assert kernels.real_bytes == 8 and kernels_f32.real_bytes == 4
    Q64 = kernels.allocation_matrix(0.2, 0.25, 0.05, 0.016)
    Q32 = kernels_f32.allocation_matrix(0.2, 0.25, 0.05, 0.016)
    np.testing.assert_allclose(Q32, Q64, rtol=1e-6)
    np.testing.assert_array_equal(Q32, Q32.astype(np.float32).astype(np.float64))


# ---------------------------------------------------------------------------
# (b) array arguments: shape, dtype, type, non-finite values
# ---------------------------------------------------------------------------


def _bad_shapes(a):
    out = {"0-d": np.array(1.0), "leading-axis": a[None]}
    if a.ndim == 1:
        out["one-more"] = np.append(a, 1.0)
        out["one-less"] = a[:-1].copy()
        out["column"] = a[:, None].copy()
        out["row"] = a[None, :].copy()
    else:
        r, c = a.shape
        out["one-more-row"] = np.vstack([a, np.ones((1, c))])
        out["one-more-col"] = np.hstack([a, np.ones((r, 1))])
        out["one-more-flat"] = np.append(a.ravel(), 1.0)
        out["flattened"] = a.ravel().copy()
        out["trailing-axis"] = a[..., None].copy()
        if r != c:
            out["transposed"] = a.T.copy()
    return out


SHAPE_CASES = [(f, n, k) for f, n in ARRAY_ARGS
               for k in _bad_shapes(dict(FUNCTIONS[f][0])[n])]


def _expect_value_error(mod, fname, args, name, *texts):
    with pytest.raises(ValueError) as info:
        _call(mod, fname, args)
    msg = str(info.value)
    assert f"'{name}'" in msg, msg
    assert fname in msg, msg
    for t in texts:
        assert t in msg, msg


@mod_param
@pytest.mark.parametrize("fname, name, kind", SHAPE_CASES)
def test_array_wrong_shape(modname, fname, name, kind):
    args = _valid_args(fname)
    good = dict(args)[name]
    _expect_value_error(MODULES[modname], fname, _replace(args, name, _bad_shapes(good)[kind]),
                        name, _shape_text(good.shape))


@mod_param
@pytest.mark.parametrize("dtype", [np.float32, np.int64, np.complex128, object, np.longdouble, ">f8"])
@pytest.mark.parametrize("fname, name", ARRAY_ARGS)
def test_array_wrong_dtype(modname, fname, name, dtype):
    args = _valid_args(fname)
    good = dict(args)[name]
    _expect_value_error(MODULES[modname], fname, _replace(args, name, good.astype(dtype)), name,
                        _shape_text(good.shape))


@mod_param
@pytest.mark.parametrize("fname, name", ARRAY_ARGS)
def test_array_as_list(modname, fname, name):
    args = _valid_args(fname)
    good = dict(args)[name]
    _expect_value_error(MODULES[modname], fname, _replace(args, name, good.tolist()), name,
                        _shape_text(good.shape))
    _expect_value_error(MODULES[modname], fname, _replace(args, name, tuple(good.ravel())), name)


@mod_param
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf], ids=["nan", "inf", "-inf"])
@pytest.mark.parametrize("fname, name", ARRAY_ARGS)
def test_array_non_finite(modname, fname, name, bad):
    args = _valid_args(fname)
    good = dict(args)[name]
    for pos in sorted({0, good.size // 2, good.size - 1}):
        a = good.copy()
        a.flat[pos] = bad
        _expect_value_error(MODULES[modname], fname, _replace(args, name, a), name, "non-finite")


# ---------------------------------------------------------------------------
# (c) scalar arguments
# ---------------------------------------------------------------------------

BAD_SCALARS = {
    "nan": (float("nan"), ValueError),
    "inf": (float("inf"), ValueError),
    "-inf": (float("-inf"), ValueError),
    "np-nan": (np.float64("nan"), ValueError),
    "str": ("1.0", (ValueError, TypeError)),
    "None": (None, (ValueError, TypeError)),
    "True": (True, (ValueError, TypeError)),
    "False": (False, (ValueError, TypeError)),
    "1-elem-array": (np.array([1.0]), (ValueError, TypeError)),
    "0-d-array": (np.array(1.0), (ValueError, TypeError)),
    "complex": (1.0 + 0j, (ValueError, TypeError)),
}


@mod_param
@pytest.mark.parametrize("kind", list(BAD_SCALARS))
@pytest.mark.parametrize("fname, name", SCALAR_ARGS)
def test_scalar_bad(modname, fname, name, kind):
    value, exc = BAD_SCALARS[kind]
    args = _replace(_valid_args(fname), name, value)
    with pytest.raises(exc) as info:
        _call(MODULES[modname], fname, args)
    assert f"'{name}'" in str(info.value), str(info.value)


# ---------------------------------------------------------------------------
# (d) allocate's equal_tilt is a bool, nothing else
# ---------------------------------------------------------------------------


@mod_param
@pytest.mark.parametrize("value", [0, 1, 1.0, "True", None, np.bool_(True), np.array(True), [True]],
                         ids=["0", "1", "1.0", "str", "None", "np.bool_", "0-d-array", "list"])
def test_equal_tilt_must_be_bool(modname, value):
    args = _replace(_valid_args("allocate"), "equal_tilt", value)
    with pytest.raises((ValueError, TypeError)) as info:
        _call(MODULES[modname], "allocate", args)
    assert "'equal_tilt'" in str(info.value)


@mod_param
def test_equal_tilt_switches(modname):
    mod = MODULES[modname]
    args = _valid_args("allocate")
    T0, a0 = _call(mod, "allocate", _replace(args, "equal_tilt", False))
    T1, a1 = _call(mod, "allocate", _replace(args, "equal_tilt", True))
    assert np.all(a1 == a1[0]) and not np.all(a0 == a0[0])  # 4.3 equal tilts, 4.2 not
    assert not np.array_equal(T0, T1)


# ---------------------------------------------------------------------------
# (e) non-contiguous / read-only arrays
# ---------------------------------------------------------------------------


def _layouts(a):
    """Equal-valued arrays that are not C-contiguous (plus a read-only one)."""
    out = {}
    if a.ndim == 1:
        big = np.full(2 * a.size + 1, np.nan)
        big[1::2] = a
        out["strided"] = big[1::2]
        out["reversed"] = a[::-1].copy()[::-1]
    else:
        out["fortran"] = np.asfortranarray(a)
        big = np.full((2 * a.shape[0], 3 * a.shape[1]), np.nan)
        big[::2, ::3] = a
        out["strided"] = big[::2, ::3]
        out["reversed"] = a[::-1, ::-1].copy()[::-1, ::-1]
        out["transposed-view"] = a.T.copy().T
    ro = a.copy()
    ro.setflags(write=False)
    out["read-only"] = ro
    return out


LAYOUT_CASES = [(f, n, k) for f, n in ARRAY_ARGS for k in _layouts(dict(FUNCTIONS[f][0])[n])]


@mod_param
@pytest.mark.parametrize("fname, name, kind", LAYOUT_CASES)
def test_noncontiguous_same_result(modname, fname, name, kind):
    mod = MODULES[modname]
    args = _valid_args(fname)
    view = _layouts(dict(args)[name])[kind]
    if kind != "read-only":
        assert not view.flags.c_contiguous
    _assert_same(_call(mod, fname, _replace(args, name, view)), _call(mod, fname, args))


@mod_param
@pytest.mark.parametrize("fname", list(FUNCTIONS))
def test_noncontiguous_all_arguments_at_once(modname, fname):
    mod = MODULES[modname]
    args = _valid_args(fname)
    strided = [(n, _layouts(v)["strided"] if _is_array_arg(v) else v) for n, v in args]
    _assert_same(_call(mod, fname, strided), _call(mod, fname, args))


# ---------------------------------------------------------------------------
# defects found by this file, fixed in cpp/kernel_call.hpp
# ---------------------------------------------------------------------------

@mod_param
def test_scalar_int_too_large_for_double(modname):
    with pytest.raises((ValueError, TypeError, OverflowError)) as info:
        MODULES[modname].allocation_matrix(10**400, 0.25, 0.05, 0.016)
    assert "'Lx'" in str(info.value)


@pytest.mark.parametrize("where", ["array", "scalar"])
def test_f32_rejects_values_beyond_float_range(where):
    if where == "array":
        q = _q.copy()
        q[3] = 1e39
        call, name = (lambda: kernels_f32.rotation(q)), "q"
    else:
        call, name = (lambda: kernels_f32.allocation_matrix(1e39, 0.25, 0.05, 0.016)), "Lx"
    with pytest.raises(ValueError) as info:
        call()
    assert f"'{name}'" in str(info.value)

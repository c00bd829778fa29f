"""Physical ranges of the controller's parameters (issue 10, item 8; decision D-28).

One table (cpp/tr_controller.c, ``tiltmrac.kernels.PARAM_RANGES``) checked by the controller's
init; ``tiltmrac.Controller(dict)`` and ``runtime/params.validate`` both meet it, with the same
words. Wrong types are TypeErrors naming the field and the type expected.
"""
import math
import re
from pathlib import Path

import numpy as np
import pytest
from controller_fixtures import paper_params
from hypothesis import given, settings
from hypothesis import strategies as st

import tiltmrac
from tiltmrac import kernels
from tiltmrac.runtime import params

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.filterwarnings("ignore::tiltmrac.runtime.params.ParameterWarning")


def toml_form(par):
    """The dict of paper_params in the input form of params.validate (no P: it is computed)."""
    return {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in par.items() if k != "P"}


# ------------------------------------------------------------------ the examples

@pytest.mark.parametrize("field, value, words", [
    ("dt", 5e-324, r"must be in \[0\.0001, 0\.1\] s \(control period"),
    ("kappa", 1e308, r"must be in \(0, 1000\] N"),
    ("kappa", 19.62, r"must be below the hover thrust m g"),
    ("m", 1e6, r"must be in \[0\.001, 100\] kg"),
    ("gamma", np.r_[np.full(38, 2.0), 1e300], r"must be in \[1e-06, 1e\+09\] \(adaptation rate.*\), entry 38 \(row-major\) is 1e\+300$"),
    ("I", np.diag([0.02, 1e-300, 0.03]), r"must be, on its diagonal, in \[1e-07, 1000\] kg m\^2"),
])
def test_controller_refuses_values_out_of_range(field, value, words):
    with pytest.raises(ValueError, match=rf"controller parameter '{field}': {words}"):
        tiltmrac.Controller(paper_params(**{field: value}))


@pytest.mark.parametrize("value", ["2", None, True, np.bool_(True), b"2", {"x": 1}, 2 + 0j])
def test_controller_refuses_wrong_types_naming_the_field_and_the_type(value):
    """m="2" was accepted (NumPy casts it), m=None reported as "non-finite"."""
    with pytest.raises(TypeError, match=r"'m' must be a real number \(float or int\), got "):
        tiltmrac.Controller(paper_params(m=value))


@pytest.mark.parametrize("value", ["zeros!", None, np.full(3, True), np.array(["1", "2", "3"])])
def test_controller_refuses_wrong_array_types(value):
    with pytest.raises(TypeError, match=r"'r_C' must be a real array \(floats or ints\) of shape \(3,\), got "):
        tiltmrac.Controller(paper_params(r_C=value))


def test_integers_and_other_real_dtypes_are_values():
    a = tiltmrac.Controller(paper_params(m=2, r_C=np.array([0, 0, 0], dtype=np.int32)))
    b = tiltmrac.Controller(paper_params(m=np.float32(2.0), r_C=np.zeros(3)))
    assert a.steps == b.steps == 0


@pytest.mark.parametrize("field, value", [("dt", 5e-324), ("kappa", 1e308), ("m", 1e6), ("dt", 0.2),
                                          ("kappa", 19.62), ("T_max", 1e5), ("g", 1e5), ("h_max", 1e12)])
def test_params_validate_meets_the_same_rule(field, value):
    with pytest.raises(params.ParameterError) as err:
        params.validate(toml_form(paper_params(**{field: value})), source="x.toml")
    assert err.value.field == field and str(err.value).startswith(f"x.toml: parameter '{field}': must ")
    with pytest.raises(ValueError) as direct:
        tiltmrac.Controller(paper_params(**{field: value}))
    assert str(direct.value) == f"controller parameter '{field}': {err.value.reason}"


@pytest.mark.parametrize("value", ["2", None, True])
def test_params_validate_refuses_wrong_types(value):
    with pytest.raises(params.ParameterError, match=r"parameter 'm': must be a number"):
        params.validate(toml_form(paper_params(m=value)))


def test_paper_file_is_inside_every_range():
    par = params.load(ROOT / "configs" / "paper.toml")
    assert kernels.check_params(par) is None


# ------------------------------------------------------------------ the table itself

def _set(par, field, value, index=0):
    """par with entry `index` of field (a diagonal entry for DIAGONAL scope) set to value."""
    r = kernels.PARAM_RANGES[field]
    cur = np.array(par[field], dtype=float)
    if cur.ndim == 0:
        return dict(par, **{field: value})
    if r["scope"] == "diagonal":
        cur[index, index] = value
    else:
        cur.flat[index] = value
    return dict(par, **{field: cur})


def _index(field, draw_i):
    """An entry that adapt = "blocks" lets be nonzero (theta_bar, theta0: row 0, columns 0-2)."""
    n = {"r_C": 3, "J": 3, "gamma": 39, "I": 3, "KP": 6, "KD": 6, "Q1": 12, "M": 12}.get(field, 1)
    if field in ("theta_bar", "theta0"):
        return draw_i % 3
    return draw_i % n


def _outside(r, draw):
    """A value just outside [lo, hi] (the bound itself where it is open), or far outside."""
    below = r["lo"] if r["lo_open"] else np.nextafter(r["lo"], -np.inf)
    above = r["hi"] if r["hi_open"] else np.nextafter(r["hi"], np.inf)
    return draw(st.sampled_from([below, above, r["lo"] - abs(r["lo"]) - 1.0, r["hi"] * 10 + 1.0,
                                 -1e308, 1e308]))


def _inside(r, draw):
    lo = np.nextafter(r["lo"], np.inf) if r["lo_open"] else r["lo"]
    hi = np.nextafter(r["hi"], -np.inf) if r["hi_open"] else r["hi"]
    return draw(st.sampled_from([lo, hi, 0.5 * (lo + hi)]) | st.floats(lo, hi))


RANGED = sorted(kernels.PARAM_RANGES)


def test_the_table_covers_every_real_field_but_p():
    assert set(RANGED) == set(params.FIELDS) - {"P", "law", "alloc", "adapt"}
    for name, r in kernels.PARAM_RANGES.items():
        assert r["lo"] < r["hi"] and r["scope"] in ("entries", "diagonal") and r["why"], name


@settings(max_examples=300, deadline=None)
@given(field=st.sampled_from(RANGED), i=st.integers(0, 38), data=st.data())
def test_every_value_outside_its_range_is_refused_naming_the_field(field, i, data):
    r = kernels.PARAM_RANGES[field]
    value = _outside(r, data.draw)
    par = _set(paper_params(), field, value, _index(field, i))
    with pytest.raises(ValueError, match=rf"^controller parameter '{field}': must be(, on its diagonal,)? in "):
        tiltmrac.Controller(par)
    bad = kernels.check_params(par)
    assert bad is not None and bad[0] == field
    with pytest.raises(params.ParameterError) as err:
        params.validate(toml_form(par))
    # the matrices' definiteness is checked first in Python, with the smallest eigenvalue
    assert err.value.field == field and (err.value.reason == bad[1] or "positive definite" in err.value.reason)


@settings(max_examples=300, deadline=None)
@given(field=st.sampled_from(RANGED), i=st.integers(0, 38), data=st.data())
def test_no_value_inside_its_range_is_refused_for_the_range(field, i, data):
    """Inside the range the range never refuses; a cross-field rule may (kappa < m g, the
    phi_ref filter's bounds, P of (40), the set (37)), and then says which."""
    r = kernels.PARAM_RANGES[field]
    par = _set(paper_params(), field, _inside(r, data.draw), _index(field, i))
    try:
        tiltmrac.Controller(par)
    except ValueError as err:
        assert " in [" not in str(err) and " in (" not in str(err), str(err)
        assert re.match(r"controller parameter '\w+': must (be|keep|solve)", str(err)), str(err)


def test_docs_table_is_the_c_table():
    """docs/controller.md, "Parameter ranges", lists each range as the C table has it."""
    text = (ROOT / "docs" / "controller.md").read_text()
    section = text.split("## Parameter ranges", 1)[1].split("\n## ", 1)[0]
    rows = {m.group(1): m.group(2) for m in re.finditer(r"^\| `(\w+)` \| ([^|]+) \|", section, re.M)}
    for name, r in kernels.PARAM_RANGES.items():
        want = f"{'(' if r['lo_open'] else '['}{r['lo']:g}, {r['hi']:g}{')' if r['hi_open'] else ']'}"
        assert name in rows and rows[name].strip().startswith(want), (name, rows.get(name), want)
    assert math.isclose(kernels.PARAM_RANGES["dt"]["lo"], 1e-4)

"""tr_bvls (cpp/tr_bvls.c) against scipy.optimize.lsq_linear(method='bvls').

The C driver tests/c/test_bvls.c is compiled with gcc into a temporary
directory; cases go to it on stdin and the solutions come back on stdout.

Accuracy measure: residual norms r = ||A x - b||; the error of the C residual
is taken relative to s = max(r_ref, ||b||, ||A||_F ||x_ref||), the scale on
which the residual is computed at all (r_ref alone is meaningless when the
system is consistent and r_ref ~ 1e-16).  Where r_ref is not small
(r_ref > 1e-3 s) the error is also checked relative to r_ref itself.
"""
import os
import platform
import re
import shutil
import subprocess

import numpy as np
import pytest
from scipy.optimize import lsq_linear

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CPP = os.path.join(ROOT, "cpp")
SRC = os.path.join(CPP, "tr_bvls.c")
DRIVER = os.path.join(ROOT, "tests", "c", "test_bvls.c")
STRICT = ["-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror"]
RTOL = 1e-9
N_RANDOM = 3000

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")


def _build(tmpdir, name, extra=()):
    exe = os.path.join(str(tmpdir), name)
    subprocess.run(["gcc", *STRICT, "-O2", *extra, "-I", CPP, DRIVER, SRC, "-lm", "-o", exe],
                   check=True, capture_output=True, text=True)
    return exe


@pytest.fixture(scope="module")
def exe(tmp_path_factory):
    return _build(tmp_path_factory.mktemp("bvls"), "test_bvls")


@pytest.fixture(scope="module")
def exe_float(tmp_path_factory):
    return _build(tmp_path_factory.mktemp("bvls_f"), "test_bvls_f", ["-DTR_REAL_FLOAT"])


def run_c(exe, cases):
    """cases: list of (A (m,n), b, lo, hi) -> list of (rc, x or None)."""
    lines = []
    for A, b, lo, hi in cases:
        A = np.asarray(A, float)
        m, n = A.shape
        vals = list(A.flatten(order="F")) + list(b) + list(lo) + list(hi)
        lines.append(f"{m} {n} " + " ".join(repr(float(v)) for v in vals))
    out = subprocess.run([exe], input="\n".join(lines) + "\n", capture_output=True,
                         text=True, check=True).stdout.split("\n")
    res = []
    for _case, line in zip(cases, out):
        tok = line.split()
        rc = int(tok[0])
        res.append((rc, np.array([float(t) for t in tok[1:]]) if rc == 0 else None))
    assert len(res) == len(cases)
    return res


def reference(A, b, lo, hi):
    """scipy bvls; variables with lo == hi are substituted out (scipy wants lo < hi)."""
    A = np.asarray(A, float)
    fixed = lo == hi
    x = np.where(fixed, lo, 0.0)
    if fixed.all():
        return x
    bb = b - A[:, fixed] @ lo[fixed]
    sol = lsq_linear(A[:, ~fixed], bb, bounds=(lo[~fixed], hi[~fixed]), method="bvls",
                     tol=1e-15, max_iter=1000)
    x[~fixed] = np.clip(sol.x, lo[~fixed], hi[~fixed])
    return x


# ---------------------------------------------------------------------------
# random cases
# ---------------------------------------------------------------------------
KINDS = ["gauss", "equal_rows", "dep_cols", "rank2", "near_dep", "bad_scale",
         "allocation", "general", "zero_col"]


def _allocation_matrix(rng):
    """u = [Fx, Fz, Mx, My, Mz] = A T for four propellers at one tilt alpha."""
    a = rng.uniform(-1.5, 1.5)
    Lx, Ly, Lz = rng.uniform(0.1, 0.4), rng.uniform(0.1, 0.4), rng.uniform(-0.05, 0.05)
    kT = rng.uniform(0.005, 0.05)
    r = np.array([[Lx, Ly, Lz], [-Lx, Ly, Lz], [-Lx, -Ly, Lz], [Lx, -Ly, Lz]])
    d = np.array([1.0, -1.0, 1.0, -1.0])
    nvec = np.array([np.sin(a), 0.0, np.cos(a)])
    A = np.zeros((5, 4))
    for i in range(4):
        mom = np.cross(r[i], nvec) + d[i] * kT * nvec
        A[:, i] = [nvec[0], nvec[2], *mom]
    return A


def make_case(rng, kind):
    m, n = 5, 4
    if kind == "gauss":
        A = rng.standard_normal((m, n))
    elif kind == "equal_rows":
        A = rng.standard_normal((m, n))
        i, j = rng.choice(m, 2, replace=False)
        A[j] = A[i]
    elif kind == "dep_cols":
        A = rng.standard_normal((m, n))
        i, j, l = rng.choice(n, 3, replace=False)
        A[:, l] = A[:, i] if rng.random() < 0.5 else rng.normal() * A[:, i] + rng.normal() * A[:, j]
    elif kind == "rank2":
        A = rng.standard_normal((m, 2)) @ rng.standard_normal((2, n))
    elif kind == "near_dep":
        A = rng.standard_normal((m, n))
        i, j = rng.choice(n, 2, replace=False)
        A[:, j] = A[:, i] + 10.0 ** rng.uniform(-12, -4) * rng.standard_normal(m)
    elif kind == "bad_scale":
        A = (10.0 ** rng.uniform(-4, 4, (m, 1))) * rng.standard_normal((m, n)) \
            * (10.0 ** rng.uniform(-3, 3, (1, n)))
    elif kind == "allocation":
        A = _allocation_matrix(rng)
    elif kind == "general":
        m, n = int(rng.integers(1, 9)), int(rng.integers(1, 5))
        A = rng.standard_normal((m, n))
    elif kind == "zero_col":
        A = rng.standard_normal((m, n))
        A[:, rng.integers(n)] = 0.0
        if rng.random() < 0.1:
            A[:] = 0.0
    else:
        raise ValueError(kind)

    if kind == "general":
        lo = rng.uniform(-5, 2, n)
        hi = lo + rng.uniform(0, 5, n)
        fix = rng.random(n) < 0.1  # some fixed variables, lo == hi
        hi[fix] = lo[fix]
    else:
        tmax = rng.uniform(0.5, 20.0)
        lo = np.zeros(n)
        hi = np.full(n, tmax) if rng.random() < 0.7 else rng.uniform(0.5, 20.0, n)

    mode = rng.integers(3)
    if mode == 0:  # arbitrary b
        b = rng.standard_normal(m) * rng.uniform(0.1, 3) * np.abs(A).max(initial=1.0) * hi.max()
    elif mode == 1:  # reachable (nearly) from inside the box
        xin = lo + (hi - lo) * rng.uniform(0.05, 0.95, n)
        b = A @ xin + (rng.standard_normal(m) * 1e-3 * np.abs(A @ xin).max(initial=0.0)
                       if rng.random() < 0.5 else 0.0)
    else:  # from far outside the box
        xout = lo + (hi - lo) * rng.uniform(-2, 3, n)
        b = A @ xout
    return A, b, lo, hi


@pytest.fixture(scope="module")
def random_results(exe):
    rng = np.random.default_rng(20240611)
    kinds = [KINDS[i % len(KINDS)] for i in range(N_RANDOM)]
    cases = [make_case(rng, k) for k in kinds]
    return kinds, cases, run_c(exe, cases)


def _errors(A, b, x_c, x_r):
    r_c = np.linalg.norm(A @ x_c - b)
    r_r = np.linalg.norm(A @ x_r - b)
    s = max(r_r, np.linalg.norm(b), np.linalg.norm(A) * np.linalg.norm(x_r), 1e-300)
    return r_c, r_r, s


def test_random_against_scipy(random_results):
    kinds, cases, out = random_results
    worst = {}
    worst_x = 0.0
    n_x = 0
    for kind, (A, b, lo, hi), (rc, x) in zip(kinds, cases, out):
        assert rc == 0
        assert np.all(x >= lo) and np.all(x <= hi), (kind, x, lo, hi)
        x_r = reference(A, b, lo, hi)
        r_c, r_r, s = _errors(A, b, x, x_r)
        e_abs = abs(r_c - r_r) / s
        e_rel = abs(r_c - r_r) / r_r if r_r > 1e-3 * s else 0.0
        w = worst.setdefault(kind, [0.0, 0.0, 0.0])
        w[0] = max(w[0], e_abs)
        w[1] = max(w[1], e_rel)
        w[2] = max(w[2], (r_c - r_r) / s)  # > 0: C worse than scipy
        assert e_abs <= RTOL, (kind, r_c, r_r, s, A, b, lo, hi, x, x_r)
        assert e_rel <= RTOL, (kind, r_c, r_r, A, b, lo, hi, x, x_r)
        # unique minimizer (full column rank, well conditioned): compare x
        if A.shape[0] >= A.shape[1] and np.linalg.cond(A) < 1e4:
            n_x += 1
            ex = np.linalg.norm(x - x_r) / max(np.linalg.norm(x_r), np.abs(hi).max(), 1e-300)
            worst_x = max(worst_x, ex)
            assert ex <= RTOL, (kind, A, b, lo, hi, x, x_r)
    print("\nworst residual error per kind: [vs scale, vs r_ref, signed (C - scipy)/scale]")
    for k, v in worst.items():
        print(f"  {k:11s} {v[0]:.2e} {v[1]:.2e} {v[2]:+.2e}")
    print(f"worst x error ({n_x} unique cases): {worst_x:.2e}")


def test_min_norm_tie_break(exe):
    # two equal columns: x0 + x1 = 2 is the whole optimal set in the box
    a = np.array([1.0, 2.0, -1.0, 0.5, 3.0])
    A = np.column_stack([a, a, [1, 0, 0, 0, 0], [0, 1, 0, 0, 0]]).astype(float)
    b = 2.0 * a
    lo, hi = np.zeros(4), np.full(4, 10.0)
    lo2 = lo.copy()
    lo2[1] = 1.5
    (rc1, x1), (rc2, x2) = run_c(exe, [(A, b, lo, hi), (A, b, lo2, hi)])
    assert rc1 == 0 and rc2 == 0
    np.testing.assert_allclose(x1, [1.0, 1.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(x2, [0.5, 1.5, 0.0, 0.0], atol=1e-12)


def test_known_solutions(exe):
    I = np.eye(4)
    cases = [
        (np.vstack([I, np.zeros((1, 4))]), np.array([-1.0, 0.5, 3.0, 2.0, 7.0]), np.zeros(4),
         np.full(4, 2.0)),  # projection onto the box
        (np.ones((5, 4)), np.full(5, 100.0), np.zeros(4), np.full(4, 3.0)),  # all at hi
        (np.zeros((5, 4)), np.ones(5), np.array([-1.0, 1.0, -3.0, 2.0]),
         np.array([1.0, 2.0, -2.0, 2.0])),  # A = 0: min-norm point of the box
    ]
    out = run_c(exe, cases)
    np.testing.assert_allclose(out[0][1], [0.0, 0.5, 2.0, 2.0], atol=1e-15)
    np.testing.assert_allclose(out[1][1], [3.0, 3.0, 3.0, 3.0], atol=1e-15)
    np.testing.assert_allclose(out[2][1], [0.0, 1.0, -2.0, 2.0], atol=1e-15)
    assert all(rc == 0 for rc, _ in out)


def test_bad_arguments(exe):
    A = np.ones((5, 4))
    b, lo, hi = np.ones(5), np.zeros(4), np.ones(4)
    nan, inf = float("nan"), float("inf")
    bad = [
        (np.ones((0, 4)), np.ones(0), lo, hi),
        (np.ones((9, 4)), np.ones(9), lo, hi),
        (np.ones((5, 0)), b, np.zeros(0), np.zeros(0)),
        (np.ones((5, 5)), b, np.zeros(5), np.ones(5)),
        (A, b, np.array([0, 2.0, 0, 0]), hi),  # lo > hi
        (np.where(np.eye(5, 4) > 0, nan, 1.0), b, lo, hi),
        (A, np.array([1, 1, inf, 1, 1.0]), lo, hi),
        (A, b, np.array([-inf, 0, 0, 0]), hi),
        (A, b, lo, np.array([1, 1, inf, 1.0])),
        (A, b, lo, np.array([1, nan, 1, 1.0])),
    ]
    good = [(np.ones((1, 1)), np.ones(1), np.zeros(1), np.ones(1)),
            (np.ones((8, 4)), np.ones(8), lo, hi),
            (np.ones((2, 4)), np.ones(2), lo, hi)]
    out = run_c(exe, bad + good)
    assert [rc for rc, _ in out] == [-1] * len(bad) + [0] * len(good)


def test_float_build_compiles_and_agrees(exe_float, random_results, tmp_path):
    # strict single-precision build: no implicit double promotion anywhere
    for extra in ([], ["-DTR_REAL_FLOAT"]):
        subprocess.run(["gcc", *STRICT, "-Wdouble-promotion", "-Wfloat-conversion",
                        "-Wconversion", "-Wshadow", *extra, "-I", CPP, "-c", SRC, "-o",
                        str(tmp_path / "o.o")], check=True, capture_output=True, text=True)
    if platform.machine() == "x86_64" and shutil.which("objdump"):
        subprocess.run(["gcc", *STRICT, "-O2", "-DTR_REAL_FLOAT", "-I", CPP, "-c", SRC, "-o",
                        str(tmp_path / "f.o")], check=True)
        dis = subprocess.run(["objdump", "-d", str(tmp_path / "f.o")], capture_output=True,
                             text=True, check=True).stdout
        assert not re.search(r"\b\w+(sd|pd)\b\s", dis.replace("cvtsi2ss", "")), \
            "double-precision instructions in the float build"
    src = open(SRC).read()
    assert not re.search(r"\b(sqrtf?|fabsf?)\s*\(", src)

    kinds, cases, out = random_results
    sel = [i for i, (A, _, _, _) in enumerate(cases)
           if A.shape[0] >= A.shape[1] and np.linalg.cond(A) < 1e3]
    out_f = run_c(exe_float, [cases[i] for i in sel])
    worst = 0.0
    for i, (rc, x) in zip(sel, out_f):
        A, b, lo, hi = cases[i]
        assert rc == 0
        x_r = reference(A, b, lo, hi)
        r_c, r_r, s = _errors(A, b, x, x_r)
        worst = max(worst, abs(r_c - r_r) / s)
    print(f"\nfloat build: worst residual error / scale over {len(sel)} cases: {worst:.2e}")
    assert worst < 1e-4

"""Controller parameters: load a TOML file, validate it, compute P of (40).

``load(path)`` reads a parameter file (``configs/paper.toml`` holds the paper's
flight test) and ``validate(raw)`` checks a dict of the same form; both return
a dict with exactly the field names of the C struct ``tr_params``
(``cpp/tr_controller.h``), in that struct's order (``FIELDS``):

=============  ========  ==========  =============================================
field          shape     unit        meaning (range: PARAM_RANGES, below)
=============  ========  ==========  =============================================
Lx, Ly         ()        m           propeller geometry (docs/conventions.md)
Lz             ()        m           height of the rotor plane above A
k              ()        N s^2       thrust coefficient of (27), T = k Omega_dot^2
kT             ()        m           drag-to-thrust ratio of (28)
m              ()        kg          the UAV's mass (decision D-12)
g              ()        m/s^2       gravity
r_C            (3,)      m           estimate of the centre of mass from A, body frame
I              (3, 3)    kg m^2      estimate of the inertia about A, symmetric PD
J              (3,)      kg m^2      propeller principal inertia (Jx blade axis)
KP, KD         (6, 6)    1/s^2, 1/s  PD gains of (18), symmetric PD
P              (12, 12)  -           computed: 0 = A_ref^T P + P A_ref + Q1 (40)
Q1             (12, 12)  -           weight of (40), symmetric PD
M              (12, 12)  -           constraint weight of (38), symmetric PD; "P": P of (40)
gamma          (39,)     -           Gamma = diag(gamma)
theta_bar      (39, 6)   -           Theta_bar, acceleration level (D-5); default 0
theta0         (39, 6)   -           Theta_hat(t0); default 0
h_max          ()        -           barrier level of (38)
sigma          ()        -           robustness gain of (46), (47)
p              ()        -           exponent of (46), a natural number
kappa          ()        N           threshold of mu_kappa in I_{3,3}, I_{3,6}
dt             ()        s           control period (one RK4 step of Theta_hat)
T_max          ()        N           per-propeller thrust limit
alpha_max      ()        rad         tilt limit |alpha_i| <= alpha_max
theta_max      ()        rad         pitch limit of a valid measurement
phi_filter_hz  ()        Hz          bandwidth of the phi_ref differentiator
law            str       -           "mrac" (46) | "emod" (47) | "none"
alloc          str       -           "independent" (Th. 4.2) | "equal" (Th. 4.3) | "bounded" |
                                     "locked" (every alpha_i = 0: the conventional quadcopter, D-22)
adapt          str       -           "blocks" (the 117 entries of Theta's structure in (18), D-19) | "full" (234)
=============  ========  ==========  =============================================

Arrays come back as C-contiguous float64 NumPy arrays of the shapes above,
numbers as Python floats (``p`` too: it is a ``casadi_real`` in C), ``law`` and
``alloc`` as strings. Matrices are row-major (a TOML matrix is a list of rows).

Input forms (the TOML file and ``validate``'s dict alike):

* a number for a scalar (TOML integers are accepted; booleans are not);
* an array (nested, a list of rows) of the field's shape;
* ``{ diag = [d1, ..., dn] }`` for a square matrix (``I``, ``KP``, ``KD``,
  ``Q1``, ``M``): the diagonal matrix diag(d);
* ``"zeros"`` for ``theta_bar`` and ``theta0``, which may also be omitted (zeros);
* ``P`` may be omitted (it is always computed); if given, it must solve (40);
* ``"P"`` for ``M``: the solution P of (40) for the given KP, KD, Q1, which meets
  Theorem 5.1's premise A_ref^T M + M A_ref <= 0 (the left side is then -Q1).

Ranges: every real field has a physical range (e.g. dt in [1e-4, 0.1] s, m in
[1e-3, 100] kg), and kappa < m g, 2 pi phi_filter_hz dt <= 0.8, ...: defined once, in
cpp/tr_controller.c (decision D-28), and checked here by the controller's own init
(``tiltmrac.kernels.check_params``), so ``load``, ``validate`` and ``tiltmrac.Controller``
refuse the same values with the same words. ``tiltmrac.kernels.PARAM_RANGES`` lists them;
docs/controller.md, "Parameter ranges", gives the table with the reasons.

Every failure raises ``ParameterError`` (a ``ValueError``) naming the field,
and the file when loaded from one. ``check_initial_error(params, e0)`` checks
that the initial point lies in the constraint set (37). A matrix ``M`` for which
``A_ref^T M + M A_ref`` is not negative semidefinite, as Theorem 5.1 assumes,
raises only a ``ParameterWarning``: the paper's own ``M = 1_12`` is such a matrix.
``lyapunov_margin(KP, KD, M)`` is the number both report: the largest eigenvalue
of A_ref^T M + M A_ref (<= 0 when the premise holds), and ``premise_report``
says it in one line.

SciPy is needed (imported when P is computed), sympy and casadi never.
"""
from __future__ import annotations

import math
import numbers
import os
import warnings
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from tiltmrac import interface as _interface  # the field lists of derive/interface.py (generated)

from .core.schema import InputError, did_you_mean, read_toml

__all__ = ["FIELDS", "LAWS", "ALLOCS", "ParameterError", "ParameterWarning",
           "load", "validate", "check_initial_error", "reference_matrix", "lyapunov_p",
           "M_FROM_P", "lyapunov_margin", "premise_holds", "premise_report"]

#: The fields of tr_params, in the struct's order (derive/interface.py, as tiltmrac.interface).
FIELDS = _interface.PARAM_FIELDS

#: Names of the adaptive laws (tr_law), the allocations (tr_alloc) and the adaptations (tr_adapt).
LAWS, ALLOCS, ADAPTS = (_interface.PARAM_CHOICES[k] for k in ("law", "alloc", "adapt"))

_SHAPES = {k: s for k, s in _interface.PARAM_SHAPES.items() if s}
_SCALARS = tuple(k for k, s in _interface.PARAM_SHAPES.items() if not s and k not in _interface.PARAM_CHOICES)
_SPD = ("I", "KP", "KD", "Q1", "M")                  # symmetric positive definite
_OPTIONAL = ("P", "theta_bar", "theta0")               # P computed, thetas default to zeros
_SYM_RTOL = 1e-12                                      # symmetry, relative to max |entry|
_P_RTOL = 1e-9                                         # residual of (40) accepted for a given P
_MARGIN_RTOL = 1e-12                                   # A_ref^T M + M A_ref <= 0 to rounding

#: The value of ``M`` that asks for P of (40) (Theorem 5.1's premise on M met by construction).
M_FROM_P = "P"


class ParameterError(InputError):
    """An invalid controller parameter.

    Attributes: ``field`` (the offending field name, or None for a file that is
    not TOML; also ``key``), ``source`` (the file, or None), ``reason`` (the bare message).
    """

    KEY_FORMAT = "parameter '{key}': "

    @property
    def field(self) -> str | None:
        """The offending field name (the error's key), or None."""
        return self.key


class ParameterWarning(UserWarning):
    """A parameter that is valid but outside a theorem's assumptions."""


# ------------------------------------------------------------------ public API

def load(path: str | Path) -> dict:
    """Read a TOML parameter file and return ``validate`` of its contents.

    path: str or os.PathLike. Raises ``ParameterError`` naming the file (and the
    field) on invalid TOML or an invalid parameter; OSError if it cannot be read.
    """
    source = os.fspath(path)
    return _validate(read_toml(source, ParameterError), source, stacklevel=4)


def validate(raw: dict, *, source: object = None) -> dict:
    """Check a parameter dict and return the tr_params dict (see the module docstring).

    raw: mapping of field name -> value in the input forms of the module
    docstring (numbers, nested lists or arrays, ``{diag = [...]}``, ``"zeros"``).
    It is not modified. ``source`` (optional) names the file in error messages.
    Returns a new dict with exactly ``FIELDS`` as keys, P computed from (40).
    Raises ``ParameterError`` on the first invalid field; warns
    ``ParameterWarning`` when A_ref^T M + M A_ref is not negative semidefinite.
    """
    return _validate(raw, source, stacklevel=4)


def _validate(raw, source, stacklevel):
    if not isinstance(raw, dict):
        raise ParameterError(None, f"parameters must be a table (dict), got {type(raw).__name__}", source)
    _check_keys(raw, source)

    m_from_p = _is_m_from_p(raw["M"])
    out = {}
    for name in FIELDS:
        if name in ("P", "law", "alloc", "adapt") or (name == "M" and m_from_p):
            continue
        if name in _SCALARS:
            out[name] = _scalar(name, raw[name], source)
        else:
            out[name] = _array(name, raw.get(name, "zeros"), source)
    out["law"] = _choice("law", raw["law"], LAWS, source)
    out["alloc"] = _choice("alloc", raw["alloc"], ALLOCS, source)
    out["adapt"] = _choice("adapt", raw["adapt"], ADAPTS, source)

    _check_values(out, source)
    if out["adapt"] == "blocks":
        _check_block_structure(out, source)
    A = reference_matrix(out["KP"], out["KD"])
    _require_hurwitz(A, source)
    out["P"] = lyapunov_p(out["KP"], out["KD"], out["Q1"], source=source)
    if m_from_p:
        out["M"] = out["P"].copy()
    if "P" in raw:
        _check_given_p(_array("P", raw["P"], source), A, out["Q1"], source)
    _warn_if_m_not_lyapunov(A, out["M"], source, stacklevel)
    return {name: out[name] for name in FIELDS}


def reference_matrix(KP: ArrayLike, KD: ArrayLike) -> np.ndarray:
    """A_ref of (25): [[0_6, 1_6], [-KP, -KD]], (12, 12), from KP, KD (6, 6)."""
    A = np.zeros((12, 12))
    A[:6, 6:] = np.eye(6)
    A[6:, :6] = -np.asarray(KP, dtype=float)
    A[6:, 6:] = -np.asarray(KD, dtype=float)
    return A


def lyapunov_p(KP: ArrayLike, KD: ArrayLike, Q1: ArrayLike, *, source: object = None) -> np.ndarray:
    """P (12, 12) of (40): 0 = A_ref^T P + P A_ref + Q1, symmetric PD.

    SciPy's ``solve_continuous_lyapunov(a, q)`` solves a X + X a^H = q, so (40)
    is a = A_ref^T, q = -Q1. The result is symmetrized; a residual of (40)
    above 1e-10 relative, or a P that is not PD, raises ``ParameterError``.
    """
    from scipy.linalg import solve_continuous_lyapunov  # host-side only

    A = reference_matrix(KP, KD)
    Q1 = np.asarray(Q1, dtype=float)
    P = solve_continuous_lyapunov(A.T, -Q1)
    P = np.ascontiguousarray(0.5 * (P + P.T))
    if not np.all(np.isfinite(P)):
        raise ParameterError("P", "the solution of (40) is not finite (A_ref not Hurwitz?)", source)
    res = _lyapunov_residual(P, A, Q1)
    scale = max(1.0, float(np.max(np.abs(Q1))), float(np.max(np.abs(P)) * np.max(np.abs(A))))
    if res > 1e-10 * scale:
        raise ParameterError("P", f"solving (40) left a residual of {res:.3g}: KP, KD are too badly "
                                  "conditioned", source)
    if not _is_pd(P):
        raise ParameterError("P", "the solution of (40) is not positive definite", source)
    return P


def lyapunov_margin(KP: ArrayLike, KD: ArrayLike, M: ArrayLike) -> float:
    """Largest eigenvalue of A_ref^T M + M A_ref (symmetrized); KP, KD (6, 6), M (12, 12).

    Theorem 5.1 asks A_ref^T M + M A_ref <= 0 of the constraint weight M in (38): the
    premise holds when this is <= 0 (to rounding, see ``premise_holds``). For the
    paper's gains it is +49.84 with M = 1_12 and -lambda_min(Q1) = -1 with M = P.
    """
    A = reference_matrix(KP, KD)
    M = np.asarray(M, dtype=float)
    S = A.T @ M + M @ A
    return float(np.max(np.linalg.eigvalsh(0.5 * (S + S.T))))


def premise_holds(KP: ArrayLike, KD: ArrayLike, M: ArrayLike) -> bool:
    """True when A_ref^T M + M A_ref <= 0 to rounding (1e-12 of its largest entry, at least 1e-12)."""
    A = reference_matrix(KP, KD)
    M = np.asarray(M, dtype=float)
    scale = max(1.0, float(np.max(np.abs(A.T @ M + M @ A))))
    return lyapunov_margin(KP, KD, M) <= _MARGIN_RTOL * scale


def premise_report(params: dict) -> str:
    """One line: whether params' M meets Theorem 5.1's A_ref^T M + M A_ref <= 0, and by how much.

    params: a dict returned by ``load``/``validate``.
    """
    lam = lyapunov_margin(params["KP"], params["KD"], params["M"])
    verdict = "meets" if premise_holds(params["KP"], params["KD"], params["M"]) else "violates"
    return (f"M {verdict} Theorem 5.1's premise A_ref^T M + M A_ref <= 0 "
            f"(largest eigenvalue {lam:.4g})")


def check_initial_error(params: dict, e0: ArrayLike) -> None:
    """Require the initial point (e0, theta0 - theta_bar) inside the constraint set (37).

    params: a dict returned by ``load``/``validate``. e0: (12,) initial tracking
    error [q - q_ref; qdot - qdot_ref] (m, rad; m/s, rad/s). With
    dTheta = theta0 - theta_bar and the Gamma^-1 weight of decision D-4,
        h = h_max - e0^T M e0 - sum_ij dTheta_ij^2 / gamma_i
    must be > 0 (V of (39) is undefined at h <= 0). Raises ``ParameterError``
    naming 'theta0' when the adaptive-gain part alone reaches h_max (no e0 can be
    admissible), else naming 'e0' (and theta0's share). Returns None.
    """
    try:
        e = np.asarray(e0, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError("e0", "must be a numeric array of shape (12,)") from None
    if e.shape != (12,):
        raise ParameterError("e0", f"must have shape (12,), got {e.shape}")
    if not np.all(np.isfinite(e)):
        raise ParameterError("e0", "must be finite, got " + np.array2string(e, precision=3))
    M, gamma, h_max = params["M"], params["gamma"], params["h_max"]
    dtheta = params["theta0"] - params["theta_bar"]
    e_part = float(e @ M @ e)
    theta_part = float(np.sum(dtheta ** 2 / gamma[:, None]))
    h = h_max - e_part - theta_part
    if h > 0:
        return None
    budget = (f"h = h_max - e0^T M e0 - tr(dTheta^T Gamma^-1 dTheta) = {h_max:.6g} - {e_part:.6g} "
              f"- {theta_part:.6g} = {h:.6g} <= 0, outside the constraint set (37)")
    if theta_part >= h_max:
        raise ParameterError("theta0", f"theta0 - theta_bar alone exhausts h_max: {budget}")
    if theta_part > 0:
        raise ParameterError("e0", f"initial error too large for h_max with this theta0: {budget}")
    raise ParameterError("e0", f"initial error too large for h_max: {budget}")


# ------------------------------------------------------------------ parsing

def off_block_mask() -> np.ndarray:
    """(39, 6) bool: the entries of Theta outside the structure of (18),
    Theta^T = blockdiag(Theta_tran (3 x 9), Theta_rot (3 x 30))."""
    rows, cols = np.indices((39, 6))
    return (rows < 9) != (cols < 3)


def _check_block_structure(out, source):
    """adapt = "blocks" (D-19): Theta_bar and Theta_hat(t0) are zero outside the blocks."""
    for name in ("theta_bar", "theta0"):
        if np.any(out[name][off_block_mask()] != 0.0):
            raise ParameterError(name, "has nonzero entries outside the block structure of Theta in (18), "
                                       "which adapt = \"blocks\" keeps at zero", source)


def _check_keys(raw, source):
    inputs = set(FIELDS)
    for key in raw:
        if not isinstance(key, str) or key not in inputs:
            raise ParameterError(key, "unknown parameter" + _suggest(str(key), FIELDS), source)
    missing = [k for k in FIELDS if k not in raw and k not in _OPTIONAL]
    if missing:
        names = ", ".join(f"'{k}'" for k in missing)
        raise ParameterError(missing[0], f"missing (required: {names})", source)


def _suggest(word, choices):
    hit = did_you_mean(word, choices)
    return f"; did you mean '{hit}'?" if hit else f"; known parameters: {', '.join(choices)}"


def _is_number(x):
    return isinstance(x, numbers.Real) and not isinstance(x, (bool, np.bool_))


def _has_bool(x):
    if isinstance(x, (bool, np.bool_)):
        return True
    if isinstance(x, (list, tuple)):
        return any(_has_bool(v) for v in x)
    return isinstance(x, np.ndarray) and x.dtype.kind == "b"


def _scalar(name, value, source):
    if isinstance(value, np.ndarray) and value.shape == () and value.dtype.kind in "iuf":
        value = value.item()
    if not _is_number(value):
        raise ParameterError(name, f"must be a number, got {value!r}", source)
    v = float(value)
    if not math.isfinite(v):
        raise ParameterError(name, f"must be finite, got {v}", source)
    return v


def _array(name, value, source):
    shape = _SHAPES[name]
    if isinstance(value, str):
        if value == "zeros" and name in ("theta_bar", "theta0"):
            return np.zeros(shape)
        allowed = ' or "zeros"' if name in ("theta_bar", "theta0") else \
            f' or "{M_FROM_P}" (the solution of (40))' if name == "M" else ""
        raise ParameterError(name, f"must be an array of shape {shape}{allowed}, got {value!r}", source)
    if isinstance(value, dict):
        if set(value) != {"diag"} or len(shape) != 2 or shape[0] != shape[1]:
            form = "{ diag = [...] } (the only table form)" if len(shape) == 2 and shape[0] == shape[1] \
                else f"an array of shape {shape} (a table form is only for square matrices)"
            raise ParameterError(name, f"must be {form}, got a table with keys {sorted(value)}", source)
        d = _numeric(name, value["diag"], source)
        if d.shape != (shape[0],):
            raise ParameterError(name, f"diag must have {shape[0]} entries, got shape {d.shape}", source)
        _finite(name, d, source)
        return np.diag(d)
    a = _numeric(name, value, source)
    if a.shape != shape:
        raise ParameterError(name, f"must have shape {shape}, got {a.shape}", source)
    _finite(name, a, source)
    return np.ascontiguousarray(a)


def _numeric(name, value, source):
    if _has_bool(value):
        raise ParameterError(name, "must hold numbers, not booleans", source)
    try:
        a = np.array(value)
    except (TypeError, ValueError):
        raise ParameterError(name, "must be a rectangular numeric array (ragged rows?)", source) from None
    if a.dtype.kind not in "iuf":
        raise ParameterError(name, f"must be a rectangular numeric array, got {value!r:.60}", source)
    return a.astype(np.float64)


def _finite(name, a, source):
    bad = np.argwhere(~np.isfinite(a))
    if bad.size:
        idx = tuple(int(i) for i in bad[0])
        raise ParameterError(name, f"must be finite, entry {idx} is {a[idx]}", source)


def _choice(name, value, allowed, source):
    if not isinstance(value, str) or value not in allowed:
        hit = did_you_mean(value, allowed, cutoff=0.5) if isinstance(value, str) else None
        hint = f"; did you mean '{hit}'?" if hit else ""
        raise ParameterError(name, f"unknown {name} {value!r}, expected one of "
                                   f"{', '.join(repr(a) for a in allowed)}{hint}", source)
    return value


# ------------------------------------------------------------------ value rules

def _check_values(out, source):
    """Symmetry and definiteness (with the smallest eigenvalue in the message), then the physical
    ranges and the cross-field rules of the controller (decision D-28: defined once, in
    cpp/tr_controller.c; tiltmrac.kernels.PARAM_RANGES lists the ranges)."""
    for name in _SPD:
        if name in out:                                   # M = "P" is set once P is solved
            _require_spd(name, out[name], source)
    _check_ranges(out, source)


def _check_ranges(out, source):
    """Ask the controller's own init (tiltmrac.kernels.check_params) with P left to it (zeros:
    init computes P for diagonal gains; else a P of SciPy's that it accepts), so every range and
    cross-field rule has its one definition in C and its one wording. M = "P" stands in as
    P itself (1_12 where (40) has no solution: its own error follows)."""
    from tiltmrac import kernels  # the compiled controller; imports neither sympy nor casadi

    trial = {name: out[name] for name in FIELDS if name != "P" and name in out}
    if "M" not in trial:
        P = _solve_p_quietly(out)
        trial["M"] = P if np.any(P) else np.eye(12)
    bad = kernels.check_params(trial if _diagonal_gains(out) else {**trial, "P": _solve_p_quietly(out)})
    if bad is not None:
        raise ParameterError(bad[0], bad[1], source)


def _diagonal_gains(out):
    return all(np.array_equal(out[n], np.diag(np.diag(out[n]))) for n in ("KP", "KD", "Q1"))


def _solve_p_quietly(out):
    """P of (40) for the range check only (lyapunov_p reports its own failures later); zeros if none."""
    try:
        return lyapunov_p(out["KP"], out["KD"], out["Q1"])
    except (ParameterError, ValueError, np.linalg.LinAlgError):
        return np.zeros((12, 12))


def _require_spd(name, A, source):
    """Symmetric to 1e-12 relative (max |A - A^T| <= 1e-12 max |A|), PD by Cholesky."""
    asym = float(np.max(np.abs(A - A.T)))
    if asym > _SYM_RTOL * float(np.max(np.abs(A))):
        raise ParameterError(name, f"must be symmetric: max |{name} - {name}^T| = {asym:.3g}", source)
    if not _is_pd(A):
        raise ParameterError(name, f"must be positive definite: Cholesky fails{_smallest_eigenvalue(A)}", source)


def _smallest_eigenvalue(A):
    """" (smallest eigenvalue x)" for the message, or "" when LAPACK cannot say (entries near 1e308)."""
    try:
        with np.errstate(all="ignore"):
            lam = float(np.min(np.linalg.eigvalsh(0.5 * (A + A.T))))
    except np.linalg.LinAlgError:
        return ""
    return f" (smallest eigenvalue {lam:.3g})" if math.isfinite(lam) else ""


def _is_pd(A):
    try:
        np.linalg.cholesky(0.5 * (A + A.T))
    except np.linalg.LinAlgError:
        return False
    return True


def _require_hurwitz(A, source, name="KP, KD"):
    """A_ref must be Hurwitz (it is whenever KP, KD are symmetric PD; checked anyway)."""
    lam = np.linalg.eigvals(A)
    worst = float(np.max(lam.real))
    if not worst < 0:
        raise ParameterError(name, f"A_ref = [[0, 1], [-KP, -KD]] must be Hurwitz, but it has an "
                                   f"eigenvalue with real part {worst:.3g} >= 0", source)


def _lyapunov_residual(P, A, Q1):
    return float(np.max(np.abs(A.T @ P + P @ A + Q1)))


def _check_given_p(P, A, Q1, source):
    res = _lyapunov_residual(P, A, Q1)
    if res > _P_RTOL * max(1.0, float(np.max(np.abs(Q1)))):
        raise ParameterError("P", f"is computed from KP, KD, Q1 by (40); the given P leaves a residual "
                                  f"max |A_ref^T P + P A_ref + Q1| = {res:.3g} (omit P)", source)


def _is_m_from_p(value):
    return isinstance(value, str) and value == M_FROM_P


def _warn_if_m_not_lyapunov(A, M, source, stacklevel):
    KP, KD = -A[6:, :6], -A[6:, 6:]
    if not premise_holds(KP, KD, M):
        lam = lyapunov_margin(KP, KD, M)
        where = f"{source}: " if source else ""
        warnings.warn(
            f"{where}parameter 'M': A_ref^T M + M A_ref is not negative semidefinite (largest eigenvalue "
            f"{lam:.4g} > 0), which Theorem 5.1 requires of M in (38); the barrier guarantee of (46) "
            f"does not follow. The paper's own flight-test choice M = 1_12 violates it too "
            f"(A_ref^T + A_ref is indefinite unless K_P = 1_6); M = \"{M_FROM_P}\" meets it (decision D-29).",
            ParameterWarning, stacklevel=stacklevel)

"""Property tests of the C control step (cpp/tr_controller.c) through tiltmrac.Controller.

The issue's requirement: bad input never reaches an actuator. NaN or Inf measurements,
|theta| >= theta_max, h <= 0 (outside the barrier's domain), zero or negative vertical
thrust demand, an unrealizable u, thrusts beyond T_max: each gives a defined status and
finite, saturated outputs.

Every step of every example goes through Harness.step, which checks the contract of
cpp/tr_controller.h against an independent model of what the step must do:

* always: 0 <= T_i <= T_max, |alpha_i| <= alpha_max, all finite; h, V, dtheta_norm,
  phi_ref finite, V >= 0, |phi_ref| <= pi/2; only known status bits, at most one error
  bit; Theta_hat (ctrl.theta_hat) finite;
* a non-finite t / measurement / reference, or t not increasing after a good step, gives
  exactly ERR_INPUT; else |theta| >= theta_max exactly ERR_ATTITUDE; an error (these two
  and ERR_NUMERIC, which is always alone: no warning bits) holds the last good command bit
  for bit and leaves Theta_hat, ctrl.steps and t_prev alone (t_prev: the next step's
  ERR_INPUT iff t <= t_prev is checked against the last good step's t). Before any good
  step the held command is the hover trim: T = min(m g / 4, T_max), alpha 0, u = [0, m g,
  0, 0, 0], v_z = m g, V = 0, h = h_max - s0, dtheta_norm = sqrt(s0), s0 = |Theta0 -
  Theta_bar|^2_{F, Gamma^-1} (h, dtheta_norm to a relative tolerance, then bit for bit);
* a good step: h, V, dtheta_norm finite (a non-finite one is ERR_NUMERIC, KV1),
  dtheta_norm = |Theta_hat - Theta_bar|_{F, Gamma^-1} before the update,
  h <= h_max - dtheta_norm^2, OUTSIDE_BARRIER iff h <= 0, V = 0 iff h <= 0;
  LOW_THRUST iff u1 <= kappa or v_z <= kappa (KV3); T, alpha are the saturation of
  kernels.allocate / allocate_bounded / allocate_locked of cmd.u and THRUST_SATURATED / TILT_SATURATED say
  whether a clip happened; UNREALIZED iff |Q A(alpha) T - u| > 1 % |u| + 1 mN (recomputed here with
  kernels.allocation_matrix, away from a 1e-6 relative band at the threshold);
* law "mrac": barrier bits only there, BARRIER_STEP / BARRIER_SUBSTEP exclusive and never
  with OUTSIDE_BARRIER; with OUTSIDE_BARRIER or BARRIER_STEP Theta_hat is unchanged, else
  h stays > 0 at the new Theta_hat; law "none": Theta_hat never changes; adapt "blocks"
  (builds that have it, decision D-19): entries outside the blocks never change.

Strategies: parameter variations (law, alloc (all four), tiny h_max so h <= 0 is common, large gamma
so one RK4 step crosses the barrier, Theta0 near the boundary, small T_max / alpha_max,
theta_max up to just below 90 deg, unusual dt, filter bandwidth, p, sigma); measurements
and references drawn plausibly (numpy from a hypothesis-drawn seed, at a drawn scale) and
then corrupted by hypothesis-drawn overrides at any field: NaN, +-Inf, extreme finite
values (+-1e30, subnormals, 1e84 .. 1.8e308), |theta| at, just inside and beyond
theta_max and 90 deg, wild references (far away, huge accelerations, free fall
r_ddot_z = -g, huge moments); sequences of up to 8 steps on one controller with
repeated, decreasing, tiny, huge and non-finite t.

Budget (derandomized, no database): 3000 + 2500 + 2000 + 1000 + 1500 (float build) + 400 + 400
+ 400 + 400 + 400 + 400 (init's phi filter bound) = 12,400 generated examples in the passing
property tests (most are sequences of several steps; about 35,000 checked steps), plus
test_full_contract_without_known_exceptions (400). Most of the file's time is hypothesis drawing
the examples, which is why the strategies (below) are built once, at import.
test_sequences_float_build runs the sequences through tiltmrac.kernels_f32 (casadi_real =
float, the firmware's precision), where the inputs are rounded to float first.

Fixed contract violations (this file pinned them as strict xfails against the earlier C;
they are now plain regression tests, test_kv1_* .. test_kv5_*, the old reproducers in their
docstrings):

KV1 h, V, |dTheta| (or sigma |e^T P B|^p) non-finite for absurd but finite errors (q[0] =
    1e155: e^T M e overflows): now ERR_NUMERIC and the last good command held.
KV2 law "emod": a non-finite RK4 step of (47) emitted the new command and advanced
    ctrl.steps / t_prev: now ERR_NUMERIC alone, last good command held, nothing advanced.
KV3 zero vertical demand (free fall r_ddot_z = -g at e = 0, I_{3,6} lifts v_z to +kappa)
    was nominal: LOW_THRUST is now u1 <= kappa or v_z <= kappa.
KV4 init accepted phi_filter_hz with an unstable filter discretization: now rejected for
    2 pi f dt > 0.8 or (2 pi f)^2 |r_C| > g / 2 (ValueError naming 'phi_filter_hz').
KV5 alloc "bounded" gave T = 0 for |u| beyond ~2e15 N: the bounded allocation (the step's
    and kernels.allocate_bounded, both cpp/tr_allocation.c) now scales a u with |u| > 10
    T_max sum|Q_ij| down along its direction first, so T = T_max.

KV6 UNREALIZED was lost for |u| beyond ~1.3e154 (sums of squares overflowed, inf vs inf);
KV7 alloc "bounded" gave T = 0 for the same |u| (the scaling divided by an infinite norm);
    both now use scaled norms (tr_scaled_norm, cpp/tr_allocation.c).
KV8 an ERR_NUMERIC step advanced the phi_ref filter state, so a held step changed the next
    good command; the filter state is now kept only with a step that ends without error.
test_kv6_* .. test_kv8_* and test_full_contract_without_known_exceptions (no tolerated
exception at all) keep them fixed.

Not a violation, but worth knowing: with alloc "bounded" the solver never exceeds T_max,
so a huge vertical demand gives UNREALIZED and T_i = T_max but no THRUST_SATURATED (no
clip happened); the tests assert exactly that.

TILTMRAC_CONTROLLER_CONFIG=configs/paper.toml runs the suite over that file's parameters
(tests whose exact bits depend on the brief's values are then skipped).
"""
from __future__ import annotations

import math
import os
import warnings
from collections import Counter

import numpy as np
import pytest
import scipy.linalg as sl
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st
from oracle.paper import tilt_matrix  # A(alpha) (8, 4) of (29)

import tiltmrac
from tiltmrac import kernels as K

try:  # the float build (firmware precision); older builds could not import both
    from tiltmrac import kernels_f32 as K32
except ImportError:  # pragma: no cover
    K32 = None

# ---------------------------------------------------------------------------
# status bits (exported by tiltmrac.kernels)
# ---------------------------------------------------------------------------

NAMES = ["THRUST_SATURATED", "TILT_SATURATED", "UNREALIZED", "LOW_THRUST", "BARRIER_STEP",
         "BARRIER_SUBSTEP", "OUTSIDE_BARRIER", "ERR_INPUT", "ERR_ATTITUDE", "ERR_NUMERIC", "ERR_ADAPT_STEP"]
BIT = {n: getattr(K, "STATUS_" + n) for n in NAMES}
THRUST_SAT, TILT_SAT, UNREALIZED, LOW_THRUST = (BIT[n] for n in NAMES[:4])
BARRIER_STEP, BARRIER_SUBSTEP, OUTSIDE = (BIT[n] for n in NAMES[4:7])
ERR_INPUT, ERR_ATTITUDE, ERR_NUMERIC, ERR_ADAPT = (BIT[n] for n in NAMES[7:])
ERR_MASK = K.STATUS_ERROR_MASK
KNOWN = 0
for _b in BIT.values():
    KNOWN |= _b
WARN_MASK = KNOWN & ~ERR_MASK

HALF_PI = math.pi / 2

# Statistics of what the property tests exercised (for the report; printed with -s).
SEEN: Counter = Counter()

# ---------------------------------------------------------------------------
# parameters (the paper's flight-test values)
# ---------------------------------------------------------------------------

KP = np.diag([4.0, 7.0, 5.5, 35, 20, 60])
KD = np.diag([2.2, 2.0, 3.0, 9.0, 4.5, 10])
_A = np.block([[np.zeros((6, 6)), np.eye(6)], [-KP, -KD]])
P = sl.solve_continuous_lyapunov(_A.T, -np.eye(12))
PAPER = dict(Lx=0.2, Ly=0.25, Lz=0.05, k=1.5e-5, kT=0.016, m=2.0, g=9.81, r_C=np.zeros(3),
             I=np.diag([0.0208, 0.0468, 0.0303]), J=np.array([1e-6, 3e-5, 3e-5]), KP=KP, KD=KD, P=P,
             Q1=np.eye(12), M=np.eye(12), gamma=np.full(39, 2.0), theta_bar=np.zeros((39, 6)),
             theta0=np.zeros((39, 6)), h_max=185.5, sigma=1e-5, p=1.0, kappa=1e-3, dt=1 / 150,
             T_max=15.0, alpha_max=np.pi / 2, theta_max=np.radians(80), phi_filter_hz=10.0,
             law="mrac", alloc="independent")
# TILTMRAC_CONTROLLER_CONFIG=configs/paper.toml runs the suite over that file's values
# (tiltmrac.runtime.params.load) instead; tests whose exact bits depend on the values above
# are then skipped.
CONFIG = os.environ.get("TILTMRAC_CONTROLLER_CONFIG")
if CONFIG:
    from tiltmrac.runtime.params import load as _load

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        PAPER = dict(_load(CONFIG))


def _adapt_modes():
    """The 'adapt' parameter (decision D-19) of builds that have it; [None] for older ones."""
    try:
        tiltmrac.Controller(dict(PAPER, adapt="full"))
    except ValueError as exc:
        if "adapt" in str(exc):
            return [None]
        raise
    return ["blocks", "full"]


ADAPTS = _adapt_modes()
FULL = {} if ADAPTS == [None] else {"adapt": "full"}  # every entry of Theta_hat adapts
if ADAPTS != [None]:
    PAPER.setdefault("adapt", "blocks")
# adapt = "blocks": Theta_bar, Theta_hat(t0) vanish outside the blocks of (18):
# rows < 9 x cols < 3 and rows >= 9 x cols >= 3
BLOCKS = (np.arange(39)[:, None] < 9) == (np.arange(6)[None, :] < 3)
brief_values_only = pytest.mark.skipif(bool(CONFIG), reason="exact bits for the brief's parameter values")
SPIN = np.array([-1.0, 1.0, -1.0, 1.0])
HOVER_SPIN = SPIN * math.sqrt(PAPER["m"] * PAPER["g"] / 4 / PAPER["k"])
MG = PAPER["m"] * PAPER["g"]
TRIM = min(MG / 4, PAPER["T_max"])  # hover trim per propeller


def params(**over):
    p = dict(PAPER)
    p.update(over)
    return p


# ---------------------------------------------------------------------------
# measurements and references as plain dicts of float64 arrays / floats
# ---------------------------------------------------------------------------

MEAS_FIELDS = [("q", 6), ("qdot", 6), ("alpha", 4), ("alpha_dot", 4), ("Omega", 4), ("Omega_dot", 4)]
REF_ARRAYS = [("r", 3), ("r_dot", 3), ("r_ddot", 3)]
REF_SCALARS = ["theta", "theta_dot", "theta_ddot", "psi", "psi_dot", "psi_ddot"]
# every component a corruption can hit: (struct, field, index or None)
SLOTS = ([("meas", f, i) for f, n in MEAS_FIELDS for i in range(n)]
         + [("ref", f, i) for f, n in REF_ARRAYS for i in range(n)]
         + [("ref", f, None) for f in REF_SCALARS])


def hover_meas_dict():
    d = {f: np.zeros(n) for f, n in MEAS_FIELDS}
    d["Omega_dot"] = HOVER_SPIN.copy()
    return d


def level_ref_dict():
    d = {f: np.zeros(n) for f, n in REF_ARRAYS}
    d.update({f: 0.0 for f in REF_SCALARS})
    return d


def to_meas(d, mod=K):
    # Measurement(**fields) rejects non-finite values; the writable views do not, and the
    # C step must cope with whatever a driver writes there.
    m = mod.Measurement()
    with np.errstate(over="ignore"):  # the float build's views round 1e300 to inf
        for f, _ in MEAS_FIELDS:
            getattr(m, f)[:] = d[f]
    return m


def to_ref(d, mod=K):
    r = mod.Reference()
    with np.errstate(over="ignore"):
        for f, _ in REF_ARRAYS:
            getattr(r, f)[:] = d[f]
    for f in REF_SCALARS:
        setattr(r, f, float(d[f]))
    return r


def read_back(m, r):
    """What the C step sees (in the float build, the inputs rounded to float)."""
    md = {f: np.array(getattr(m, f), dtype=float) for f, _ in MEAS_FIELDS}
    rd = {f: np.array(getattr(r, f), dtype=float) for f, _ in REF_ARRAYS}
    rd.update({f: float(getattr(r, f)) for f in REF_SCALARS})
    return md, rd


def all_finite(t, md, rd):
    """Whether t and every component of md and rd are finite (one isfinite over all of them)."""
    values = [md[f] for f, _ in MEAS_FIELDS] + [rd[f] for f, _ in REF_ARRAYS] + [[t] + [rd[f] for f in REF_SCALARS]]
    return bool(np.isfinite(np.concatenate(values)).all())


def f32(x):
    """x rounded to float (as static_cast<float> in the binding), back as float64."""
    with np.errstate(over="ignore"):
        return np.asarray(x, dtype=np.float32).astype(float) if np.ndim(x) else float(np.float32(x))


def hover_command(par, single=False):
    """The command held before any good step: the hover trim, with h and dtheta_norm of
    Theta_hat(t0) at e = 0: h = h_max - s0, dtheta_norm = sqrt(s0), s0 = |Theta0 - Theta_bar|^2_{F,
    Gamma^-1} (the adapted entries; for adapt = "blocks" the rest are zero, so the full sum).
    h and dtheta_norm are sums computed in another order here: compare them with a tolerance."""
    if single:
        mg = float(np.float32(par["m"]) * np.float32(par["g"]))
        quarter = float(np.float32(mg) / np.float32(4.0))
        T_max, h_max = f32(par["T_max"]), f32(par["h_max"])
    else:
        mg = par["m"] * par["g"]
        quarter, T_max, h_max = mg / 4, par["T_max"], par["h_max"]
    s0 = theta_s(np.asarray(par["theta0"], float), np.asarray(par["theta_bar"], float), np.asarray(par["gamma"], float))
    return dict(T=np.full(4, min(quarter, T_max)), alpha=np.zeros(4), u=np.array([0, mg, 0, 0, 0.0]),
                v=np.array([0, 0, mg, 0, 0, 0.0]), phi_ref=0.0, h=h_max - s0, V=0.0, dtheta_norm=math.sqrt(s0))


def command_dict(cmd):
    return dict(T=np.array(cmd.T, dtype=float), alpha=np.array(cmd.alpha, dtype=float),
                u=np.array(cmd.u, dtype=float), v=np.array(cmd.v, dtype=float),
                phi_ref=cmd.phi_ref, h=cmd.h, V=cmd.V, dtheta_norm=cmd.dtheta_norm)


def same_command(a, b, rtol=None):
    """Bit for bit; with rtol, h and dtheta_norm (of the hover trim) to that tolerance."""
    loose = ("h", "dtheta_norm") if rtol is not None else ()
    return (all(np.array_equal(np.asarray(a[k]), np.asarray(b[k])) for k in a if k not in loose)
            and all(math.isclose(a[k], b[k], rel_tol=rtol, abs_tol=rtol) for k in loose))


def theta_s(th, theta_bar, gamma):
    """|Theta_hat - Theta_bar|^2_{F, Gamma^-1} (Gamma = diag(gamma) over the 39 rows)."""
    with np.errstate(over="ignore", invalid="ignore"):
        d = th - theta_bar
        return float(np.sum(d * d / gamma[:, None]))



# ---------------------------------------------------------------------------
# the checker
# ---------------------------------------------------------------------------


class Harness:
    """One controller plus an independent model of what each step must do.

    mod is tiltmrac.kernels (double) or tiltmrac.kernels_f32 (the float build of the same C,
    as on the firmware): there the parameters and inputs are rounded to float first, and the
    checks that compare with sums computed here get float-sized tolerances."""

    def __init__(self, par, allow_known=True, mod=K):
        self.par = par
        self.allow_known = allow_known
        self.mod = mod
        self.single = mod is not K
        n = f32 if self.single else (lambda x: np.asarray(x, dtype=float) if np.ndim(x) else float(x))
        self.n = n
        # the parameters as the C holds them
        self.T_max, self.alpha_max, self.theta_max = n(par["T_max"]), n(par["alpha_max"]), n(par["theta_max"])
        self.h_max, self.tb, self.gam = n(par["h_max"]), n(par["theta_bar"]), n(par["gamma"])
        self.rtol = 2e-4 if self.single else 1e-9       # sums of squares over 234 entries
        self.band = 1e-5 if self.single else 1e-6       # UNREALIZED threshold band (relative)
        self.overflow = 1.8e19 if self.single else 1.3e154  # |u| beyond which sum u_i^2 may overflow
        self.kappa = n(par["kappa"])
        self.ctrl = mod.Controller(par)
        self.last_good = hover_command(par, self.single)
        self.trim = True  # last_good is the modelled hover trim (h, dtheta_norm to rtol)
        self.t_prev = None
        self.Q = mod.allocation_matrix(par["Lx"], par["Ly"], par["Lz"], par["kT"])
        assert np.all(np.isfinite(self.ctrl.theta_hat))

    def known(self, tag, cond):
        """A remaining contract violation (module docstring, KV6): tolerated only by allow_known."""
        if cond:
            SEEN["known:" + tag] += 1
            assert self.allow_known, f"known violation {tag}"
        return cond

    def step(self, t, md, rd):
        ctrl = self.ctrl
        m, r = to_meas(md, self.mod), to_ref(rd, self.mod)
        md, rd = read_back(m, r)
        t = self.n(float(t))
        th0, steps0 = ctrl.theta_hat, ctrl.steps
        cmd = ctrl.step(t, m, r).copy()
        th1, steps1 = ctrl.theta_hat, ctrl.steps
        st_ = cmd.status
        c = command_dict(cmd)
        SEEN["steps" + ("_f32" if self.single else "")] += 1
        for name, b in BIT.items():
            if st_ & b:
                SEEN[name] += 1

        # --- always: finite, saturated outputs, defined status, finite Theta_hat
        assert isinstance(st_, int) and st_ & ~KNOWN == 0, f"undefined status bits {st_:#x}"
        assert bin(st_ & ERR_MASK).count("1") <= 1, f"several error bits {cmd.flags()}"
        assert np.all(np.isfinite(c["T"])) and np.all(np.isfinite(c["alpha"])), c
        assert np.all(c["T"] >= 0.0) and np.all(c["T"] <= self.T_max), c["T"]
        assert np.all(np.abs(c["alpha"]) <= self.alpha_max), c["alpha"]
        assert math.isfinite(c["phi_ref"]) and abs(c["phi_ref"]) <= self.n(HALF_PI), c["phi_ref"]
        assert math.isfinite(c["V"]) and c["V"] >= 0.0, c["V"]
        # (KV1 fixed: a non-finite h or |dTheta| is ERR_NUMERIC, never reported)
        assert math.isfinite(c["h"]), c["h"]
        assert math.isfinite(c["dtheta_norm"]) and c["dtheta_norm"] >= 0.0, c["dtheta_norm"]
        assert np.all(np.isfinite(th1)), "Theta_hat not finite"

        # --- input errors: exact status, command held, nothing advanced
        finite = all_finite(t, md, rd)
        t_ok = steps0 == 0 or t > self.t_prev
        if not finite or not t_ok:
            expect = ERR_INPUT
        elif not abs(md["q"][4]) < self.theta_max:
            expect = ERR_ATTITUDE
        else:
            expect = None
        if expect is not None:
            assert st_ == expect, (cmd.flags(), finite, t_ok)
        else:
            assert st_ & (ERR_INPUT | ERR_ATTITUDE) == 0, cmd.flags()
        held = bool(st_ & ERR_MASK)
        if held:
            # every error (KV2 fixed: also emod's non-finite RK4) is exactly one error bit, no
            # warning, the last good command, and nothing advanced (t_prev: self.t_prev stays,
            # so the next step's ERR_INPUT iff t <= t_prev checks the C's t_prev too)
            # (or the adaptive step refused as too large: docs/controller.md, ERR_ADAPT_STEP)
            assert expect is not None or st_ in (ERR_NUMERIC, ERR_ADAPT), cmd.flags()
            assert same_command(c, self.last_good, self.rtol if self.trim else None), (
                "error did not hold the last good command", c, self.last_good)
            if self.trim:  # the trim as the C holds it, bit for bit from now on
                self.last_good, self.trim = c, False
            assert np.array_equal(th0, th1), "Theta_hat advanced on an error"
            assert steps1 == steps0, "steps advanced on an error"
            SEEN["held_" + ("numeric" if st_ in (ERR_NUMERIC, ERR_ADAPT) else "input")] += 1
            return cmd

        # --- a good step
        assert steps1 == steps0 + 1
        self._check_good(cmd, c, th0, th1, st_)
        self.t_prev = t
        self.last_good, self.trim = c, False
        return cmd

    def _check_good(self, cmd, c, th0, th1, st_):
        par, rtol = self.par, self.rtol
        h_max, T_max, alpha_max = self.h_max, self.T_max, self.alpha_max
        s0, s1 = theta_s(th0, self.tb, self.gam), theta_s(th1, self.tb, self.gam)
        h, u = c["h"], c["u"]
        assert np.all(np.isfinite(u)) and np.all(np.isfinite(c["v"])), c
        # h, V, |dTheta| at the sample
        if math.isfinite(s0):
            assert math.isclose(c["dtheta_norm"] ** 2, s0, rel_tol=rtol, abs_tol=1e-300), (c["dtheta_norm"], s0)
            assert h <= h_max - s0 + rtol * (h_max + s0), (h, s0)
        assert bool(st_ & OUTSIDE) == (not h > 0), (h, cmd.flags())
        if not h > 0:
            assert c["V"] == 0.0
        assert math.isfinite(c["V"]), c["V"]
        # vertical demand (KV3 fixed): u1 <= kappa or v_z <= kappa
        low = u[1] <= self.kappa or c["v"][2] <= self.kappa
        assert bool(st_ & LOW_THRUST) == low, (u, c["v"], cmd.flags())
        # allocation of cmd.u (same generated kernels, same precision), then saturation
        if par["alloc"] == "bounded":
            T_a, al_a = self.mod.allocate_bounded(u, par["Lx"], par["Ly"], par["Lz"], par["kT"], par["T_max"])
        elif par["alloc"] == "locked":
            T_a, al_a = self.mod.allocate_locked(u, par["Lx"], par["Ly"], par["Lz"], par["kT"])
        else:
            T_a, al_a = self.mod.allocate(u, par["Lx"], par["Ly"], par["Lz"], par["kT"], par["alloc"] == "equal")
        T_a, al_a = np.asarray(T_a), np.asarray(al_a)
        if np.all(np.isfinite(T_a)) and np.all(np.isfinite(al_a)):
            T_s = np.clip(T_a, 0.0, T_max)
            al_s = np.clip(al_a, -alpha_max, alpha_max)
            assert np.array_equal(c["T"], T_s), (c["T"], T_s)
            assert np.array_equal(c["alpha"], al_s), (c["alpha"], al_s)
            assert bool(st_ & THRUST_SAT) == bool(np.any((T_a < 0) | (T_a > T_max))), (T_a, cmd.flags())
            assert bool(st_ & TILT_SAT) == bool(np.any(np.abs(al_a) > alpha_max)), (al_a, cmd.flags())
        # realized wrench
        QA = self.Q @ tilt_matrix(c["alpha"])
        with np.errstate(over="ignore", invalid="ignore"):
            miss = math.hypot(*(QA @ c["T"] - u))
        size = math.hypot(*u)
        thr = 0.01 * size + 1e-3
        slack = self.band * (size + 4 * T_max) + 1e-12
        if miss > thr + slack:
            # KV6: sum u_i^2 overflows beyond ~1.3e154 (five terms; ~1.8e19 in float), then
            # the C compares inf <= 0.01 inf + 1e-3 and loses UNREALIZED
            if not self.known("KV6 UNREALIZED lost", size > self.overflow and not st_ & UNREALIZED):
                assert st_ & UNREALIZED, (miss, thr, cmd.flags())
        elif miss < thr - slack:
            assert not st_ & UNREALIZED, (miss, thr, cmd.flags())
        # adaptive law and barrier
        barrier = st_ & (BARRIER_STEP | BARRIER_SUBSTEP)
        if par["law"] != "mrac":
            assert not barrier, cmd.flags()
        if par["law"] == "none":
            assert np.array_equal(th0, th1)
        if par.get("adapt") == "blocks":
            assert np.array_equal(th0[~BLOCKS], th1[~BLOCKS]), "an entry outside the blocks adapted"
        if par["law"] == "mrac":
            assert barrier != (BARRIER_STEP | BARRIER_SUBSTEP), cmd.flags()
            if st_ & OUTSIDE:
                assert not barrier, cmd.flags()
            if st_ & (OUTSIDE | BARRIER_STEP):
                assert np.array_equal(th0, th1), "Theta_hat moved although frozen"
            elif math.isfinite(h):
                # h at the new Theta_hat with the same e: h + s0 - s1 > 0 (up to rounding)
                h1 = h + s0 - s1
                assert h1 > -rtol * 0.1 * (h_max + abs(h) + s0 + s1), (h, s0, s1, cmd.flags())
                SEEN["mrac_advanced" if not np.array_equal(th0, th1) else "mrac_still"] += 1


# ---------------------------------------------------------------------------
# strategies
# ---------------------------------------------------------------------------

NONFINITE = [math.nan, math.inf, -math.inf]
MODERATE = [1e30, -1e30, 1e-30, -1e-30, 5e-324, -5e-324, 2.2250738585072014e-308, 0.0, -0.0,
            1e6, -1e6, 1e10, -1e10, 1e15, -1e15]
HUGE = [1e84, -1e84, 1e100, 1e154, -1e154, 1e155, -1e155, 1e200, -1e200, 1e300, 1.7976931348623157e308,
        -1.7976931348623157e308]
# wild reference values: far away, huge accelerations, free fall, 90 deg pitch, big moments
WILD_REF = {
    ("r", 2): [1e3, -1e3, 1e6, 1e30, -1e30],
    ("r_ddot", 2): [-9.81, -9.81 * (1 + 1e-12), -20.0, -1e3, -1e30, 1e3, 1e6, 1e30],
    ("theta", None): [HALF_PI, -HALF_PI, math.pi, 3.0, 1e30],
    ("psi_ddot", None): [1e4, -1e4, 1e30],
    ("theta_ddot", None): [1e4, -1e4, 1e30],
}


# The strategies are built once, at import: a strategy built inside a composite is built,
# validated and labelled again at every draw, which took a third or more of these tests' time. Each draw
# below is the same choice from the same strategy as it was when they were built in place, so
# the derandomized examples are the same ones.
KINDS = {huge: st.sampled_from(["nonfinite", "moderate", "moderate", "float", "wild"] + ["huge", "huge"] * huge)
         for huge in (False, True)}
WILD_KEYS = st.sampled_from(sorted(WILD_REF, key=str))
WILD_VALUES = {key: st.sampled_from(values) for key, values in WILD_REF.items()}
SLOT = st.sampled_from(SLOTS)
NONFINITE_VALUE = st.sampled_from(NONFINITE)
MODERATE_VALUE = st.sampled_from(MODERATE)
HUGE_VALUE = st.sampled_from(HUGE) | st.floats(allow_nan=False, allow_infinity=False)
FLOAT_VALUE = {huge: st.floats(-1e30 if not huge else None, 1e30 if not huge else None,
                               allow_nan=False, allow_infinity=False) for huge in (False, True)}


@st.composite
def corruption(draw, huge=True):
    """(slot, value or an attitude code) overriding one component of a sample."""
    kind = draw(KINDS[huge])
    if kind == "wild":
        key = draw(WILD_KEYS)
        return ("ref",) + key, draw(WILD_VALUES[key])
    slot = draw(SLOT)
    if kind == "nonfinite":
        v = draw(NONFINITE_VALUE)
    elif kind == "moderate":
        v = draw(MODERATE_VALUE)
    elif kind == "huge":
        v = draw(HUGE_VALUE)
    else:
        v = draw(FLOAT_VALUE[huge])
    return slot, v


ATTITUDE = ["at", "-at", "inside", "-inside", "90", "-90", "below90", "beyond", "pi", "1e30"]


def attitude_value(code, theta_max):
    return {"at": theta_max, "-at": -theta_max, "inside": math.nextafter(theta_max, 0.0),
            "-inside": -math.nextafter(theta_max, 0.0), "90": HALF_PI, "-90": -HALF_PI,
            "below90": math.nextafter(HALF_PI, 0.0), "beyond": 1.7, "pi": math.pi, "1e30": -1e30}[code]


def plausible(seed, scale):
    """A plausible sample (numpy from a seed) at a given distance from the level hover."""
    rng = np.random.default_rng(seed)
    md = hover_meas_dict()
    md["q"] = scale * rng.uniform(-1, 1, 6) * np.array([3, 3, 3, 1, 1.2, 4])
    md["qdot"] = scale * rng.uniform(-5, 5, 6)
    md["alpha"] = scale * rng.uniform(-1.5, 1.5, 4)
    md["alpha_dot"] = scale * rng.uniform(-5, 5, 4)
    md["Omega"] = rng.uniform(0, 2 * np.pi, 4) + scale * rng.uniform(-100, 100, 4)
    md["Omega_dot"] = HOVER_SPIN * (1 + scale * rng.uniform(-0.5, 0.5, 4))
    rd = level_ref_dict()
    rd["r"] = scale * rng.uniform(-3, 3, 3)
    rd["r_dot"] = scale * rng.uniform(-2, 2, 3)
    rd["r_ddot"] = scale * rng.uniform(-5, 5, 3)
    rd["theta"], rd["theta_dot"], rd["theta_ddot"] = scale * rng.uniform(-1, 1, 3) * [0.5, 2, 5]
    rd["psi"], rd["psi_dot"], rd["psi_ddot"] = scale * rng.uniform(-1, 1, 3) * [10, 2, 5]
    # the reference's position sits near the measured one, so e is small at small scale
    rd["r"] = md["q"][:3] + rd["r"] * 0.1
    rd["psi"] = md["q"][5] + 0.1 * rd["psi"]
    return md, rd


def apply(md, rd, overrides, theta_max):
    for slot, v in overrides:
        if slot == "att":
            md["q"][4] = attitude_value(v, theta_max)
            continue
        struct, f, i = slot
        d = md if struct == "meas" else rd
        if i is None:
            d[f] = v
        else:
            d[f][i] = v


SCALES = [0.0, 1e-3, 0.03, 0.3, 1.0, 3.0]
SEED = st.integers(0, 2**32 - 1)
SCALE = st.sampled_from(SCALES)
CORRUPTIONS = {huge: st.lists(corruption(huge), max_size=4) for huge in (False, True)}
ONE_IN_5 = st.integers(0, 4)
ATTITUDE_CODE = st.sampled_from(ATTITUDE)


@st.composite
def sample(draw, huge=True, corrupt=True):
    """(seed, scale, overrides): a plausible sample with 0 .. 4 corruptions."""
    seed = draw(SEED)
    scale = draw(SCALE)
    over = []
    if corrupt:
        over = draw(CORRUPTIONS[huge])
        if draw(ONE_IN_5) == 0:
            over.append(("att", draw(ATTITUDE_CODE)))
    return seed, scale, over


# the time of the next step relative to the previous one
TIME = st.sampled_from(["dt"] * 8 + ["tiny", "big", "same", "back", "nan", "inf", "-inf", "ulp"])


def next_time(t, code, dt):
    return {"dt": t + dt, "tiny": t + 1e-9, "big": t + 1e6, "same": t, "back": t - dt, "nan": math.nan,
            "inf": math.inf, "-inf": -math.inf, "ulp": math.nextafter(t, math.inf)}[code]


LAW = st.sampled_from(["none", "mrac", "emod"])
LAW_VARIED = st.sampled_from(["none", "mrac", "mrac", "emod"])
ALLOC = st.sampled_from(["independent", "equal", "bounded", "locked"])
GAMMAS = {"paper": np.full(39, 2.0), "small": np.full(39, 1e-3), "large": np.full(39, 1e5),
          "huge": np.full(39, 1e9), "mixed": np.logspace(-3, 9, 39)}
# the parameter variations, in the order param_sets draws them
H_MAX = st.sampled_from([185.5, 185.5, 10.0, 1.0, 1e-2, 1e-6])
GAMMA = st.sampled_from(["paper", "small", "large", "huge", "mixed"])
SIGMA = st.sampled_from([0.0, 1e-5, 1.0])
P_EXPONENT = st.sampled_from([1, 1, 2, 3])
T_MAX = st.sampled_from([15.0, 15.0, 3.0, 100.0])
ALPHA_MAX = st.sampled_from([np.pi / 2, np.pi / 2, 1.0, 0.3])
# theta_max up to the largest double (or, in the float build, float) below 90 deg
THETA_MAX = {single: st.sampled_from([np.radians(80), np.radians(80), np.radians(30), below_90]) for single, below_90 in (
    (False, math.nextafter(HALF_PI, 0.0)), (True, float(np.nextafter(np.float32(HALF_PI), np.float32(0)))))}
DT = st.sampled_from([1 / 150, 1 / 150, 1e-4, 0.1])
PHI_FILTER_HZ = st.sampled_from([PAPER["phi_filter_hz"], 0.1])
ADAPT = st.sampled_from(ADAPTS)
COIN = st.booleans()
# Theta0's share of the barrier h_max (float: not so close to its edge that rounding crosses it)
FRAC = {single: st.sampled_from([0.0, 0.0, 0.5, 0.99, 0.99 if single else 0.999999]) for single in (False, True)}


@st.composite
def param_sets(draw, vary=True, single=False):
    if not vary:
        return params(law=draw(LAW), alloc=draw(ALLOC))
    p = params(law=draw(LAW_VARIED), alloc=draw(ALLOC))
    p["h_max"] = draw(H_MAX)
    p["gamma"] = GAMMAS[draw(GAMMA)].copy()  # its own array, as each example had
    p["sigma"] = draw(SIGMA)
    p["p"] = float(draw(P_EXPONENT))
    p["T_max"] = draw(T_MAX)
    p["alpha_max"] = draw(ALPHA_MAX)
    p["theta_max"] = draw(THETA_MAX[single])
    p["dt"] = draw(DT)
    # filters init accepts (2 pi f dt <= 0.8; r_C = 0): init's rejection of the rest is
    # test_kv4_* (KV4 fixed)
    p["phi_filter_hz"] = draw(PHI_FILTER_HZ) * min(1.0, (1 / 150) / p["dt"])
    adapt = draw(ADAPT)
    mask = BLOCKS if adapt == "blocks" else np.ones((39, 6), bool)
    if adapt is not None:
        p["adapt"] = adapt
    rng = np.random.default_rng(draw(SEED))
    if draw(COIN):
        p["theta_bar"] = rng.normal(size=(39, 6)) * 0.1 * mask
    frac = draw(FRAC[single])
    d = rng.normal(size=(39, 6)) * mask
    s = np.sum(d * d / p["gamma"][:, None])
    p["theta0"] = p["theta_bar"] + d * math.sqrt(frac * p["h_max"] / s)
    return p


def steps_strategy(n_max, huge=True):
    return st.lists(st.tuples(TIME, sample(huge)), min_size=1, max_size=n_max)


def run_sequence(par, t0, steps, allow_known=True, mod=K):
    hz = Harness(par, allow_known, mod)
    t = t0
    for i, (tcode, (seed, scale, over)) in enumerate(steps):
        t = t if i == 0 else next_time(t if math.isfinite(t) else 0.0, tcode, par["dt"])
        md, rd = plausible(seed, scale)
        apply(md, rd, over, par["theta_max"])
        hz.step(t, md, rd)
    return hz


def prop_settings(n, **kw):
    return settings(max_examples=n, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                           HealthCheck.filter_too_much], **kw)


T0 = st.sampled_from([0.0, 0.0, -5.0, 1e9, 1e300, math.nan])

# ---------------------------------------------------------------------------
# property tests
# ---------------------------------------------------------------------------


@pytest.fixture(scope="module", autouse=True)
def _report_coverage():
    """With -s: how many steps ran and how often each status bit / known violation showed."""
    yield
    print("\ncontroller steps checked:", dict(sorted(SEEN.items())))



@prop_settings(3000)
@given(par=param_sets(vary=False), warm=st.booleans(), s=sample(huge=True))
def test_single_step_any_input(par, warm, s):
    """One (possibly corrupted) step, on a fresh controller or after one good hover step."""
    hz = Harness(par)
    t = 0.0
    if warm:
        md, rd = plausible(0, 0.03)
        hz.step(t, md, rd)
        assert hz.ctrl.steps == 1
        t = par["dt"]
    seed, scale, over = s
    md, rd = plausible(seed, scale)
    apply(md, rd, over, par["theta_max"])
    hz.step(t, md, rd)


@prop_settings(2500)
@given(par=param_sets(vary=False), t0=T0, steps=steps_strategy(8))
def test_sequences_paper_parameters(par, t0, steps):
    """Up to 8 steps on one controller: corruptions, repeated / decreasing / non-finite t."""
    run_sequence(par, t0, steps)


@prop_settings(2000)
@given(par=param_sets(vary=True), t0=T0, steps=steps_strategy(8))
def test_sequences_varied_parameters(par, t0, steps):
    """As above over parameter variations: tiny h_max (h <= 0), large gamma (RK4 across the
    barrier), Theta0 near the boundary, small T_max / alpha_max, theta_max near 90 deg."""
    run_sequence(par, t0, steps)


@prop_settings(1000)
@given(par=param_sets(vary=True), t0=T0,
       steps=st.lists(st.tuples(TIME, sample(huge=False, corrupt=False)), min_size=2, max_size=8))
def test_sequences_plausible_inputs(par, t0, steps):
    """Clean plausible samples only: the adaptive law actually runs (and meets the barrier)."""
    run_sequence(par, t0, steps)


@pytest.mark.skipif(K32 is None, reason="tiltmrac.kernels_f32 does not import")
@prop_settings(1500)
@given(par=param_sets(vary=True, single=True), t0=T0, steps=steps_strategy(6))
def test_sequences_float_build(par, t0, steps):
    """The same sequences through the float build (casadi_real = float, as on the firmware):
    inputs beyond the float range become +-inf in the struct and must give ERR_INPUT."""
    run_sequence(par, t0, steps, mod=K32)


def at_rest_harness(par):
    """A controller and the level hover at the reference (e = 0 at the first step)."""
    return Harness(par), hover_meas_dict(), level_ref_dict()


LAWS_ALLOCS = st.tuples(st.sampled_from(["none", "mrac", "emod"]),
                        st.sampled_from(["independent", "equal", "bounded", "locked"]))


@prop_settings(400)
@given(la=LAWS_ALLOCS, T_max=st.sampled_from([15.0, 3.0, 100.0]),
       excess=st.floats(1.001, 1e29))
def test_huge_vertical_demand_saturates(la, T_max, excess):
    """u1 > 4 T_max: THRUST_SATURATED (independent / equal / locked: T_i clipped to T_max) and
    UNREALIZED; bounded: the solver stops at T_max, UNREALIZED."""
    par = params(law=la[0], alloc=la[1], T_max=T_max)
    hz, md, rd = at_rest_harness(par)
    rd["r_ddot"][2] = excess * 4 * T_max / par["m"]  # u1 = m (g + a) > 4 T_max
    cmd = hz.step(0.0, md, rd)
    assert cmd.u[1] > 4 * T_max
    assert cmd.status & UNREALIZED and not cmd.status & ERR_MASK, cmd.flags()
    if la[1] != "bounded":
        assert cmd.status & THRUST_SAT, cmd.flags()
    # KV5 fixed: the bounded allocation scales u down first, so T = T_max at every size
    # (up to u1 ~ 6e30 here; beyond the overflow of sum u_i^2 it is KV7)
    assert np.all(np.asarray(cmd.T) == T_max), cmd.T


@prop_settings(400)
@given(la=LAWS_ALLOCS, a=st.floats(9.81 * (1 + 1e-12), 1e30) | st.sampled_from([9.81 * (1 + 1e-12), 9.82, 1e30]),
       tilt=st.sampled_from([np.pi / 2, 0.3]))
def test_negative_vertical_demand_is_low_thrust(la, a, tilt):
    """r_ddot_z < -g at e = 0: the vertical demand m (g + r_ddot_z) is negative: LOW_THRUST."""
    par = params(law=la[0], alloc=la[1], alpha_max=tilt)
    hz, md, rd = at_rest_harness(par)
    rd["r_ddot"][2] = -a
    cmd = hz.step(0.0, md, rd)
    assert cmd.status & LOW_THRUST and not cmd.status & ERR_MASK, cmd.flags()
    assert cmd.u[1] <= 0


@prop_settings(400)
@given(la=LAWS_ALLOCS, axis=st.sampled_from(["theta_ddot", "psi_ddot"]), sign=st.sampled_from([1.0, -1.0]),
       mag=st.floats(1e4, 1e30))
def test_unrealizable_moment_is_unrealized(la, axis, sign, mag):
    """A huge pitch or yaw moment demand (I * 1e4 rad/s^2 and up) is beyond what four
    15 N propellers give: UNREALIZED, outputs saturated."""
    par = params(law=la[0], alloc=la[1])
    hz, md, rd = at_rest_harness(par)
    rd[axis] = sign * mag
    cmd = hz.step(0.0, md, rd)
    assert cmd.status & UNREALIZED and not cmd.status & ERR_MASK, cmd.flags()


@prop_settings(400)
@given(par=param_sets(vary=True), code=st.sampled_from(ATTITUDE), warm=st.booleans())
def test_attitude_limit(par, code, warm):
    """|theta| >= theta_max (up to and beyond 90 deg): ERR_ATTITUDE and the last good command;
    just inside theta_max: no attitude error."""
    hz, md, rd = at_rest_harness(par)
    t = 0.0
    if warm:
        hz.step(t, md, rd)
        t += par["dt"]
    md["q"][4] = attitude_value(code, par["theta_max"])
    cmd = hz.step(t, md, rd)
    inside = abs(md["q"][4]) < par["theta_max"]
    assert bool(cmd.status & ERR_ATTITUDE) == (not inside), (code, cmd.flags())


@prop_settings(400)
@given(par=param_sets(vary=False), slots=st.lists(st.sampled_from(SLOTS + ["t"]), min_size=1, max_size=3, unique=True),
       bad=st.sampled_from(NONFINITE), warm=st.integers(0, 3), att=st.booleans())
def test_nonfinite_anywhere_is_err_input(par, slots, bad, warm, att):
    """NaN / +-Inf in any field (also with a bad attitude: ERR_INPUT comes first), after 0 .. 3
    good steps: exactly ERR_INPUT and the last good command."""
    hz, md, rd = at_rest_harness(par)
    t = 0.0
    for _ in range(warm):
        hz.step(t, md, rd)
        t += par["dt"]
    md, rd = hover_meas_dict(), level_ref_dict()
    if att:  # before the bad values: a non-finite q[4] must not be overwritten by the bad attitude
        md["q"][4] = 1.7
    tt = t
    for s in slots:
        if s == "t":
            tt = bad
        else:
            apply(md, rd, [(s, bad)], par["theta_max"])
    cmd = hz.step(tt, md, rd)
    assert cmd.status == ERR_INPUT, cmd.flags()


@prop_settings(400, phases=[Phase.explicit, Phase.generate])
@given(par=param_sets(vary=False), t0=T0, steps=steps_strategy(4))
def test_full_contract_without_known_exceptions(par, t0, steps):
    """The sequences above with no tolerated violation (KV6 is fixed)."""
    run_sequence(par, t0, steps, allow_known=False)


# ---------------------------------------------------------------------------
# deterministic cases with exact status bits
# ---------------------------------------------------------------------------

ALLOCS = ["independent", "equal", "bounded"]
LAWS = ["none", "mrac", "emod"]


def one_step(par, t=0.0, meas=None, ref=None, warm=0):
    hz, md, rd = at_rest_harness(par)
    for i in range(warm):
        hz.step(i * par["dt"], md, rd)
    md2, rd2 = hover_meas_dict(), level_ref_dict()
    if meas:
        for k, v in meas.items():
            apply(md2, rd2, [(("meas",) + k, v)], par["theta_max"])
    if ref:
        for k, v in ref.items():
            apply(md2, rd2, [(("ref",) + k, v)], par["theta_max"])
    cmd = hz.step(t + warm * par["dt"], md2, rd2)
    return hz, cmd


@pytest.mark.parametrize("law", LAWS)
@pytest.mark.parametrize("alloc", ALLOCS)
def test_hover_is_nominal(law, alloc):
    hz, cmd = one_step(params(law=law, alloc=alloc))
    assert cmd.status == 0 and cmd.ok
    np.testing.assert_allclose(cmd.T, MG / 4, rtol=1e-12)
    np.testing.assert_array_equal(cmd.alpha, 0.0)
    assert cmd.h == PAPER["h_max"] and cmd.V == 0.0 and cmd.dtheta_norm == 0.0


@pytest.mark.parametrize("slot", SLOTS, ids=lambda s: f"{s[1]}[{s[2]}]" if s[2] is not None else s[1])
@pytest.mark.parametrize("bad", NONFINITE, ids=["nan", "inf", "-inf"])
def test_nonfinite_field_before_and_after_a_good_step(slot, bad):
    par = params()
    hz, md, rd = at_rest_harness(par)
    bad_md, bad_rd = hover_meas_dict(), level_ref_dict()
    apply(bad_md, bad_rd, [(slot, bad)], par["theta_max"])
    cmd = hz.step(0.0, bad_md, bad_rd)  # before any good step: hover trim
    assert cmd.status == ERR_INPUT and cmd.flags() == ["ERR_INPUT"] and not cmd.ok
    np.testing.assert_array_equal(cmd.T, TRIM)
    np.testing.assert_array_equal(cmd.alpha, 0.0)
    md["q"][0] = 0.05  # a good step that differs from the trim
    good = hz.step(0.0, md, rd).copy()
    assert good.ok and not np.array_equal(good.T, np.full(4, TRIM))
    cmd = hz.step(par["dt"], bad_md, bad_rd)
    assert cmd.status == ERR_INPUT
    np.testing.assert_array_equal(cmd.T, good.T)
    np.testing.assert_array_equal(cmd.alpha, good.alpha)


@pytest.mark.parametrize("t", [math.nan, math.inf, -math.inf])
def test_nonfinite_time(t):
    hz, cmd = one_step(params(), t=t)
    assert cmd.status == ERR_INPUT


@pytest.mark.parametrize("dt", [0.0, -1 / 150, -1e9], ids=["same", "back", "far-back"])
def test_time_not_increasing(dt):
    par = params()
    hz, md, rd = at_rest_harness(par)
    hz.step(1.0, md, rd)
    assert hz.step(1.0 + dt, md, rd).status == ERR_INPUT
    assert hz.step(1.0 + par["dt"], md, rd).status == 0  # recovers at the next increasing t
    assert hz.ctrl.steps == 2


def test_first_step_accepts_any_finite_time():
    for t in (-1e9, 0.0, 1e300):
        hz, cmd = one_step(params(), t=t)
        assert cmd.status == 0


@pytest.mark.parametrize("theta", ["at", "-at", "90", "-90", "below90", "beyond", "pi", "1e30"])
def test_attitude_error(theta):
    par = params()
    hz, md, rd = at_rest_harness(par)
    md["q"][4] = attitude_value(theta, par["theta_max"])
    cmd = hz.step(0.0, md, rd)
    assert cmd.status == ERR_ATTITUDE and cmd.flags() == ["ERR_ATTITUDE"]
    np.testing.assert_array_equal(cmd.T, TRIM)


def test_attitude_just_inside_is_accepted():
    par = params()
    hz, md, rd = at_rest_harness(par)
    md["q"][4] = rd["theta"] = math.nextafter(par["theta_max"], 0.0)
    cmd = hz.step(0.0, md, rd)
    assert not cmd.status & ERR_MASK


def test_nan_attitude_is_an_input_error():
    hz, cmd = one_step(params(), meas={("q", 4): math.nan})
    assert cmd.status == ERR_INPUT


def test_numeric_error_holds_hover_trim():
    """A finite but absurd position (1.7e308 m): beta overflows, ERR_NUMERIC, trim held."""
    for alloc in ALLOCS:
        hz, cmd = one_step(params(alloc=alloc), meas={("q", 0): 1.7e308})
        assert cmd.status == ERR_NUMERIC, (alloc, cmd.flags())
        np.testing.assert_array_equal(cmd.T, TRIM)


@pytest.mark.parametrize("alloc", ALLOCS)
def test_outside_barrier_freezes_theta_hat(alloc):
    """h <= 0 at the sample (h_max = 1e-2, e of 10 cm): OUTSIDE_BARRIER, V = 0, Theta_hat frozen."""
    par = params(h_max=1e-2, alloc=alloc)
    hz, cmd = one_step(par, meas={("q", 0): 0.1})
    assert cmd.status == OUTSIDE, cmd.flags()
    assert cmd.h < 0 and cmd.V == 0.0
    np.testing.assert_array_equal(hz.ctrl.theta_hat, 0.0)


def test_emod_runs_outside_the_barrier():
    par = params(h_max=1e-2, law="emod")
    hz, cmd = one_step(par, meas={("q", 0): 0.1, ("qdot", 0): 0.1})
    assert cmd.status == OUTSIDE, cmd.flags()
    assert not np.array_equal(hz.ctrl.theta_hat, 0.0)


SUBSTEP_CASE = dict(q=[-0.04, 0.06, 0.18, -0.03, 0.1, -0.04], qdot=[-0.05, -0.01, 0.05, -0.06, 0.17, 0.03])


@brief_values_only
def test_rk4_substeps_stay_inside_the_barrier():
    """gamma = 1e5: the third step needs substeps of (46) to stay inside h > 0."""
    par = params(gamma=np.full(39, 1e5), **FULL)
    hz = Harness(par)
    md, rd = hover_meas_dict(), level_ref_dict()
    md["q"][:], md["qdot"][:] = SUBSTEP_CASE["q"], SUBSTEP_CASE["qdot"]
    got = [hz.step(i * par["dt"], md, rd).status for i in range(3)]
    base = THRUST_SAT | TILT_SAT | UNREALIZED | LOW_THRUST
    assert got == [0, base, base | BARRIER_SUBSTEP], [hex(g) for g in got]


@brief_values_only
def test_rk4_across_the_barrier_freezes_theta_hat():
    """gamma = 1e8: one RK4 step (even with 16 substeps) would cross h <= 0: BARRIER_STEP,
    Theta_hat unchanged."""
    par = params(gamma=np.full(39, 1e8), **FULL)
    hz = Harness(par)
    md, rd = hover_meas_dict(), level_ref_dict()
    md["q"][:] = [0.1, -0.1, 0.1, 0.02, 0.01, 0.03]
    md["qdot"][:] = 0.1
    cmd = hz.step(0.0, md, rd)
    assert cmd.status == BARRIER_STEP, cmd.flags()
    np.testing.assert_array_equal(hz.ctrl.theta_hat, 0.0)


@pytest.mark.parametrize("alloc,bits", [
    ("independent", THRUST_SAT | UNREALIZED), ("equal", THRUST_SAT | UNREALIZED), ("bounded", UNREALIZED)])
def test_huge_vertical_demand(alloc, bits):
    hz, cmd = one_step(params(alloc=alloc), ref={("r_ddot", 2): 1e3})
    assert cmd.status == bits, cmd.flags()
    np.testing.assert_array_equal(cmd.T, PAPER["T_max"])


@pytest.mark.parametrize("alloc", ALLOCS)
def test_hover_trim_beyond_T_max(alloc):
    """T_max = 3 N < m g / 4: even the hover needs more than T_max."""
    hz, cmd = one_step(params(alloc=alloc, T_max=3.0))
    bits = UNREALIZED if alloc == "bounded" else THRUST_SAT | UNREALIZED
    assert cmd.status == bits, cmd.flags()
    np.testing.assert_array_equal(cmd.T, 3.0)


@pytest.mark.parametrize("alloc", ALLOCS)
def test_negative_vertical_demand(alloc):
    """r_ddot_z = -20 m/s^2 at e = 0: u1 = m (g - 20) (-20.38 N)."""
    hz, cmd = one_step(params(alloc=alloc), ref={("r_ddot", 2): -20.0})
    assert cmd.status == TILT_SAT | UNREALIZED | LOW_THRUST, cmd.flags()
    assert cmd.u[1] == pytest.approx(PAPER["m"] * (PAPER["g"] - 20.0))


@pytest.mark.parametrize("alloc", ALLOCS)
def test_demand_just_below_zero(alloc):
    """v_z in [-kappa, 0): I_{3,6} puts it at -kappa: LOW_THRUST."""
    hz, cmd = one_step(params(alloc=alloc), ref={("r_ddot", 2): -PAPER["g"] - 1e-4 * PAPER["kappa"]})
    assert cmd.status & LOW_THRUST and cmd.u[1] == -PAPER["kappa"], (cmd.flags(), cmd.u)


@brief_values_only
@pytest.mark.parametrize("alloc,bits", [
    ("independent", THRUST_SAT | TILT_SAT | UNREALIZED), ("equal", THRUST_SAT | UNREALIZED),
    ("bounded", UNREALIZED)])
def test_huge_yaw_moment_is_unrealized(alloc, bits):
    hz, cmd = one_step(params(alloc=alloc), ref={("psi_ddot", None): 1e4})
    assert cmd.status == bits, cmd.flags()


@pytest.mark.parametrize("alloc", ALLOCS)
def test_tilt_limit_saturates(alloc):
    """A 2 m/s^2 sideways demand needs ~11 deg of tilt; alpha_max = 0.1 rad clips it."""
    hz, cmd = one_step(params(alloc=alloc, alpha_max=0.1), ref={("r_ddot", 0): 2.0})
    assert cmd.status == TILT_SAT | UNREALIZED, cmd.flags()
    np.testing.assert_array_equal(cmd.alpha, 0.1)


# ---------------------------------------------------------------------------
# KV1 .. KV5 (fixed): regression tests with the old reproducers
# ---------------------------------------------------------------------------


def hover_step(ctrl, t, meas=None, ref=None, mod=K):
    md, rd = hover_meas_dict(), level_ref_dict()
    for (f, i), v in (meas or {}).items():
        md[f][i] = v
    for (f, i), v in (ref or {}).items():
        if i is None:
            rd[f] = v
        else:
            rd[f][i] = v
    return ctrl.step(t, to_meas(md, mod), to_ref(rd, mod)).copy()


@pytest.mark.parametrize("law", LAWS)
@pytest.mark.parametrize("alloc", ALLOCS)
def test_kv1_overflowing_error_is_numeric_and_held(law, alloc):
    """KV1 (fixed). Old reproducer: Controller(paper params, law='none', alloc='equal').step(0.0,
    Measurement(q=[1e155,0,0,0,0,0], Omega_dot=hover), Reference()) returned h = -inf (e^T M e
    overflows) and THRUST_SATURATED|OUTSIDE_BARRIER without UNREALIZED. Now: exactly ERR_NUMERIC,
    the hover trim (h = h_max - s0, dtheta_norm = sqrt(s0)), nothing advanced; after a good step
    the good command is held, and t_prev is that of the good step."""
    par = params(law=law, alloc=alloc)
    ctrl = tiltmrac.Controller(par)
    cmd = hover_step(ctrl, 0.0, meas={("q", 0): 1e155})
    assert cmd.status == ERR_NUMERIC, cmd.flags()
    trim = hover_command(par)
    np.testing.assert_array_equal(cmd.T, TRIM)
    np.testing.assert_array_equal(cmd.alpha, 0.0)
    assert cmd.h == pytest.approx(trim["h"]) and cmd.dtheta_norm == pytest.approx(trim["dtheta_norm"])
    assert ctrl.steps == 0
    np.testing.assert_array_equal(ctrl.theta_hat, par["theta0"])
    good = hover_step(ctrl, 1.0, meas={("q", 0): 0.05})
    assert good.ok and ctrl.steps == 1
    th = ctrl.theta_hat
    for q0, qd0 in ((1e155, 0.0), (0.0, 1e155), (1e200, 1e200)):
        cmd = hover_step(ctrl, 2.0, meas={("q", 0): q0, ("qdot", 0): qd0})
        assert cmd.status == ERR_NUMERIC, cmd.flags()
        assert same_command(command_dict(cmd), command_dict(good))
        assert ctrl.steps == 1 and np.array_equal(ctrl.theta_hat, th)
    assert hover_step(ctrl, 1.5).ok  # t_prev still 1.0


@pytest.mark.parametrize("alloc", ALLOCS)
def test_kv2_emod_numeric_error_holds_last_good(alloc):
    """KV2 (fixed). Old reproducer: Controller(paper params, law='emod', adapt='full').step(0.0,
    Measurement(q=[1e84,0,0,0,0,0], Omega_dot=hover), Reference()) returned
    THRUST_SATURATED|TILT_SATURATED|UNREALIZED|OUTSIDE_BARRIER|ERR_NUMERIC with T = [15]*4 (the new
    command, not the hover trim) and steps = 1. Now: exactly ERR_NUMERIC, the trim (or the last
    good command), Theta_hat, steps and t_prev not advanced. (law 'none' on the same input is no
    error: the non-finite value is the RK4 of (47).)"""
    par = params(law="emod", alloc=alloc, **FULL)
    bad = {("q", 0): 1e84}
    assert not hover_step(tiltmrac.Controller(params(law="none", alloc=alloc, **FULL)), 0.0, meas=bad).status & ERR_MASK
    ctrl = tiltmrac.Controller(par)
    cmd = hover_step(ctrl, 0.0, meas=bad)
    assert cmd.status == ERR_NUMERIC, cmd.flags()
    np.testing.assert_array_equal(cmd.T, TRIM)
    np.testing.assert_array_equal(cmd.alpha, 0.0)
    assert ctrl.steps == 0
    np.testing.assert_array_equal(ctrl.theta_hat, par["theta0"])
    good = hover_step(ctrl, 1.0, meas={("q", 0): 0.05, ("qdot", 0): 0.1})
    assert good.ok and ctrl.steps == 1
    th = ctrl.theta_hat
    cmd = hover_step(ctrl, 2.0, meas=bad)
    assert cmd.status == ERR_NUMERIC, cmd.flags()
    assert same_command(command_dict(cmd), command_dict(good))
    assert ctrl.steps == 1 and np.array_equal(ctrl.theta_hat, th)
    assert hover_step(ctrl, 1.5).ok  # t_prev still 1.0


@pytest.mark.parametrize("law", LAWS)
@pytest.mark.parametrize("alloc", ALLOCS)
def test_kv3_zero_vertical_demand_is_low_thrust(law, alloc):
    """KV3 (fixed). Old reproducer: Controller(paper params).step(0.0, Measurement(Omega_dot=hover),
    Reference(r_ddot=[0,0,-9.81])) (free fall: zero vertical demand) returned status 0 with
    u1 = kappa = 1e-3 (I_{3,6} lifts v_z = 0 to +kappa). Now LOW_THRUST (u1, v_z <= kappa)."""
    hz, cmd = one_step(params(law=law, alloc=alloc), ref={("r_ddot", 2): -PAPER["g"]})
    assert cmd.status & LOW_THRUST and not cmd.status & ERR_MASK, (cmd.flags(), cmd.u)
    assert cmd.u[1] == pytest.approx(PAPER["kappa"]) and cmd.v[2] == pytest.approx(PAPER["kappa"])
    # just above the threshold: no LOW_THRUST
    hz, cmd = one_step(params(law=law, alloc=alloc), ref={("r_ddot", 2): -PAPER["g"] + 2 * PAPER["kappa"] / PAPER["m"]})
    assert cmd.u[1] > PAPER["kappa"] and not cmd.status & LOW_THRUST, (cmd.flags(), cmd.u)


def _filter_ok(f, dt, r_C, g):
    wn = 2 * math.pi * f
    return wn * dt <= 0.8 and wn * wn * float(np.linalg.norm(r_C)) <= g / 2


@prop_settings(400)
@given(f=st.floats(1e-3, 1e3), dt=st.sampled_from([1e-4, 1 / 150, 1e-2, 0.1]),
       rc=st.sampled_from([0.0, 1e-3, 0.01, 0.05]))
def test_kv4_phi_filter_bound_at_init(f, dt, rc):
    """KV4 (fixed). Old reproducer: Controller(params with phi_filter_hz=40, dt=1/150) was accepted
    and stepping Measurement(q=[0,0.3,0,0,0,0], qdot=[0.1,0,...], Omega_dot=hover), Reference() at
    t = i/150 gave u2 ~ 1e153 and then ERR_NUMERIC for ever. Now init rejects 2 pi f dt > 0.8 or
    (2 pi f)^2 |r_C| > g/2 with a ValueError naming 'phi_filter_hz' (values within 1e-9 of the
    bound are left out) and accepts the rest."""
    r_C = np.array([0.0, 0.0, -rc])
    wn = 2 * math.pi * f
    for x in (wn * dt / 0.8, wn * wn * rc / (PAPER["g"] / 2)):
        if abs(x - 1) < 1e-9:
            return
    par = params(phi_filter_hz=f, dt=dt, r_C=r_C)
    if _filter_ok(f, dt, r_C, par["g"]):
        tiltmrac.Controller(par)
    else:
        with pytest.raises(ValueError, match="phi_filter_hz"):
            tiltmrac.Controller(par)


def test_kv4_old_reproducer_rejected_and_bound_stable():
    """The old KV4 reproducer is rejected; at the bound (2 pi f dt = 0.8 for r_C = 0) 300 steps
    stay error free."""
    with pytest.raises(ValueError, match="phi_filter_hz"):
        tiltmrac.Controller(params(phi_filter_hz=40.0))
    rc = float(np.linalg.norm(PAPER["r_C"]))
    f = min(0.8 / PAPER["dt"], math.sqrt(PAPER["g"] / 2 / rc) if rc > 0 else math.inf) / (2 * math.pi)
    ctrl = tiltmrac.Controller(params(phi_filter_hz=f * (1 - 1e-12)))
    md, rd = hover_meas_dict(), level_ref_dict()
    md["q"][1], md["qdot"][0] = 0.3, 0.1
    m, r = to_meas(md), to_ref(rd)
    for i in range(300):
        cmd = ctrl.step(i / 150, m, r)
        assert not cmd.status & ERR_NUMERIC, (i, cmd.flags(), cmd.u)


@pytest.mark.parametrize("law", LAWS)
@pytest.mark.parametrize("a", [5e15, 1e20, 1e100, 5e152])
def test_kv5_bounded_huge_vertical_demand_keeps_full_thrust(law, a):
    """KV5 (fixed). Old reproducer: Controller(paper params, alloc='bounded').step(0.0,
    Measurement(Omega_dot=hover), Reference(r_ddot=[0,0,5e15])) (u1 = 1e16 N) returned T = [0]*4
    with UNREALIZED (tr_bvls's tie rule); kernels.allocate_bounded(u=[0,1e16,0,0,0], ...) the same.
    Now both scale u down first: T = T_max, UNREALIZED, no THRUST_SATURATED (no clip happened).
    (Beyond the overflow of sum u_i^2, |u| > ~1.3e154, see KV7.)"""
    hz, cmd = one_step(params(law=law, alloc="bounded"), ref={("r_ddot", 2): a})
    assert cmd.u[1] > 1e15
    assert cmd.status == UNREALIZED, cmd.flags()
    np.testing.assert_array_equal(cmd.T, PAPER["T_max"])
    T, al = K.allocate_bounded(np.array([0.0, 2 * a, 0, 0, 0]), PAPER["Lx"], PAPER["Ly"], PAPER["Lz"], PAPER["kT"],
                               PAPER["T_max"])
    np.testing.assert_array_equal(T, PAPER["T_max"])
    np.testing.assert_array_equal(al, 0.0)


@pytest.mark.parametrize("adapt", [a for a in ADAPTS if a is not None] or [None])
@pytest.mark.parametrize("frac", [0.0, 0.5, 0.999])
def test_hover_trim_reports_theta0(adapt, frac):
    """The command held before any good step: the trim with h = h_max - s0 and dtheta_norm =
    sqrt(s0), s0 = |Theta0 - Theta_bar|^2_{F, Gamma^-1} (blocks: the block entries, the same sum)."""
    rng = np.random.default_rng(7)
    mask = BLOCKS if adapt == "blocks" else np.ones((39, 6), bool)
    gamma = np.logspace(-1, 1, 39)
    tb = rng.normal(size=(39, 6)) * 0.1 * mask
    d = rng.normal(size=(39, 6)) * mask
    d *= math.sqrt(frac * PAPER["h_max"] / np.sum(d * d / gamma[:, None]))
    over = dict(gamma=gamma, theta_bar=tb, theta0=tb + d)
    if adapt is not None:
        over["adapt"] = adapt
    par = params(**over)
    s0 = frac * PAPER["h_max"]
    for bad in ({("q", 0): math.nan}, {("q", 4): 1.7}, {("q", 0): 1e155}):
        ctrl = tiltmrac.Controller(par)
        cmd = hover_step(ctrl, 0.0, meas=bad)
        assert cmd.status & ERR_MASK, cmd.flags()
        assert cmd.h == pytest.approx(PAPER["h_max"] - s0, rel=1e-12, abs=1e-12)
        assert cmd.dtheta_norm == pytest.approx(math.sqrt(s0), rel=1e-12, abs=1e-12)
        assert cmd.V == 0.0 and cmd.phi_ref == 0.0
        np.testing.assert_array_equal(cmd.T, TRIM)


# ---------------------------------------------------------------------------
# KV6..KV8, fixed (scaled norms in tr_unrealized / tr_allocate_bounded; the phi_ref filter
# state kept only with a good step): regression tests with the old reproducers
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("alloc,a", [("equal", 1e155), ("independent", 1e154), ("equal", 1e300)])
def test_kv6_overflowing_demand_is_unrealized(alloc, a):
    hz = Harness(params(alloc=alloc), allow_known=False)
    md, rd = hover_meas_dict(), level_ref_dict()
    rd["r_ddot"][2] = a
    cmd = hz.ctrl.step(0.0, to_meas(md), to_ref(rd))
    assert not cmd.status & ERR_MASK
    assert cmd.status & UNREALIZED, cmd.flags()


@pytest.mark.parametrize("a", [1e154, 1e200, 1e300])
def test_kv7_bounded_overflowing_demand_keeps_full_thrust(a):
    T, _ = K.allocate_bounded(np.array([0.0, 2 * a, 0, 0, 0]), PAPER["Lx"], PAPER["Ly"], PAPER["Lz"], PAPER["kT"],
                              PAPER["T_max"])
    ctrl = tiltmrac.Controller(params(alloc="bounded"))
    cmd = hover_step(ctrl, 0.0, ref={("r_ddot", 2): a})
    assert cmd.status & (UNREALIZED | ERR_MASK), cmd.flags()
    if not cmd.status & ERR_MASK:
        np.testing.assert_array_equal(cmd.T, PAPER["T_max"])
    np.testing.assert_array_equal(T, PAPER["T_max"])


@pytest.mark.parametrize("law", LAWS)
def test_kv8_numeric_error_leaves_no_trace(law):
    par = params(law=law, **FULL)
    md, rd = plausible(1, 0.3)
    bad_md = {f: v.copy() for f, v in md.items()}
    bad_md["q"][0] = 1e155

    def run(with_bad):
        ctrl = tiltmrac.Controller(par)
        ctrl.step(0.0, to_meas(md), to_ref(rd))
        if with_bad:
            assert ctrl.step(par["dt"], to_meas(bad_md), to_ref(rd)).status == ERR_NUMERIC
        return command_dict(ctrl.step(2 * par["dt"], to_meas(md), to_ref(rd)))

    assert same_command(run(True), run(False))

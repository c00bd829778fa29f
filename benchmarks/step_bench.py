"""Speed of one control step (tr_controller_step), four ways, written into BENCHMARKS.md.

Measured side by side in one run on this machine (never as a timed test):

  * native C: benchmarks/c/bench_step.c compiled here with gcc -O2 (double) against
    cpp/tr_controller.c, cpp/tr_allocation.c, cpp/tr_bvls.c, cpp/tr_mrac_step.c and the generated/*.c kernels tr_controller.c uses;
    median ns per step over batches (clock_gettime), and the instruction count of one step
    from `valgrind --tool=callgrind` (repeatable on a noisy machine) with the inclusive
    count of every function under tr_controller_step;
  * the same C step through tiltmrac.Controller from Python (time.perf_counter_ns);
  * the same data flow in Python over the NumPy transcription of the paper
    (tests/oracle/paper.py: phi_ref, regressor, adaptive_w, beta, control_input, allocate,
    mrac_rk4), a benchmark path only (OracleKernels below);
  * the same data flow over the CasADi Functions of derive.codegen.generate.Registry,
    evaluated numerically from Python with NumPy inputs (the flat mrac_rk4 kernel).

Every path runs the same parameters (the paper's flight test) over the same deterministic
measurement sequence (sample(); bench_step.c has the same formulas and the script checks
that both give the same numbers), each batch from a freshly initialized controller, so
every batch does the same work. The first command of each Python path is checked against
the native step (T, alpha to ~1e-9).

Usage: .venv/bin/python benchmarks/step_bench.py [--steps N] [--quick] [--no-write]
"""
from __future__ import annotations

import argparse
import json
import math
import os
import platform
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from machine import cpu_name, write_section  # noqa: E402  (benchmarks/ is on sys.path when run as a script)

from tiltmrac.interface import STATUS_BITS, STATUS_ERROR_MASK
from tiltmrac.runtime.core.geometry import SPIN_SIGNS

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "BENCHMARKS.md"
HARNESS = ROOT / "benchmarks" / "c" / "bench_step.c"
BEGIN, END = "<!-- step-bench:begin -->", "<!-- step-bench:end -->"
COMMAND = ".venv/bin/python benchmarks/step_bench.py"

# targets of the issue, on this machine
TARGET_NATIVE_NS = 2000.0
TARGET_PY_RATIO = 3.0        # Python-bound step within 3x of the native one
TARGET_NUMPY_RATIO = 50.0    # native at least 50x faster than the NumPy path
TARGET_CASADI_RATIO = 30.0   # native at least 30x faster than the casadi.Function path

# status bits of tr_cmd.status, as derive/interface.py declares them
WARN_THRUST_SATURATED, WARN_TILT_SATURATED, WARN_UNREALIZED, WARN_LOW_THRUST = (
    STATUS_BITS[k] for k in ("THRUST_SATURATED", "TILT_SATURATED", "UNREALIZED", "LOW_THRUST"))
WARN_BARRIER_STEP, WARN_BARRIER_SUBSTEP, WARN_OUTSIDE_BARRIER = (
    STATUS_BITS[k] for k in ("BARRIER_STEP", "BARRIER_SUBSTEP", "OUTSIDE_BARRIER"))
ERR_INPUT, ERR_ATTITUDE, ERR_NUMERIC = (STATUS_BITS[k] for k in ("ERR_INPUT", "ERR_ATTITUDE", "ERR_NUMERIC"))
ERR_MASK = STATUS_ERROR_MASK


# --------------------------------------------------------------------------------------
# parameters and the measurement sequence (the same as bench_step.c)
# --------------------------------------------------------------------------------------
def flight_test_params() -> dict:
    """tr_params of the paper's flight test, as the dict tiltmrac.Controller takes (no P:
    tr_controller_init computes it for the diagonal gains)."""
    return {
        "Lx": 0.2, "Ly": 0.25, "Lz": 0.05, "k": 1.5e-5, "kT": 0.016, "m": 2.0, "g": 9.81,
        "r_C": np.zeros(3), "I": np.diag([0.0208, 0.0468, 0.0303]), "J": np.array([1e-6, 3e-5, 3e-5]),
        "KP": np.diag([4.0, 7.0, 5.5, 35.0, 20.0, 60.0]), "KD": np.diag([2.2, 2.0, 3.0, 9.0, 4.5, 10.0]),
        "Q1": np.eye(12), "M": np.eye(12), "gamma": np.full(39, 2.0),
        "theta_bar": np.zeros((39, 6)), "theta0": np.zeros((39, 6)),
        "h_max": 185.5, "sigma": 1e-5, "p": 1.0, "kappa": 1e-3, "dt": 1.0 / 150.0, "T_max": 15.0,
        "alpha_max": math.pi / 2.0, "theta_max": 80.0 * math.pi / 180.0, "phi_filter_hz": 10.0,
        "law": "mrac", "alloc": "independent",
    }


class Sample:
    """One sample: t, the measurement (q, qdot, alpha, alpha_dot, Omega, Omega_dot) and the
    reference (r, r_dot, r_ddot, theta.., psi..), as float64 arrays and floats."""
    __slots__ = ("t", "q", "qdot", "alpha", "alpha_dot", "Omega", "Omega_dot", "r", "r_dot", "r_ddot",
                 "theta", "theta_dot", "theta_ddot", "psi", "psi_dot", "psi_ddot")

    def flat(self) -> list:
        """The order bench_step.c's `seq` mode prints."""
        out = [self.t]
        for name in ("q", "qdot", "alpha", "alpha_dot", "Omega", "Omega_dot", "r", "r_dot", "r_ddot"):
            out += list(getattr(self, name))
        return out + [self.theta, self.theta_dot, self.theta_ddot, self.psi, self.psi_dot, self.psi_ddot]


def sample(k: int, dt: float) -> Sample:
    """Sample k (t = (k + 1) dt) of the near-hover sequence; libm through math, as in C."""
    sin, cos = math.sin, math.cos
    t = float(k + 1) * dt
    s = Sample()
    s.t = t
    s.r = np.array([0.3 * sin(0.5 * t), 0.2 * sin(0.7 * t), 1.0 + 0.1 * sin(0.3 * t)])
    s.r_dot = np.array([0.15 * cos(0.5 * t), 0.14 * cos(0.7 * t), 0.03 * cos(0.3 * t)])
    s.r_ddot = np.array([-0.075 * sin(0.5 * t), -0.098 * sin(0.7 * t), -0.009 * sin(0.3 * t)])
    s.theta, s.theta_dot, s.theta_ddot = 0.05 * sin(0.4 * t), 0.02 * cos(0.4 * t), -0.008 * sin(0.4 * t)
    s.psi, s.psi_dot, s.psi_ddot = 0.3 * sin(0.2 * t), 0.06 * cos(0.2 * t), -0.012 * sin(0.2 * t)
    s.q = np.array([s.r[0] + 0.02 * sin(3.1 * t), s.r[1] + 0.02 * cos(2.3 * t), s.r[2] + 0.01 * sin(1.7 * t),
                    0.03 * sin(2.9 * t), s.theta + 0.02 * cos(3.7 * t), s.psi + 0.01 * sin(4.3 * t)])
    s.qdot = np.array([s.r_dot[0] + 0.05 * cos(3.1 * t), s.r_dot[1] - 0.04 * sin(2.3 * t),
                       s.r_dot[2] + 0.02 * cos(1.7 * t), 0.08 * cos(2.9 * t),
                       s.theta_dot - 0.07 * sin(3.7 * t), s.psi_dot + 0.04 * cos(4.3 * t)])
    s.alpha = np.array([0.05 * sin(1.3 * t + i) for i in range(4)])
    s.alpha_dot = np.array([0.065 * cos(1.3 * t + i) for i in range(4)])
    s.Omega = np.array([math.fmod(610.0 * t + i, 2.0 * math.pi) for i in range(4)])
    s.Omega_dot = np.array([SPIN_SIGNS[i] * (600.0 + 20.0 * sin(0.9 * t + i)) for i in range(4)])
    return s


# --------------------------------------------------------------------------------------
# the control step of tr_controller_step in Python, over a set of kernels
# --------------------------------------------------------------------------------------
class PyStep:
    """tr_controller_step's data flow (cpp/tr_controller.c) over kernels K: validate ->
    phi_ref from the previous v_tran (D-9) -> filtered rates -> q_ref, e -> Phi -> w -> beta
    -> u -> allocation -> saturation, unrealized check -> h, V -> Theta_hat by RK4 of (46)
    (split into 2..16 substeps while a stage crosses h <= 0). Law (46), Theorem 4.2 only
    (what the benchmark runs). A benchmark path, not a second implementation to rely on."""

    def __init__(self, K, par: dict, P: np.ndarray):
        self.K, self.P = K, P
        self.par = par
        self.Lx, self.Ly, self.Lz, self.kT = par["Lx"], par["Ly"], par["Lz"], par["kT"]
        self.m, self.g, self.kappa, self.dt = par["m"], par["g"], par["kappa"], par["dt"]
        self.r_C, self.I, self.J = par["r_C"], par["I"], par["J"]
        self.KP, self.KD, self.M, self.gamma = par["KP"], par["KD"], par["M"], par["gamma"]
        self.h_max, self.sigma, self.p_exp = par["h_max"], par["sigma"], par["p"]
        self.T_max, self.alpha_max, self.theta_max = par["T_max"], par["alpha_max"], par["theta_max"]
        self.wn = 2.0 * math.pi * par["phi_filter_hz"]
        self.theta_bar = np.array(par["theta_bar"], dtype=float)
        self.theta_hat = np.array(par["theta0"], dtype=float)
        self.v_tran_prev = np.array([0.0, 0.0, self.m * self.g])
        self.phi_f = [0.0, 0.0]
        self.alpha_dot_prev = np.zeros(4)
        self.Omega_dot_prev = np.zeros(4)
        self.t_prev = 0.0
        self.steps = 0
        trim = min(self.m * self.g / 4.0, self.T_max)
        self.last_good = {"T": np.full(4, trim), "alpha": np.zeros(4), "status": 0}

    def _hold(self, status):
        return {**self.last_good, "status": status}

    def step(self, s: Sample) -> dict:
        K = self.K
        t, q, qdot = s.t, s.q, s.qdot
        if not (math.isfinite(t) and np.isfinite(q).all() and np.isfinite(qdot).all()
                and np.isfinite(s.alpha).all() and np.isfinite(s.alpha_dot).all()
                and np.isfinite(s.Omega).all() and np.isfinite(s.Omega_dot).all()) \
                or (self.steps > 0 and not t > self.t_prev):
            return self._hold(ERR_INPUT)
        if not abs(q[4]) < self.theta_max:
            return self._hold(ERR_ATTITUDE)

        # reference roll (D-9) and its critically damped tracking filter
        phi_ref = K.phi_ref(self.v_tran_prev, s.theta, s.psi, self.kappa)
        if self.steps == 0:
            self.phi_f = [phi_ref, 0.0]
        wn, dt = self.wn, self.dt
        acc = wn * wn * (phi_ref - self.phi_f[0]) - 2.0 * wn * self.phi_f[1]
        self.phi_f[1] += dt * acc
        self.phi_f[0] += dt * self.phi_f[1]
        rate = self.phi_f[1]
        two_pi = 2.0 * math.pi
        psi_ref = s.psi + two_pi * math.floor((q[5] - s.psi) / two_pi + 0.5)   # D-15
        r, rd, rdd = s.r, s.r_dot, s.r_ddot
        q_ref = np.array([r[0], r[1], r[2], phi_ref, s.theta, psi_ref])
        qd_ref = np.array([rd[0], rd[1], rd[2], rate, s.theta_dot, s.psi_dot])
        qdd_ref = np.array([rdd[0], rdd[1], rdd[2], acc, s.theta_ddot, s.psi_ddot])
        e = np.concatenate([q - q_ref, qdot - qd_ref])

        phi = K.regressor(q, qdot, self.m, self.g)
        w = K.adaptive_w(self.theta_hat, self.theta_bar, phi)
        prop = np.empty((6, 4))
        prop[0], prop[1], prop[3], prop[4] = s.alpha, s.alpha_dot, s.Omega, s.Omega_dot
        if self.steps:
            prop[2] = (s.alpha_dot - self.alpha_dot_prev) / dt
            prop[5] = (s.Omega_dot - self.Omega_dot_prev) / dt
        else:
            prop[2] = prop[5] = 0.0
        v = K.beta(q, qdot, q_ref, qd_ref, qdd_ref, w, self.theta_bar, self.r_C, self.I, self.m, self.g,
                   prop, self.J, self.KP, self.KD, self.kappa)
        u = K.control_input(v, q_ref)
        T, alpha = K.allocate(u, self.Lx, self.Ly, self.Lz, self.kT)
        if not (np.isfinite(v).all() and np.isfinite(u).all() and np.isfinite(T).all()
                and np.isfinite(alpha).all()):
            return self._hold(ERR_NUMERIC)
        status = WARN_LOW_THRUST if u[1] <= 0.0 else 0

        # saturation, then |Q A(alpha) T - u| > 1 % of |u| + 1 mN
        T, alpha = T.copy(), alpha.copy()
        for i in range(4):
            if not T[i] >= 0.0:
                T[i], status = 0.0, status | WARN_THRUST_SATURATED
            if T[i] > self.T_max:
                T[i], status = self.T_max, status | WARN_THRUST_SATURATED
            if alpha[i] > self.alpha_max:
                alpha[i], status = self.alpha_max, status | WARN_TILT_SATURATED
            if alpha[i] < -self.alpha_max:
                alpha[i], status = -self.alpha_max, status | WARN_TILT_SATURATED
        Q = K.allocation_matrix(self.Lx, self.Ly, self.Lz, self.kT)
        QA = Q[:, 0::2] * np.cos(alpha) + Q[:, 1::2] * np.sin(alpha)
        if np.linalg.norm(QA @ T - u) > 0.01 * np.linalg.norm(u) + 1e-3:
            status |= WARN_UNREALIZED

        # h, V at the sample, then Theta_hat by one RK4 step of (46)
        dtheta = self.theta_hat - self.theta_bar
        h = K.constraint_h(e, dtheta, self.M, self.gamma, self.h_max)
        V = K.barrier_v(e, dtheta, self.P, self.M, self.gamma, self.h_max) if h > 0.0 else 0.0
        if not h > 0.0:
            status |= WARN_OUTSIDE_BARRIER
        else:
            status |= self._advance(e, phi)

        cmd = {"T": T, "alpha": alpha, "u": u, "v": v, "phi_ref": phi_ref, "h": h, "V": V, "status": status}
        self.v_tran_prev = v[:3].copy()
        self.alpha_dot_prev, self.Omega_dot_prev = s.alpha_dot, s.Omega_dot
        self.t_prev = t
        self.steps += 1
        if not status & ERR_MASK:
            self.last_good = cmd
        return cmd

    def _advance(self, e, phi) -> int:
        K = self.K
        for n in (1, 2, 4, 8, 16):
            cur, ok = self.theta_hat, True
            for _ in range(n):
                cur, h_min = K.mrac_rk4(cur, e, phi, self.theta_bar, self.P, self.M, self.gamma, self.h_max,
                                        self.sigma, self.p_exp, self.dt / n)
                ok = h_min > 0.0 and np.isfinite(cur).all()
                if not ok:
                    break
            if ok and K.constraint_h(e, cur - self.theta_bar, self.M, self.gamma, self.h_max) > 0.0:
                self.theta_hat = cur
                return WARN_BARRIER_SUBSTEP if n > 1 else 0
        return WARN_BARRIER_STEP


KERNEL_NAMES = ("phi_ref", "regressor", "adaptive_w", "beta", "control_input", "allocate",
                "allocation_matrix", "constraint_h", "barrier_v", "mrac_rk4")


class OracleKernels:
    """The kernels of one step from the NumPy transcription of the paper (tests/oracle/paper.py)."""

    def __init__(self, paper):
        self.phi_ref = paper.phi_ref
        self.regressor = paper.regressor
        self.adaptive_w = paper.adaptive_w
        self.beta = paper.beta
        self.control_input = paper.control_input
        self.allocate = lambda u, Lx, Ly, Lz, kT: paper.allocate(u, Lx, Ly, Lz, kT, False)   # Theorem 4.2
        self.allocation_matrix = paper.allocation_matrix
        self.constraint_h = paper.constraint_h
        self.barrier_v = paper.barrier_v
        self.mrac_rk4 = paper.mrac_rk4


class CasadiKernels:
    """The kernels of one step as casadi.Function (SX graphs of derive.codegen.generate.Registry),
    called with NumPy inputs; outputs converted back to NumPy for the next kernel."""

    def __init__(self, reg):
        f = {n: reg(n) for n in ("phi_ref", "regressor", "adaptive_w", "beta", "control_input",
                                 "allocate_independent", "allocation_matrix", "constraint_h", "barrier_v",
                                 "mrac_rk4")}
        self.functions = f
        phi_ref, regressor, adaptive_w, beta = f["phi_ref"], f["regressor"], f["adaptive_w"], f["beta"]
        control_input, alloc, amat = f["control_input"], f["allocate_independent"], f["allocation_matrix"]
        ch, bv, rk4 = f["constraint_h"], f["barrier_v"], f["mrac_rk4"]
        self.phi_ref = lambda v, th, ps, ka: float(phi_ref(v, th, ps, ka))
        self.regressor = lambda q, qd, m, g: regressor(q, qd, m, g).full().ravel()
        self.adaptive_w = lambda th, tb, ph: adaptive_w(th, tb, ph).full().ravel()
        self.beta = lambda *a: beta(*a).full().ravel()
        self.control_input = lambda v, qr: control_input(v, qr).full().ravel()

        def allocate(u, Lx, Ly, Lz, kT):
            T, a = alloc(u, Lx, Ly, Lz, kT)
            return T.full().ravel(), a.full().ravel()

        def mrac_rk4(*a):
            nxt, h_min = rk4(*a)
            return nxt.full(), float(h_min)

        self.allocate, self.mrac_rk4 = allocate, mrac_rk4
        self.allocation_matrix = lambda *a: amat(*a).full()
        self.constraint_h = lambda *a: float(ch(*a))
        self.barrier_v = lambda *a: float(bv(*a))


class Profiled:
    """Wraps each kernel of K with a perf_counter_ns accumulator (for the breakdown only)."""

    def __init__(self, K):
        self.ns = dict.fromkeys(KERNEL_NAMES, 0)
        for name in KERNEL_NAMES:
            setattr(self, name, self._wrap(name, getattr(K, name)))

    def _wrap(self, name, fn):
        clock, ns = time.perf_counter_ns, self.ns

        def timed(*a):
            t0 = clock()
            out = fn(*a)
            ns[name] += clock() - t0
            return out
        return timed


# --------------------------------------------------------------------------------------
# native harness: build, run, callgrind
# --------------------------------------------------------------------------------------
#: The hand-written C of the control step (cpp/), in the harness's link order.
HAND_C = ("cpp/tr_controller.c", "cpp/tr_allocation.c", "cpp/tr_bvls.c", "cpp/tr_mrac_step.c")


def kernel_sources(root: Path = ROOT) -> list[Path]:
    """The generated/*.c whose kernel tr_controller.c or the harness names."""
    text = (root / "cpp" / "tr_controller.c").read_text() + (root / HARNESS.relative_to(ROOT)).read_text()
    return [path for path in sorted((root / "generated").glob("tr_*.c"))
            if re.search(rf"\b{re.escape(path.stem)}\b", text)]


def have_adapt(root: Path = ROOT) -> bool:
    """tr_params has the adapt field (D-19: Theta_hat adapts in blocks or in full)."""
    return any("TR_ADAPT_FULL" in p.read_text() for p in (root / "cpp" / "tr_controller.h", root / "generated" / "tr_interface.h"))


def have_span(root: Path = ROOT) -> bool:
    """tr_controller has the mrac_span switch (D-35: the span path of a uniform Gamma)."""
    return "mrac_span" in (root / "cpp" / "tr_controller.h").read_text()


def w_function(root: Path = ROOT) -> str:
    """The function tr_controller_step computes w (36) with."""
    text = (root / "cpp" / "tr_controller.c").read_text()
    for name in ("tr_mrac_adaptive_w_weight", "tr_mrac_adaptive_w_rows", "tr_mrac_adaptive_w"):
        if re.search(rf"\b{name}\s*\(", text):
            return name
    return "tr_adaptive_w"


def compile_cmd(out: Path, opt: str = "-O2", parts: bool = True, root: Path = ROOT) -> list[str]:
    """gcc command line of the harness over the sources under root (run with cwd = root)."""
    rel = lambda p: str(Path(p).relative_to(root))
    defs = ["-DBENCH_MRAC_ADAPTIVE_W"] if w_function(root) != "tr_adaptive_w" else []
    defs += ["-DBENCH_HAVE_ADAPT"] if have_adapt(root) else []
    defs += ["-DBENCH_HAVE_SPAN"] if have_span(root) else []
    step_h = (root / "cpp" / "tr_mrac_step.h").read_text()
    defs += ["-DBENCH_RK4_BLOCK_ARG"] if re.search(r"tr_mrac_rk4_46\(\s*int\s+block", step_h) else []
    defs += [] if parts else ["-DBENCH_NO_PARTS"]
    defs += ["-DBENCH_SPIN_SIGNS=" + ",".join(f"{s:.1f}" for s in SPIN_SIGNS)]   # runtime/core/geometry.py's
    return (["gcc", "-std=c99", opt, "-g", "-Wall", "-Wextra", "-Igenerated", "-Icpp"] + defs
            + [str(HARNESS.relative_to(ROOT)), *HAND_C] + [rel(p) for p in kernel_sources(root)]
            + ["-lm", "-o", str(out)])


#: the function that introduced the span path (D-35); the commit before it is the "before"
SPAN_MARKER = "tr_mrac_span_gram"


def before_commit() -> str | None:
    """The commit just before the span path of D-35 entered cpp/tr_mrac_step.c (git's pickaxe),
    or None outside a git checkout / before that change."""
    out = subprocess.run(["git", "log", "--format=%H", "--reverse", "-S", SPAN_MARKER, "--", "cpp/tr_mrac_step.c"],
                         cwd=ROOT, capture_output=True, text=True)
    first = out.stdout.split()
    if out.returncode != 0 or not first:
        return None
    rev = subprocess.run(["git", "rev-parse", "--short", first[0] + "^"], cwd=ROOT, capture_output=True, text=True)
    return rev.stdout.strip() or None


def build_before(rev: str, tmp: Path) -> Path:
    """The harness of commit rev built from that commit's own cpp/, generated/ and benchmarks/c/."""
    tree = tmp / f"before-{rev}"
    tree.mkdir()
    archive = subprocess.run(["git", "archive", "--format=tar", rev, "cpp", "generated", "benchmarks/c"],
                             cwd=ROOT, capture_output=True, check=True).stdout
    subprocess.run(["tar", "-x", "-C", str(tree)], input=archive, check=True)
    binary = tmp / f"bench_step_{rev}"
    subprocess.run(compile_cmd(binary, root=tree, parts=False), cwd=tree, check=True, capture_output=True)
    return binary


def sources_digest() -> str:
    """sha256 (16 hex) of the C the native step is built from, to tell which version was measured."""
    import hashlib
    h = hashlib.sha256()
    for p in [HARNESS, ROOT / "cpp" / "tr_controller.h", ROOT / "cpp" / "tr_mrac_step.h",
              ROOT / "generated" / "tr_interface.h"] + [ROOT / c for c in HAND_C] + kernel_sources():
        h.update(p.read_bytes())
    return h.hexdigest()[:16]


def run_json(cmd: list[str]) -> dict:
    out = subprocess.run(cmd, check=True, capture_output=True, text=True, cwd=ROOT).stdout
    return json.loads(out)


_CG_LINE = re.compile(r"^\s*([\d,]+)\s+\(\s*[\d.]+%\)\s+(.+?)\s*$")


def callgrind_functions(out_file: Path, inclusive: bool) -> tuple[int, dict[str, int]]:
    """PROGRAM TOTALS and function -> Ir from callgrind_annotate (all functions)."""
    text = subprocess.run(["callgrind_annotate", f"--inclusive={'yes' if inclusive else 'no'}",
                           "--threshold=100", "--auto=no", str(out_file)],
                          check=True, capture_output=True, text=True).stdout
    total, funcs = 0, {}
    for line in text.splitlines():
        m = _CG_LINE.match(line)
        if not m:
            continue
        ir, rest = int(m.group(1).replace(",", "")), m.group(2)
        if rest == "PROGRAM TOTALS":
            total = ir
            continue
        rest = re.sub(r"\s+\[[^\]]*\]$", "", rest)              # drop " [object]"
        fn = rest.split(":", 1)[1] if ":" in rest else rest   # drop "file:"
        fn = fn.split("@@")[0]
        # a function split over several source files (inlined code) appears once per file
        funcs[fn] = max(funcs.get(fn, 0), ir) if inclusive else funcs.get(fn, 0) + ir
    return total, funcs


def run_callgrind(binary: Path, n: int, tmp: Path, pre: tuple = (), whole_program: bool = True) -> dict:
    """Ir of n steps, collected only inside tr_controller_step, and per function."""
    out = tmp / ("callgrind.out" + "".join(pre).replace("-", "").replace("=", "_"))
    subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}",
                    "--toggle-collect=tr_controller_step", str(binary), *pre, "count", str(n)],
                   check=True, capture_output=True, text=True, cwd=ROOT)
    total, incl = callgrind_functions(out, True)
    _, excl = callgrind_functions(out, False)
    if not whole_program:
        return {"n": n, "total": total, "per_step": total / n, "incl": incl, "excl": excl}
    # the whole program too (start-up, sequence, init), for the record
    whole = tmp / "callgrind_whole.out"
    subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={whole}", str(binary), "count",
                    str(n)], check=True, capture_output=True, text=True, cwd=ROOT)
    whole_total, _ = callgrind_functions(whole, True)
    return {"n": n, "total": total, "per_step": total / n, "incl": incl, "excl": excl, "whole_total": whole_total}


def measure_native(binary: Path, n: int, batches: int, tmp: Path, pre: tuple) -> dict:
    """Median time and callgrind Ir per step of one configuration of a harness binary."""
    return {"time": run_json([str(binary), *pre, "time", str(n), str(batches)]),
            "cg": run_callgrind(binary, n, tmp, pre, whole_program=False)}


def measure_paths(binary: Path, n: int, batches: int, tmp: Path, log) -> dict:
    """Before and after the span path (D-35), both adapt settings: the commit before it (built from its
    own sources), the general path of today's sources (--path=general) and the span path."""
    out = {}
    adapts = ("full", "blocks") if have_adapt() else ("full",)
    rev = before_commit()
    if rev:
        log(f"the step before the span path: building commit {rev} ...")
        old = build_before(rev, tmp)
        out["before"] = {"rev": rev, **{a: measure_native(old, n, batches, tmp, (f"--adapt={a}",)) for a in adapts}}
    if have_span():
        log("the general path (--path=general) and the span path ...")
        out["general"] = {a: measure_native(binary, n, batches, tmp, (f"--adapt={a}", "--path=general"))
                          for a in adapts}
        out["span"] = {a: measure_native(binary, n, batches, tmp, (f"--adapt={a}", "--path=span")) for a in adapts}
    return out


# --------------------------------------------------------------------------------------
# timing of the Python paths
# --------------------------------------------------------------------------------------
def time_batches(make_runner, batches: int, n: int) -> tuple[list[float], object]:
    """Per-step ns of `batches` batches; make_runner() returns a fresh zero-argument runner
    (created outside the timed region) whose call runs n steps and returns what it returns."""
    clock, per_step, first_out = time.perf_counter_ns, [], None
    warm = make_runner()
    warm()
    for b in range(batches):
        run = make_runner()
        t0 = clock()
        out = run()
        t1 = clock()
        per_step.append((t1 - t0) / n)
        if b == 0:
            first_out = out
    return per_step, first_out


def controller_runner(tiltmrac, params, seq):
    meas = [tiltmrac.Measurement(q=s.q, qdot=s.qdot, alpha=s.alpha, alpha_dot=s.alpha_dot, Omega=s.Omega,
                                 Omega_dot=s.Omega_dot) for s in seq]
    refs = [tiltmrac.Reference(r=s.r, r_dot=s.r_dot, r_ddot=s.r_ddot, theta=s.theta, theta_dot=s.theta_dot,
                               theta_ddot=s.theta_ddot, psi=s.psi, psi_dot=s.psi_dot, psi_ddot=s.psi_ddot)
            for s in seq]
    items = [(s.t, m, r) for s, m, r in zip(seq, meas, refs)]

    def make():
        step = tiltmrac.Controller(params).step

        def run():
            for t, m, r in items:
                step(t, m, r)
        return run
    return make, items


def controller_params(tiltmrac, params: dict) -> dict:
    """params for tiltmrac.Controller: with adapt = "full" when the installed binding knows the key."""
    try:
        tiltmrac.Controller({**params, "adapt": "full"})
        return {**params, "adapt": "full"}
    except ValueError as err:
        if "adapt" not in str(err):
            raise
        return dict(params)


def stats(xs: list[float]) -> dict:
    xs = sorted(xs)
    q = lambda f: xs[min(len(xs) - 1, max(0, round(f * (len(xs) - 1))))]
    return {"median": statistics.median(xs), "min": xs[0], "max": xs[-1], "p10": q(0.1), "p90": q(0.9),
            "batches": len(xs)}


def max_diff(a, b) -> float:
    return float(np.max(np.abs(np.asarray(a, dtype=float) - np.asarray(b, dtype=float))))


# --------------------------------------------------------------------------------------
# machine
# --------------------------------------------------------------------------------------


def virtualized() -> bool:
    try:
        return " hypervisor" in open("/proc/cpuinfo").read()
    except OSError:
        return False


def tool_version(cmd: list[str]) -> str:
    try:
        return subprocess.run(cmd, capture_output=True, text=True).stdout.splitlines()[0].strip()
    except (OSError, IndexError):
        return "unavailable"


def extension_flags() -> str:
    """How the installed extension's C was compiled (from the scikit-build CMake cache)."""
    for cache in sorted(ROOT.glob("build/cp*/CMakeCache.txt")):
        text = cache.read_text(errors="replace")
        bt = re.search(r"^CMAKE_BUILD_TYPE:STRING=(.*)$", text, re.M)
        fl = re.search(r"^CMAKE_C_FLAGS_RELEASE:STRING=(.*)$", text, re.M)
        ninja = cache.with_name("build.ninja")
        lto = ninja.exists() and "-flto" in ninja.read_text(errors="replace")
        if bt:
            flags = fl.group(1).strip() if fl and bt.group(1) == "Release" else "?"
            return f"CMake {bt.group(1)} (C: {flags}{'; pybind11 adds -flto' if lto else ''})"
    return "CMake Release"


def make_bench_runs_this() -> bool:
    try:
        return "benchmarks/step_bench.py" in (ROOT / "Makefile").read_text()
    except OSError:
        return False


# --------------------------------------------------------------------------------------
# report
# --------------------------------------------------------------------------------------
# parts of one native step: (label, callgrind function, isolated-timing name in bench_step parts)
NATIVE_PARTS = (
    ("RK4 of (46), 4 stages over the 39x6 Theta_hat (general path)", "tr_mrac_rk4_46", "tr_mrac_rk4_46"),
    ("RK4 of (46) in its span: the Gram matrix (D-35)", "tr_mrac_span_gram", "tr_mrac_span_gram"),
    ("RK4 of (46) in its span: 4 stages on 3 coordinates", "tr_mrac_span_rk4_46", "tr_mrac_span_rk4_46"),
    ("RK4 of (46) in its span: one pass rebuilds Theta_hat", "tr_mrac_span_rebuild_46", "tr_mrac_span_rebuild_46"),
    ("e^T P e, e^T M e, e^T P B, e^T M B (axis-coupled P, M)", "tr_mrac_step_invariants_axis",
     "tr_mrac_step_invariants_axis"),
    ("beta (18) given a_hat = Theta_bar^T Phi - w (D-36)", "tr_beta_given", "tr_beta_given"),
    ("e^T P e, e^T M e, e^T P B, e^T M B", "tr_mrac_step_invariants", "tr_mrac_step_invariants"),
    ("w (36) (on the span path with the gain weight at the sample, one pass)", "W_FUNCTION", "W_FUNCTION"),
    ("allocation, Theorem 4.2", "tr_allocate_independent", "tr_allocate_independent"),
    ("Q A(alpha) of the unrealized check", "tr_tilted_allocation", "tr_allocation_matrix + 4 cos/sin (unrealized check)"),
    ("Phi (21)-(22)", "tr_regressor", "tr_regressor"),
    ("phi_ref (12)-(13)", "tr_phi_ref", "tr_phi_ref"),
    ("u (14), (16)", "tr_control_input", "tr_control_input"),
)


#: parts that only one path or one kind of P, M calls: left out of the table when absent
OPTIONAL_PARTS = ("tr_mrac_rk4_46", "tr_mrac_span_gram", "tr_mrac_span_rk4_46", "tr_mrac_span_rebuild_46",
                  "tr_mrac_step_invariants_axis", "tr_mrac_step_invariants")

# targets of issue 14 (Ir per tr_controller_step, callgrind)
TARGET_IR = {"full": 15000, "blocks": 12000}


def render_paths(r: dict) -> list[str]:
    """The before/after table of the span path (D-35)."""
    paths = r.get("paths", {})
    if not paths:
        return []
    us = lambda ns: f"{ns / 1000:,.2f}"
    L = ["### Before and after the span path (D-35)", "",
         "One `tr_controller_step`, the same sequence and parameters, counted by callgrind and timed as above. "
         + (f"*Before*: commit `{paths['before']['rev']}` (the one before the span path entered "
            "`cpp/tr_mrac_step.c`), built here from its own sources and harness. " if "before" in paths else "")
         + "*General path*: today's sources with `--path=general` (`tr_controller.mrac_span = 0`: every RK4 stage "
         "a pass over the entries, what a general diagonal Γ runs; it shares the axis-coupled invariants and w "
         "over the adapted rows). *Span path*: what init picks for the uniform Γ = 2·1₃₉.", "",
         "| adapt | configuration | Ir per step | native median (µs) | p10–p90 (µs) | target | result |",
         "|---|---|---:|---:|---:|---|---|"]
    for a in ("full", "blocks"):
        rows = [(f"before (`{paths['before']['rev']}`)", paths.get("before", {}).get(a)),
                ("general path", paths.get("general", {}).get(a)), ("span path", paths.get("span", {}).get(a))]
        for label, m in rows:
            if not m:
                continue
            ir, t = m["cg"]["per_step"], m["time"]
            span = label == "span path"
            target = f"≤ {TARGET_IR[a]:,} Ir" if span else "–"
            result = ("**pass**" if ir <= TARGET_IR[a] else "**FAIL**") if span else "–"
            L.append(f"| {a} | {label} | {ir:,.0f} | {us(t['median_ns'])} | {us(t['p10_ns'])}–{us(t['p90_ns'])} "
                     f"| {target} | {result} |")
    L.append("")
    return L


def render(r: dict) -> str:
    nat, cg, py, npy, cas = r["native"], r["callgrind"], r["python"], r["numpy"], r["casadi"]
    no3 = r["native_o3"]
    nmed = nat["median_ns"]
    f1 = lambda x: f"{x:,.0f}" if x >= 100 else f"{x:,.1f}"
    us = lambda ns: f"{ns / 1000:,.2f}" if ns < 1e5 else f"{ns / 1000:,.0f}"
    ok = lambda b: "**pass**" if b else "**FAIL**"
    checks = {
        "native": nmed <= TARGET_NATIVE_NS,
        "python": py["median"] <= TARGET_PY_RATIO * nmed,
        "numpy": npy["median"] >= TARGET_NUMPY_RATIO * nmed,
        "casadi": cas["median"] >= TARGET_CASADI_RATIO * nmed,
    }
    r["checks"] = checks
    L = [BEGIN, "## One control step (`tr_controller_step`)", "",
         f"Measured by `benchmarks/step_bench.py` (`{COMMAND}`"
         f"{'; `make bench` runs it' if make_bench_runs_this() else ''}) in one run, "
         f"side by side: {r['n_steps']} steps of a deterministic near-hover measurement sequence per batch, "
         "every batch from a freshly initialized controller (so every batch does the same work), "
         "median over batches. Parameters: the paper's flight test (K_P = diag(4, 7, 5.5, 35, 20, 60), "
         "K_D = diag(2.2, 2, 3, 9, 4.5, 10), h_max = 185.5, M = Q_1 = 1_12, p = 1, Γ = 2·1_39, σ = 1e-5, "
         "dt = 1/150 s, m = 2 kg, Ī = diag(0.0208, 0.0468, 0.0303), Lx = 0.2, Ly = 0.25, Lz = 0.05, "
         "k_T = 0.016, T_max = 15 N, α_max = π/2, θ_max = 80°, κ = 1e-3, J = (1e-6, 3e-5, 3e-5); "
         "r̄_C = 0, Θ̄ = Θ̂(t0) = 0), law (46), allocation Theorem 4.2, P computed by `tr_controller_init`. "
         f"Status over a batch: {r['status_text']}.", "",
         f"Machine: {r['machine']}.", "",
         f"C measured: `benchmarks/c/bench_step.c`, `cpp/tr_controller.h`, {', '.join('`' + c + '`' for c in HAND_C)} and "
         f"{len(r['kernels'])} generated files ({', '.join('`' + k + '`' for k in r['kernels'])}), sha256 "
         f"`{r['digest']}`; w (36) by `{r['w_function']}`."
         + (" **The installed `tiltmrac` extension disagrees with these sources after "
            f"{r['n_steps']} steps ({r['agree']['python_last']:.1e}): it is probably stale (`make build`).**"
            if r["agree"]["python_last"] > 1e-9 else ""), "",
         "| path | median per step (µs) | p10–p90 (µs) | batches | native is × faster | target | result |",
         "|---|---:|---:|---:|---:|---|---|",
         f"| native C, gcc -O2 (`benchmarks/c/bench_step.c`) | {us(nmed)} | {us(nat['p10_ns'])}–{us(nat['p90_ns'])} "
         f"| {nat['batches']} | 1 | ≤ 2 µs median | {ok(checks['native'])} |",
         f"| native C, gcc -O3 (the same harness; for reference, the extension's level) | {us(no3['median_ns'])} | "
         f"{us(no3['p10_ns'])}–{us(no3['p90_ns'])} | {no3['batches']} | {no3['median_ns'] / nmed:.2f} (-O3 / -O2) | – | – |",
         *([f"| native C, gcc -O2, adapt = blocks (D-19: only the 117 entries of Θ's structure adapt; not the "
             f"paper's 234, so not what the other paths compute) | {us(r['native_blocks']['median_ns'])} | "
             f"{us(r['native_blocks']['p10_ns'])}–{us(r['native_blocks']['p90_ns'])} | "
             f"{r['native_blocks']['batches']} | {r['native_blocks']['median_ns'] / nmed:.2f} (blocks / full) | "
             f"≤ 2 µs median (for information) | "
             f"{'pass' if r['native_blocks']['median_ns'] <= TARGET_NATIVE_NS else 'fail'} |"]
           if "native_blocks" in r else []),
         f"| `tiltmrac.Controller.step` from Python | {us(py['median'])} | {us(py['p10'])}–{us(py['p90'])} "
         f"| {py['batches']} | {py['median'] / nmed:.2f} (Python / native) | within 3× of native "
         f"(≤ {us(TARGET_PY_RATIO * nmed)} µs) | {ok(checks['python'])} |",
         f"| NumPy transcription of the paper (`tests/oracle/paper.py`) | {us(npy['median'])} | "
         f"{us(npy['p10'])}–{us(npy['p90'])} | {npy['batches']} | {npy['median'] / nmed:,.0f} | native ≥ 50× faster "
         f"| {ok(checks['numpy'])} |",
         f"| `casadi.Function` (SX, Registry, flat `mrac_rk4`) from Python | {us(cas['median'])} | "
         f"{us(cas['p10'])}–{us(cas['p90'])} | {cas['batches']} | {cas['median'] / nmed:,.0f} | "
         f"native ≥ 30× faster | {ok(checks['casadi'])} |", "",
         f"Instructions of one native step (`valgrind --tool=callgrind --toggle-collect=tr_controller_step`, "
         f"{cg['n']} steps): **{cg['per_step']:,.0f} Ir per step** ({cg['total']:,} in total; the whole "
         f"program, start-up and sequence included, {cg['whole_total']:,})"
         + (f"; with adapt = blocks {r['callgrind_blocks']['per_step']:,.0f} Ir per step"
            if "callgrind_blocks" in r else "") + ". The count is repeatable; the "
         f"time is not on this machine (a shared 2-core VM): the native minimum was {us(nat['min_ns'])} µs, "
         f"the maximum {us(nat['max_ns'])} µs.", "",
         f"Agreement on the first sample with the native step (max |Δ| over T and α): "
         f"`Controller` {r['agree']['python_first']:.1e}, NumPy {r['agree']['numpy_first']:.1e}, "
         f"CasADi {r['agree']['casadi_first']:.1e}; after {r['n_steps']} steps: `Controller` "
         f"{r['agree']['python_last']:.1e}, NumPy {r['agree']['numpy_last']:.1e}, "
         f"CasADi {r['agree']['casadi_last']:.1e} (N, rad).", "",
         *render_paths(r),
         "### Where the native step goes", "",
         "Inclusive instructions per step of each function under `tr_controller_step` (callgrind), and the "
         "same kernel timed alone in `bench_step parts` (the step's inputs rebuilt from the sequence; the "
         "RK4 row without the invariants). \"Glue\" is the rest: instructions that `tr_controller_step` "
         "executes itself (input checks, the φ_ref filter, the h and V sum over the 234 entries of ΔΘ̂ at "
         "the sample and the end-state check after the RK4, saturation, copies).", "",
         "| part | function | Ir per step | share | alone (ns) |", "|---|---|---:|---:|---:|"]
    per = cg["per_step"]
    parts_ns = {p["name"]: p["median_ns"] for p in r["parts"]}
    for label, fn, pname in NATIVE_PARTS:
        fn, pname = fn.replace("W_FUNCTION", r["w_function"]), pname.replace("W_FUNCTION", r["w_function"])
        ns = parts_ns.get(pname)
        if fn not in cg["incl"] and fn in OPTIONAL_PARTS:
            continue                       # a path this configuration does not take
        if fn not in cg["incl"]:
            L.append(f"| {label} | `{fn}` | inlined (in the glue) | – | {f1(ns) if ns is not None else '–'} |")
            continue
        ir = cg["incl"][fn] / cg["n"]
        L.append(f"| {label} | `{fn}` | {ir:,.0f} | {100 * ir / per:.1f} % | {f1(ns) if ns is not None else '–'} |")
    glue = cg["excl"].get("tr_controller_step", 0) / cg["n"]
    hv = parts_ns.get("h, V at the sample (234-term sum) + end-state check")
    L.append(f"| glue in `tr_controller_step` itself | `tr_controller_step` (self) | {glue:,.0f} | "
             f"{100 * glue / per:.1f} % | {f1(hv) + ' (the two 234-term sums)' if hv is not None else '–'} |")
    libm = {fn: ir / cg["n"] for fn, ir in cg["incl"].items()
            if fn in ("__sincos_fma", "__sin_fma", "__cos_fma", "atan2", "__atan2_finite", "__ieee754_atan2_fma",
                      "floor", "pow", "__pow", "sqrt", "fmod", "__memcpy_avx_unaligned_erms", "memcpy",
                      "__memcpy_evex_unaligned_erms", "__memset_evex_unaligned_erms", "__memset_avx2_unaligned_erms")}
    if libm:
        L += ["", "libc/libm under the step (inclusive Ir per step, counted inside the parts above): "
              + ", ".join(f"`{k}` {v:,.0f}" for k, v in sorted(libm.items(), key=lambda kv: -kv[1])) + "."]
    L += ["", "Top functions by self instructions per step: "
          + ", ".join(f"`{fn}` {ir / cg['n']:,.0f}" for fn, ir in
                      sorted(cg["excl"].items(), key=lambda kv: -kv[1])[:8]) + "."]

    L += ["", "### Where the Python paths go", "",
          "Share of the step's time in each kernel (one extra, instrumented batch of each path; the rest is "
          "the Python glue of the step).", "",
          "| kernel | NumPy path | casadi.Function path |", "|---|---:|---:|"]
    for name in KERNEL_NAMES:
        L.append(f"| `{name}` | {100 * npy['profile'][name]:.1f} % | {100 * cas['profile'][name]:.1f} % |")
    L.append(f"| glue (Python) | {100 * npy['profile']['glue']:.1f} % | {100 * cas['profile']['glue']:.1f} % |")

    shares = [(label, cg["incl"][fn.replace("W_FUNCTION", r["w_function"])] / cg["n"]) for label, fn, _ in NATIVE_PARTS
              if fn.replace("W_FUNCTION", r["w_function"]) in cg["incl"]]
    shares.append(("glue in `tr_controller_step`", glue))
    shares.sort(key=lambda kv: -kv[1])
    L += ["", "### Verdict", "",
          "Dominant parts of the native step (callgrind, inclusive): "
          + "; ".join(f"{label} {100 * ir / per:.0f} %" for label, ir in shares[:3]) + ".", ""]
    L.append("- Native step ≤ 2 µs median: " + ("met" if checks["native"] else
             f"**not met** ({us(nmed)} µs, {nmed / TARGET_NATIVE_NS:.1f}× the target)") + ".")
    L.append("- `Controller` within 3× of native: " + ("met" if checks["python"] else "**not met**") +
             f" ({py['median'] / nmed:.2f}× the -O2 step, {py['median'] / no3['median_ns']:.2f}× the -O3 one: the "
             "extension's C is built by CMake Release at -O3, and the binding costs little next to the step).")
    L.append("- Native ≥ 50× faster than NumPy: " + ("met" if checks["numpy"] else "**not met**") +
             f" ({npy['median'] / nmed:,.0f}×).")
    L.append("- Native ≥ 30× faster than `casadi.Function`: " + ("met" if checks["casadi"] else "**not met**") +
             f" ({cas['median'] / nmed:,.0f}×).")
    L += ["", "Exact commands: `" + COMMAND + "`; the native harness is built as `"
          + " ".join(r["compile_cmd"]).replace(str(r["binary"]), "bench_step") + "`, timed as `bench_step time "
          f"{r['n_steps']} {nat['batches']}` and counted as `valgrind --tool=callgrind --callgrind-out-file=... "
          f"--toggle-collect=tr_controller_step bench_step count {cg['n']}`, then `callgrind_annotate "
          "--inclusive=yes`.", END]
    return "\n".join(L) + "\n"


def write(section: str) -> None:
    """Replace the marked section of BENCHMARKS.md, or append it."""
    write_section(section, BEGIN, END, BENCH)


# --------------------------------------------------------------------------------------
def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=1000, help="steps per batch (default 1000)")
    ap.add_argument("--quick", action="store_true", help="fewer batches (a smoke run)")
    ap.add_argument("--no-write", action="store_true", help="print the section, leave BENCHMARKS.md alone")
    args = ap.parse_args(argv)
    n = args.steps
    b_native, b_py, b_numpy, b_casadi = (30, 10, 2, 2) if args.quick else (400, 100, 5, 7)
    log = lambda *a: print(*a, file=sys.stderr, flush=True)
    for tool in ("gcc", "valgrind", "callgrind_annotate"):
        if shutil.which(tool) is None:
            sys.exit(f"step_bench: '{tool}' not found (valgrind: apt-get update && apt-get install -y valgrind)")

    sys.path.insert(0, str(ROOT))
    sys.path.insert(0, str(ROOT / "tests"))
    from oracle import paper

    import tiltmrac

    params = flight_test_params()
    seq = [sample(k, params["dt"]) for k in range(n)]
    r = {"n_steps": n, "load_start": os.getloadavg()[0], "w_function": w_function(), "digest": sources_digest(),
         "kernels": [p.name for p in kernel_sources()]}

    with tempfile.TemporaryDirectory(prefix="step_bench_") as tmpd:
        tmp = Path(tmpd)
        binary = tmp / "bench_step"
        cmd = compile_cmd(binary)
        log("compiling:", " ".join(cmd))
        built = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
        r["parts_built"] = built.returncode == 0
        if not r["parts_built"]:
            # the isolated timings call kernel APIs directly; without them only tr_controller.h is used
            log("the full harness did not build (a kernel API it times alone changed?); building it "
                "without the isolated timings:\n" + built.stderr[-2000:])
            cmd = compile_cmd(binary, parts=False)
            subprocess.run(cmd, check=True, cwd=ROOT)
        r["compile_cmd"], r["binary"] = cmd, binary
        binary_o3 = tmp / "bench_step_O3"
        subprocess.run(compile_cmd(binary_o3, "-O3", parts=r["parts_built"]), check=True, cwd=ROOT)

        # the two generators agree
        cseq = run_json([str(binary), "seq", str(n)])["samples"]
        seq_diff = max(max_diff(c, s.flat()) for c, s in zip(cseq, seq))
        if seq_diff > 1e-12:
            sys.exit(f"step_bench: the C and Python measurement sequences differ by {seq_diff:.3g}")
        r["seq_diff"] = seq_diff

        log(f"native: {b_native} batches of {n} steps")
        nat = run_json([str(binary), "time", str(n), str(b_native)])
        nat_o3 = run_json([str(binary_o3), "time", str(n), str(b_native)])
        first = run_json([str(binary), "first", str(n)])
        parts = run_json([str(binary), "parts", str(n), str(max(20, b_native // 10))])["parts"]
        log("callgrind ...")
        cg = run_callgrind(binary, n, tmp)
        if have_adapt():
            log("native, adapt = blocks (D-19) ...")
            r["native_blocks"] = run_json([str(binary), "--adapt=blocks", "time", str(n), str(b_native)])
            r["callgrind_blocks"] = run_callgrind(binary, n, tmp, ("--adapt=blocks",), whole_program=False)
        r["paths"] = measure_paths(binary, n, b_native, tmp, log)
    r["native"], r["native_o3"], r["parts"], r["callgrind"] = nat, nat_o3, parts, cg
    so, nf = nat["status_or"], nat["flagged_steps_per_batch"]
    r["status_text"] = ("every step nominal (status 0)" if so == 0 else
                        f"{nf} of {n} steps with a status bit (OR of the bits: {so})")

    # tiltmrac.Controller (adapt = "full" where the binding has the field: the paper's 39 x 6 of (46))
    log(f"tiltmrac.Controller: {b_py} batches")
    ctl_params = controller_params(tiltmrac, params)
    make, items = controller_runner(tiltmrac, ctl_params, seq)
    py_times, _ = time_batches(make, b_py, n)
    ctl = tiltmrac.Controller(ctl_params)
    py_first = ctl.step(*items[0]).copy()
    for it in items[1:]:
        py_last = ctl.step(*it)
    r["python"] = stats(py_times)

    # NumPy oracle
    log(f"NumPy oracle: {b_numpy} batches")
    P_np = paper.lyapunov_p(np.diag(params["KP"]), np.diag(params["KD"]), np.diag(params["Q1"]))
    K_np = OracleKernels(paper)

    def make_np(K=K_np):
        st = PyStep(K, params, P_np)
        return lambda: [st.step(s) for s in seq]
    np_times, np_cmds = time_batches(make_np, b_numpy, n)
    r["numpy"] = stats(np_times)

    # casadi.Function
    log("casadi.Function: building the Registry functions ...")
    t0 = time.perf_counter()
    from derive.codegen.generate import Registry
    reg = Registry()
    K_ca = CasadiKernels(reg)
    P_ca = reg("lyapunov_p")(np.diag(params["KP"]), np.diag(params["KD"]), np.diag(params["Q1"])).full()
    r["casadi_build_s"] = time.perf_counter() - t0
    log(f"casadi.Function: {b_casadi} batches")

    def make_ca(K=K_ca):
        st = PyStep(K, params, P_ca)
        return lambda: [st.step(s) for s in seq]
    ca_times, ca_cmds = time_batches(make_ca, b_casadi, n)
    r["casadi"] = stats(ca_times)

    # breakdown of the Python paths (one instrumented batch each)
    for key, K, P in (("numpy", K_np, P_np), ("casadi", K_ca, P_ca)):
        prof = Profiled(K)
        st = PyStep(prof, params, P)
        t0 = time.perf_counter_ns()
        for s in seq:
            st.step(s)
        total = time.perf_counter_ns() - t0
        share = {k: v / total for k, v in prof.ns.items()}
        share["glue"] = 1.0 - sum(share.values())
        r[key]["profile"] = share

    # agreement with the native step
    Tn0 = first["first"]["T"] + first["first"]["alpha"]
    Tn1 = first["last"]["T"] + first["last"]["alpha"]
    cmd_vec = lambda c: list(c["T"]) + list(c["alpha"])
    r["agree"] = {
        "python_first": max_diff(list(py_first.T) + list(py_first.alpha), Tn0),
        "python_last": max_diff(list(py_last.T) + list(py_last.alpha), Tn1),
        "numpy_first": max_diff(cmd_vec(np_cmds[0]), Tn0), "numpy_last": max_diff(cmd_vec(np_cmds[-1]), Tn1),
        "casadi_first": max_diff(cmd_vec(ca_cmds[0]), Tn0), "casadi_last": max_diff(cmd_vec(ca_cmds[-1]), Tn1),
    }
    if max(r["agree"]["numpy_first"], r["agree"]["casadi_first"], r["agree"]["python_first"]) > 1e-9:
        log("WARNING: a path disagrees with the native step on the first sample by more than 1e-9:", r["agree"])

    la = os.getloadavg()
    r["machine"] = (f"{os.cpu_count()} cores, {cpu_name()}{' (virtual machine)' if virtualized() else ''}, "
                    f"Linux {platform.release()}, 1-min load average {r['load_start']:.2f} at the start and "
                    f"{la[0]:.2f} at the end; "
                    f"{tool_version(['gcc', '--version'])}; {tool_version(['valgrind', '--version'])}; "
                    f"Python {platform.python_version()}, NumPy {np.__version__}, "
                    f"CasADi {__import__('casadi').__version__}; `tiltmrac` extension as installed in .venv, "
                    f"{extension_flags()}")
    section = render(r)
    print(section)
    log("checks:", r["checks"], f"(casadi Registry build {r['casadi_build_s']:.1f} s)")
    if not args.no_write:
        write(section)
        log(f"wrote the step-bench section of {BENCH}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Write build/firmware/replay_data.h: the recorded sequence the firmware replays.

    python firmware/make_replay.py [--out build/firmware/replay_data.h] [--n 100] [--seed 150]

The header holds a tr_params initializer (replay_params) and, for N samples at
150 Hz, arrays replay_t[N], replay_meas[N] (tr_meas) and replay_ref[N] (tr_ref)
of cpp/tr_controller.h. It is compiled into both the Cortex-M4F float image and
the host's double reference build of firmware/replay.c.

Vehicle and controller: a 2 kg H-frame tilt-rotor, Lx = 0.2, Ly = 0.25,
Lz = 0.05 m, kT = 0.016 m, k = 1.5e-5 N s^2, T_max = 15 N, inertia about A
diag(0.0208, 0.0468, 0.0303) kg m^2, r_C = (0, 0, -0.02) m, propeller inertia
J = (2e-6, 8e-5, 8.2e-5) kg m^2; the paper's gains K_P = diag(4, 7, 5.5, 35,
20, 60), K_D = diag(2.2, 2, 3, 9, 4.5, 10), h_max = 185.5, M = 1_12, p = 1,
Gamma = 2 1_39, Q_1 = 1_12, sigma = 1e-5, dt = 1/150 s, the constrained robust
MRAC (46) and the allocation of Theorem 4.2; kappa = 0.1, alpha_max = 45 deg,
theta_max = 1.3 rad and a 2 Hz phi_ref filter (phi_filter_hz: the reference
roll comes from the previous step's v_tran, decision D-9, and with r_C below A
its filtered acceleration feeds back into v_tran through the mass matrix; on
this sequence that loop diverges from 4 Hz up, near sqrt(g / |r_Cz|) / 2 pi =
3.5 Hz, and the filter's own discretization is unstable beyond 19.8 Hz at
150 Hz, omega dt > 2 sqrt(2) - 2); P solves (40),
A_ref^T P + P A_ref + Q_1 = 0, by scipy.linalg.solve_continuous_lyapunov and is
checked against the generated tr_lyapunov_p; Theta_bar = Theta(r_C, I)
(tiltmrac.kernels.theta) and Theta_hat(t0) = Theta_bar.

Flight (deterministic, fixed seed): hover at 1 m for 0.4 s, then a minimum-jerk
move of (-0.30, +0.10, +0.15) m with a 0.1 rad yaw turn over 0.9 s. The
"measurements" are synthetic: the reference delayed by 50 ms (a lagging
vehicle), small attitude oscillations, tilts that follow the needed forward
force, spin rates around hover, plus Gaussian noise. Three samples exercise the
error paths on purpose (their status does not depend on rounding):
  k = 60   a NaN in the measured altitude          -> TR_ERR_INPUT
  k = 75   a time stamp equal to the previous one  -> TR_ERR_INPUT
  k = 85   a pitch of 1.5 rad > theta_max = 1.3      -> TR_ERR_ATTITUDE

Exactness: the times, measurements and references are rounded to float32 and
written as hexadecimal floating literals, so the float image and the double
host build read bit-identical inputs; the parameters are written in full
double precision (the float build rounds them once, at compile time), so that
the double build's P solves (40) to double precision.
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
from scipy.linalg import solve_continuous_lyapunov

try:
    from tiltmrac.interface import PARAM_CHOICES
    from tiltmrac.runtime.core.geometry import SPIN_SIGNS  # docs/conventions.md
except ImportError as err:  # pragma: no cover - the venv has it
    raise SystemExit(f"make_replay.py needs the tiltmrac package (make build): {err}") from None

ROOT = Path(__file__).resolve().parents[1]
RATE = 150.0
#: The input section of the recorded flight; firmware/mps2_an386.ld places it in the output section
#: .replay by this name (the object's own name survives neither LTO nor -fdata-sections alike).
SECTION = ".replay"

# tr_law, tr_alloc of generated/tr_interface.h: each C enum value is its choice's index
TR_LAW_MRAC = PARAM_CHOICES["law"].index("mrac")
TR_ALLOC_INDEPENDENT = PARAM_CHOICES["alloc"].index("independent")

KP = np.array([4.0, 7.0, 5.5, 35.0, 20.0, 60.0])
KD = np.array([2.2, 2.0, 3.0, 9.0, 4.5, 10.0])
Q1 = np.ones(12)

INJECT_NAN, INJECT_REPEAT_T, INJECT_ATTITUDE = 60, 75, 85


def lyapunov_p(kp, kd, q1):
    """P of (40): A_ref^T P + P A_ref + Q_1 = 0, A_ref = [[0, 1], [-K_P, -K_D]]."""
    A = np.block([[np.zeros((6, 6)), np.eye(6)], [-np.diag(kp), -np.diag(kd)]])
    P = solve_continuous_lyapunov(A.T, -np.diag(q1))
    P = 0.5 * (P + P.T)
    residual = np.abs(A.T @ P + P @ A + np.diag(q1)).max()
    assert residual < 1e-12, residual
    return P


def params():
    m, g = 2.0, 9.81
    r_C = np.array([0.0, 0.0, -0.02])
    inertia = np.diag([0.0208, 0.0468, 0.0303])
    P = lyapunov_p(KP, KD, Q1)
    try:   # cross-check with the generated kernel when the package is importable
        from tiltmrac import kernels
        P_gen = kernels.lyapunov_p(KP, KD, Q1)
        assert np.allclose(P_gen, P, rtol=1e-10, atol=1e-12), "tr_lyapunov_p disagrees with SciPy"
        theta_bar = np.asarray(kernels.theta(r_C, inertia), dtype=float)
    except ImportError as err:  # pragma: no cover - the venv has it
        raise SystemExit(f"make_replay.py needs the tiltmrac package (make build): {err}") from None
    assert theta_bar.shape == (39, 6)
    return {
        "Lx": 0.2, "Ly": 0.25, "Lz": 0.05, "k": 1.5e-5, "kT": 0.016, "m": m, "g": g,
        "r_C": r_C, "I": inertia.reshape(-1), "J": np.array([2e-6, 8e-5, 8.2e-5]),
        "KP": np.diag(KP).reshape(-1), "KD": np.diag(KD).reshape(-1),
        "P": P.reshape(-1), "Q1": np.diag(Q1).reshape(-1), "M": np.eye(12).reshape(-1),
        "gamma": np.full(39, 2.0),
        "theta_bar": theta_bar.reshape(-1),      # row-major 39 x 6 (the C API's order)
        "theta0": theta_bar.reshape(-1),
        "h_max": 185.5, "sigma": 1e-5, "p": 1.0, "kappa": 0.1, "dt": 1.0 / RATE,
        "T_max": 15.0, "alpha_max": math.radians(45.0), "theta_max": 1.3, "phi_filter_hz": 2.0,
        "law": TR_LAW_MRAC, "alloc": TR_ALLOC_INDEPENDENT,
    }


def minimum_jerk(t, t0, t1):
    """s, ds/dt, d2s/dt2 of the quintic blend 10 x^3 - 15 x^4 + 6 x^5 on [t0, t1]."""
    T = t1 - t0
    x = np.clip((t - t0) / T, 0.0, 1.0)
    s = x ** 3 * (10.0 + x * (-15.0 + 6.0 * x))
    ds = 30.0 * x ** 2 * (1.0 - x) ** 2 / T
    dds = 60.0 * x * (1.0 - x) * (1.0 - 2.0 * x) / T ** 2
    return s, ds, dds


def reference(t):
    """r, r_dot, r_ddot (N, 3); psi, psi_dot, psi_ddot (N,)."""
    x0 = np.array([0.0, 0.0, 1.0])
    d = np.array([-0.30, 0.10, 0.15])
    s, ds, dds = minimum_jerk(t, 0.4, 1.3)
    r = x0 + np.outer(s, d)
    r_dot = np.outer(ds, d)
    r_ddot = np.outer(dds, d)
    psi = 0.2 + 0.1 * s
    return r, r_dot, r_ddot, psi, 0.1 * ds, 0.1 * dds


def sequence(n, seed, par):
    rng = np.random.default_rng(seed)
    t = np.arange(n) / RATE
    r, r_dot, r_ddot, psi, psi_dot, psi_ddot = reference(t)
    # the vehicle: the reference 50 ms late, plus small oscillations
    lag = 0.05
    rl, rl_dot, rl_ddot, psil, psil_dot, _ = reference(t - lag)
    w1, w2, w3 = 2 * np.pi * 1.1, 2 * np.pi * 0.8, 2 * np.pi * 1.7
    roll = 0.010 * np.sin(w1 * t)
    roll_dot = 0.010 * w1 * np.cos(w1 * t)
    pitch = -0.015 * np.sin(w2 * t + 0.3)
    pitch_dot = -0.015 * w2 * np.cos(w2 * t + 0.3)
    yaw = psil + 0.005 * np.sin(w3 * t)
    yaw_dot = psil_dot + 0.005 * w3 * np.cos(w3 * t)
    q = np.column_stack([rl + 0.004 * np.sin(w3 * t)[:, None] * np.array([1.0, -0.5, 0.3]), roll, pitch, yaw])
    qdot = np.column_stack([rl_dot + 0.004 * w3 * np.cos(w3 * t)[:, None] * np.array([1.0, -0.5, 0.3]),
                            roll_dot, pitch_dot, yaw_dot])
    q += rng.normal(0.0, [1e-3, 1e-3, 1e-3, 1e-3, 1e-3, 1e-3], q.shape)
    qdot += rng.normal(0.0, [5e-3, 5e-3, 5e-3, 5e-3, 5e-3, 5e-3], qdot.shape)
    # tilts that follow the needed horizontal force in the body x direction
    g = par["g"]
    c, s_ = np.cos(yaw), np.sin(yaw)
    a_bx = c * rl_ddot[:, 0] + s_ * rl_ddot[:, 1]
    tilt = np.arctan2(a_bx, g + rl_ddot[:, 2])
    offsets = np.array([0.01, -0.01, 0.005, -0.005])
    alpha = tilt[:, None] + offsets + rng.normal(0.0, 1e-3, (n, 4))
    alpha_dot = np.gradient(tilt, t)[:, None] + rng.normal(0.0, 1e-2, (n, 4))
    # spin rates around hover, T = k Omega_dot^2, signed
    hover = np.sqrt(par["m"] * (g + rl_ddot[:, 2]) / 4.0 / par["k"])
    Omega_dot = SPIN_SIGNS * (hover[:, None] * (1.0 + 0.02 * np.sin(w1 * t[:, None] + np.arange(4))))
    Omega = np.cumsum(Omega_dot, axis=0) / RATE + rng.uniform(-np.pi, np.pi, 4)
    Omega = (Omega + np.pi) % (2 * np.pi) - np.pi
    meas = {"q": q, "qdot": qdot, "alpha": alpha, "alpha_dot": alpha_dot, "Omega": Omega, "Omega_dot": Omega_dot}
    ref = {"r": r, "r_dot": r_dot, "r_ddot": r_ddot, "theta": np.zeros(n), "theta_dot": np.zeros(n),
           "theta_ddot": np.zeros(n), "psi": psi, "psi_dot": psi_dot, "psi_ddot": psi_ddot}
    # float32-exact inputs
    t = t.astype(np.float32).astype(float)
    meas = {k: v.astype(np.float32).astype(float) for k, v in meas.items()}
    ref = {k: v.astype(np.float32).astype(float) for k, v in ref.items()}
    # the error paths
    nan_at = np.zeros((n, 6), dtype=bool)
    if n > INJECT_NAN:
        nan_at[INJECT_NAN, 2] = True
    if n > INJECT_REPEAT_T:
        t[INJECT_REPEAT_T] = t[INJECT_REPEAT_T - 1]
    if n > INJECT_ATTITUDE:
        meas["q"][INJECT_ATTITUDE, 4] = 1.5
    return t, meas, ref, nan_at


def lit(x: float) -> str:
    """A C literal of casadi_real for x: hexadecimal (exact), through TR_C."""
    x = float(x)
    if math.isnan(x):
        return "NAN"
    assert math.isfinite(x), x
    return f"TR_C({x.hex()})"


def arr(v) -> str:
    return "{" + ", ".join(lit(x) for x in np.asarray(v, dtype=float).reshape(-1)) + "}"


def header(n: int, seed: int) -> str:
    par = params()
    t, meas, ref, nan_at = sequence(n, seed, par)
    out = ["/* GENERATED by firmware/make_replay.py - do not edit; rebuilt by `make firmware`.",
           f" * {n} samples at {RATE:g} Hz of a hover-then-move flight (seed {seed}); see make_replay.py.",
           " * Times, measurements and references are float32-exact hexadecimal literals, so the",
           " * float image and the double host build read the same bits; parameters are full double. */",
           "#ifndef REPLAY_DATA_H", "#define REPLAY_DATA_H", "", "#include <math.h>", "",
           '#include "tr_controller.h"', "", f"#define REPLAY_N {n}",
           f"#define REPLAY_SEED {seed}", "",
           "/* the recorded flight in a section of its own (the image's linker script keeps it in .replay,",
           "   apart from the controller's constants, by this name, with and without LTO) */",
           f'#define REPLAY_SECTION __attribute__((section("{SECTION}")))', "",
           "static const tr_params replay_params REPLAY_SECTION = {"]
    for key, val in par.items():
        if key in ("law", "alloc"):
            out.append(f"    .{key} = {int(val)},")
        elif np.ndim(val) == 0:
            out.append(f"    .{key} = {lit(val)}, /* {float(val):.9g} */")
        else:
            out.append(f"    .{key} = {arr(val)},")
    out.append("};")
    out.append("")
    out.append("static const casadi_real replay_t[REPLAY_N] REPLAY_SECTION = {")
    out.extend(f"    {lit(x)}," for x in t)
    out.append("};")
    out.append("")
    out.append("static const tr_meas replay_meas[REPLAY_N] REPLAY_SECTION = {")
    for k in range(n):
        q = [("NAN" if nan_at[k, i] else lit(x)) for i, x in enumerate(meas["q"][k])]
        fields = [".q = {" + ", ".join(q) + "}"] + [f".{name} = {arr(meas[name][k])}"
                                                    for name in ("qdot", "alpha", "alpha_dot", "Omega", "Omega_dot")]
        out.append(f"    /* {k}: t = {t[k]:.6f} s */ {{" + ", ".join(fields) + "},")
    out.append("};")
    out.append("")
    out.append("static const tr_ref replay_ref[REPLAY_N] REPLAY_SECTION = {")
    for k in range(n):
        fields = [f".{name} = {arr(ref[name][k])}" for name in ("r", "r_dot", "r_ddot")]
        fields += [f".{name} = {lit(ref[name][k])}" for name in
                   ("theta", "theta_dot", "theta_ddot", "psi", "psi_dot", "psi_ddot")]
        out.append(f"    /* {k} */ {{" + ", ".join(fields) + "},")
    out.append("};")
    out.append("")
    out.append("#endif /* REPLAY_DATA_H */")
    return "\n".join(out) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "build" / "firmware" / "replay_data.h")
    ap.add_argument("--n", type=int, default=100)  # 100 samples keep the whole image under 64 KB
    ap.add_argument("--seed", type=int, default=150)
    a = ap.parse_args()
    text = header(a.n, a.seed)
    a.out.parent.mkdir(parents=True, exist_ok=True)
    # rewrite only on change, so make does not rebuild replay.o for nothing
    if not a.out.exists() or a.out.read_text() != text:
        tmp = a.out.with_suffix(".tmp")
        tmp.write_text(text)
        tmp.replace(a.out)


if __name__ == "__main__":
    main()

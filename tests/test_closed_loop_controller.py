"""tiltmrac.Controller closes the loop against the perfect-model plant on the paper's mission.

The plant (runtime/sim/plant.py) is the controller's own nominal model (2) -- the
same m, r_C, I, J and geometry -- integrated with RK4 at 1 kHz, with the thrusts and
tilts of each command held over the control period dt of configs/paper.toml
(1/150 s) and ideal tilt servos. The reference is the paper's Section VI mission
(runtime/mission/reference.py): hover at 1 m for 7 s, 2 m toward -X over [7, 15] s,
hover, 1 m toward +X over [22, 26] s, hover until 30 s.

The vehicle starts off the reference, DX0 = 2 cm in x, y and z and 0.02 rad in yaw
(|e_pose(0)| = 0.04), so the first hover shows the error decaying from a real offset.

Why the bounds (measured values in brackets, dt = 1/150 s, see the report of the
closed-loop issue):
  * With a perfect model, beta (18) cancels the dynamics exactly; what remains is
    the zero-order hold over dt, the one-sample lag of phi_ref (decision D-9) and the
    phi_ref differentiator. The initial offset decays with the PD poles of (18):
    slowest real part zeta*omega_n = KD/2 = 1.0 1/s (y), so after SETTLE = 3 s it is
    below e^-3 |e0| ~ 2 mm. Law "none": max position error after 3 s < 3 mm [0.53 mm].
  * The adaptive laws start from Theta_hat = 0 = Theta; the initial offset drives
    Theta_hat away from it, and w = -Theta_hat^T Phi then acts as a disturbance while
    the vehicle moves: after 3 s, position error < 3 cm max [1.0 cm] and < 1 cm RMS
    [3.2 mm]; attitude error < 0.01 rad [1.8e-3 rad].
  * Over the whole flight: RMS < 2 cm [0.6 cm], max < 5 cm [3.5 cm = |e_pos(0)|].
  * In every hover phase the error at its end is below the one at its start (the
    largest |e_pose| over the last 0.5 s of the phase below the largest over its first
    0.5 s).
  * No error status bit (status & 0xFF00) in any step; thrusts in [0, T_max], tilts
    within alpha_max; for "mrac" the barrier h (38) stays > 0.

The configuration is flown as it is. Two findings of this loop shaped it:
  * the phi_ref filter (D-9): with r_C = [0, 0, r_z] != 0, v_tran of (18) holds
    m R (r_C x omega_dot_ref), so its y component contains m r_z phi_ref_ddot; the
    differentiator passes phi_ref to phi_ref_ddot with gain (2 pi f)^2 and the next
    phi_ref is -v_y / (m g): a per-sample loop gain ~ |r_z| (2 pi f)^2 / g. For r_z = 3 mm
    10 Hz diverged from exact hover (8 Hz held). tr_controller_init now rejects a
    bandwidth whose loop gain passes 0.5, and the config uses 2 Hz;
  * adapting all 39 x 6 entries (adapt = "full") with the paper's Gamma = 2 makes the
    lateral channel unstable: at hover Phi has one non-zero entry, Phi_39 = -m g (a
    rotational-block entry), so the off-block Theta_hat_39,y adds a proportional gain of
    about gamma (m g)^2 P[7,7] = 110 gamma 1/s^2 on e_y, faster than the roll loop that
    realizes y (omega_n = sqrt(35) rad/s). adapt = "blocks" (D-19) keeps the structure of
    Theta in (18) and flies with Gamma = 2.
"""
import warnings
from pathlib import Path

import numpy as np
import pytest

import tiltmrac
from tiltmrac.interface import STATUS_ERROR_MASK
from tiltmrac.runtime import params as P

try:
    from tiltmrac.runtime.mission.reference import PAPER_DURATION, PAPER_HOVERS, PAPER_X0
    from tiltmrac.runtime.sim import Plant, paper_mission
except ImportError:   # the package not rebuilt yet: the sources (tests/conftest.py puts the root on sys.path)
    from runtime.mission.reference import PAPER_DURATION, PAPER_HOVERS, PAPER_X0
    from runtime.sim import Plant, paper_mission

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs" / "paper.toml"

ERR_MASK = STATUS_ERROR_MASK      # the error bits of tr_cmd.status (derive/interface.py)
PERFECT_MODEL_OVERRIDES = {}     # none: the configuration as it is
DX0 = 0.02                      # m and rad: initial offset in x, y, z (m) and yaw (rad)
SETTLE = 3.0                    # s, the initial offset has decayed by e^-3 after this
DIVERGED = 1.0                  # m: stop a flight whose position error passes this


def config(**overrides):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", P.ParameterWarning)
        par = P.load(str(CONFIG))
    return dict(par, **overrides)


def fly(par, q0, duration=PAPER_DURATION):
    """Fly the paper's mission with tiltmrac.Controller(par) in the loop of the perfect-model plant.

    Returns a dict of per-step arrays: t (N,), e (N, 6) pose error [r - r_ref, phi - phi_ref,
    theta - theta_ref, psi - psi_ref], status (N,), T (N, 4), alpha (N, 4), h (N,); and
    diverged (bool), set when |r - r_ref| passed DIVERGED and the flight was stopped.
    """
    ctrl = tiltmrac.Controller(par)
    plant = Plant(par)                                # ideal tilt servos
    plant.reset(q0, T0=np.full(4, par["m"] * par["g"] / 4))   # propellers spinning at hover trim
    meas, ref = tiltmrac.Measurement(), tiltmrac.Reference()
    dt = par["dt"]
    n = int(round(duration / dt))
    log = {k: [] for k in ("t", "e", "status", "T", "alpha", "h")}
    diverged = False
    for k in range(n):
        t = k * dt
        m = plant.measure()
        for f in ("q", "qdot", "alpha", "alpha_dot", "Omega", "Omega_dot"):
            getattr(meas, f)[:] = m[f]
        r = paper_mission(t)
        ref.r[:], ref.r_dot[:], ref.r_ddot[:] = r["r"], r["r_dot"], r["r_ddot"]
        for f in ("theta", "theta_dot", "theta_ddot", "psi", "psi_dot", "psi_ddot"):
            setattr(ref, f, r[f])
        cmd = ctrl.step(t, meas, ref)
        e = np.r_[m["q"][:3] - r["r"], m["q"][3:] - [cmd.phi_ref, r["theta"], r["psi"]]]
        for key, val in (("t", t), ("e", e), ("status", cmd.status), ("T", np.array(cmd.T)),
                         ("alpha", np.array(cmd.alpha)), ("h", cmd.h)):
            log[key].append(val)
        if np.linalg.norm(e[:3]) > DIVERGED:
            diverged = True
            break
        plant.step(np.array(cmd.T), np.array(cmd.alpha), dt)
    out = {k: np.array(v) for k, v in log.items()}
    out["diverged"] = diverged
    return out


def start_offset():
    return np.r_[np.asarray(PAPER_X0) + [DX0, DX0, -DX0], 0.0, 0.0, DX0]


def tracked(o, par, law):
    """The assertions of the module docstring on flight o; returns the measured numbers."""
    assert not o["diverged"], f"diverged at t = {o['t'][-1]:.2f} s"
    t, e = o["t"], o["e"]
    assert t[-1] == pytest.approx(PAPER_DURATION - par["dt"])
    bad = np.flatnonzero(o["status"] & ERR_MASK)
    assert bad.size == 0, f"error status {o['status'][bad[0]]:#x} at t = {t[bad[0]]:.3f} s"
    assert np.all(o["T"] >= 0) and np.all(o["T"] <= par["T_max"])
    assert np.all(np.abs(o["alpha"]) <= par["alpha_max"] + 1e-12)
    if law == "mrac":
        assert np.all(o["h"] > 0)

    pos = np.linalg.norm(e[:, :3], axis=1)
    late = t >= SETTLE
    got = dict(rms=np.sqrt(np.mean(pos ** 2)), max=pos.max(), late_rms=np.sqrt(np.mean(pos[late] ** 2)),
               late_max=pos[late].max(), late_att=np.abs(e[late, 3:]).max(), h_min=o["h"].min(),
               warn=int(np.bitwise_or.reduce(o["status"])))
    assert got["rms"] < 0.02 and got["max"] < 0.05, got
    late_bound = 0.003 if law == "none" else 0.03
    assert got["late_max"] < late_bound and got["late_rms"] < 0.01, got
    assert got["late_att"] < 0.01, got
    assert np.abs(e[:, 3:]).max() < 0.05, got

    size = np.linalg.norm(e, axis=1)
    for a, b in PAPER_HOVERS:
        first = size[(t >= a) & (t < a + 0.5)].max()
        last = size[(t >= b - 0.5) & (t < b)].max()
        got[f"hover{a:g}-{b:g}"] = (first, last)
        assert last < first, (a, b, first, last)
    return got


@pytest.mark.parametrize("law", ["none", "mrac", "emod"])
def test_paper_mission_is_tracked_and_e_decays(law):
    par = config(law=law, **PERFECT_MODEL_OVERRIDES)
    assert par["dt"] == pytest.approx(1 / 150)
    got = tracked(fly(par, start_offset()), par, law)
    print(law, {k: (np.round(v, 6) if not isinstance(v, int) else hex(v)) for k, v in got.items()})


def test_fast_phi_filter_is_rejected_by_init():
    """D-9: 10 Hz with |r_C| = 3 mm gives a phi_ref loop gain ~1.2 (diverged in flight)."""
    with pytest.raises(ValueError, match="'phi_filter_hz'"):
        tiltmrac.Controller(config(phi_filter_hz=10.0))


def test_full_adaptation_with_the_papers_gamma_diverges():
    """D-19: the reason for adapt = "blocks": all 234 entries with Gamma = 2 lose the y channel."""
    o = fly(config(law="mrac", adapt="full"), np.r_[PAPER_X0, 0.0, 0.0, 0.0])
    assert o["diverged"] or np.any(o["status"] & ERR_MASK)

"""D-9 / D-9b: the phi_ref loop of the control step, phi_ref_ddot through the filter (decision D-32).

phi_ref comes from the previous step's v_tran (D-9); its filtered rate and acceleration enter
q_ref, and phi_ref_ddot comes back into the next v_tran through -m R r_C^x omega_dot_ref: a loop
of per-sample gain about omega_n^2 |r_C| / g. With a 10 Hz filter and |r_C| = 3 mm that loop
diverged in flight; init now bounds the gain at 0.5 (and omega_n dt at 0.8).

Here the real C step (tiltmrac.Controller) runs that loop alone: the measurement is held at hover
while the reference asks for a lateral offset, so v_tran has a y component and phi_ref != 0; with
no adaptation (law none) nothing moves but the phi_ref filter. The loop must settle on the
implicit solution of (12)-(15), phi_ref = phi_ref(v_tran(phi_ref)), for every filter that init
accepts, up to the corners of its bound, and not ring up on the way.
"""
import math
import warnings
from pathlib import Path

import numpy as np
import pytest

import tiltmrac
from tiltmrac import kernels
from tiltmrac.runtime import params

CONFIG = Path(__file__).resolve().parents[1] / "configs" / "paper.toml"
OFFSET_Y = 0.2          # m, the reference's lateral offset: v_y = m K_P,y 0.2 = 2.8 N, phi_ref about -0.14 rad
STEPS = 900             # 6 s at 150 Hz: the slowest corner (2 Hz, gain 0.5) settles well within


def config(**change):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", params.ParameterWarning)
        par = params.load(str(CONFIG))
    return dict(par, law="none", **change)


def bound_hz(r_c, g, dt):
    """The largest phi_filter_hz init accepts: omega_n^2 |r_C| <= g / 2 and omega_n dt <= 0.8."""
    wn = min(math.sqrt(0.5 * g / r_c), 0.8 / dt)
    return wn / (2 * math.pi)


def held_loop(par):
    """phi_ref (STEPS,) and the last command of the control step at a held hover measurement."""
    ctrl = tiltmrac.Controller(par)
    meas, ref = tiltmrac.Measurement(), tiltmrac.Reference()
    meas.q[:] = [0.0, 0.0, 1.0, 0.0, 0.0, 0.0]
    meas.Omega_dot[:] = math.sqrt(par["m"] * par["g"] / 4 / par["k"])
    ref.r[:] = [0.0, OFFSET_Y, 1.0]
    phi = np.empty(STEPS)
    for k in range(STEPS):
        cmd = ctrl.step(k * par["dt"], meas, ref)
        assert cmd.ok, cmd.flags()
        phi[k] = cmd.phi_ref
    return phi, cmd


CORNERS = [(0.003, None), (0.003, "bound"), (0.010, "bound"), (0.0005, "bound")]


@pytest.mark.parametrize("r_z, hz", CORNERS, ids=["config-2Hz", "3mm-at-bound", "10mm-at-bound", "0.5mm-dt-bound"])
def test_phi_ref_loop_settles_on_the_implicit_solution(r_z, hz):
    base = config()
    r_c = np.array([0.0, 0.0, r_z])
    f = base["phi_filter_hz"] if hz is None else bound_hz(r_z, base["g"], base["dt"]) * (1 - 1e-9)
    par = dict(base, r_C=r_c, phi_filter_hz=f)
    phi, cmd = held_loop(par)
    # settled: the last steps no longer move, and the value solves (12)-(15) with its own v_tran
    assert np.max(np.abs(np.diff(phi[-50:]))) < 1e-10
    implicit = kernels.phi_ref(np.array(cmd.v[:3]), 0.0, 0.0, par["kappa"])
    assert phi[-1] == pytest.approx(implicit, abs=1e-9)
    assert -0.2 < phi[-1] < -0.1                 # the lateral offset asks for a real roll
    # no ring-up: the loop never overshoots the settled value by more than the first step's move
    assert np.max(np.abs(phi - phi[-1])) <= abs(phi[0] - phi[-1]) * 1.5 + 1e-12


def test_phi_ddot_ref_reaches_v_tran_through_r_c():
    """The loop is real: with r_C = 0 the settled v_tran does not depend on the filter, with
    r_C != 0 the transient of v_y does (phi_ref_ddot times m r_z), and the two settle alike."""
    base = config()
    runs = {}
    for r_z in (0.0, 0.005):
        for hz in (1.0, 3.0):
            par = dict(base, r_C=np.array([0.0, 0.0, r_z]), phi_filter_hz=hz)
            runs[(r_z, hz)] = held_loop(par)
    (p0a, _), (p0b, _) = runs[(0.0, 1.0)], runs[(0.0, 3.0)]
    assert np.array_equal(p0a, p0b)                      # without r_C, phi_ref_ddot never reaches v_tran
    (pa, _), (pb, _) = runs[(0.005, 1.0)], runs[(0.005, 3.0)]
    assert np.max(np.abs(pa[:60] - pb[:60])) > 1e-4      # with r_C it does, through the filter
    assert pa[-1] == pytest.approx(pb[-1], abs=1e-9)     # and the fixed point is the filter's own


def filter_replay(phi, wn, dt):
    """The phi_ref filter of the control step over phi (N,) rad: its rate (N,) rad/s and acceleration
    (N,) rad/s^2, critically damped at wn rad/s by semi-implicit Euler, starting at rest on phi[0]."""
    x, xd = phi[0], 0.0
    rate, acc = np.empty_like(phi), np.empty_like(phi)
    for k, p in enumerate(phi):
        acc[k] = wn * wn * (p - x) - 2 * wn * xd
        xd += dt * acc[k]
        x += dt * xd
        rate[k] = xd
    return rate, acc


def test_v_is_beta_at_the_filtered_phi_ref_rate_and_acceleration():
    """Each step's v is (18) at q_ref, qdot_ref, qddot_ref carrying phi_ref and the filter's rate and
    acceleration: phi_ref_ddot reaches v_tran (about 1 N of v_y in the first steps with r_z = 5 mm),
    it is not only the rate and the angle that close the loop."""
    par = dict(config(), r_C=np.array([0.0, 0.0, 0.005]), phi_filter_hz=3.0)
    ctrl = tiltmrac.Controller(par)
    meas, ref = tiltmrac.Measurement(), tiltmrac.Reference()
    meas.q[:] = [0.0, 0.0, 1.0, 0.0, 0.0, 0.0]
    meas.Omega_dot[:] = math.sqrt(par["m"] * par["g"] / 4 / par["k"])
    ref.r[:] = [0.0, OFFSET_Y, 1.0]
    phi, v = np.empty(60), np.empty((60, 6))
    for k in range(60):
        cmd = ctrl.step(k * par["dt"], meas, ref)
        phi[k], v[k] = cmd.phi_ref, cmd.v
    rate, acc = filter_replay(phi, 2 * math.pi * par["phi_filter_hz"], par["dt"])
    prop = np.zeros((6, 4))
    prop[4] = meas.Omega_dot                  # held: no tilt, no spin-up (Omega_ddot = 0 after step 0)

    def beta(k, phi_ddot):
        return kernels.beta(np.array(meas.q), np.zeros(6), np.array([0.0, OFFSET_Y, 1.0, phi[k], 0.0, 0.0]),
                            np.array([0.0, 0.0, 0.0, rate[k], 0.0, 0.0]), np.array([0.0, 0.0, 0.0, phi_ddot, 0.0, 0.0]),
                            np.zeros(6), par["theta_bar"], par["r_C"], par["I"], par["m"], par["g"], prop, par["J"],
                            par["KP"], par["KD"], par["kappa"])
    for k in range(1, 60):
        assert np.allclose(v[k], beta(k, acc[k]), rtol=0, atol=1e-9), k
    assert max(np.max(np.abs(beta(k, acc[k])[:3] - beta(k, 0.0)[:3])) for k in range(1, 10)) > 0.5

"""Checks that a mutation run found missing, each aimed at a bug a developer could really make.

* the cart's normal force under a taut rope (cpp/sim/tr_sim.c: m_c g + T n_z, the rope lifts);
* the pitch-reference limit for a negative pitch (runtime/mission/scenario.py: |theta| < theta_max);
* the D-19 block mask at its column boundary (runtime/params.py: Theta^T = blockdiag(3 x 9, 3 x 30));
* the campaign's noise seed reaching the flight (runtime/campaign/driver.py);
* the phi_ref filter's step response (cpp/tr_controller.c, the reference roll's critically damped
  second-order filter of bandwidth phi_filter_hz, semi-implicit Euler over dt).
"""
import tomllib

import numpy as np
import pytest
from controller_fixtures import paper_params, spin_rates

import tiltmrac
from tiltmrac import kernels
from tiltmrac.runtime import params
from tiltmrac.runtime.campaign.draws import draw, overrides, parse_vary
from tiltmrac.runtime.campaign.driver import fly_draw
from tiltmrac.runtime.core.metrics import metrics
from tiltmrac.runtime.mission.scenario import ScenarioError, load
from tiltmrac.runtime.sim import flight

SCENARIO = "scenarios/paper_cart.toml"
pytestmark = pytest.mark.filterwarnings("ignore::tiltmrac.runtime.params.ParameterWarning")


# ------------------------------------------------------------------ the cart under a taut rope

def test_a_rope_pulling_up_unloads_the_cart():
    """Rope nearly vertical and taut with T |n_z| = m_c g / 2, the cart rolling at 0.5 m/s along x
    (perpendicular to the rope, so the damper adds nothing): over one plant step its acceleration is
    (-T n_xy - c_rr N v / |v|) / m_c with N = m_c g + T n_z = m_c g / 2 (the sign error N = m_c g - T n_z
    gives 3 m_c g / 2, three times the rolling drag)."""
    sc = load(SCENARIO)
    cfg = flight.sim_config(sc, 9.81)
    par = sc.controller_params()
    f = kernels.Flight(cfg, par, flight.reference_rows(sc, 10, par["dt"]))
    m_c, g, k, L = cfg["cart_mass"], cfg["g"], cfg["rope_k"], cfg["rope_length"]
    offset = 0.3                                              # m, hitch beside the attachment, along y
    n_z = -1.0                                                # first guess, refined once below
    for _ in range(3):
        T = 0.5 * m_c * g / abs(n_z)
        d = L + T / k
        n_z = -np.sqrt(d ** 2 - offset ** 2) / d
    attach = np.asarray(cfg["rope_attach"])
    hitch = np.array([0.0, offset])
    z = cfg["hitch_height"] + np.sqrt(d ** 2 - offset ** 2) - attach[2]
    # level vehicle, its attachment point straight above (0, 0), the hitch at (0, offset)
    f.set_state(q=np.r_[-attach[:2], z, 0.0, 0.0, 0.0], u=np.zeros(6), T=np.zeros(4),
                cart=hitch, cart_v=[0.5, 0.0])
    tension = f.rope_tension()
    assert tension == pytest.approx(T, rel=1e-9)
    n = np.array([0.0, offset, -np.sqrt(d ** 2 - offset ** 2)]) / d
    normal = m_c * g + tension * n[2]
    assert normal == pytest.approx(0.5 * m_c * g, rel=1e-6)
    v = np.array([0.5, 0.0])
    h = 1.0 / sc.plant["rate_hz"]
    f.hold(np.zeros(4), np.zeros(4), 1)
    got = (f.state["cart_v"] - v) / h
    # along y only the rope acts: the tension the cart felt over the step (the damper's share grows
    # as the unsupported vehicle starts to fall) is within 3 % of the tension at its start
    felt = -m_c * got[1] / n[1]
    assert felt == pytest.approx(tension, rel=0.03)
    # along x only the rolling drag acts, with the normal force of that tension
    want_x = -cfg["c_rr"] * (m_c * g + felt * n[2]) * v[0] / np.sqrt(v @ v + 0.01 ** 2) / m_c
    assert got[0] == pytest.approx(want_x, rel=1e-2)          # the sign error: 3x


# ------------------------------------------------------------------ the pitch-reference limit

_WP = "{{t={t}, r=[0.0, 0.0, 1.0], theta={th}, psi=0.0}}"


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_pitch_waypoints_beyond_theta_max_are_refused_on_either_side(sign):
    theta_max = load(SCENARIO).controller_params()["theta_max"]
    wps = "[" + _WP.format(t=0.0, th=0.0) + ", " + _WP.format(t=5.0, th=sign * 1.05 * theta_max) + "]"
    with pytest.raises(ScenarioError, match=r"reference\.waypoints\[1\]\.theta.*theta_max"):
        load(SCENARIO, [f"reference.waypoints={wps}"])
    inside = "[" + _WP.format(t=0.0, th=0.0) + ", " + _WP.format(t=5.0, th=sign * 0.95 * theta_max) + "]"
    assert load(SCENARIO, [f"reference.waypoints={inside}"]).waypoints["theta"][1] == pytest.approx(
        sign * 0.95 * theta_max)


def test_a_negative_initial_pitch_beyond_theta_max_is_refused():
    theta_max = load(SCENARIO).controller_params()["theta_max"]
    with pytest.raises(ScenarioError, match=r"initial\.q.*theta_max"):
        load(SCENARIO, [f"initial.q=[0, 0, 1, 0, {-1.05 * theta_max}, 0]"])


# ------------------------------------------------------------------ the D-19 block mask

def test_off_block_mask_is_the_complement_of_the_two_blocks():
    """Theta (39, 6): rows 0-8 x columns 0-2 (Theta_tran^T) and rows 9-38 x columns 3-5 (Theta_rot^T)
    adapt; the other 117 entries are off-block."""
    want = np.ones((39, 6), bool)
    want[:9, :3] = False
    want[9:, 3:] = False
    np.testing.assert_array_equal(params.off_block_mask(), want)


@pytest.mark.parametrize("row, col, allowed", [(9, 3, True), (8, 2, True), (0, 3, False), (8, 3, False),
                                               (9, 2, False), (38, 0, False), (38, 5, True)])
def test_block_structure_check_at_the_column_boundary(row, col, allowed):
    with open("configs/paper.toml", "rb") as f:
        given = tomllib.load(f)
    theta0 = np.zeros((39, 6))
    theta0[row, col] = 0.1
    given.update(adapt="blocks", theta0=theta0.tolist())
    if allowed:
        assert params.validate(given)["theta0"][row, col] == 0.1
    else:
        with pytest.raises(params.ParameterError, match="'theta0'.*block structure"):
            params.validate(given)


# ------------------------------------------------------------------ the campaign's noise seed

def test_the_campaign_noise_seed_reaches_the_flight():
    """A campaign row is the flight of its drawn values *and* its drawn noise seed: the same as
    flying the scenario with seed = that seed, and not the scenario file's seed."""
    base = ["duration_s=1.5"]
    vary = ["cart.mass=uniform(4.0, 9.0)"]
    row, = fly_draw(SCENARIO, base, vary, 7, 3, ["crmrac"])
    assert row["error"] is None
    varies = [parse_vary(t) for t in vary]
    values, noise_seed = draw(varies, 7, 3)
    assert row["seed"] == noise_seed
    file_seed = load(SCENARIO).seed
    assert noise_seed != file_seed
    value_sets = overrides(varies, values, load(SCENARIO, base).to_toml_dict())

    def flown(seed):
        sc = load(SCENARIO, base + value_sets + [f"seed={seed}"])
        return metrics(flight.fly(sc, "crmrac"), sc.motors["T_max"])

    want, other = flown(noise_seed), flown(file_seed)
    assert want["pos_err_L2"] != other["pos_err_L2"], "the noise seed must change the flight"
    for key in ("pos_err_L2", "pos_err_Linf", "pitch_L2_deg", "e_L2", "Fx_L2", "h_min"):
        assert row[key] == want[key], key


# ------------------------------------------------------------------ the phi_ref filter

def phi_filter_run(n, **change):
    """n control steps at a constant measurement 0.2 m off the reference in y: v_tran is the same
    every step (r_C = 0 decouples it from the reference roll's acceleration; law none), so the
    filter sees a step from phi_ref(mg e_z) = 0 at k = 0 to a constant phi_ref from k = 1.
    Returns (phi_ref (n,), phi_ref_dot (n,) = the filter's rate, the parameter dict)."""
    par = paper_params(law="none", r_C=np.zeros(3), **change)
    ctrl = tiltmrac.Controller(par)
    meas = tiltmrac.Measurement(q=[0.0, 0.2, 1.0, 0.0, 0.0, 0.0], qdot=np.zeros(6), alpha=np.zeros(4),
                                alpha_dot=np.zeros(4), Omega=np.zeros(4), Omega_dot=spin_rates(np.full(4, 4.9)))
    ref = tiltmrac.Reference(r=[0.0, 0.0, 1.0])
    phi, rate = np.empty(n), np.empty(n)
    for k in range(n):
        cmd = ctrl.step(k * par["dt"], meas, ref).copy()
        phi[k], rate[k] = cmd.phi_ref, -cmd.e[9]             # e_9 = phidot - phidot_ref, phidot = 0
    return phi, rate, par


@pytest.mark.parametrize("hz", [1.0, 2.0, 4.0])
def test_phi_ref_filter_step_response(hz):
    """The filter x'' = wn^2 (phi_ref - x) - 2 wn x' (critically damped, wn = 2 pi phi_filter_hz) by
    semi-implicit Euler over dt: the rate after a step of size D at k = 1 is [0 1] A^(k-1) [-D, 0]^T,
    A = [[1 - (wn dt)^2, dt (1 - 2 wn dt)], [-wn^2 dt, 1 - 2 wn dt]] (exactly), and within the
    discretization's error of the continuous response D wn^2 t exp(-wn t)."""
    n = 300                                                   # 2 s at 150 Hz
    phi, rate, par = phi_filter_run(n, phi_filter_hz=hz)
    dt, wn = par["dt"], 2 * np.pi * hz
    step = phi[1] - phi[0]
    assert phi[0] == 0.0 and abs(step) > 0.1
    np.testing.assert_allclose(phi[1:], phi[1], rtol=1e-12)  # the premise: a clean step
    assert rate[0] == 0.0                                     # the filter starts on the first sample
    A = np.array([[1 - (wn * dt) ** 2, dt * (1 - 2 * wn * dt)], [-wn ** 2 * dt, 1 - 2 * wn * dt]])
    z, want = np.array([-step, 0.0]), np.empty(n - 1)
    for k in range(n - 1):
        z = A @ z
        want[k] = z[1]
    np.testing.assert_allclose(rate[1:], want, rtol=1e-9, atol=1e-12 * abs(step) * wn)
    t = dt * np.arange(1, n)
    continuous = step * wn ** 2 * t * np.exp(-wn * t)
    peak = abs(step) * wn / np.e                              # of the continuous rate, at t = 1 / wn
    assert np.max(np.abs(rate[1:] - continuous)) <= 1.5 * wn * dt * peak
    assert np.min(rate[1:] * np.sign(step)) > -1e-3 * peak    # critically damped: the rate never reverses


# ------------------------------------------------------------------ the servo loop

def test_servo_steps_to_its_goal_without_overshoot():
    """The simulated AX-12A loop is critically damped (alpha'' = wn^2 (goal - alpha) - 2 wn alpha'):
    a 0.3 rad step settles on the goal without passing it (half the damping overshoots by ~16 %)."""
    sc = load(SCENARIO)
    par = sc.controller_params()
    cfg = flight.sim_config(sc, 0.0)
    cfg.update(servo_offset=np.zeros(4), servo_resolution=0.0)
    f = kernels.Flight(cfg, par, flight.reference_rows(sc, 10, par["dt"]))
    goal = 0.3
    peak = 0.0
    for _ in range(int(sc.plant["rate_hz"])):                 # 1 s, one plant step at a time
        f.hold(np.zeros(4), np.full(4, goal), 1)
        peak = max(peak, float(np.max(f.state["alpha"])))
    assert peak <= goal * (1 + 1e-3)
    np.testing.assert_allclose(f.state["alpha"], goal, rtol=1e-2)

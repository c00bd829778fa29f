"""The simulator's plant (cpp/sim/tr_sim.c over generated/tr_plant_dynamics.c) obeys physics.

* With no thrust, no gravity and the rope slack the vehicle is a free multibody
  system: its kinetic energy, linear momentum and angular momentum (about the
  inertial origin) are conserved. They are computed here body by body from the
  frame and the four propeller groups -- not from the plant's mass matrix -- so
  the check is independent of the equations it tests.
* The rope is unilateral: zero tension while slack, k (d - L) + c d' once taut.
* The cart coasts to rest against rolling resistance c_rr m g.
"""
import numpy as np
import pytest

from tiltmrac import kernels
from tiltmrac.runtime.mission.scenario import load
from tiltmrac.runtime.sim import flight

SCENARIO = "scenarios/paper_cart.toml"
pytestmark = pytest.mark.filterwarnings("ignore::tiltmrac.runtime.params.ParameterWarning")


def free_flight(**changes):
    """A Flight with the paper scenario's true vehicle, g = 0 and the given config changes."""
    sc = load(SCENARIO)
    params = sc.controller_params()
    cfg = flight.sim_config(sc, g=0.0)
    cfg.update(rope_length=1e3, **changes)
    ref = flight.reference_rows(sc, 10, params["dt"])
    return kernels.Flight(cfg, params, ref), cfg


def rotation(q):
    """R(q) = Rz(psi) Ry(theta) Rx(phi), body to inertial."""
    f, t, p = q[3:6]
    Rx = np.array([[1, 0, 0], [0, np.cos(f), -np.sin(f)], [0, np.sin(f), np.cos(f)]])
    Ry = np.array([[np.cos(t), 0, np.sin(t)], [0, 1, 0], [-np.sin(t), 0, np.cos(t)]])
    Rz = np.array([[np.cos(p), -np.sin(p), 0], [np.sin(p), np.cos(p), 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def bodies(cfg, state):
    """(mass, position (3,), velocity (3,), inertia (3, 3) inertial axes, omega (3,) inertial) of each body.

    No tilt rates and no spin (the test holds both at zero), so every body turns with
    the frame; the propeller groups' inertia diag(J) is turned by Ry(alpha_i) Rz(Omega_i).
    """
    q, u = state["q"], state["u"]
    R = rotation(q)
    w = R @ u[3:6]
    corners = np.array([(1, 1, 1), (-1, 1, 1), (-1, -1, 1), (1, -1, 1)]) * [cfg["Lx"], cfg["Ly"], cfg["Lz"]]
    out = []
    parts = [(cfg["m_f"], np.asarray(cfg["r_f"]), np.asarray(cfg["I_f"]).reshape(3, 3))]
    for i, c in enumerate(corners):
        a, W = state["alpha"][i], state["Omega"][i]
        Ry = np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])
        Rz = np.array([[np.cos(W), -np.sin(W), 0], [np.sin(W), np.cos(W), 0], [0, 0, 1]])
        B = Ry @ Rz
        parts.append((cfg["m_p"], c, B @ np.diag(cfg["J"]) @ B.T))
    for m, r_body, I_body in parts:
        p = q[:3] + R @ r_body
        v = u[:3] + np.cross(w, R @ r_body)
        out.append((m, p, v, R @ I_body @ R.T, w))
    return out


def invariants(cfg, state):
    """Kinetic energy (J), linear momentum (3,) N s and angular momentum about the origin (3,) N m s."""
    E, P, H = 0.0, np.zeros(3), np.zeros(3)
    for m, p, v, I, w in bodies(cfg, state):
        E += 0.5 * m * v @ v + 0.5 * w @ I @ w
        P += m * v
        H += np.cross(p, m * v) + I @ w
    return E, P, H


@pytest.mark.parametrize("seed", range(5))
def test_free_vehicle_conserves_energy_and_momentum(seed):
    rng = np.random.default_rng(seed)
    f, cfg = free_flight()
    alpha = rng.uniform(-0.8, 0.8, 4)
    f.set_state(q=np.r_[rng.uniform(-1, 1, 3), rng.uniform(-0.5, 0.5, 3)],
                u=np.r_[rng.uniform(-2, 2, 3), rng.uniform(-3, 3, 3)],
                T=np.zeros(4), alpha=alpha, alpha_dot=np.zeros(4), Omega=rng.uniform(-3, 3, 4))
    q_start = f.state["q"]
    before = invariants(cfg, f.state)
    f.hold(np.zeros(4), alpha, 2400)                    # 2 s at 1.2 kHz, servos resting at their goals
    after = invariants(cfg, f.state)
    assert f.failure is None and abs(f.t - 2.0) < 1e-9
    assert f.rope_tension() == 0.0
    assert np.all(f.state["T"] == 0.0) and np.allclose(f.state["alpha"], alpha, atol=0, rtol=0)
    scale_E, scale_P, scale_H = before[0], np.linalg.norm(before[1]), np.linalg.norm(before[2])
    assert abs(after[0] - before[0]) <= 1e-8 * scale_E, (before[0], after[0])
    assert np.linalg.norm(after[1] - before[1]) <= 1e-9 * scale_P
    assert np.linalg.norm(after[2] - before[2]) <= 1e-8 * scale_H
    assert np.linalg.norm(f.state["q"][3:] - q_start[3:]) > 0.5    # it tumbled: the check is not trivial


def test_conservation_check_can_fail():
    """With gravity on, the same check sees energy and momentum change (the test is not vacuous)."""
    sc = load(SCENARIO)
    params = sc.controller_params()
    cfg = flight.sim_config(sc, g=9.81)
    cfg.update(rope_length=1e3)
    f = kernels.Flight(cfg, params, flight.reference_rows(sc, 10, params["dt"]))
    f.set_state(T=np.zeros(4), u=np.r_[0.5, 0, 0, 0.2, -0.3, 0.1])
    before = invariants(cfg, f.state)
    f.hold(np.zeros(4), np.zeros(4), 600)
    after = invariants(cfg, f.state)
    assert abs(after[1][2] - before[1][2]) > 1.0        # falls: vertical momentum grows by m g t


def rope_geometry(f, cfg):
    """Distance (m) and its rate (m/s) from the attachment point to the cart's hitch, by hand."""
    s = f.state
    R = rotation(s["q"])
    p_att = s["q"][:3] + R @ np.asarray(cfg["rope_attach"])
    v_att = s["u"][:3] + R @ np.cross(s["u"][3:6], cfg["rope_attach"])
    p_hitch = np.r_[s["cart"], cfg["hitch_height"]]
    v_hitch = np.r_[s["cart_v"], 0.0]
    d = p_hitch - p_att
    n = d / np.linalg.norm(d)
    return np.linalg.norm(d), n @ (v_hitch - v_att)


def test_rope_tension_zero_while_slack_positive_when_taut():
    sc = load(SCENARIO)
    params = sc.controller_params()
    cfg = flight.sim_config(sc, g=9.81)
    f = kernels.Flight(cfg, params, flight.reference_rows(sc, 10, params["dt"]))
    L = cfg["rope_length"]
    dist, _ = rope_geometry(f, cfg)
    assert dist < L and f.rope_tension() == 0.0           # slack at t = 0, as the scenario says
    # pull the cart away: stretched by 1 cm and separating at 0.1 m/s
    n_xy = (f.state["cart"] - f.state["q"][:2]) / np.linalg.norm(f.state["cart"] - f.state["q"][:2])
    for stretch in (0.01, 0.002):
        for cart_speed in (0.1, -0.1, 0.0):
            cart = f.state["cart"].copy()
            for _ in range(30):                           # place the hitch at distance L + stretch
                d, _ = rope_geometry(f, cfg)
                f.set_state(cart=f.state["cart"] + (L + stretch - d) * n_xy)
            f.set_state(cart_v=cart_speed * n_xy)
            d, rate = rope_geometry(f, cfg)
            expected = max(0.0, cfg["rope_k"] * (d - L) + cfg["rope_c"] * rate)
            assert d > L
            assert f.rope_tension() == pytest.approx(expected, rel=1e-12)
            assert f.rope_tension() > 0.0
            f.set_state(cart=cart)
    # a damper cannot push: closing fast while barely stretched gives zero, not a negative tension
    for _ in range(30):
        d, _ = rope_geometry(f, cfg)
        f.set_state(cart=f.state["cart"] + (L + 1e-4 - d) * n_xy)
    f.set_state(cart_v=-5.0 * n_xy)
    assert f.rope_tension() == 0.0


def test_cart_coasts_to_rest_against_rolling_resistance():
    """A slack rope and 0.5 m/s: the cart stops after v^2 / (2 c_rr g) (to the regularization's cm/s)."""
    f, cfg = free_flight(g=9.81)                          # the rope is 1 km long: slack throughout
    f.set_state(cart_v=[0.5, 0.0])
    x0 = f.state["cart"][0]
    f.hold(np.zeros(4), np.zeros(4), 1200 * 4)            # 4 s; the falling vehicle does not reach the rope
    travelled = f.state["cart"][0] - x0
    expected = 0.5 ** 2 / (2 * cfg["c_rr"] * cfg["g"])
    assert abs(f.state["cart_v"][0]) < 0.02 and f.state["cart_v"][1] == 0.0
    assert travelled == pytest.approx(expected, rel=0.05)


# ------------------------------------------------------------------ actuators and sensors

def paper_flight(steps, **changes):
    """(Flight, cfg, params, reference rows) of the paper scenario with the given config changes."""
    sc = load(SCENARIO)
    params = sc.controller_params()
    cfg = flight.sim_config(sc, params["g"])
    cfg.update(**changes)
    ref = flight.reference_rows(sc, steps, params["dt"])
    return kernels.Flight(cfg, params, ref), cfg, params, ref


def quadratic_motor(cfg, T_cmd):
    """Steady thrust (N) of the quadratic motor behind the autopilot's linear map at hover.

    PWM = s_h + (T_cmd - T_h) / (2 T_max s_h) with s_h = sqrt(h_f), T_h = h_f T_max (the tangent of
    T = T_max PWM^2 at hover), clipped to [0, 1]; unclipped that is T_cmd + (T_cmd - T_h)^2 / (4 T_max h_f).
    """
    hf, T_max = cfg["hover_fraction"], cfg["T_max"]
    pwm = np.clip(np.sqrt(hf) + (np.asarray(T_cmd) - hf * T_max) / (2 * T_max * np.sqrt(hf)), 0.0, 1.0)
    return T_max * pwm ** 2


def motor_decay(cfg, dt):
    """Factor by which one control period of RK4 substeps shrinks T - T_ss (the linear lag of tau)."""
    z = -dt / cfg["substeps"] / cfg["motor_tau"]
    return (1 + z + z ** 2 / 2 + z ** 3 / 6 + z ** 4 / 24) ** cfg["substeps"]


@pytest.mark.parametrize("hover_fraction", [0.3, 0.49, 0.5, 0.7, 0.05])
def test_start_trim_goes_through_the_quadratic_pwm_curve(hover_fraction):
    """The start thrusts (a quarter of the weight each, commanded) come out of the PWM curve:
    above the command by (T - T_h)^2 / (4 T_max h_f) off hover, T_max where the PWM saturates (h_f = 0.05)."""
    f, cfg, _, _ = paper_flight(10, hover_fraction=hover_fraction)
    T0 = (cfg["m_f"] + 4 * cfg["m_p"]) * cfg["g"] / 4
    T_h = hover_fraction * cfg["T_max"]
    expected = quadratic_motor(cfg, T0)
    assert np.allclose(f.state["T"], expected, rtol=1e-14, atol=0)
    if hover_fraction == 0.05:
        assert expected == cfg["T_max"]                         # PWM clipped at 1
    else:
        assert expected == pytest.approx(T0 + (T0 - T_h) ** 2 / (4 * cfg["T_max"] * hover_fraction), rel=1e-12)
    f_ideal, _, _, _ = paper_flight(10, hover_fraction=hover_fraction, pwm_quadratic=0)
    assert np.all(f_ideal.state["T"] == T0)                     # the ideal motor delivers the command


def test_motors_follow_the_pwm_curve_in_flight():
    """Over 2 s of the paper flight each period's thrust relaxes, by the motor's first-order lag, to
    the PWM curve's steady thrust of that period's command (recovered from the log by inverting the lag)."""
    steps = 300
    f, cfg, params, _ = paper_flight(steps)
    c = flight.columns_of(f.run(steps))
    T = np.column_stack([c[f"T_{i}"] for i in range(1, 5)])
    T_cmd = np.column_stack([c[f"T_cmd_{i}"] for i in range(1, 5)])
    rho = motor_decay(cfg, params["dt"])
    T_ss = (T[1:] - rho * T[:-1]) / (1 - rho)                  # T_k+1 = T_ss + rho (T_k - T_ss)
    expected = quadratic_motor(cfg, T_cmd[:-1])
    assert np.max(np.abs(T_ss - expected)) < 1e-9
    assert np.max(np.abs(expected - T_cmd[:-1])) > 1e-3        # the commands left hover: the curve mattered


@pytest.mark.parametrize("delay", [0.02, 0.011, 0.0])
def test_mocap_position_arrives_after_the_delay(delay):
    """With no position noise the controller sees, at t_k, the true position of the newest mocap
    sample t_j with t_j + delay <= t_k, and the velocity by differencing it with the one before."""
    steps = 120
    f, cfg, params, ref = paper_flight(steps, pos_noise=0.0, delay=delay)
    f.set_state(u=[0.3, -0.2, 0.1, 0.0, 0.0, 0.0])            # moving, so a late sample differs
    c = flight.columns_of(f.run(steps))
    axes = ("x", "y", "z")
    q = np.column_stack([c[f"q_{a}"] for a in axes])
    seen = np.column_stack([c[f"e_{i + 1}"] + c[f"q_ref_{a}"] for i, a in enumerate(axes)])
    seen_v = np.column_stack([c[f"e_{i + 7}"] for i in range(3)]) + ref[:, 3:6]
    period, dt = cfg["mocap_period"], params["dt"]
    assert period == pytest.approx(dt)                         # one sample per row: row j is sample j
    checked = 0
    for k in range(steps):
        j = max((i for i in range(k + 1) if i * period + delay <= c["t"][k] + 1e-12), default=-1)
        if j < 1:
            assert np.allclose(seen[k], cfg["q0"][:3], atol=1e-12)     # the start pose until two arrive
            continue
        assert np.allclose(seen[k], q[j], rtol=0, atol=1e-12), (k, j)
        assert np.allclose(seen_v[k], (q[j] - q[j - 1]) / period, rtol=0, atol=1e-9), (k, j)
        checked += 1
    assert checked >= steps - 5
    assert np.min(np.linalg.norm(np.diff(q, axis=0), axis=1)) > 1e-4  # moving: a sample off by one row shows

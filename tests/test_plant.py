"""The perfect-model plant (runtime/sim/plant.py) and the mission reference (runtime/mission/reference.py).

Plant: hover at the analytic trim stays put; free fall accelerates at -g; with zero
gravity and no thrust, kinetic energy, linear momentum and angular momentum about
the centre of mass are conserved (also with spinning, tilting propellers, which
checks the signs of the rotor terms as the plant uses them); tilted thrust gives
the expected instantaneous accelerations; RK4 converges at fourth order; a hold
that is not a multiple of 1 ms ends with a short step.
Reference: waypoints, continuity of r, r_dot, r_ddot, derivatives consistent with
finite differences, scalar and vector evaluation agree.
"""
import numpy as np
import pytest

from tiltmrac import kernels

try:
    from tiltmrac.runtime.mission import reference
    from tiltmrac.runtime.sim import Plant, paper_mission, tilt_matrix
except ImportError:   # the package not rebuilt yet: the sources (tests/conftest.py puts the root on sys.path)
    from runtime.mission import reference
    from runtime.sim import Plant, paper_mission, tilt_matrix

# The controller's nominal model of the paper (Section VI-A, decision D-12) and a
# two-blade propeller inertia (blade along x).
PAR = dict(Lx=0.2, Ly=0.25, Lz=0.05, k=1e-5, kT=0.016, m=2.0, g=9.81, r_C=np.array([0.0, 0.0, -0.02]),
           I=np.diag([0.0208, 0.0468, 0.0303]), J=np.array([2e-6, 8e-5, 8.2e-5]))
HOVER_Q = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
DT = 1.0 / 150


def params(**change):
    return dict(PAR, **change)


def fly(plant, T, alpha, seconds, dt=DT):
    for _ in range(int(round(seconds / dt))):
        plant.step(T, alpha, dt)
    return plant


def com_momenta(plant, h_rel=None):
    """Linear momentum (3,), angular momentum about the centre of mass (3,), both inertial,
    and the kinetic energy of the rigid body 1/2 xi^T M xi (h_rel: rotors' relative
    angular momentum, body frame)."""
    q, y = plant.q, plant.y
    h_rel = np.zeros(3) if h_rel is None else h_rel
    v, w = y[6:9], y[9:12]
    R = kernels.rotation(q)
    r, m = plant.r_C, plant.m
    p = m * (v + R @ np.cross(w, r))
    I_C = plant.I - m * (r @ r * np.eye(3) - np.outer(r, r))
    H = R @ (I_C @ w + h_rel)
    xi = y[6:12]
    E = 0.5 * xi @ kernels.mass_matrix(q, plant.r_C, plant.I, plant.m) @ xi
    return p, H, E


# ---------------------------------------------------------------------- plant
@pytest.mark.parametrize("r_C", [np.zeros(3), np.array([0.0, 0.0, -0.02])])
@pytest.mark.parametrize("tau", [0.0, 0.02])
def test_hover_at_trim_stays_put(r_C, tau):
    """T_i = m g / 4, alpha = 0: A stays at rest at 1 m for 5 s (r_C on the body z axis)."""
    plant = Plant(params(r_C=r_C), tilt_tau=tau)
    plant.reset(HOVER_Q)
    fly(plant, np.full(4, PAR["m"] * PAR["g"] / 4), np.zeros(4), 5.0)
    meas = plant.measure()
    assert plant.t == pytest.approx(5.0)
    assert np.allclose(meas["q"], HOVER_Q, atol=1e-9)
    assert np.allclose(meas["qdot"], 0, atol=1e-9)
    assert np.allclose(np.abs(meas["Omega_dot"]), np.sqrt(PAR["m"] * PAR["g"] / 4 / PAR["k"]))
    assert np.array_equal(np.sign(meas["Omega_dot"]), [-1, 1, -1, 1])


def test_hover_trim_is_an_equilibrium_at_any_yaw():
    plant = Plant(PAR)
    q0 = np.array([1.0, -2.0, 3.0, 0.0, 0.0, 2.5])
    plant.reset(q0)
    fly(plant, np.full(4, PAR["m"] * PAR["g"] / 4), np.zeros(4), 2.0)
    assert np.allclose(plant.q, q0, atol=1e-9)


def test_free_fall_accelerates_at_minus_g():
    """No thrust, any attitude and r_C: A falls at -g and the body does not start to rotate."""
    plant = Plant(params(r_C=np.array([0.01, -0.02, -0.03])))
    q0 = np.array([0.5, 0.2, 10.0, 0.3, -0.2, 1.0])
    v0 = np.array([1.0, -0.5, 2.0])
    plant.reset(q0, np.r_[v0, 0, 0, 0])
    t = 1.2
    fly(plant, np.zeros(4), np.zeros(4), t)
    want = q0[:3] + v0 * t + 0.5 * np.array([0, 0, -PAR["g"]]) * t ** 2
    assert np.allclose(plant.q[:3], want, atol=1e-10)
    assert np.allclose(plant.qdot[:3], v0 + np.array([0, 0, -PAR["g"]]) * t, atol=1e-10)
    assert np.allclose(plant.q[3:], q0[3:], atol=1e-12)
    assert np.allclose(plant.omega, 0, atol=1e-12)


def test_torque_free_tumbling_conserves_energy_and_momenta():
    """g = 0, T = 0, r_C off the axes, a tumbling start: p, H_C and 1/2 xi^T M xi are constant."""
    plant = Plant(params(g=0.0, r_C=np.array([0.02, -0.01, -0.03])))
    q0 = np.array([0.0, 0.0, 0.0, 0.4, -0.3, 0.7])
    omega0 = np.array([2.0, -1.5, 3.0])
    plant.reset(q0, np.r_[0.3, -0.2, 0.1, kernels.euler_rates_matrix(q0) @ omega0])
    p0, H0, E0 = com_momenta(plant)
    fly(plant, np.zeros(4), np.zeros(4), 2.0)
    p1, H1, E1 = com_momenta(plant)
    assert np.linalg.norm(plant.omega - omega0) > 0.1         # it really tumbles (I not spherical)
    assert np.allclose(p1, p0, rtol=0, atol=1e-9 * np.linalg.norm(p0))
    assert np.allclose(H1, H0, rtol=0, atol=1e-8 * np.linalg.norm(H0))
    assert E1 == pytest.approx(E0, rel=1e-8)


class SpinOnly(Plant):
    """Propellers spin at chosen rates but give no thrust or drag (the momentum test's motor)."""

    spin = np.array([-400.0, 300.0, -500.0, 600.0])

    def spin_rates(self, T):
        return self.spin.copy()

    def input_forces(self, T, A):
        return np.zeros(5)


def test_spinning_tilting_rotors_conserve_total_angular_momentum():
    """g = 0, no thrust; spherical propeller inertia (I_Pi = J 1, so the constant I stays exact);
    rotors spin (unequal rates) and tilt through the servo lag while the body tumbles:
    H_C = R (I_C omega + sum J omega_Pi), omega_Pi = alpha_dot e2 + Omega_dot n_i, is constant.
    This exercises the gyroscopic, tilt-rotor gyroscopic and inertial counter-torque terms."""
    Jp = 3e-4
    tau = 0.05
    plant = SpinOnly(params(g=0.0, r_C=np.array([0.01, 0.0, -0.02]), J=np.full(3, Jp)), tilt_tau=tau)
    q0 = np.array([0.0, 0.0, 0.0, 0.2, 0.1, -0.3])
    plant.reset(q0, np.r_[0, 0, 0, kernels.euler_rates_matrix(q0) @ np.array([0.5, -1.0, 0.8])],
                alpha0=np.array([0.3, -0.2, 0.0, 0.1]))
    cmd = np.array([-0.4, 0.5, 0.6, -0.3])

    def h_rel(alpha, alpha_dot):
        n = np.stack([np.sin(alpha), np.zeros(4), np.cos(alpha)])            # (3, 4) spin axes
        w_p = alpha_dot[None, :] * np.array([[0.0], [1.0], [0.0]]) + SpinOnly.spin[None, :] * n
        return Jp * w_p.sum(axis=1)

    # a new command makes alpha_dot jump at t = 0 (an impulse the plant does not model):
    # the reference momentum is the one just after the jump
    alpha_dot0 = (cmd - plant.alpha) / tau
    _, H0, _ = com_momenta(plant, h_rel(plant.alpha, alpha_dot0))
    Hs = []
    for _ in range(60):                                                      # 0.4 s, same command
        plant.step(np.zeros(4), cmd, DT)
        Hs.append(com_momenta(plant, h_rel(plant.alpha, plant.alpha_dot))[1])
    Hs = np.array(Hs)
    assert np.max(np.abs(plant.alpha - np.array([0.3, -0.2, 0.0, 0.1]))) > 0.3   # the tilts moved
    assert np.max(np.abs(Hs - H0)) < 1e-9 * np.linalg.norm(H0)
    # the rotor terms matter: with the rotors' momentum left out, H is far from constant
    _, H_body, _ = com_momenta(plant)
    assert np.linalg.norm(H_body - com_momenta(plant, h_rel(plant.alpha, plant.alpha_dot))[1]) > 1e-3 * np.linalg.norm(H0)


def test_tilted_thrust_accelerations():
    """Equal tilts a, T_i = m g / (4 cos a), r_C = 0, at rest: A accelerates at g tan a along body x
    (= inertial X at zero yaw), and the thrusts' offset Lz pitches the body with 4 Lz T sin a."""
    a = 0.2
    plant = Plant(params(r_C=np.zeros(3)))
    T = np.full(4, PAR["m"] * PAR["g"] / (4 * np.cos(a)))
    prop = np.zeros((6, 4))
    prop[0] = a
    prop[4] = plant.spin_rates(T)
    y = np.r_[HOVER_Q, np.zeros(6)]
    acc = plant.accelerations(y, prop, plant.input_forces(T, tilt_matrix(np.full(4, a))))
    assert np.allclose(acc[6:9], [PAR["g"] * np.tan(a), 0, 0], atol=1e-12)
    want = np.linalg.solve(PAR["I"], [0, 4 * PAR["Lz"] * T[0] * np.sin(a), 0])
    assert np.allclose(acc[9:12], want, atol=1e-10)


def test_tilt_matrix_and_input_reproduce_allocate():
    """The plant's Q A(alpha) T realizes u for the allocation of Theorem 4.2."""
    u = np.array([0.5, 19.6, 0.02, -0.01, 0.005])
    T, alpha = kernels.allocate(u, PAR["Lx"], PAR["Ly"], PAR["Lz"], PAR["kT"], False)
    plant = Plant(PAR)
    assert np.allclose(plant.input_forces(T, tilt_matrix(alpha)), u, atol=1e-12)


def test_servo_lag_is_first_order():
    tau = 0.04
    plant = Plant(PAR, tilt_tau=tau)
    plant.reset(HOVER_Q)
    cmd = np.array([0.1, -0.2, 0.3, 0.0])
    plant.step(np.zeros(4), cmd, 0.05)
    assert np.allclose(plant.alpha, cmd * (1 - np.exp(-0.05 / tau)), atol=1e-14)
    assert np.allclose(plant.alpha_dot, cmd / tau * np.exp(-0.05 / tau), atol=1e-12)
    ideal = Plant(PAR)
    ideal.reset(HOVER_Q)
    ideal.step(np.zeros(4), cmd, 1e-3)
    assert np.array_equal(ideal.alpha, cmd) and np.array_equal(ideal.alpha_dot, np.zeros(4))


def test_rk4_is_fourth_order_and_short_last_step():
    """Errors against a fine solution shrink ~16x per halving of the step; a 1/150 s hold is six
    1 ms steps plus one of 2/3 ms, the same as integrating those steps explicitly.

    The order test uses an axisymmetric propeller (Jx = Jy): with a two-blade inertia the
    blade-angle terms oscillate at 2 Omega_dot (~220 Hz at hover), only ~4.5 samples per
    period at 1 kHz, and the error is not yet in the asymptotic regime there."""
    q0 = np.array([0.0, 0.0, 1.0, 0.3, -0.2, 0.5])
    qd0 = np.r_[0.5, -0.3, 0.2, 2.0, -3.0, 1.5]
    T = np.array([6.0, 4.0, 5.5, 3.5])
    alpha = np.array([0.3, -0.2, 0.1, 0.25])

    def run(h, seconds=0.4, hold=0.04):
        p = Plant(params(J=np.array([8e-5, 8e-5, 8.2e-5])), tilt_tau=0.03, step_size=h)
        p.reset(q0, qd0)
        fly(p, T, alpha, seconds, dt=hold)
        return p.y

    ref = run(1.25e-4)
    e1, e2 = (np.linalg.norm(run(h) - ref) for h in (2e-3, 1e-3))
    assert 13 < e1 / e2 < 19, (e1, e2)

    a, c = Plant(PAR), Plant(PAR)
    a.reset(q0, qd0)
    c.reset(q0, qd0)
    a.step(T, alpha, DT)
    for _ in range(6):
        c.step(T, alpha, 1e-3)
    c.step(T, alpha, DT - 6e-3)
    assert a.t == pytest.approx(DT) and c.t == pytest.approx(DT)
    assert np.allclose(a.y, c.y, rtol=0, atol=1e-13)
    assert np.allclose(a.Omega, c.Omega, atol=1e-12)


def test_measure_returns_copies_and_reset_rates():
    plant = Plant(PAR)
    q0 = np.array([0.0, 0.0, 1.0, 0.1, 0.2, 0.3])
    qd0 = np.array([0.1, 0.2, 0.3, 0.4, 0.5, 0.6])
    plant.reset(q0, qd0, T0=np.full(4, 4.0))
    meas = plant.measure()
    assert np.allclose(meas["q"], q0) and np.allclose(meas["qdot"], qd0, atol=1e-14)
    assert np.allclose(meas["Omega_dot"], [-632.4555320, 632.4555320, -632.4555320, 632.4555320])
    meas["q"][:] = 99
    assert np.allclose(plant.q, q0)


def test_bad_inputs_are_refused():
    plant = Plant(PAR)
    with pytest.raises(ValueError):
        plant.step(np.array([1.0, -1.0, 1.0, 1.0]), np.zeros(4), DT)
    with pytest.raises(ValueError):
        plant.step(np.array([1.0, np.nan, 1.0, 1.0]), np.zeros(4), DT)
    with pytest.raises(ValueError):
        plant.step(np.ones(3), np.zeros(4), DT)
    with pytest.raises(ValueError):
        Plant(PAR, tilt_tau=-1.0)


# ------------------------------------------------------------------ reference
def test_paper_mission_waypoints():
    x0 = np.array([0.0, 0.0, 1.0])
    for t, dx in [(0, 0), (3.5, 0), (7, 0), (15, -2), (18, -2), (22, -2), (26, -1), (28, -1), (30, -1), (40, -1)]:
        ref = paper_mission(float(t))
        assert np.allclose(ref["r"], x0 + [dx, 0, 0], atol=1e-15), t
        assert ref["r"].shape == (3,) and isinstance(ref["theta"], float)
        if t in (0, 3.5, 7, 15, 18, 22, 26, 28, 30, 40):
            assert np.allclose(ref["r_dot"], 0, atol=1e-15) and np.allclose(ref["r_ddot"], 0, atol=1e-15)
        assert ref["theta"] == ref["theta_dot"] == ref["theta_ddot"] == 0.0
        assert ref["psi"] == ref["psi_dot"] == ref["psi_ddot"] == 0.0
    assert paper_mission(11.0)["r"][0] == pytest.approx(-1.0)     # midpoint of the 2 m leg
    assert paper_mission(24.0)["r"][0] == pytest.approx(-1.5)
    assert paper_mission(5.0, psi=0.7)["psi"] == 0.7


def test_paper_mission_is_smooth_and_consistent():
    t = np.linspace(0.0, 30.0, 30001)
    ref = paper_mission(t)
    assert ref["r"].shape == (t.size, 3) and ref["theta"].shape == t.shape
    h = t[1] - t[0]
    # central differences: O(h^2) inside the segments, O(h * jerk jump) at their ends (~5e-4)
    for f, df, tol in (("r", "r_dot", 1e-6), ("r_dot", "r_ddot", 1e-3)):
        fd = np.gradient(ref[f], h, axis=0)
        assert np.max(np.abs(fd - ref[df])) < tol, f
        # continuity: no jumps between neighbouring samples beyond the slope
        assert np.max(np.abs(np.diff(ref[f], axis=0))) < 1e-3
    assert np.max(np.abs(np.diff(ref["r_ddot"], axis=0))) < 1e-3
    assert np.max(np.abs(ref["r_dot"][:, 0])) == pytest.approx(1.875 * 2 / 8, rel=1e-4)
    assert np.max(np.abs(ref["r_ddot"][:, 0])) == pytest.approx(5.7735 * 1 / 16, rel=1e-3)
    assert np.all(ref["r"][:, 1] == 0) and np.all(ref["r"][:, 2] == 1)
    for k in (0, 4321, 17000, 29999):
        one = paper_mission(float(t[k]))
        for name in ("r", "r_dot", "r_ddot", "theta", "psi"):
            assert np.allclose(one[name], ref[name][k]), name


def test_minimum_jerk_ends():
    s, ds, dds = reference.minimum_jerk(np.array([0.0, 1.0]))
    assert np.allclose(s, [0, 1]) and np.allclose(ds, 0) and np.allclose(dds, 0)
    with pytest.raises(ValueError):
        reference.waypoint_trajectory(1.0, [0.0, 0.0], np.zeros((2, 3)))

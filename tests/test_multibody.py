"""The derived equations of motion (2)-(6) agree with an independent multibody model.

tests/multibody/kane.py builds the frame and four tilting, spinning propellers as
rigid bodies in sympy.physics.mechanics (Kane's method, A away from the centre of
mass, tilts and spins prescribed). The generated kernels must reproduce its mass
matrix and forcing, thrust and drag loads included, to 1e-9.
"""
import numpy as np
import pytest
from multibody.kane import build_model
from oracle.paper import tilt_matrix  # A(alpha) (8, 4) of (29)
from sampling import gamma_matrix, pose, prop_inertia, propellers, spd

from tiltmrac import kernels

N_STATES = 200



def random_case(rng):
    params = dict(m_f=rng.uniform(0.5, 5), r_f=rng.uniform(-0.1, 0.1, 3), I_f=spd(rng, 3, 0.03),
                  m_p=rng.uniform(0.005, 0.05), J=prop_inertia(rng), Lx=rng.uniform(0.1, 0.4),
                  Ly=rng.uniform(0.1, 0.4), Lz=rng.uniform(0, 0.1), k_T=rng.uniform(0.005, 0.05),
                  g=9.81)
    q = pose(rng)
    return params, q, rng.uniform(-5, 5, 3), rng.uniform(-10, 10, 3), propellers(rng), rng.uniform(0, 15, 4)


def derived_equations(params, q, v, omega, prop, T):
    """(M, f + G Q A(alpha) T) from the generated kernels."""
    p = params
    m, r_C, I = kernels.vehicle_inertia(prop[0], prop[3], p["m_f"], p["r_f"], p["I_f"], p["m_p"], p["J"],
                                        p["Lx"], p["Ly"], p["Lz"])
    qdot = np.r_[v, gamma_matrix(q) @ omega]
    M = kernels.mass_matrix(q, r_C, I, m)
    f = kernels.dynamics_forces(q, qdot, r_C, I, m, p["g"], prop, p["J"])
    u = kernels.allocation_matrix(p["Lx"], p["Ly"], p["Lz"], p["k_T"]) @ tilt_matrix(prop[0]) @ T
    return M, f + kernels.input_matrix(q) @ u


@pytest.fixture(scope="module")
def model():
    return build_model()


def test_equations_of_motion_match_multibody(model):
    rng = np.random.default_rng(7)
    worst_M = worst_F = 0.0
    for _ in range(N_STATES):
        case = random_case(rng)
        Mk, Fk = model.evaluate(*case)
        M, F = derived_equations(*case)
        worst_M = max(worst_M, np.max(np.abs(M - Mk)) / np.max(np.abs(Mk)))
        worst_F = max(worst_F, np.max(np.abs(F - Fk)) / np.max(np.abs(Fk)))
    assert worst_M < 1e-9 and worst_F < 1e-9, (worst_M, worst_F)


def test_each_propeller_term_matters(model):
    """Dropping any one named rotor term of (5) breaks the agreement (the check can fail)."""
    rng = np.random.default_rng(11)
    params, q, v, omega, prop, T = random_case(rng)
    Mk, Fk = model.evaluate(params, q, v, omega, prop, T)
    M, F = derived_equations(params, q, v, omega, prop, T)
    qdot = np.r_[v, gamma_matrix(q) @ omega]
    terms = kernels.rotor_terms(q, qdot, prop, params["J"])
    for row in range(4):
        F_without = F.copy()
        F_without[3:] += terms[row]   # (5) subtracts each term; adding it back removes it
        assert np.max(np.abs(F_without - Fk)) > 1e3 * max(1e-12, np.max(np.abs(F - Fk))), row


def test_rotor_terms_use_central_inertia(model):
    """Decision D-1b: with I_Pi about A (parallel-axis term added) in the propeller terms of (5),
    the equations no longer match the multibody model; with the central inertia they do."""
    rng = np.random.default_rng(13)
    params, q, v, omega, prop, T = random_case(rng)
    _, Fk = model.evaluate(params, q, v, omega, prop, T)
    _, F = derived_equations(params, q, v, omega, prop, T)
    p = params
    signs = [(1, 1), (-1, 1), (-1, -1), (1, -1)]
    extra = np.zeros(3)
    e2 = np.array([0.0, 1.0, 0.0])
    for i, (sx, sy) in enumerate(signs):
        r = np.array([sx * p["Lx"], sy * p["Ly"], p["Lz"]])
        steiner = p["m_p"] * (r @ r * np.eye(3) - np.outer(r, r))
        a, ad, add, _, Od, Odd = prop[:, i]
        n = np.array([np.sin(a), 0.0, np.cos(a)])
        w_dot = add * e2 + Odd * n + Od * ad * np.cross(e2, n)
        extra += steiner @ w_dot
    F_parallel_axis = F.copy()
    F_parallel_axis[3:] -= extra
    assert np.max(np.abs(F - Fk)) < 1e-9 * np.max(np.abs(Fk))
    assert np.max(np.abs(F_parallel_axis - Fk)) > 1e-3 * np.max(np.abs(Fk))


def plant_equations(params, q, v, omega, prop, T, F_ext=None, r_ext=None):
    """(M_k, F_k) of the simulator's generated plant (derive/plant.py -> tr_plant_dynamics)."""
    p = params
    u = np.r_[v, omega]
    F_ext = np.zeros(3) if F_ext is None else F_ext
    r_ext = np.zeros(3) if r_ext is None else r_ext
    return kernels.plant_dynamics(q, u, p["m_f"], p["r_f"], p["I_f"], p["m_p"], p["J"], p["Lx"], p["Ly"],
                                  p["Lz"], p["k_T"], p["g"], prop, T, F_ext, r_ext)


def test_generated_plant_matches_the_controllers_derivation():
    """The plant's C (Kane's method) and the controller's C (derive/dynamics.py) share no code and agree."""
    rng = np.random.default_rng(17)
    worst_M = worst_F = 0.0
    for _ in range(N_STATES):
        case = random_case(rng)
        Mk, Fk = plant_equations(*case)
        M, F = derived_equations(*case)
        worst_M = max(worst_M, np.max(np.abs(M - Mk)) / np.max(np.abs(Mk)))
        worst_F = max(worst_F, np.max(np.abs(F - Fk)) / np.max(np.abs(Fk)))
    assert worst_M < 1e-9 and worst_F < 1e-9, (worst_M, worst_F)


def test_plant_rope_force_is_a_force_at_a_point():
    """A force F (inertial) at r (body) adds [F; r x R^T F] to the generalized forces (u: v_A, omega)."""
    rng = np.random.default_rng(19)
    for _ in range(20):
        params, q, v, omega, prop, T = random_case(rng)
        F_ext, r_ext = rng.uniform(-50, 50, 3), rng.uniform(-0.3, 0.3, 3)
        _, F0 = plant_equations(params, q, v, omega, prop, T)
        _, F1 = plant_equations(params, q, v, omega, prop, T, F_ext, r_ext)
        R = kernels.rotation(q)
        expected = np.r_[F_ext, np.cross(r_ext, R.T @ F_ext)]
        np.testing.assert_allclose(F1 - F0, expected, rtol=1e-10, atol=1e-10)

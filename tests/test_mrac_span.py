"""The span path of one RK4 step of (46) and (47) under a uniform Gamma = gamma 1_39 (decision D-35).

With e and Phi held over the step, every stage state of (46) is c0 dTheta(t_k) + c1 mask o Phi a^T +
c2 mask o Phi b^T (a = e^T P B, b = e^T M B, the D-19 mask applied alike), so the step is a 3-D ODE in
c whose gain weight s is the quadratic form c^T G c; (47) reduces to 2 coordinates. Checked here:

* the claim itself, symbolically (derive.mrac.span_claim_46 / _47 with every datum a symbol, both
  masks), and the Gram identity gain_weight(sum c_k E_k) = c^T G c;
* the C (kernels.mrac_rk4_span, emod_rk4_span: cpp/tr_mrac_step.c as the controller calls it) against
  the derivation's coefficient map run through derive.mrac.rk4_step on the coordinates, against the
  flat generated mrac_rk4 / emod_rk4, the structured loops and the NumPy oracle at 1e-12 over the
  whole domain of tests/sampling.py (with its gamma made uniform), including steps whose stages
  cross the barrier (h near 0 at the sample, V large, large gamma), both masks, both laws, and a
  hypothesis property over gamma, dt, sigma, p and the barrier's margin;
* the controller: a uniform Gamma takes the span path (fewer instructions: benchmarks/step_bench.py)
  and gives the commands and Theta_hat of the general path (Gamma one ulp off uniform) to 1e-12.

Can fail: test_perturbed_coefficient_map_breaks_the_claim perturbs one coefficient of the map and
watches the symbolic residual become nonzero; the same flip of c2' in the C (tr_mrac_span_rates_46)
moves the span step 4.2e-3 relative from the structured loops (D-35), far beyond TOL.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from oracle import paper
from sampling import sample

import tiltmrac
from derive import mrac
from derive.symbols import N_PHI, N_THETA_COLS
from tiltmrac import kernels

TOL = 1e-12


def block_mask(blocks: bool) -> np.ndarray:
    """The adapted entries (39, 6): all, or the D-19 blocks."""
    return np.array(mrac.span_mask(blocks, N_PHI, N_THETA_COLS).tolist(), float)


def uniform(args, gamma: float | None = None):
    """The mrac_rk4 arguments of tests/sampling.py with Gamma = gamma 1 (gamma: their first entry)."""
    th, e, phi, tb, P, M, g, h_max, sigma, p, dt = args
    gamma = float(g[0]) if gamma is None else gamma
    return [th, e, phi, tb, P, M, np.full(N_PHI, gamma), h_max, sigma, p, dt]


def masked(args, blocks: bool):
    """Theta_hat equal to Theta_bar off the blocks (the controller's D-19 state)."""
    args = list(args)
    m = block_mask(blocks)
    args[0] = args[3] + (args[0] - args[3]) * m
    return args


def oracle_rk4(args, blocks: bool):
    """(46) by the NumPy oracle, its right-hand side masked as D-19 projects it."""
    th, e, phi, tb, P, M, g, h_max, sigma, p, dt = args
    m = block_mask(blocks)
    nxt, stages = paper._rk4(lambda x: m * paper.mrac_rhs(x, e, phi, tb, P, M, g, h_max, sigma, p), th, dt)
    return nxt, min(paper.constraint_h(e, s - tb, M, g, h_max) for s in stages)


def close(got, want, tol=TOL):
    return np.max(np.abs(got - want)) <= tol * max(np.max(np.abs(want)), 1.0)


# --------------------------------------------------------------------------------------------
# the claim, symbolically
# --------------------------------------------------------------------------------------------
def _symbols():
    d0 = sp.Matrix(N_PHI, N_THETA_COLS, lambda i, j: sp.Symbol(f"d_{i}_{j}"))
    phi = sp.Matrix(sp.symbols(f"phi0:{N_PHI}"))
    a, b = sp.Matrix(1, N_THETA_COLS, sp.symbols("a0:6")), sp.Matrix(1, N_THETA_COLS, sp.symbols("b0:6"))
    csig, gamma, V, ce = sp.symbols("csig gamma V c_e", positive=True)
    return d0, phi, a, b, csig, gamma, V, ce, sp.symbols("c0:3")


@pytest.mark.parametrize("blocks", [False, True])
def test_span_claim_holds_symbolically(blocks):
    d0, phi, a, b, csig, gamma, V, ce, c = _symbols()
    res, G, basis = mrac.span_claim_46(d0, phi, a, b, csig, gamma, V, blocks, c)
    assert all(sp.expand(x) == 0 for x in res)
    s = mrac.gain_weight(mrac.span_element(c, basis), [gamma] * N_PHI)
    assert sp.expand(s - mrac.span_weight(c, G)) == 0
    assert all(sp.expand(x) == 0 for x in mrac.span_claim_47(d0, phi, a, ce, gamma, blocks, c[:2]))
    # the element update the claim uses is (46): constrained_rhs_structured, equal to the flat law
    # in test_mrac_structured.py, is structured_update at V of (39)


def test_perturbed_coefficient_map_breaks_the_claim(monkeypatch):
    d0, phi, a, b, csig, gamma, V, ce, c = _symbols()
    right = mrac.span_rates_46
    monkeypatch.setattr(mrac, "span_rates_46",
                        lambda c_, V_, cs, g: [*right(c_, V_, cs, g)[:2], gamma / (1 + V_) * (V_ + cs * c_[2])])
    res, _, _ = mrac.span_claim_46(d0, phi, a, b, csig, gamma, V, False, c)
    assert any(sp.expand(x) != 0 for x in res)


# --------------------------------------------------------------------------------------------
# the C against the derivation, the flat kernels, the structured loops and the oracle
# --------------------------------------------------------------------------------------------
def derivation_step(args, blocks: bool):
    """RK4 of derive.mrac.span_rates_46 on the coordinates (derive.mrac.rk4_step on NumPy arrays),
    the Gram matrix and the rebuild in NumPy: (Theta_hat_next, h_min)."""
    th, e, phi, tb, P, M, g, h_max, sigma, p, dt = args
    gamma, m = g[0], block_mask(blocks)
    a, b = (P @ e)[6:], (M @ e)[6:]
    ePe, eMe, csig = e @ P @ e, e @ M @ e, sigma * np.linalg.norm(a) ** p
    basis = [(th - tb) * m, np.outer(phi, a) * m, np.outer(phi, b) * m]
    G = np.array([[np.sum(x * y) / gamma for y in basis] for x in basis])
    weight = lambda c: c @ G @ c

    def f(c):
        return np.array(mrac.span_rates_46(c, mrac.barrier_of_weight(weight(c), ePe, eMe, h_max), csig, gamma))
    c1, stages = mrac.rk4_step(f, np.array([1.0, 0.0, 0.0]), dt)
    h_min = min(h_max - eMe - weight(c) for c in stages)
    return tb + sum(ck * E for ck, E in zip(c1, basis)) + (th - tb) * (1 - m), h_min


@pytest.mark.parametrize("blocks", [False, True])
@pytest.mark.parametrize("seed", range(3))
def test_span_c_is_the_derivations_map(seed, blocks):
    args = masked(uniform(sample("mrac_rk4", np.random.default_rng(seed))), blocks)
    args[8] = 0.3                                            # sigma: the damping moves the step
    want, h_want = derivation_step(args, blocks)
    got, h_got = kernels.mrac_rk4_span(*args, blocks=blocks)
    assert np.max(np.abs(want - args[0])) > 1e-6 * np.max(np.abs(args[0]))
    assert close(got, want) and h_got == pytest.approx(h_want, rel=TOL)


@pytest.mark.parametrize("seed", range(200))
def test_span_c_matches_flat_kernel(seed):
    rng = np.random.default_rng(seed)
    args = uniform(sample("mrac_rk4", rng))
    flat, h_flat = kernels.mrac_rk4(*args)
    got, h_got = kernels.mrac_rk4_span(*args)
    assert close(got, flat) and h_got == pytest.approx(h_flat, rel=TOL)
    th, e, phi, P, g, sigma, dt = sample("emod_rk4", rng)
    e_args = (th, e, phi, P, np.full(N_PHI, g[0]), sigma, dt)
    assert close(kernels.emod_rk4_span(*e_args), kernels.emod_rk4(*e_args))


@pytest.mark.parametrize("blocks", [False, True])
@pytest.mark.parametrize("seed", range(20))
def test_span_c_matches_oracle_and_structured_loops(seed, blocks):
    rng = np.random.default_rng(1000 + seed)
    args = masked(uniform(sample("mrac_rk4", rng)), blocks)
    want, h_want = oracle_rk4(args, blocks)
    got, h_got = kernels.mrac_rk4_span(*args, blocks=blocks)
    loops, h_loops = kernels.mrac_rk4_structured(*args, blocks=blocks)
    assert close(got, want) and h_got == pytest.approx(h_want, rel=TOL)
    assert close(got, loops) and h_got == pytest.approx(h_loops, rel=TOL)
    th, e, phi, P, g, sigma, dt = sample("emod_rk4", rng)
    th = th * block_mask(blocks)
    e_args = (th, e, phi, P, np.full(N_PHI, g[0]), sigma, dt)
    m = block_mask(blocks)
    e_want, _ = paper._rk4(lambda x: m * paper.emod_rhs(x, e, phi, P, e_args[4], sigma), th, dt)
    assert close(kernels.emod_rk4_span(*e_args, blocks=blocks), e_want)
    assert close(kernels.emod_rk4_span(*e_args, blocks=blocks), kernels.emod_rk4_structured(*e_args, blocks=blocks))


def barrier_crossing(rng, blocks: bool):
    """A step whose stages cross the barrier: h at the sample 0.5 % .. 5 % of h_max (V large), gamma
    2 .. 30, so the step spends more than the margin (h_min from -0.1 to -1e4 here). Larger gammas
    cross deeper, through a stage with h near 0 where V is singular: there any two roundings of the
    law part (flat, loops, oracle alike), not only the span path."""
    args = masked(uniform(sample("mrac_rk4", rng), gamma=float(rng.uniform(2.0, 30.0))), blocks)
    th, e, phi, tb, P, M, g, _, sigma, p, dt = args
    used = e @ M @ e + np.sum((th - tb) ** 2) / g[0]
    args[7] = used / (1.0 - rng.uniform(0.005, 0.05))
    return args


@pytest.mark.parametrize("blocks", [False, True])
def test_span_c_across_the_barrier(blocks):
    crossed = 0
    for seed in range(60):
        rng = np.random.default_rng(5000 + seed)
        args = barrier_crossing(rng, blocks)
        got, h_got = kernels.mrac_rk4_span(*args, blocks=blocks)
        want, h_want = oracle_rk4(args, blocks)
        loops, h_loops = kernels.mrac_rk4_structured(*args, blocks=blocks)
        crossed += h_want < 0.0
        assert close(got, want) and h_got == pytest.approx(h_want, rel=TOL)
        assert close(got, loops) and h_got == pytest.approx(h_loops, rel=TOL)
        if not blocks:
            flat, h_flat = kernels.mrac_rk4(*args)
            assert close(got, flat) and h_got == pytest.approx(h_flat, rel=TOL)
    assert crossed >= 50                                          # the steps do cross


@settings(max_examples=300, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**32 - 1), log_gamma=st.floats(-3.0, 3.0), log_dt=st.floats(-4.0, -1.0),
       log_sigma=st.floats(-6.0, 0.0), p=st.integers(1, 4), margin=st.floats(0.001, 0.95),
       blocks=st.booleans())
def test_span_c_property(seed, log_gamma, log_dt, log_sigma, p, margin, blocks):
    rng = np.random.default_rng(seed)
    args = masked(uniform(sample("mrac_rk4", rng), gamma=10.0 ** log_gamma), blocks)
    th, e, phi, tb, P, M, g, _, _, _, _ = args
    args[7] = (e @ M @ e + np.sum((th - tb) ** 2) / g[0]) / (1.0 - margin)   # h = margin h_max
    args[8], args[9], args[10] = 10.0 ** log_sigma, float(p), 10.0 ** log_dt
    got, h_got = kernels.mrac_rk4_span(*args, blocks=blocks)
    loops, h_loops = kernels.mrac_rk4_structured(*args, blocks=blocks)
    want, h_want = oracle_rk4(args, blocks)
    assert np.all(np.isfinite(got)) == np.all(np.isfinite(want))
    if np.all(np.isfinite(want)) and math.isfinite(h_want):
        assert close(got, want) and close(got, loops)
        assert h_got == pytest.approx(h_want, rel=TOL, abs=TOL * args[7])
        assert h_got == pytest.approx(h_loops, rel=TOL, abs=TOL * args[7])
    th47 = th * block_mask(blocks)
    e_args = (th47, e, phi, P, g, args[8], args[10])
    assert close(kernels.emod_rk4_span(*e_args, blocks=blocks), kernels.emod_rk4_structured(*e_args, blocks=blocks))


def test_span_binding_refuses_a_general_gamma():
    args = sample("mrac_rk4", np.random.default_rng(0))
    with pytest.raises(ValueError, match="gamma"):
        kernels.mrac_rk4_span(*args)


# --------------------------------------------------------------------------------------------
# the controller takes the span path for a uniform Gamma, with the general path's results
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("law", ["mrac", "emod"])
@pytest.mark.parametrize("adapt", ["blocks", "full"])
def test_controller_span_path_equals_general_path(law, adapt):
    import sys
    from pathlib import Path
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    import step_bench

    par = {**step_bench.flight_test_params(), "law": law, "adapt": adapt, "h_max": 5.0}
    general = dict(par, gamma=np.r_[np.nextafter(2.0, 3.0), np.full(N_PHI - 1, 2.0)])   # one ulp off uniform
    a, b = tiltmrac.Controller(par), tiltmrac.Controller(general)
    _, items = step_bench.controller_runner(tiltmrac, par, [step_bench.sample(k, par["dt"]) for k in range(600)])
    worst = 0.0
    for t, m, r in items:
        ca, cb = a.step(t, m, r), b.step(t, m, r)
        assert ca.status == cb.status
        worst = max(worst, float(np.max(np.abs(np.r_[ca.T, ca.alpha] - np.r_[cb.T, cb.alpha]))),
                    abs(ca.h - cb.h) / par["h_max"])
    moved = float(np.max(np.abs(a.theta_hat)))
    assert moved > 1e-3                                          # Theta_hat did adapt
    assert worst <= TOL and close(a.theta_hat, b.theta_hat, 1e-10)
    if adapt == "blocks":
        assert np.all(a.theta_hat[block_mask(True) == 0] == 0.0)

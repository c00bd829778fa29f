"""Where the simulated flight test departs from the paper's, each recorded in decision D-33.

Each test pins the deviation as flown, so that changing it (or closing it) fails here and sends the
change to docs/decisions.md. The paper's M = 1_12 against Theorem 5.1's premise is pinned by
tests/test_barrier.py; the freeze and substep policy at h <= 0 by
tests/test_controller_properties.py (test_outside_barrier_freezes_theta_hat,
test_rk4_substeps_stay_inside_the_barrier); the rope's stiffness and damping by
tests/test_scenario.py (test_paper_rope_stiffness_and_damping_follow_the_comments).
"""
import warnings
from pathlib import Path

import numpy as np
import pytest

from tiltmrac.runtime import params
from tiltmrac.runtime.core.metrics import metrics
from tiltmrac.runtime.mission.reference import minimum_jerk
from tiltmrac.runtime.mission.scenario import load
from tiltmrac.runtime.sim.flight import fly

PAPER = Path(__file__).resolve().parents[1] / "scenarios" / "paper_cart.toml"
#: Section VI: peak thrust 92.56 % (46) and 96.68 % (47) of the available; F_X L-inf 10.76 N (46).
PAPER_THRUST_PEAK = (0.9256, 0.9668)
PAPER_FX_LINF = 10.76


@pytest.fixture(scope="module")
def paper():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", params.ParameterWarning)
        return load(PAPER)


def test_the_flown_case_is_milder_than_the_flight(paper):
    """D-33 (b): the simulated cart asks less of the motors than the paper's did: thrust L-inf
    0.64 of T_max against 0.93-0.97, F_X L-inf 7.6 N against 10.76 N."""
    for law in ("crmrac", "emod"):
        m = metrics(fly(paper, law), paper.motors["T_max"])
        assert 0.55 < m["thrust_ratio_Linf"] < 0.75 < min(PAPER_THRUST_PEAK)
        assert 6.5 < m["Fx_Linf"] < 8.5 < PAPER_FX_LINF


def test_the_reference_is_minimum_jerk_between_waypoints(paper):
    """D-33 (c): the paper gives the waypoints, not the shape; the 2 m leg (7-15 s) follows
    x = -2 (10 tau^3 - 15 tau^4 + 6 tau^5) with zero velocity and acceleration at both ends."""
    tau = np.linspace(0.0, 1.0, 9)
    ref = paper.reference(7.0 + 8.0 * tau)
    s = 10 * tau ** 3 - 15 * tau ** 4 + 6 * tau ** 5
    assert np.allclose(ref["r"][:, 0], -2.0 * s, atol=1e-12)
    assert np.allclose(minimum_jerk(tau)[0], s, atol=1e-12)
    for end in (0, -1):
        assert ref["r_dot"][end, 0] == pytest.approx(0.0, abs=1e-12)
        assert ref["r_ddot"][end, 0] == pytest.approx(0.0, abs=1e-12)


def test_the_aft_edge_is_the_body_plus_x_edge_facing_the_cart(paper):
    """D-33 (d): "attached to the aft edge" read as aft with respect to the travel: the vehicle flies
    towards -X, the cart sits at +X, the hitch is on the body +x edge."""
    assert paper.rope["attach_body"][0] > 0
    assert paper.cart["position"][0] > paper.initial["q"][0]
    assert paper.waypoints["r"][2, 0] < paper.waypoints["r"][1, 0]    # the 7-15 s leg goes towards -X


def test_rolling_resistance_and_mocap_delay_follow_their_sources(paper):
    """D-33 (e): the numbers the paper does not give, recomputed from their sourced parts:
    c_rr = lever arm 0.4-0.8 mm over a 25 mm wheel plus 0.003 bearing friction, taken at the top;
    mocap delay = Vicon 4 ms + differencing and send 1 ms + WiFi 8 ms + 2.5 ms acquisition
    + 3.3 ms half a 150 Hz period = 18.8 ms, rounded to 20 ms."""
    lo, hi = 0.4e-3 / 25e-3 + 0.003, 0.8e-3 / 25e-3 + 0.003
    assert lo <= paper.cart["rolling_resistance"] <= hi
    delay = 4e-3 + 1e-3 + 8e-3 + 2.5e-3 + 0.5 / 150.0
    assert paper.sensors["delay_s"] == pytest.approx(delay, abs=1.5e-3)

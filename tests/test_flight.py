"""The paper's flight test in simulation (scenarios/paper_cart.toml), end to end.

Each flight is 30 s of simulated time in about 0.1 s of wall time, so the whole
mission is flown here, not a shortened stand-in.
"""
import math

import numpy as np
import pytest

from tiltmrac.runtime.core.metrics import metrics
from tiltmrac.runtime.mission.scenario import load
from tiltmrac.runtime.sim.flight import fly

SCENARIO = "scenarios/paper_cart.toml"
pytestmark = pytest.mark.filterwarnings("ignore::tiltmrac.runtime.params.ParameterWarning")


@pytest.fixture(scope="module")
def flights():
    sc = load(SCENARIO)
    return {law: fly(sc, law) for law in ("crmrac", "emod", "pd", "locked")}


def test_crmrac_tracks_the_mission_with_h_positive(flights):
    """Theorem 5.1's promise on the paper's mission: (46) completes and h > 0 throughout."""
    log = flights["crmrac"]
    m = metrics(log, log.meta["T_max"])
    assert log.completed and log.failure is None
    assert log.columns["t"][-1] == pytest.approx(30.0 - 1.0 / 150.0)
    assert m["h_first_violation_s"] is None and m["h_min"] > 0.0
    assert m["pos_err_Linf"] < 0.6                       # tracks: the cart pulls it back by < 0.6 m
    c = log.columns
    final = np.hypot(c["q_x"][-150:] - c["q_ref_x"][-150:], c["q_z"][-150:] - c["q_ref_z"][-150:])
    assert final.max() < 0.05                             # and it is back on the reference at the end


def test_rope_becomes_taut_near_the_papers_time(flights):
    """The rope length was chosen for 10.10 s along the reference; flown, it goes taut within 0.2 s of it."""
    for law in ("crmrac", "emod"):
        m = metrics(flights[law], 10.0)
        assert m["t_taut_s"] == pytest.approx(10.10, abs=0.2), law


def test_commands_are_finite_and_within_limits(flights):
    """No NaN reaches an actuator, whatever the law did (locked stops early, but its log is clean)."""
    sc = load(SCENARIO)
    T_max, alpha_max = sc.controller["T_max"], sc.controller["alpha_max"]
    for law, log in flights.items():
        c = log.columns
        T = np.column_stack([c[f"T_cmd_{i}"] for i in range(1, 5)])
        a = np.column_stack([c[f"alpha_cmd_{i}"] for i in range(1, 5)])
        assert np.all(np.isfinite(T)) and np.all(np.isfinite(a)), law
        assert T.min() >= 0.0 and T.max() <= T_max, law
        assert np.abs(a).max() <= alpha_max + 1e-12, law
        if law == "locked":
            assert np.all(a == 0.0)


def test_flight_is_deterministic_for_a_seed():
    sc = load(SCENARIO, ["duration_s=3"])
    a, b = fly(sc, "crmrac"), fly(sc, "crmrac")
    for name in a.columns:
        np.testing.assert_array_equal(a.columns[name], b.columns[name], err_msg=name)
    c = fly(load(SCENARIO, ["duration_s=3", "seed=2"]), "crmrac")
    assert not np.array_equal(a.columns["q_x"], c.columns["q_x"])


def test_adaptation_removes_the_offset_pd_keeps():
    """Ideal sensors, a long rope, the true vehicle (centre of mass 7 mm from the estimate): pd hovers
    at a steady offset, crmrac adapts most of it away within the 7 s hover."""
    sc = load(SCENARIO, ["rope.length=100", "sensors.position_noise_m=0", "sensors.attitude_noise_deg=0",
                         "sensors.rate_noise_deg_s=0", "duration_s=7"])
    final = {}
    for law in ("crmrac", "pd"):
        c = fly(sc, law).columns
        final[law] = np.hypot(c["q_x"] - c["q_ref_x"], c["q_z"] - c["q_ref_z"])[-150:].max()
    assert final["pd"] > 0.1
    assert final["crmrac"] < 0.05 and final["crmrac"] < 0.2 * final["pd"], final


def test_progress_reports_simulated_seconds():
    calls = []
    fly(load(SCENARIO, ["duration_s=2.5"]), "pd", progress=lambda done, total: calls.append((done, total)))
    assert [round(d, 6) for d, _ in calls] == [1.0, 2.0, 2.5] and all(t == 2.5 for _, t in calls)


@pytest.mark.parametrize("tau, flies", [(0.025, True), (0.05, False)])
def test_motor_lag_boundary_of_the_papers_gains(tau, flies):
    """Decision D-25: with the paper's Gamma = 2 the adaptive law flies a 25 ms motor lag and loses the
    pitch axis at 50 ms within seconds, in hover; the non-adaptive pd flies both."""
    sc = load(SCENARIO, [f"motors.time_constant_s={tau}"])
    crmrac, pd = fly(sc, "crmrac"), fly(sc, "pd")
    assert pd.completed
    assert crmrac.completed is flies
    if not flies:
        assert crmrac.failure == "attitude" and crmrac.columns["t"][-1] < 7.0


def test_wall_time_is_recorded(flights):
    for log in flights.values():
        assert math.isfinite(log.wall_s) and log.wall_s > 0.0

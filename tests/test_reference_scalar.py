"""The flight loop's scalar reference (WaypointReference, Scenario.reference_at) against the array
functions of the simulation: the same values to an ulp or two (NumPy's vectorized pow rounds
differently from libm's), over the whole mission and beyond it."""
import numpy as np
import pytest
from conftest import ROOT
from hypothesis import given, settings
from hypothesis import strategies as st

from tiltmrac.runtime.mission import scenario as S
from tiltmrac.runtime.mission.reference import WaypointReference, waypoint_trajectory

ULPS = 4e-15           # a few ulps of values of order 1 (m, rad and their rates here)
FIELDS = ("r", "r_dot", "r_ddot", "theta", "theta_dot", "theta_ddot", "psi", "psi_dot", "psi_ddot")


@pytest.fixture(scope="module")
def paper():
    return S.load(ROOT / "scenarios" / "paper_cart.toml")


def test_reference_at_equals_reference_over_the_mission(paper):
    """Every 1/150 s from before the start to after the end, the waypoints and the segment ends."""
    ts = np.r_[np.arange(-1.0, paper.duration_s + 2.0, 1.0 / 150.0), paper.waypoints["t"]]
    arrays = paper.reference(ts)
    for k, t in enumerate(ts):
        one = paper.reference_at(float(t))
        for f in FIELDS:
            np.testing.assert_allclose(one[f], arrays[f][k], rtol=0, atol=ULPS, err_msg=f"{f} at t = {t}")


@settings(max_examples=300, deadline=None)
@given(st.lists(st.floats(0.05, 5.0), min_size=1, max_size=6),
       st.lists(st.floats(-10.0, 10.0), min_size=14, max_size=14), st.floats(-3.0, 40.0))
def test_waypoint_reference_equals_waypoint_trajectory(gaps, coords, t):
    times = np.cumsum([0.0] + gaps)
    rng = np.random.default_rng(len(gaps))
    points = np.resize(np.asarray(coords), (times.size, 3)) + rng.normal(size=(times.size, 3))
    want = waypoint_trajectory(t, times, points)
    got = WaypointReference(times, points).at(t)
    scale = 1.0 + np.max(np.abs(points))
    for w, g, unit in zip(want, got, (1.0, 1.0 / min(gaps), 1.0 / min(gaps) ** 2)):
        np.testing.assert_allclose(g, w, rtol=0, atol=ULPS * scale * unit)


@pytest.mark.parametrize("times, values", [([0.0], [[1.0]]), ([0.0, 0.0], [[1.0], [2.0]]), ([0.0, 1.0], [1.0, 2.0])])
def test_waypoint_reference_refuses_bad_waypoints(times, values):
    with pytest.raises(ValueError, match="increasing"):
        WaypointReference(times, values)

"""The virtual PX4 flies its own modes: the stand-in for PX4's multicopter controllers, its land
detector and the auto-disarm (runtime/sitl/px4_flight.py, runtime/sitl/px4_commander.py).

Pure tests on a fake clock (the stand-in's reference, the land detector, the commander's auto-disarm)
and one over loopback DDS: in offboard the companion's ActuatorMotors fly and the stand-in never
runs; after the offboard loss the stand-in flies; on the ground PX4 disarms and the motors idle.
"""
import math
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
from test_sitl_px4_dds import HOVER, Companion, handshake, in_offboard_armed, run

from tiltmrac.runtime.link.px4_msgs import VehicleStatus as VS
from tiltmrac.runtime.mission.scenario import load
from tiltmrac.runtime.sitl.px4_commander import COM_DISARM_LAND_S, COM_OF_LOSS_T_S
from tiltmrac.runtime.sitl.px4_dds import VirtualPx4
from tiltmrac.runtime.sitl.px4_flight import LNDMC_TRIG_TIME_S, LNDMC_Z_VEL_MAX_M_S, MPC_LAND_SPEED_M_S, LandDetector, Px4Flight

SCENARIO = Path(__file__).resolve().parents[1] / "scenarios" / "paper_cart.toml"
PERIOD_S = 1.0 / 150.0
LAND, DESCEND, LOITER = (VS.NAVIGATION_STATE_AUTO_LAND, VS.NAVIGATION_STATE_DESCEND,
                         VS.NAVIGATION_STATE_AUTO_LOITER)
pytestmark = pytest.mark.filterwarnings("ignore::tiltmrac.runtime.params.ParameterWarning")


@pytest.fixture(scope="module")
def scenario():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return load(SCENARIO)


def state(p=(0.3, -0.2, 1.0), v=(0.0, 0.0, 0.0), euler=(0.0, 0.0, 0.1)):
    """A plant state of the Flight's shape: at p (m) with velocity v (m/s), hovering thrust."""
    return {"q": np.r_[p, euler], "u": np.r_[v, 0.0, 0.0, 0.0], "alpha": np.zeros(4), "alpha_dot": np.zeros(4),
            "T": np.full(4, 4.9)}


def fly(flight, mode, has_position, seconds, st=lambda t: state(), t0=10.0):
    """Step the stand-in at the SITL's period for seconds from t0 on st(t); (times, references r (N, 3),
    r_dot (N, 3), commands (N, 4))."""
    ts, r, rd, n = [], [], [], []
    for k in range(int(round(seconds / PERIOD_S))):
        t = t0 + k * PERIOD_S
        n.append(flight.step(t, mode, has_position, st(t)))
        ts.append(t)
        r.append(np.array(flight.ref.r))
        rd.append(np.array(flight.ref.r_dot))
    return np.array(ts), np.array(r), np.array(rd), np.array(n)


# ---------------------------------------------------------------------- the stand-in, pure
def test_the_stand_in_is_the_papers_pd_baseline_with_the_tilts_locked(scenario):
    """Law "pd" (tr_params law "none": no adaptation), alloc "locked" (alpha = 0), the scenario's own gains."""
    flight = Px4Flight(scenario, scenario.motors["T_max"])
    own = scenario.controller_params("pd")
    assert flight.params["law"] == "none" and flight.params["alloc"] == "locked"
    for key in own.keys() - {"law", "alloc"}:              # the gains and the model as the scenario's pd flies them
        assert np.array_equal(np.asarray(flight.params[key]), np.asarray(own[key])), key


def test_auto_land_holds_the_handover_position_and_descends_at_mpc_land_speed(scenario):
    """AUTO_LAND with a position estimate: the reference keeps the horizontal position and heading of the
    handover and descends at PX4's MPC_LAND_SPEED (not floored at the ground); the commands are motors'."""
    flight = Px4Flight(scenario, scenario.motors["T_max"])
    t, r, rd, n = fly(flight, LAND, True, 2.0)
    assert np.allclose(r[:, :2], [0.3, -0.2]) and flight.ref.psi == pytest.approx(0.1)
    rate = -np.polyfit(t, r[:, 2], 1)[0]
    assert rate == pytest.approx(MPC_LAND_SPEED_M_S, rel=1e-6) and MPC_LAND_SPEED_M_S == 0.7
    assert r[-1, 2] < 1.0 - 0.7 * 1.9 and np.allclose(rd[:, 2], -MPC_LAND_SPEED_M_S)
    assert np.all(np.isfinite(n)) and np.all((n >= 0.0) & (n <= 1.0)) and n.std() > 0
    assert flight.engagements == [{"t": 10.0, "nav_state": LAND, "p0": [0.3, -0.2, 1.0]}]


def test_descend_without_a_position_follows_the_vehicle_horizontally(scenario):
    """DESCEND (no position estimate): no horizontal hold, the reference is where the vehicle is and how it
    moves; the descent is AUTO_LAND's. AUTO_LAND that lost its position flies the same."""
    for mode, has_position in ((DESCEND, False), (LAND, False)):
        flight = Px4Flight(scenario, scenario.motors["T_max"])
        drift = lambda t: state(p=(0.3 + 0.5 * (t - 10.0), -0.2, 1.0), v=(0.5, 0.0, 0.0))  # noqa: E731
        t, r, rd, _ = fly(flight, mode, has_position, 1.0, st=drift)
        assert np.allclose(r[:, 0], 0.3 + 0.5 * (t - 10.0)) and np.allclose(rd[:, 0], 0.5)
        assert -np.polyfit(t, r[:, 2], 1)[0] == pytest.approx(MPC_LAND_SPEED_M_S, rel=1e-6)


def test_loiter_holds_the_position_and_a_new_engagement_starts_anew(scenario):
    flight = Px4Flight(scenario, scenario.motors["T_max"])
    _, r, rd, _ = fly(flight, LOITER, True, 0.5)
    assert np.allclose(r, [0.3, -0.2, 1.0]) and np.allclose(rd, 0.0)
    flight.release()
    _, r, _, _ = fly(flight, LAND, True, 0.2, st=lambda t: state(p=(1.0, 1.0, 2.0)), t0=20.0)
    assert np.allclose(r[0], [1.0, 1.0, 2.0]) and [e["t"] for e in flight.engagements] == [10.0, 20.0]


def test_the_land_detector_needs_the_ground_and_a_low_vertical_speed_for_lndmc_trig_time():
    d = LandDetector(ground_z=0.0)
    assert (LNDMC_TRIG_TIME_S, LNDMC_Z_VEL_MAX_M_S) == (1.0, 0.25)
    assert not d.update(0.0, 0.0, -0.7)                    # at the ground, still descending
    assert not d.update(0.1, 0.0, 0.0) and not d.update(1.05, 0.0, 0.0)
    assert d.update(1.1, 0.0, 0.0)                          # LNDMC_TRIG_TIME on the ground, at rest
    assert not d.update(1.2, 0.5, 0.0)                      # lifted: the stages start again
    assert not d.update(1.3, 0.0, 0.0) and d.update(2.31, 0.0, 0.1)


# ---------------------------------------------------------------------- the commander's auto-disarm
def test_auto_disarm_com_disarm_land_after_landed_keeps_auto_land_and_idles_the_motors():
    """Offboard lost -> AUTO_LAND (a position estimate); the land detector says landed for COM_DISARM_LAND:
    disarmed, nav_state stays AUTO_LAND (what VehicleStatus tells the companion), the motors idle."""
    c, t = in_offboard_armed()
    c.on_actuator_motors(t, HOVER)
    assert np.allclose(c.motor_output(t), 0.6)
    c.on_visual_odometry(t + 0.5)
    c.update(t + COM_OF_LOSS_T_S + 0.1)
    assert c.nav_state == LAND and c.flies_itself()
    t_landed = t + 1.5
    c.on_land_detector(t_landed, True)
    c.on_land_detector(t_landed + 1.0, False)               # a bounce: the time starts again
    c.on_land_detector(t_landed + 1.1, True)
    c.on_land_detector(t_landed + 1.1 + COM_DISARM_LAND_S - 0.01, True)
    assert c.armed
    c.on_land_detector(t_landed + 1.1 + COM_DISARM_LAND_S, True)
    assert not c.armed and c.nav_state == LAND and not c.flies_itself() and COM_DISARM_LAND_S == 2.0
    assert np.all(c.motor_output(t_landed + 3.5) == 0.0)
    last = c.events[-1]
    assert last["event"] == "disarmed" and not last["forced"] and "COM_DISARM_LAND" in last["why"]
    assert "AUTO_LAND" in last["why"]


def test_in_offboard_the_commander_does_not_fly_itself():
    c, t = in_offboard_armed()
    assert c.nav_state == VS.NAVIGATION_STATE_OFFBOARD and not c.flies_itself()
    c.on_land_detector(t, True)
    c.on_land_detector(t + 5.0, True)                        # the companion disarms after its landing itself
    assert not c.flies_itself()


# ---------------------------------------------------------------------- over loopback DDS
@pytest.fixture
def pair(dds_domain):
    """(VirtualPx4, Companion) of PX4 1.15 on this test's domain."""
    vp, co = VirtualPx4("1.15", dds_domain), Companion(dds_domain, "1.15")
    yield vp, co
    co.close()
    vp.close()


def test_over_dds_the_companion_flies_offboard_and_px4_its_failsafe_then_disarms(pair, scenario):
    """With the stand-in attached: in offboard the companion's 0.6 reach the motors and the stand-in never
    steps; after the offboard loss (DESCEND: no visual odometry) the stand-in's commands do; on the ground
    PX4's land detector and COM_DISARM_LAND disarm it (VehicleStatus DISARMED in DESCEND), the motors idle."""
    vp, co = pair
    plant = {"state": state(p=(0.0, 0.0, 1.0))}
    vp.fly_with(Px4Flight(scenario, scenario.motors["T_max"]), LandDetector(0.0), lambda: plant["state"])
    out = run(vp, co, 1.2, lambda k, t: handshake(k, t, co))
    assert np.allclose(out[0], 0.6) and vp.flight.steps == 0 and not vp.flies_itself
    vp.stop_hearing("offboard_control_mode")
    out = run(vp, co, COM_OF_LOSS_T_S + 0.3, lambda k, t: handshake(k, 2.0, co))
    assert vp.commander.nav_state == DESCEND and vp.flies_itself and vp.flight.steps > 20
    assert not np.allclose(out[0], 0.6) and np.all((out[0] >= 0.0) & (out[0] <= 1.0))
    plant["state"] = state(p=(0.0, 0.0, 0.0))               # on the ground, at rest
    t_ground = time.monotonic()
    out = run(vp, co, LNDMC_TRIG_TIME_S + COM_DISARM_LAND_S + 0.4, lambda k, t: handshake(k, 2.0, co))
    assert np.all(out[0] == 0.0) and not vp.armed
    assert co.status() == (VS.ARMING_STATE_DISARMED, DESCEND, False)
    disarm = [e for e in vp.events if e["event"] == "disarmed"]
    assert len(disarm) == 1 and "COM_DISARM_LAND" in disarm[0]["why"]
    summary = vp.summary()["own_flight"]
    assert [e["nav_state"] for e in summary["engagements"]] == ["DESCEND"]
    assert summary["steps"] == vp.flight.steps and summary["cpu_mean_us"] > 0
    assert time.monotonic() - t_ground >= LNDMC_TRIG_TIME_S + COM_DISARM_LAND_S
    assert math.isfinite(summary["cpu_max_us"])

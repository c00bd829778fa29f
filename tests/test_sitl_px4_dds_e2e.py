"""``tiltmrac sitl --autopilot px4-dds`` as its own process, with a scripted companion over loopback DDS.

The companion (test_sitl_px4_dds.Companion: the link's px4_msgs types, topic names and QoS) streams
OffboardControlMode, switches to offboard, arms and holds the hover thrust open loop; without a
controller the vehicle stays up for about a second, so these runs use a short COM_OF_LOSS_T
(--com-of-loss-t 0.3) to see the faults end in PX4's failsafe while it still flies.
"""
import json
import math
import socket
import subprocess
import sys
import time

import numpy as np
from test_sitl_px4_dds import PERIOD_S, Companion

from tiltmrac.runtime.core.exit_codes import ExitCode
from tiltmrac.runtime.link.px4_msgs import PX4_CUSTOM_MAIN_MODE_OFFBOARD
from tiltmrac.runtime.link.px4_msgs import VehicleCommand as VC
from tiltmrac.runtime.link.px4_msgs import VehicleStatus as VS
from tiltmrac.runtime.sitl.px4_commander import COM_DISARM_LAND_S
from tiltmrac.runtime.sitl.px4_dds import DEFAULT_PX4_VERSION
from tiltmrac.runtime.sitl.px4_flight import LNDMC_TRIG_TIME_S

SCENARIO = "scenarios/paper_cart.toml"
#: the hover command of the scenario: T_max n^2 = the weight's share, 5 N of 10 N per motor
N_HOVER = math.sqrt(0.5)
LOSS_T = 0.3


def free_port():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def fly_sitl(tmp_path, domain, faults, duration=3.0, sets=()):
    """Run sitl with the faults (and the scenario's overrides sets) while the scripted companion flies;
    (summary, exit code, truth, companion's log)."""
    mocap = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)           # the mocap's port, never read
    mocap.bind(("127.0.0.1", 0))
    truth = tmp_path / "truth.npz"
    cmd = [sys.executable, "-m", "tiltmrac.runtime.cli", "sitl", SCENARIO, "--duration", str(duration),
           "--autopilot", "px4-dds", "--dds-domain", str(domain), "--com-of-loss-t", str(LOSS_T),
           "--mocap", f"udpout:127.0.0.1:{mocap.getsockname()[1]}", "--servo-link", str(tmp_path / "servos"),
           "--truth", str(truth)]
    for f in faults:
        cmd += ["--fault", f]
    for kv in sets:
        cmd += ["--set", kv]
    proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    co = Companion(domain, DEFAULT_PX4_VERSION)
    try:
        assert "servos on" in proc.stdout.readline()
        assert f"PX4 {DEFAULT_PX4_VERSION} on uXRCE-DDS" in proc.stdout.readline()
        t0, sent = time.monotonic(), set()
        while proc.poll() is None and time.monotonic() - t0 < duration + 20:
            t = time.monotonic() - t0
            co.stream()
            co.poll()
            if t > 0.8 and "mode" not in sent:
                co.command(command=VC.VEHICLE_CMD_DO_SET_MODE, param1=1.0, param2=float(PX4_CUSTOM_MAIN_MODE_OFFBOARD))
                sent.add("mode")
            if t > 1.0 and "arm" not in sent:
                co.command(command=VC.VEHICLE_CMD_COMPONENT_ARM_DISARM, param1=1.0)
                sent.add("arm")
            if t > 1.1:
                co.motors([N_HOVER] * 4)
            time.sleep(PERIOD_S)
        out, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
        co.close()
        mocap.close()
    lines = [json.loads(x[6:]) for x in out.splitlines() if x.startswith("sitl: {")]
    assert lines, err[-2000:]
    return lines[-1], proc.returncode, dict(np.load(truth)), co


def _events(summary, name):
    return [e for e in summary["px4"]["events"] if e["event"] == name]


def test_offboard_loss_fault_ends_in_pxs_failsafe_flown_by_pxs_stand_in(tmp_path, dds_domain):
    """offboard-loss@0.2: COM_OF_LOSS_T later PX4 leaves offboard for Descend (no visual odometry), says so
    in VehicleStatus, and flies Descend itself (the stand-in for its controllers, runtime/sitl/px4_flight.py)
    although the companion keeps sending the hover thrust: the motors do not idle. The paper's PD baseline
    with the tilts locked does not hold this vehicle (docs/sitl-px4-dds.md): it crashes, flown by PX4."""
    summary, code, truth, co = fly_sitl(tmp_path, dds_domain, ["offboard-loss@0.2"])
    left = _events(summary, "left offboard")
    assert len(left) == 1 and "COM_OF_LOSS_T" in left[0]["why"] and left[0]["nav_state"] == "DESCEND"
    assert 0.2 + LOSS_T - 0.05 <= left[0]["t_mission"] <= 0.2 + LOSS_T + 0.1, left
    assert (VS.ARMING_STATE_ARMED, VS.NAVIGATION_STATE_DESCEND, True) in \
        [(s.arming_state, s.nav_state, s.failsafe) for _, s in co.got["vehicle_status"]]
    t, T = truth["t"], truth["T"]
    assert np.all(T[t < 0.45] > 4.5)                               # the hover thrust until the loss
    after = T[(t > left[0]["t_mission"] + 0.1) & (t < left[0]["t_mission"] + 0.4)]
    assert after.size and np.all(after.sum(axis=1) > 10.0)       # PX4 flies: no run-down to idle (< 2 N)
    assert summary["px4"]["dropped"]["offboard_control_mode_not_heard"] > 0
    own = summary["px4"]["own_flight"]
    assert [e["nav_state"] for e in own["engagements"]] == ["DESCEND"] and own["law"] == "pd"
    assert abs(own["engagements"][0]["t_mission"] - left[0]["t_mission"]) <= 0.05 and own["steps"] > 20
    assert summary["flown_by"] == "PX4 DESCEND" and own["non_finite"] == 0
    assert summary["outcome"] == "crashed" and code == ExitCode.CRASHED   # the stand-in's result (docstring)


def test_dds_stall_fault_loses_offboard_and_regains_it(tmp_path, dds_domain):
    """dds-stall@0.2:0.5: no attitude reaches the companion for the stall, PX4 loses offboard COM_OF_LOSS_T
    after the last stream it heard and flies Descend itself meanwhile, and the companion's stream brings
    offboard (and its thrust) back."""
    summary, code, truth, co = fly_sitl(tmp_path, dds_domain, ["dds-stall@0.2:0.5"])
    left, back = _events(summary, "left offboard"), _events(summary, "entered offboard")[1:]
    assert len(left) == 1 and len(back) == 1 and "regained" in back[0]["why"]
    assert 0.2 + LOSS_T - 0.05 <= left[0]["t_mission"] <= 0.2 + LOSS_T + 0.1
    assert 0.7 - 0.05 <= back[0]["t_mission"] <= 0.7 + 0.1
    rx = np.array([t for t, _ in co.got["vehicle_attitude"]])
    assert np.diff(rx).max() >= 0.45                               # the stall, seen by the companion
    assert summary["px4"]["dropped"]["dds_stalled"] > 30
    t, T = truth["t"], truth["T"]
    own = summary["px4"]["own_flight"]
    assert [e["nav_state"] for e in own["engagements"]] == ["DESCEND"]      # PX4 flew the gap itself
    assert abs(own["engagements"][0]["t_mission"] - left[0]["t_mission"]) <= 0.05
    gap = back[0]["t_mission"] - left[0]["t_mission"]
    assert abs(own["steps"] - gap * 150) <= 10                              # and no longer once back
    assert T[(t > back[0]["t_mission"] + 0.3) & (t < back[0]["t_mission"] + 0.4)].min() > 4.5   # back up


def test_px4s_own_landing_disarms_on_the_ground_and_the_companion_sees_it(tmp_path, dds_domain):
    """The landing chain end to end, on a stand-in that can fly: with the controller's rotor terms removed
    (controller.J ~ 0, which decision D-24 shows keeps the locked mode in the air; the SITL's plant is
    unchanged) PX4 flies Descend from the offboard loss to the ground, its land detector and
    COM_DISARM_LAND disarm it, VehicleStatus says DISARMED in DESCEND, the motors idle, and sitl reports a
    landing flown by PX4. This checks the mechanism, not the stand-in's fidelity (docs/sitl-px4-dds.md)."""
    summary, code, truth, co = fly_sitl(tmp_path, dds_domain, ["offboard-loss@0"], duration=9.0,
                                        sets=["controller.J=[1e-10, 1e-10, 1e-10]", "initial.q=[0, 0, 0.5, 0, 0, 0]"])
    assert summary["outcome"] == "landed" and code == ExitCode.OK, summary
    assert summary["flown_by"] == "PX4 DESCEND" and summary["touchdown_tilt_deg"] < 30.0
    px4 = summary["px4"]
    disarm = _events(summary, "disarmed")
    assert len(disarm) == 1 and "COM_DISARM_LAND" in disarm[0]["why"] and not px4["armed"], px4["events"]
    seen = [(s.arming_state, s.nav_state) for _, s in co.got["vehicle_status"]]
    assert (VS.ARMING_STATE_DISARMED, VS.NAVIGATION_STATE_DESCEND) in seen and seen[-1][0] == VS.ARMING_STATE_DISARMED
    handover = px4["own_flight"]["engagements"][0]["t_mission"]
    t, T, q = truth["t"], truth["T"], truth["q"]
    descent = (t > handover + 0.5) & (q[:, 2] > 0.2)
    assert descent.any() and np.all(T[descent].sum(axis=1) > 10.0)          # flown, not falling on idle motors
    assert disarm[0]["t_mission"] - handover >= LNDMC_TRIG_TIME_S + COM_DISARM_LAND_S   # after touchdown


# ---------------------------------------------------------------------- with tiltmrac fly over px4-dds
def fly_over_dds(tmp_path, domain, mission_s, faults=(), tilts="ax12"):
    """sitl --autopilot px4-dds and fly with [autopilot] link = "px4-dds" on loopback, the tilts over the
    AX-12A bus or (tilts="px4") as ActuatorServos through PX4; (sitl summary, sitl's exit code, fly's
    exit code, fly's last stdout line)."""
    mocap = free_port()
    sitl = subprocess.Popen(
        [sys.executable, "-m", "tiltmrac.runtime.cli", "sitl", SCENARIO, "--duration", str(mission_s + 15),
         "--autopilot", "px4-dds", "--px4-version", DEFAULT_PX4_VERSION, "--dds-domain", str(domain),
         "--mocap", f"udpout:127.0.0.1:{mocap}", "--servo-link", str(tmp_path / "servos"), "--tilts", tilts,
         *[a for f in faults for a in ("--fault", f)]],
        stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert "servos on" in sitl.stdout.readline()
        fly = subprocess.run(
            [sys.executable, "-m", "tiltmrac.runtime.cli", "fly", "configs/fly_sitl.toml", "--out", str(tmp_path / "run"),
             "--set", 'autopilot.link="px4-dds"', "--set", f'autopilot.px4_version="{DEFAULT_PX4_VERSION}"',
             "--set", f"autopilot.dds_domain={domain}", "--set", f'mocap.url="udpin:127.0.0.1:{mocap}"',
             "--set", f'servos.port="{tmp_path / "servos"}"', "--set", f"duration_s={mission_s}",
             "--set", f'servos.link="{"px4" if tilts == "px4" else "dynamixel"}"'],
            stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=mission_s + 60)
        out, err = sitl.communicate(timeout=mission_s + 30)
    finally:
        if sitl.poll() is None:
            sitl.kill()
            sitl.communicate()
    lines = [json.loads(x[6:]) for x in out.splitlines() if x.startswith("sitl: {")]
    assert lines, err[-2000:]
    return lines[-1], sitl.returncode, fly.returncode, (fly.stdout.strip().splitlines() or [""])[-1] + fly.stderr[-1500:]


def test_fly_over_px4_dds_flies_an_8_s_mission_and_lands(tmp_path, dds_domain):
    """The handshake, 8 s of the README mission over DDS, the landing, the disarm and NaN at the end;
    the tilts as ActuatorServos through PX4 (over the AX-12A bus the README's DDS flight flies them:
    tests/test_px4_dds_e2e.py)."""
    tilts = "px4"
    summary, sitl_code, fly_code, fly_says = fly_over_dds(tmp_path, dds_domain, 8.0, tilts=tilts)
    assert fly_code == ExitCode.OK and "mission completed and landed" in fly_says, fly_says
    assert sitl_code == ExitCode.OK and summary["outcome"] == "landed", summary
    px4 = summary["px4"]
    assert [e["event"] for e in px4["events"]] == ["entered offboard", "armed", "disarmed"], px4["events"]
    assert px4["events"][-1]["forced"] is False and not px4["armed"]          # a disarm PX4 allows: on the ground
    assert px4["received"]["actuator_motors"] > 8.0 * 140 and px4["visual_odometry"] > 8.0 * 100
    assert px4["received"]["actuator_motors_all_nan"] >= 1                     # fly's stop: disarmed motors
    assert px4["dropped"].get("motors_not_offboard", 0) == 0
    assert (px4["received"].get("actuator_servos", 0) > 8.0 * 140) == (tilts == "px4")

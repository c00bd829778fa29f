"""``tiltmrac sitl --autopilot px4-dds`` + ``tiltmrac fly`` with ``[autopilot] link = "px4-dds"``, end to end.

The SITL vehicle's virtual PX4 (runtime/sitl/px4_dds.py) on its own process behind the uXRCE-DDS
topics, the companion's px4-dds link (runtime/flight/px4_dds.py) in this one; DDS on loopback only
(tests/conftest.py sets CYCLONEDDS_URI, both processes use it) on this test's own domain. The
whole README mission, then the two faults of the DDS link, each ending in its documented failsafe.
"""
import json
import socket
import subprocess
import sys
from pathlib import Path

import pytest

from tiltmrac.runtime.core.exit_codes import ExitCode
from tiltmrac.runtime.flight import app

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = str(ROOT / "scenarios" / "paper_cart.toml")
CONFIG = str(ROOT / "configs" / "fly_sitl.toml")
VERSION = "1.16"                  # a versioned release: vehicle_status_v1
pytestmark = pytest.mark.filterwarnings("ignore::tiltmrac.runtime.params.ParameterWarning")


def free_port():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def fly_dds(tmp_path, domain, duration, faults=(), mission_s=None, state_rate_hz=None):
    """sitl (px4-dds, `duration` s, faults; state_rate_hz: the firmware's rate_limit on the state topics)
    in a subprocess and fly in this one; (fly's summary, fly's events, sitl's summary)."""
    mocap, link = free_port(), str(tmp_path / "servos")
    cmd = [sys.executable, "-m", "tiltmrac.runtime.cli", "sitl", SCENARIO, "--duration", str(duration),
           "--autopilot", "px4-dds", "--px4-version", VERSION, "--dds-domain", str(domain),
           "--mocap", f"udpout:127.0.0.1:{mocap}", "--servo-link", link]
    for f in faults:
        cmd += ["--fault", f]
    if state_rate_hz is not None:
        cmd += ["--state-rate-hz", str(state_rate_hz)]
    sitl = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert "servos on" in sitl.stdout.readline()
        overrides = ['autopilot.link="px4-dds"', f'autopilot.px4_version="{VERSION}"', f"autopilot.dds_domain={domain}",
                     f'mocap.url="udpin:127.0.0.1:{mocap}"', f'servos.port="{link}"']
        if mission_s is not None:
            overrides.append(f"duration_s={mission_s}")
        summary = app.fly(CONFIG, overrides, out=tmp_path / "run", print_fn=lambda *a: None)
        out, err = sitl.communicate(timeout=duration + 30)
    finally:
        if sitl.poll() is None:
            sitl.kill()
            sitl.communicate()
    events = [json.loads(x) for x in (tmp_path / "run" / "events.jsonl").read_text().splitlines()]
    lines = [json.loads(x[6:]) for x in out.splitlines() if x.startswith("sitl: {")]
    assert lines, err[-2000:]
    return summary, events, lines[-1]


def test_the_readme_mission_flies_over_dds_and_ends_disarmed(tmp_path, dds_domain):
    """The README's DDS flight, PX4's state topics at the loop's rate: the whole 30 s mission through the
    rope's jerk, the landing, and PX4 disarmed at the end. benchmarks/link_flight_study.py: 6 of 6 such
    flights completed, 3 of them with stress-ng --cpu 2 running (BENCHMARKS.md, docs/px4-dds.md)."""
    summary, events, sitl = fly_dds(tmp_path, dds_domain, duration=50.0, state_rate_hz=150)
    assert summary["outcome"] == "OK" and summary["failsafe_bits"] == 0
    m = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert m["completed"] and all(m[k] is not None for k in ("pos_err_L2", "e_L2", "h_min"))
    px4 = sitl["px4"]
    assert [e["event"] for e in px4["events"]][:2] == ["entered offboard", "armed"]
    assert px4["events"][-1]["event"] == "disarmed" and not px4["armed"]          # fly disarmed it at the end
    assert px4["received"]["actuator_motors"] >= 0.9 * summary["cycles"]
    assert px4["visual_odometry"] > 0                                          # the mocap reached PX4
    timing = [e for e in events if e["kind"] == "loop_timing"][-1]
    # cycles start on VehicleAttitude: 98-99 % of them on a machine loaded by stress-ng --cpu 2, once
    # Cyclone's data-path threads run at the loop's priority; a late sample starts a cycle on its timer
    assert timing["synced_cycles"] > 0.75 * summary["cycles"], timing


@pytest.mark.parametrize("fault,cause,px4_flies", [("offboard-loss@6", "OFFBOARD_LOST", "AUTO_LAND"),
                                                   ("dds-stall@6:0.5", "ATTITUDE_STALE", None)])
def test_a_dds_fault_ends_in_its_failsafe(tmp_path, dds_domain, fault, cause, px4_flies):
    """Each fault ends in fly's failsafe, which hands the vehicle to PX4 and watches it (runner.py's
    handed_over). After offboard-loss PX4 flies its own failsafe (AUTO_LAND: fly forwarded the mocap)
    with the stand-in for its controllers; after the stall fly stops its OffboardControlMode stream, and
    whether PX4 takes over (COM_OF_LOSS_T later) before the vehicle is down varies. Either way the SITL
    vehicle crashes, since the stand-in, the paper's PD baseline with the tilts locked, does not hold this
    vehicle (docs/sitl-px4-dds.md), and fly's watch says so from the measurements: CRASHED, never a
    landing."""
    summary, events, sitl = fly_dds(tmp_path, dds_domain, duration=15.0, faults=[fault], mission_s=10.0)
    failsafes = [e["cause"] for e in events if e["kind"] == "failsafe"]
    assert failsafes[0] == cause and set(failsafes) <= {cause, "MOCAP_STALE"}, failsafes
    assert summary["outcome"] == ExitCode.CRASHED.name and summary["final_mode"] == "done"
    handover = [e for e in events if e["kind"] == "handover"]
    assert len(handover) == 1 and handover[0]["cause"] == cause
    done = [e for e in events if e["kind"] == "mode" and e["new"] == "done"]
    assert done and done[0]["reason"] in ("autopilot_touchdown_too_fast", "mocap_stale"), done
    own = sitl["px4"]["own_flight"]
    if px4_flies:
        left = [e for e in sitl["px4"]["events"] if e["event"] == "left offboard"]
        assert len(left) == 1 and left[0]["nav_state"] == px4_flies and "COM_OF_LOSS_T" in left[0]["why"], left
        assert 6.0 + 0.9 <= left[0]["t_mission"] <= 6.0 + 1.2, left             # COM_OF_LOSS_T = 1 s after
        assert own["engagements"][0]["nav_state"] == px4_flies and own["steps"] > 50, own
        assert abs(own["engagements"][0]["t_mission"] - left[0]["t_mission"]) <= 0.05, own
        assert sitl["flown_by"] in ("PX4 AUTO_LAND", "PX4 DESCEND"), sitl    # DESCEND once fly's mocap ends
    assert own["law"] == "pd" and own["alloc"] == "locked" and sitl["outcome"] == "crashed"

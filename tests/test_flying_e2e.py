"""``tiltmrac sitl`` + ``tiltmrac fly`` end to end, through the real protocol stacks on loopback.

The SITL vehicle runs as its own process (the simulator's plant in real time behind a
virtual autopilot, a virtual ground station and four virtual AX-12A on a pseudo-terminal);
the companion runtime flies it through pymavlink and the unmodified dynamixel-sdk. Every
test is bounded in wall time (the subprocess is killed at its deadline).
"""
import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from tiltmrac.runtime.core.logio import read_run
from tiltmrac.runtime.core.metrics import metrics
from tiltmrac.runtime.flight import app
from tiltmrac.runtime.mission.scenario import load
from tiltmrac.runtime.sim.flight import fly as simulate

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = str(ROOT / "scenarios" / "paper_cart.toml")
CONFIG = str(ROOT / "configs" / "fly_sitl.toml")
pytestmark = pytest.mark.filterwarnings("ignore::tiltmrac.runtime.params.ParameterWarning")


def free_port():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Sitl:
    """tiltmrac sitl in a subprocess on fresh ports and a fresh pty link."""

    def __init__(self, tmp, duration, faults=(), overrides=(), signing_key=None, serial=False):
        self.ap_port, self.mc_port = free_port(), free_port()
        self.link = str(tmp / "servos")
        self.truth = str(tmp / "truth.npz")
        self.serial = str(tmp / "autopilot") if serial else None    # the autopilot's port: a pty linked here
        ap_url = f"pty:{self.serial}" if serial else f"udpout:127.0.0.1:{self.ap_port}"
        cmd = [sys.executable, "-m", "tiltmrac.runtime.cli", "sitl", SCENARIO, "--duration", str(duration),
               "--autopilot", ap_url, "--mocap", f"udpout:127.0.0.1:{self.mc_port}",
               "--servo-link", self.link, "--truth", self.truth]
        for f in faults:
            cmd += ["--fault", f]
        for o in overrides:
            cmd += ["--set", o]
        if signing_key:
            cmd += ["--signing-key", signing_key]
        self.proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                     text=True)
        self.deadline = time.monotonic() + duration + 30.0
        line = self.proc.stdout.readline()
        assert "servos on" in line, (line, self.proc.stderr.read() if self.proc.poll() is not None else "")
        if serial:
            line = self.proc.stdout.readline()
            assert "autopilot's serial port at" in line, line

    def fly_overrides(self, law="crmrac", duration_s=None):
        ap_url = f"serial:{self.serial}" if self.serial else f"udpin:127.0.0.1:{self.ap_port}"
        out = [f'autopilot.url="{ap_url}"', f'mocap.url="udpin:127.0.0.1:{self.mc_port}"',
               f'servos.port="{self.link}"', f'law="{law}"']
        if duration_s is not None:
            out.append(f"duration_s={duration_s}")
        return out

    def finish(self):
        try:
            out, err = self.proc.communicate(timeout=max(1.0, self.deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            self.proc.kill()
            out, err = self.proc.communicate()
            pytest.fail(f"sitl did not finish in time; stderr: {err[-2000:]}")
        summary = [json.loads(line[6:]) for line in out.splitlines() if line.startswith("sitl: {")]
        assert summary, err[-2000:]
        return summary[-1], dict(np.load(self.truth)) if os.path.exists(self.truth) else None

    def kill(self):
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGKILL)
            self.proc.communicate()


@pytest.fixture
def sitl_factory(tmp_path):
    made = []

    def make(duration, **kw):
        s = Sitl(tmp_path, duration, **kw)
        made.append(s)
        return s
    yield make
    for s in made:
        s.kill()


def flying_rows(columns):
    """Mask of the rows logged while the mission flew (mode 2)."""
    return columns["mode"] == 2


def norms(t, x):
    """(L2 by the trapezoidal rule, Linf) of samples x (N,) or (N, k) at times t (N,)."""
    n = np.linalg.norm(np.atleast_2d(x.T).T, axis=1) if x.ndim > 1 else np.abs(x)
    return float(np.sqrt(np.trapezoid(n * n, t))), float(n.max())


def test_sitl_and_fly_agree_with_simulate(sitl_factory, tmp_path):
    """16 s of the paper mission (hover, the 2 m move with the rope going taut at ~10.1 s, the error's
    peak near 12 s), then the landing, flown through the protocol stacks in real time.

    What agrees, and the tolerances, from four SITL runs beside five simulated seeds:
    * the position error's L2 over the 16 s within 30 % of `tiltmrac simulate` (SITL runs: -20 % to
      +18 %; simulated seeds spread by 5 %). In hover the SITL wanders more (L2 over 0-10 s 1.6-1.7x
      the simulator's, consistently): its clock and the vehicle's are not synchronized, so a mocap
      sample or a command waits up to a period, and its tilt feedback reads one servo per cycle
      (37.5 Hz each) where the simulator reads all four at 150 Hz. After the rope's jerk the rope
      either stays taut (error peak 0.41-0.49 m, as simulated) or snaps slack once and the cart
      coasts (0.29 m, with 12 deg of pitch): the extra latency tips that either way, so the peak
      and the pitch are bounded here, not matched;
    * the rope goes taut within 0.25 s of the simulated time (runs: 10.09-10.19 s against 10.13 s);
    * h stays positive; the mission completes and lands; the loop runs at 150 Hz within 3 %."""
    sitl = sitl_factory(24.0)
    out = tmp_path / "flight"
    summary = app.fly(CONFIG, sitl.fly_overrides(duration_s=16.0), out=str(out), print_fn=lambda *a: None)
    sitl_summary, truth = sitl.finish()
    log, _ = read_run(out)
    c = {**log.columns, **log.extra}
    fl = flying_rows(c)
    assert fl.sum() > 16.0 * 150 * 0.95
    t = c["t"][fl]
    pos = np.column_stack([c[f"q_{a}"] - c[f"q_ref_{a}"] for a in "xyz"])[fl]
    pos_L2, pos_Linf = norms(t, pos)
    _, pitch_Linf = norms(t, np.degrees(c["q_theta"][fl]))
    m_sim = metrics(simulate(load(SCENARIO, ["duration_s=16"]), "crmrac"), 10.0)
    assert pos_L2 == pytest.approx(m_sim["pos_err_L2"], rel=0.30)
    assert pos_Linf < 0.6 and pitch_Linf < 15.0
    assert np.all(c["h"][fl] > 0)
    taut = truth["t"][np.argmax(truth["rope_tension"] > 0)]
    assert taut == pytest.approx(m_sim["t_taut_s"], abs=0.25)
    assert summary["final_mode"] == "done" and summary["failsafe_bits"] == 0
    assert 145.0 < summary["rate_hz"] < 155.0
    assert sitl_summary["failure"] is None


def read_events(out):
    return [json.loads(x) for x in (Path(out) / "events.jsonl").read_text().splitlines()]


def end_reason(events):
    """The reason of the last mode change to done ('landed', 'landing unconfirmed', a failsafe's cause)."""
    return [e for e in events if e["kind"] == "mode" and e["new"] == "done"][-1].get("reason")


def assert_completed_through_the_jerk(summary, sitl_summary, truth, c, duration_s):
    """The mission flown to its end and landed (a measured touch-down), the plant never crashed,
    the rope went taut (~10.1 s) while the vehicle flew, h stayed positive, the loop near 150 Hz."""
    assert summary["final_mode"] == "done" and summary["failsafe_bits"] == 0
    assert sitl_summary["failure"] is None
    fl = flying_rows(c)
    assert c["t"][fl][-1] > duration_s - 0.1
    assert np.all(c["h"][fl] > 0)
    taut = truth["t"][np.argmax(truth["rope_tension"] > 0)]
    assert 9.8 < taut < 10.5
    assert 140.0 < summary["rate_hz"] < 155.0


def test_mocap_drop_with_the_rope_taut_recovers_and_lands_on_fresh_data(sitl_factory, tmp_path):
    """0.3 s without ODOMETRY at t = 12.5 s, the rope taut and pulling the cart: MOCAP_STALE, a blind
    phase on the held position; once motion capture is fresh again for MOCAP_FRESH_SAMPLES samples
    the vehicle lands from its measured position and the touch-down is measured (not a timer's:
    before, the held z stayed 1.000 while the flight was declared landed). Every cycle is logged."""
    sitl = sitl_factory(26.0, faults=["mocap-drop@12.5:0.3"])
    out = tmp_path / "flight"
    summary = app.fly(CONFIG, sitl.fly_overrides(duration_s=16.0), out=str(out), print_fn=lambda *a: None)
    sitl_summary, truth = sitl.finish()
    log, _ = read_run(out)
    c = {**log.columns, **log.extra}
    first = np.argmax(c["failsafe"] & 1 > 0)
    assert 12.5 < c["t"][first] < 12.8
    assert np.all(np.diff(c["t"][c["mode"] >= 2]) > 0)        # every cycle logged, in order, before and after
    events = read_events(out)
    trip = [e for e in events if e.get("cause") == "MOCAP_STALE"]
    back = [e for e in events if e["kind"] == "mocap_recovered"]
    assert len(trip) == 1 and len(back) == 1
    assert 0.2 < back[0]["t"] - trip[0]["t"] < 0.5              # the drop, less the timeout, plus N fresh samples
    blind = (truth["t"] >= trip[0]["t"]) & (truth["t"] <= back[0]["t"])
    assert truth["t"][np.argmax(truth["rope_tension"] > 0)] < trip[0]["t"]      # taut before the drop ...
    assert truth["rope_tension"][blind].max() > 0                              # ... and pulling while blind
    after = c["t"] > back[0]["t"]
    assert np.all(c["mode"][after] >= 4)                       # failsafe landing, then done: no resumed mission
    assert np.all(np.isfinite(c["q_z"][after & (c["mode"] == 4)]))
    pitch = np.degrees(np.abs(truth["q"][(truth["t"] > 10.0) & (truth["t"] < c["t"][-1]), 4]))
    assert pitch.max() < 30.0
    controlled = (c["mode"] >= 2) & (c["mode"] <= 4)
    assert sitl_summary["failure"] is None and np.all(c["h"][controlled] > 0)
    assert summary["final_mode"] == "done" and summary["failsafe_bits"] == 1
    assert end_reason(events) == "landed"
    assert c["q_z"][-2] < 0.1 + 0.0                             # measured on the ground (ground_z_m = 0)


def test_full_readme_mission_through_the_rope_jerk(sitl_factory, tmp_path):
    """The README's flight as written (30 s of the mission, then the landing) through the rope's
    jerk at ~10.1 s: it completes, lands on a measured touch-down, and its metrics are numbers.
    (sitl gets 50 s, not the README's 40: its clock starts before fly's.)"""
    sitl = sitl_factory(50.0)
    out = tmp_path / "flight"
    summary = app.fly(CONFIG, sitl.fly_overrides(), out=str(out), print_fn=lambda *a: None)
    sitl_summary, truth = sitl.finish()
    log, _ = read_run(out)
    c = {**log.columns, **log.extra}
    assert_completed_through_the_jerk(summary, sitl_summary, truth, c, 30.0)
    assert end_reason(read_events(out)) == "landed"
    m = json.loads((out / "metrics.json").read_text())
    # t_taut_s stays null: the companion has no rope sensor (docs/flying.md, "Metrics of a flight");
    # the rope's jerk is checked on the plant's truth above
    norms_and_extremes = [k for k in m if k.endswith(("_L2", "_Linf", "_L2_deg", "_Linf_deg")) or k == "h_min"]
    assert "pos_err_L2" in norms_and_extremes
    nulls = sorted(k for k in norms_and_extremes if m[k] is None)
    assert not nulls, f"null metrics of a completed flight: {nulls}"


@pytest.fixture
def stress_ng():
    """stress-ng from Debian (tools/ensure-stress-ng.sh installs it); skips, saying why, if it cannot."""
    setup = subprocess.run(["bash", str(ROOT / "tools" / "ensure-stress-ng.sh")], capture_output=True, text=True,
                           timeout=600)
    if setup.returncode != 0:
        pytest.skip(f"stress-ng is missing and could not be installed: {setup.stderr.strip()[-400:]}")
    procs = []

    def start(cpus, seconds):
        p = subprocess.Popen([setup.stdout.strip(), "--cpu", str(cpus), "--timeout", f"{int(seconds)}s", "--quiet"],
                             stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        procs.append(p)
        return p
    yield start
    for p in procs:
        if p.poll() is None:
            p.kill()
        p.wait()


def test_flight_under_one_core_of_cpu_load(sitl_factory, stress_ng, tmp_path):
    """With `stress-ng --cpu 1` busy for the whole flight (bounded by its own --timeout), 14 s of the
    mission through the rope's jerk complete and land: the loop and the plant ask for real-time
    priority and the plant catches up late wake-ups (docs/flying.md, "Real time under load")."""
    load = stress_ng(1, 40)
    time.sleep(0.5)
    sitl = sitl_factory(24.0)
    out = tmp_path / "flight"
    summary = app.fly(CONFIG, sitl.fly_overrides(duration_s=14.0), out=str(out), print_fn=lambda *a: None)
    sitl_summary, truth = sitl.finish()
    assert load.poll() is None                                  # the load was on until the end
    log, _ = read_run(out)
    c = {**log.columns, **log.extra}
    assert_completed_through_the_jerk(summary, sitl_summary, truth, c, 14.0)
    assert end_reason(read_events(out)) == "landed"
    assert sitl_summary["timing"]["lost_periods"] == 0


def test_servo_overload_and_corrupt_bytes(sitl_factory, tmp_path):
    """Garbled bytes on the servo line are survived; an overload bit on servo 2 starts a landing."""
    sitl = sitl_factory(14.0, faults=["servo-corrupt@2.0:6", "servo-overload@4.0:2"])
    out = tmp_path / "flight"
    summary = app.fly(CONFIG, sitl.fly_overrides(duration_s=8.0), out=str(out), print_fn=lambda *a: None)
    sitl.finish()
    log, _ = read_run(out)
    c = {**log.columns, **log.extra}
    assert summary["failsafe_bits"] == 8
    first = np.argmax(c["failsafe"] & 8 > 0)
    assert 3.9 < c["t"][first] < 5.0
    assert c["servo_error"][first] & 0x20


def test_autopilot_link_closed_mid_flight(sitl_factory, tmp_path):
    """The autopilot's socket closes at t = 3 s: HEARTBEAT_LOST or ATTITUDE_STALE, the loop ends, no crash,
    the log keeps every row up to the fault."""
    sitl = sitl_factory(10.0, faults=["autopilot-close@3.0"])
    out = tmp_path / "flight"
    summary = app.fly(CONFIG, sitl.fly_overrides(duration_s=8.0), out=str(out), print_fn=lambda *a: None)
    sitl.finish()
    log, _ = read_run(out)
    c = {**log.columns, **log.extra}
    assert summary["failsafe_bits"] & (2 | 4) and summary["final_mode"] == "done"
    assert 3.0 < c["t"][c["mode"] >= 1][-1] < 4.0
    assert not log.completed


def test_a_flight_over_the_autopilots_serial_port(sitl_factory, tmp_path):
    """PX4 <= 1.13 over USB: the SITL's autopilot on a pty (pty:PATH), fly on serial:PATH at 921600 baud.
    10 s of the mission (take-off and hover) complete and land, at the loop's rate, with nothing rejected."""
    sitl = sitl_factory(16.0, serial=True)
    out = tmp_path / "flight"
    summary = app.fly(CONFIG, sitl.fly_overrides(duration_s=10.0), out=str(out), print_fn=lambda *a: None)
    sitl_summary, _ = sitl.finish()
    log, _ = read_run(out)
    c = {**log.columns, **log.extra}
    fl = flying_rows(c)
    assert fl.sum() > 10.0 * 150 * 0.95
    pos = np.column_stack([c[f"q_{a}"] - c[f"q_ref_{a}"] for a in "xyz"])[fl]
    assert norms(c["t"][fl], pos)[1] < 0.3
    assert summary["final_mode"] == "done" and summary["failsafe_bits"] == 0 and log.completed
    assert 145.0 < summary["rate_hz"] < 155.0
    assert sitl_summary["outcome"] == "landed"
    assert summary["rejected_packets"] == 0, summary["rejected"]


def test_signed_links_ignore_and_log_unsigned_and_foreign_packets(sitl_factory, tmp_path):
    """With signing required, an unsigned HEARTBEAT and a correctly signed ATTITUDE from a foreign system
    id, both sent to the companion's autopilot port mid-flight, are ignored (the flight goes on, no
    failsafe) and logged in events.jsonl with their reasons."""
    import threading

    from pymavlink.dialects.v20 import common as mavlink2

    from tiltmrac.runtime.link.mavlink_link import open_link

    key = tmp_path / "key.bin"
    key.write_bytes(os.urandom(32))
    key.chmod(0o600)
    sitl = Sitl(tmp_path, 10.0, signing_key=str(key))
    try:
        out = tmp_path / "flight"
        overrides = sitl.fly_overrides(duration_s=4.0) + [f'security.signing_key="{key}"',
                                                           "security.require_signing=true"]

        def rogue():
            time.sleep(2.0)
            mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)      # the autopilot's ids, unsigned
            buf = mav.heartbeat_encode(2, 12, 0, 0, 4).pack(mav)
            with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
                for _ in range(5):
                    s.sendto(buf, ("127.0.0.1", sitl.ap_port))
            foreign = open_link(f"udpout:127.0.0.1:{sitl.ap_port}", source_system=77, source_component=1,
                                allowed=[(245, 191)], signing_key=str(key))
            for _ in range(5):
                foreign.send(foreign.mav.attitude_encode(0, 3.0, 3.0, 3.0, 0.0, 0.0, 0.0))
            foreign.close()

        thread = threading.Thread(target=rogue, daemon=True)
        thread.start()
        summary = app.fly(CONFIG, overrides, out=str(out), print_fn=lambda *a: None)
        thread.join(5.0)
        sitl.finish()
    finally:
        sitl.kill()
    events = [json.loads(x) for x in (out / "events.jsonl").read_text().splitlines()]
    reasons = {e["reason"] for e in events if e["kind"] == "rejected"}
    assert {"unsigned", "foreign_source"} <= reasons, reasons
    assert summary["failsafe_bits"] == 0 and summary["final_mode"] == "done"
    assert summary["rejected_packets"] >= 10

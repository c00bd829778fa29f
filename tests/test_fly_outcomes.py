"""Outcomes of ``tiltmrac fly`` and ``tiltmrac sitl`` told truthfully (docs/flying.md, Exit codes).

fly: OK only for a mission flown to its end and a landing confirmed by measurements;
FAILSAFE_LANDED, CRASHED, LINK_FAILED otherwise (on fake links and a fake clock). sitl: a crash
at touchdown is a failure and exits CRASHED. Corrupt bytes on the servo bus leave an event.
One end-to-end flight ends by a failsafe and exits FAILSAFE_LANDED.
"""
import math
import time
from types import SimpleNamespace

import numpy as np
import pytest
from test_runner import CONFIG, FakeAutopilot, FakeMocap, FakeServos, Recorder, fly_for

from tiltmrac.runtime import cli
from tiltmrac.runtime.core.exit_codes import ExitCode
from tiltmrac.runtime.flight import app
from tiltmrac.runtime.flight.config import load_fly_config
from tiltmrac.runtime.flight.flightlog import EVENTS, read_events
from tiltmrac.runtime.flight.mocap import MocapSample
from tiltmrac.runtime.flight.runner import Runner
from tiltmrac.runtime.flight.servos import FAULTS, ServoBus, ServoBusError
from tiltmrac.runtime.mission.scenario import load
from tiltmrac.runtime.sitl import app as sitl_app
from tiltmrac.runtime.sitl.servos import VirtualServoBus

pytestmark = pytest.mark.filterwarnings("ignore::tiltmrac.runtime.params.ParameterWarning")


class TrackingMocap(FakeMocap):
    """Motion capture of a vehicle that follows the runner's position reference exactly."""

    def __init__(self):
        super().__init__()
        self.runner = None

    def update(self, now):
        if self.on:
            z = self.runner.ref.r[2] if self.runner.landing_from is not None else 1.0
            self.latest = MocapSample(now, int(now * 1e6), np.array([0.0, 0.0, z]), np.zeros(3))


class Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t

    def sleep(self, s):
        self.t += max(s, 0.0)


def make_runner(duration_s=1.0, clock=None):
    cfg = load_fly_config(CONFIG, [f"duration_s={duration_s}"])
    ap, mc, sv, rec = FakeAutopilot(), TrackingMocap(), FakeServos(), Recorder()
    kw = {} if clock is None else {"clock": clock, "sleep": clock.sleep}
    r = Runner(cfg, load(cfg[""]["mission"]), ap, mc, sv, rec, log_event=rec.event, **kw)
    mc.runner = r
    return r, ap, mc, sv


def at_end(r, t):
    """The runner's clock read as the loop ended at fake time t."""
    r.clock = lambda: t
    return app.outcome(r)


# ------------------------------------------------------------------ fly, on fake links
def test_completed_mission_with_a_measured_landing_is_ok():
    r, *_ = make_runner()
    t = fly_for(r, 6.0)
    code, text = at_end(r, t)
    assert r.mode == "done" and code is ExitCode.OK and text.startswith("mission completed and landed")


def test_the_landing_is_judged_as_the_loop_ended_not_after_its_cleanup():
    """A real loop (fake clock) that lands; then 0.2 s pass before the outcome is asked (the
    collector's full pass after the loop, measured 60-120 ms, or a slow log write) while the
    vehicle's links are quiet: still OK, judged on the samples as the loop ended."""
    clock = Clock()
    r, *_ = make_runner(clock=clock)
    r.run(8.0, priority=False)
    assert r.mode == "done" and r.ended_at == clock.t
    clock.t += 0.2
    code, text = app.outcome(r)
    assert code is ExitCode.OK, text


def test_failsafe_that_lands_is_failsafe_landed():
    r, ap, mc, sv = make_runner(duration_s=10.0)
    t = fly_for(r, 1.0)
    sv.errors[2] = 0x20                                          # overload: SERVO_ERROR, land
    t = fly_for(r, 5.0, t0=t)
    code, text = at_end(r, t)
    assert r.mode == "done" and code is ExitCode.FAILSAFE_LANDED and "SERVO_ERROR" in text


def test_motors_stopped_in_the_air_is_crashed():
    r, ap, mc, sv = make_runner(duration_s=10.0)
    t = fly_for(r, 1.0)
    ap.update = lambda now: None                                  # the autopilot goes silent at 1 m
    t = fly_for(r, 2.0, t0=t)
    code, text = at_end(r, t)
    assert r.mode == "done" and code is ExitCode.CRASHED and "1.00 m above the ground" in text


def test_blind_landing_that_measurements_cannot_confirm_is_crashed():
    r, ap, mc, sv = make_runner(duration_s=10.0)
    t = fly_for(r, 1.0)
    mc.on = False                                                 # MOCAP_STALE, and it never returns
    # the blind hold (0.5 s), the descent from 1 m at land_rate (3.3 s), then LAND_TIMEOUT_S (3 s)
    t = fly_for(r, 9.0, t0=t)
    code, text = at_end(r, t)
    assert r.mode == "done" and code is ExitCode.CRASHED and "no fresh motion capture" in text


def test_landing_on_its_side_is_crashed():
    r, ap, mc, sv = make_runner()
    t = fly_for(r, 3.0)
    ap.euler = np.array([0.0, math.radians(70.0), 0.0])          # at the ground, pitched 70 deg
    t = fly_for(r, 3.0, t0=t)
    code, text = at_end(r, t)
    assert code is ExitCode.CRASHED and "tilted 70 deg" in text


def test_links_that_never_come_up_end_the_wait_and_are_link_failed():
    clock = Clock()
    r, ap, mc, sv = make_runner(clock=clock)
    ap.update = lambda now: None                                  # no autopilot
    r.run(100.0, startup_s=2.0)
    assert r.mode == "idle" and 2.0 <= clock.t < 2.1              # gave up after the startup time
    code, text = app.outcome(r)
    assert code is ExitCode.LINK_FAILED and "autopilot never heard" in text


def test_cli_fly_returns_the_outcome_and_link_failed_for_servos(monkeypatch, capsys):
    args = cli._parser().parse_args(["fly", CONFIG])
    for name in ("OK", "FAILSAFE_LANDED", "CRASHED", "LINK_FAILED"):
        monkeypatch.setattr(app, "fly", lambda *a, name=name, **k: {"outcome": name})
        assert args.run(args) is ExitCode[name]

    def no_servos(*a, **k):
        raise ServoBusError("servo id 3 does not answer on /dev/null at 1000000 baud")
    monkeypatch.setattr(app, "fly", no_servos)
    assert args.run(args) is ExitCode.LINK_FAILED
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "servo id 3" in err and "Traceback" not in err


# ------------------------------------------------------------------ sitl touchdowns
def vehicle(z, v, pitch=0.0, failure=None, started=True):
    state = {"q": np.array([0.0, 0.0, z, 0.0, pitch, 0.0]), "u": np.r_[v, 0.0, 0.0, 0.0]}
    return SimpleNamespace(started=started, flight=SimpleNamespace(failure=failure, state=state))


def test_sitl_touchdown_tells_a_landing_from_a_crash():
    g = 9.81
    assert sitl_app.touchdown(vehicle(0.4, [0.0, 0.0, -3.0]), g) is None          # still in the air
    assert sitl_app.touchdown(vehicle(-0.1, [0.0, 0.0, -9.0], started=False), g) is None   # held on the stand
    landed = sitl_app.touchdown(vehicle(-0.001, [0.0, 0.0, -1.5]), g)
    assert landed["outcome"] == "landed" and landed["failure"] is None
    hard = sitl_app.touchdown(vehicle(-0.01, [0.0, 0.0, -4.4]), g)               # a fall from 1 m
    assert hard["outcome"] == "crashed" and "4.40 m/s" in hard["failure"]
    side = sitl_app.touchdown(vehicle(-0.01, [0.0, 0.0, -0.5], pitch=1.27), g)   # pitched 73 deg
    assert "73 deg" in sitl_app.touchdown(vehicle(-0.01, [0.0, 0.0, -0.5], pitch=1.27 - 4 * math.pi), g)["failure"]
    assert side["outcome"] == "crashed" and "73 deg" in side["failure"]
    gone = sitl_app.touchdown(vehicle(1.0, [0.0, 0.0, 0.0], failure="diverged"), g)
    assert gone["outcome"] == "crashed" and "diverged" in gone["failure"]
    assert sitl_app.exit_code(hard) is ExitCode.CRASHED and sitl_app.exit_code(landed) is ExitCode.OK
    assert sitl_app.exit_code({"outcome": "flying", "failure": None}) is ExitCode.OK


def test_cli_sitl_returns_crashed_for_a_crash(monkeypatch):
    args = cli._parser().parse_args(["sitl", "scenarios/paper_cart.toml"])
    monkeypatch.setattr(sitl_app, "run", lambda *a, **k: {"outcome": "crashed", "failure": "crashed: ..."})
    assert args.run(args) is ExitCode.CRASHED
    monkeypatch.setattr(sitl_app, "run", lambda *a, **k: {"outcome": "landed", "failure": None})
    assert args.run(args) is ExitCode.OK


# ------------------------------------------------------------------ servo bus faults
def test_corrupt_bytes_on_the_servo_bus_are_reported():
    virtual = VirtualServoBus().start()
    faults = []
    bus = ServoBus(virtual.port, 1_000_000, on_fault=lambda ident, what, text: faults.append((ident, what)))
    try:
        bus.open()
        for _ in range(4):
            bus.poll_positions()
        virtual.corrupt_next_reply(3)
        bus.poll_positions()
    finally:
        bus.close()
        virtual.stop()
    assert faults and faults[0][0] == 1 and faults[0][1] in ("corrupt", "timeout") and faults[0][1] in FAULTS


# ------------------------------------------------------------------ end to end
def test_failsafe_flight_exits_failsafe_landed(tmp_path, capsys):
    """sitl with garbled servo bytes at 2 s and an overload bit on servo 2 at 3 s; fly through the cli's
    own subcommand: SERVO_ERROR lands the vehicle, fly returns FAILSAFE_LANDED, its final line says so,
    the garbled bytes left a servo_fault event, and sitl saw a landing, not a crash."""
    from test_flying_e2e import Sitl

    sitl = Sitl(tmp_path, 20.0, faults=["servo-corrupt@2.0:6", "servo-overload@3.0:2"])
    try:
        out = tmp_path / "flight"
        argv = ["fly", CONFIG, "--out", str(out)] + sum((["--set", o] for o in sitl.fly_overrides(duration_s=8.0)), [])
        args = cli._parser().parse_args(argv)
        code = args.run(args)
        sitl_summary, _ = sitl.finish()
    finally:
        sitl.kill()
    last = (capsys.readouterr().out.strip().splitlines() or [""])[-1]
    assert code is ExitCode.FAILSAFE_LANDED, last
    assert last.startswith("fly: FAILSAFE_LANDED (exit 3): failsafe:SERVO_ERROR")
    events = read_events(out / EVENTS)
    assert any(e["kind"] == "servo_fault" and e["what"] in ("corrupt", "timeout") for e in events)
    assert sitl_summary["outcome"] == "landed" and sitl_summary["failure"] is None


def test_a_late_ping_reply_at_open_is_retried_not_a_traceback(monkeypatch):
    """The SDK's ping raises IndexError when a late reply to an earlier try answers its model read
    (seen on a loaded machine); open() retries instead of crashing."""
    from dynamixel_sdk import PacketHandler

    from tiltmrac.runtime.flight import servos

    calls = []

    class LateReply(type(PacketHandler(1.0))):
        def ping(self, port, dxl_id):
            calls.append(dxl_id)
            if len(calls) == 1:
                raise IndexError("list index out of range")
            return super().ping(port, dxl_id)

    monkeypatch.setattr(servos, "PacketHandler", lambda version: LateReply())
    virtual = VirtualServoBus().start()
    try:
        bus = ServoBus(virtual.port, 1_000_000).open()            # the SDK's 34 ms reply timeout: load-proof
        bus.close()
    finally:
        virtual.stop()
    assert calls[:2] == [1, 1] and set(calls) == {1, 2, 3, 4}


def test_slow_first_replies_at_open_are_waited_for_then_the_loop_uses_its_own_timeout(monkeypatch):
    """Every reply 15 ms late while the bus opens (a busy companion computer before the flight):
    open() waits for them (OPEN_LATENCY_MS), where the loop's 3 ms latency term (a reply timeout
    of about 8 ms) would have declared the servo missing; after open() the loop's reads use the
    configured latency_ms again."""
    from tiltmrac.runtime.flight import servos

    send = VirtualServoBus._send

    def late(self, reply):
        time.sleep(0.015)
        send(self, reply)
    monkeypatch.setattr(VirtualServoBus, "_send", late)
    virtual = VirtualServoBus().start()
    try:
        bus = ServoBus(virtual.port, 1_000_000, latency_ms=3.0).open()
        assert bus._port.latency_ms == 3.0 < servos.OPEN_LATENCY_MS
        bus.close()
    finally:
        virtual.stop()


# ------------------------------------------------------------------ opening the servo bus
class _Bus:
    """A ServoBus stand-in whose open() fails with the given errors, then opens."""

    def __init__(self, errors, port_name):
        self.errors, self.port_name = errors, port_name

    def open(self):
        if self.errors:
            raise self.errors.pop(0)
        return "opened"


def test_open_servos_waits_for_servos_that_do_not_answer_yet(tmp_path):
    """A bus still powering up (or tiltmrac sitl still starting) answers a moment later."""
    port = tmp_path / "servos"
    port.touch()
    errors = [ServoBusError("servo id 1 does not answer", silent=True) for _ in range(3)]
    assert app._open_servos(lambda: _Bus(errors, str(port)), deadline_s=5.0) == "opened"
    silent = [ServoBusError("servo id 1 does not answer", silent=True) for _ in range(100)]
    with pytest.raises(ServoBusError, match="does not answer"):
        app._open_servos(lambda: _Bus(silent, str(port)), deadline_s=0.3)
    assert len(silent) < 100


def test_open_servos_fails_at_once_on_a_port_that_cannot_be_opened(tmp_path):
    port = tmp_path / "servos"
    port.touch()
    errors = [ServoBusError("cannot open servo port"), ServoBusError("never reached")]
    with pytest.raises(ServoBusError, match="cannot open"):
        app._open_servos(lambda: _Bus(errors, str(port)), deadline_s=5.0)
    assert len(errors) == 1

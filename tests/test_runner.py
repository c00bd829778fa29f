"""The fly loop's state machine and failsafes, on fake links and a fake clock (no sockets, no waiting)."""
import math

import numpy as np
import pytest

from tiltmrac.runtime.flight.autopilot import AttitudeSample
from tiltmrac.runtime.flight.config import load_fly_config
from tiltmrac.runtime.flight.mocap import MocapSample
from tiltmrac.runtime.flight.runner import FAILSAFE, MODE, Runner
from tiltmrac.runtime.mission.scenario import load

CONFIG = "configs/fly_sitl.toml"
pytestmark = pytest.mark.filterwarnings("ignore::tiltmrac.runtime.params.ParameterWarning")


class FakeAutopilot:
    def __init__(self):
        self.attitude, self.t_hb, self.sent, self.euler = None, -math.inf, [], np.zeros(3)

    def update(self, now):
        self.attitude = AttitudeSample(now, self.euler.copy(), np.zeros(3), 0)
        self.t_hb = now

    def heartbeat_age(self, now):
        return now - self.t_hb

    def link_age(self, now):
        return now - self.t_hb

    def send_thrusts(self, T):
        assert np.all(np.isfinite(T))
        self.sent.append(np.array(T))


class FakeMocap:
    def __init__(self):
        self.latest, self.on = None, True
        self.position, self.velocity = np.array([0.0, 0.0, 1.0]), np.zeros(3)

    def update(self, now):
        if self.on:
            self.latest = MocapSample(now, int(now * 1e6), self.position.copy(), self.velocity.copy())


class FakeServos:
    def __init__(self):
        self.errors, self.comm_failures, self.goals = {i: 0 for i in range(1, 5)}, {i: 0 for i in range(1, 5)}, []

    def poll_positions(self):
        return np.zeros(4)

    def write_goals(self, alpha):
        assert np.all(np.isfinite(alpha))
        self.goals.append(np.array(alpha))


class Recorder:
    def __init__(self):
        self.rows, self.events = [], []

    def append(self, row):
        self.rows.append(row)

    def event(self, kind, **info):
        self.events.append((kind, info))


def runner(**overrides):
    cfg = load_fly_config(CONFIG, [f"{k}={v}" for k, v in overrides.items()])
    links = FakeAutopilot(), FakeMocap(), FakeServos()
    rec = Recorder()
    r = Runner(cfg, load(cfg[""]["mission"]), *links, rec, log_event=rec.event)
    return r, links, rec


def fly_for(r, seconds, t0=0.0, each=None):
    n = int(round(seconds / r.dt))
    for k in range(n):
        now = t0 + k * r.dt
        if each:
            each(now)
        r.cycle(now)
    return t0 + n * r.dt


def failsafes(rec):
    return [info["cause"] for kind, info in rec.events if kind == "failsafe"]


def follow_reference(r, mc):
    """A fake vehicle that tracks the runner's position reference exactly (for the landing's measurements)."""
    def each(now):
        if r.landing_from is not None:
            mc.position, mc.velocity = r.ref.r.copy(), r.ref.r_dot.copy()
    return each


def test_flies_the_mission_then_lands_and_stops():
    r, (ap, mc, sv), rec = runner(duration_s=1.0)
    fly_for(r, 6.0, each=follow_reference(r, mc))
    modes = [row["mode"] for row in rec.rows]
    assert modes[0] == MODE["armed"] and MODE["flying"] in modes and MODE["landing"] in modes
    assert r.mode == "done" and r.failsafe == 0 and r.landed_confirmed
    assert np.all(ap.sent[-1] == 0.0)                       # motors stopped after the landing


def test_stale_mocap_lands_blind_on_the_held_position():
    r, (ap, mc, sv), rec = runner(duration_s=10.0)
    t = fly_for(r, 1.0)
    mc.on = False
    fly_for(r, 1.0, t0=t)                                  # past the blind phase's hold (BLIND_HOLD_S)
    assert failsafes(rec) == ["MOCAP_STALE"] and r.mode == "failsafe"
    assert r.held_position is not None and r.ref.r_dot[2] < 0      # descending from where it was


def test_heartbeat_loss_stops_commanding():
    r, (ap, mc, sv), rec = runner(duration_s=10.0)
    t = fly_for(r, 1.0)
    ap.update = lambda now: None                           # the autopilot goes silent
    n_sent = len(ap.sent)
    fly_for(r, 2.0, t0=t)
    assert failsafes(rec)[0] in ("HEARTBEAT_LOST", "ATTITUDE_STALE") and r.mode == "done"
    assert len(ap.sent) <= n_sent + 16 and np.all(ap.sent[-1] == 0.0)


def test_servo_overload_bit_lands():
    r, (ap, mc, sv), rec = runner(duration_s=10.0)
    t = fly_for(r, 1.0)
    sv.errors[3] = 0x20                                     # overload
    fly_for(r, 0.1, t0=t)
    assert failsafes(rec) == ["SERVO_ERROR"] and r.mode == "failsafe" and r.failsafe == FAILSAFE["SERVO_ERROR"]


def test_controller_errors_land_and_never_reach_the_links():
    """A non-finite attitude makes every step an input error (TR_ERR_INPUT); after
    failsafe.controller_errors in a row the runtime lands; every command sent stayed finite."""
    r, (ap, mc, sv), rec = runner(duration_s=10.0)
    t = fly_for(r, 1.0)
    ap.euler = np.array([np.nan, 0.0, 0.0])
    fly_for(r, 0.2, t0=t)
    assert "CONTROLLER" in failsafes(rec) and r.mode == "failsafe"
    assert all(np.all(np.isfinite(T)) for T in ap.sent) and all(np.all(np.isfinite(a)) for a in sv.goals)


def test_every_cycle_is_logged_with_its_mode():
    r, _, rec = runner(duration_s=1.0)
    fly_for(r, 2.0)
    assert len(rec.rows) == 300
    assert all({"mode", "failsafe", "t", "status"} <= row.keys() for row in rec.rows)

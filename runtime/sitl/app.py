"""``tiltmrac sitl SCENARIO``: the software-in-the-loop vehicle as its own process (docs/flying.md).

Opens the virtual autopilot (MAVLink 2 over UDP to the companion's autopilot port), the
virtual ground station (ODOMETRY to its motion-capture port) and four virtual AX-12A on a
pseudo-terminal (linked at --servo-link), prints the pty path, then runs the scenario's
plant in real time (runtime/sitl/vehicle.py) for --duration seconds or until the vehicle
crashes, and writes the plant's truth to --truth (NPZ).

Faults for tests and rehearsals (``--fault KIND@T[:ARG]``, repeatable; T in s since the
companion's first thrust command, when the plant starts moving):
``mocap-drop@T:S`` (no ODOMETRY for S seconds from T), ``servo-corrupt@T:N`` (garble the
next N reply bytes of the servo bus), ``servo-overload@T:ID`` (servo ID reports the overload
bit), ``autopilot-close@T`` (the virtual autopilot's socket closes).
Nothing here imports sympy or casadi.
"""
from __future__ import annotations

import json
import sys
import time
import warnings

import numpy as np

from .. import params as _params
from ..sim.scenario import load as load_scenario

DEFAULTS = dict(autopilot="udpout:127.0.0.1:14550", mocap="udpout:127.0.0.1:14551",
                servo_link="/tmp/tiltmrac-servos")
#: The virtual devices' MAVLink identities (docs/flying.md) and whom they accept.
AUTOPILOT_ID, GROUND_ID, COMPANION_ID = (1, 1), (255, 190), (245, 191)


def parse_fault(text: str):
    """'kind@t[:arg]' -> (kind, t s, arg str or None); raises ValueError naming the text."""
    kinds = ("mocap-drop", "servo-corrupt", "servo-overload", "autopilot-close")
    try:
        kind, rest = text.split("@", 1)
        t, _, arg = rest.partition(":")
        if kind not in kinds:
            raise ValueError
        return kind, float(t), arg or None
    except ValueError:
        raise ValueError(f"--fault {text!r}: expected KIND@T[:ARG] with KIND one of {kinds}") from None


class Faults:
    """Scheduled faults applied to the virtual devices as the vehicle's clock passes them."""

    def __init__(self, faults, vehicle, autopilot, ground, servos):
        self.todo = sorted(faults, key=lambda f: f[1])
        self.vehicle, self.autopilot, self.ground, self.servos = vehicle, autopilot, ground, servos
        self.mocap_off_until = -1.0
        self.log = []

    def apply(self, t: float) -> None:
        while self.todo and self.todo[0][1] <= t:
            kind, at, arg = self.todo.pop(0)
            self.log.append({"t": t, "fault": kind, "arg": arg})
            if kind == "mocap-drop":
                self.mocap_off_until = t + float(arg or 0.3)
            elif kind == "servo-corrupt":
                self.servos.corrupt_next_reply(int(arg or 4))
            elif kind == "servo-overload":
                self.servos.set_error(int(arg or 1), 0x20)
            elif kind == "autopilot-close":
                self.vehicle.autopilot = _ClosedAutopilot(self.vehicle.autopilot, time.monotonic())
                self.autopilot.link.close()

    def mission_time(self) -> float:
        """s since the companion's first command (faults are scheduled on it); -1 before."""
        v = self.vehicle
        return v.t - v.t_start if v.started else -1.0

    def mocap_enabled(self, t: float) -> bool:
        return t >= self.mocap_off_until


class _ClosedAutopilot:
    """The autopilot after its link closed: it hears nothing, says nothing, and, as an autopilot
    whose offboard commands stop, keeps the last command until the vehicle's command timeout."""

    def __init__(self, closed, t_closed):
        self.controls, _ = closed.latest_controls(t_closed)
        self.t_closed = t_closed

    def latest_controls(self, now):
        return self.controls, now - self.t_closed

    def send_state(self, now, euler, omega):
        pass


class _GatedGround:
    """The ground station behind the mocap-drop fault."""

    def __init__(self, ground, faults, vehicle):
        self.ground, self.faults, self.vehicle = ground, faults, vehicle

    def send(self, now, t_usec, position, velocity):
        if self.faults.mocap_enabled(self.faults.mission_time()):
            self.ground.send(now, t_usec, position, velocity)


def run(scenario_path, *, overrides=(), duration=None, autopilot_url=DEFAULTS["autopilot"],
        mocap_url=DEFAULTS["mocap"], servo_link=DEFAULTS["servo_link"], truth=None, faults=(),
        signing_key=None, print_fn=print) -> dict:
    """Run the SITL vehicle; returns a summary (periods, failure, faults applied)."""
    from ..flight.mavlink_link import load_signing_key, open_link
    from .autopilot import VirtualAutopilot
    from .mocap import VirtualGroundStation
    from .servos import VirtualServoBus
    from .vehicle import SitlVehicle

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", _params.ParameterWarning)
        scenario = load_scenario(scenario_path, overrides)
    key = load_signing_key(signing_key) if signing_key else None
    ap_link = open_link(autopilot_url, source_system=AUTOPILOT_ID[0], source_component=AUTOPILOT_ID[1],
                        allowed=[COMPANION_ID], signing_key=key)
    gs_link = open_link(mocap_url, source_system=GROUND_ID[0], source_component=GROUND_ID[1],
                        allowed=[COMPANION_ID], signing_key=key)
    servos = VirtualServoBus().start(link=servo_link)
    autopilot, ground = VirtualAutopilot(ap_link), VirtualGroundStation(gs_link)
    print_fn(f"sitl: servos on {servos.port}" + (f" (linked at {servo_link})" if servo_link else ""), flush=True)
    try:
        vehicle = SitlVehicle(scenario, autopilot, ground, servos)
        plan = Faults([parse_fault(f) if isinstance(f, str) else f for f in faults], vehicle, autopilot,
                      ground, servos)
        vehicle.ground = _GatedGround(ground, plan, vehicle)
        periods = _loop(vehicle, plan, scenario.duration_s if duration is None else duration)
        summary = {"periods": periods, "failure": vehicle.flight.failure, "faults": plan.log,
                   "t_end": vehicle.t, "timing": vehicle.timing}
        if truth:
            np.savez(truth, **vehicle.truth_arrays())
        print_fn("sitl: " + json.dumps(summary), flush=True)
        return summary
    finally:
        servos.stop()
        for link in (ap_link, gs_link):
            try:
                link.close()
            except Exception:
                pass


def _loop(vehicle, plan, duration):
    """Real-time periods of the vehicle with the fault plan (the vehicle's own clock, which
    catches up late wake-ups: runtime/sitl/vehicle.py); returns the number of periods run."""
    def faults():
        if vehicle.started:
            plan.apply(plan.mission_time())
    return vehicle.run(duration, before_step=faults)


if __name__ == "__main__":
    sys.exit(run(sys.argv[1]) is None)

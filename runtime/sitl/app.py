"""``tiltmrac sitl SCENARIO``: the software-in-the-loop vehicle as its own process (docs/flying.md).

Opens the virtual autopilot (MAVLink 2 over UDP to the companion's autopilot port, or with
``--autopilot px4-dds`` a virtual PX4 on the uXRCE-DDS topics: runtime/sitl/px4_dds.py,
docs/sitl-px4-dds.md), the virtual ground station (ODOMETRY to its motion-capture port) and four virtual AX-12A on a
pseudo-terminal (linked at --servo-link), prints the pty path, then runs the scenario's
plant in real time (runtime/sitl/vehicle.py) for --duration seconds or until the vehicle
touches the ground, and writes the plant's truth to --truth (NPZ).

Touchdown (``touchdown``): the ground is the simulator's, z = 0 (tr_sim.c ends a run
there). The vehicle has landed when it reaches it no faster than a drop from the height
at which ``tiltmrac fly`` confirms a landing (sqrt(2 g LANDED_HEIGHT_M), 2.4 m/s) and
tilted LANDED_TILT_RAD at most (body z from the vertical); otherwise it crashed, as it
did when the plant diverged. The run ends at a crash, or AFTER_TOUCHDOWN_S after a landing, reporting the vehicle at rest on the ground meanwhile (the plant models no ground contact). The final line
``sitl: {...}`` holds ``outcome`` ("landed", "crashed", or "flying" / "held" when the
duration ended first) and ``failure`` (null unless crashed); ``exit_code`` maps it:
CRASHED for a crash, OK otherwise.

Faults for tests and rehearsals (``--fault KIND@T[:ARG]``, repeatable; T in s since the
companion's first thrust command, when the plant starts moving):
``mocap-drop@T:S`` (no ODOMETRY for S seconds from T), ``servo-corrupt@T:N`` (garble the
next N reply bytes of the servo bus), ``servo-overload@T:ID`` (servo ID reports the overload
bit), ``autopilot-close@T`` (the virtual autopilot's socket closes; MAVLink only);
with ``--autopilot px4-dds``: ``offboard-loss@T`` (the vehicle stops hearing OffboardControlMode,
as if the companion's stream died: PX4's offboard-loss failsafe after COM_OF_LOSS_T) and
``dds-stall@T:S`` (no DDS traffic either way for S seconds, a stalled agent or serial link).
Nothing here imports sympy or casadi.
"""
from __future__ import annotations

import json
import math
import sys
import time
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .. import params as _params
from ..core.exit_codes import ExitCode
from ..core.landing import LANDED_HEIGHT_M, LANDED_TILT_RAD, tilt_rad
from ..link.ax12 import RAD_PER_TICK
from ..mission.scenario import load as load_scenario

DEFAULTS = dict(autopilot="udpout:127.0.0.1:14550", mocap="udpout:127.0.0.1:14551",
                servo_link="/tmp/tiltmrac-servos")
#: ``--autopilot`` value that selects the virtual PX4 on uXRCE-DDS instead of a MAVLink URL
PX4_DDS = "px4-dds"
#: the faults of each kind of autopilot (parse_fault's one list is their union, in this order)
MAVLINK_FAULTS = ("autopilot-close",)
DDS_FAULTS = ("offboard-loss", "dds-stall")
#: ``--tilts``: where the plant's tilt goals come from (the AX-12A bus, or PX4's ActuatorServos)
TILTS = ("ax12", "px4")
FAULT_KINDS = ("mocap-drop", "servo-corrupt", "servo-overload") + MAVLINK_FAULTS + DDS_FAULTS
#: The virtual devices' MAVLink identities (docs/flying.md) and whom they accept.
AUTOPILOT_ID, GROUND_ID, COMPANION_ID = (1, 1), (255, 190), (245, 191)
#: The ground's height (m, inertial z): the simulator's (tr_sim.c's check_failure, "ground").
GROUND_Z_M = 0.0
#: s the vehicle keeps reporting, at rest where it landed, after touchdown: the companion confirms a
#: landing from 0.1 s of measurements at the ground (runtime/flight/runner.py), later than the plant
#: touches it, and a real vehicle's autopilot does not fall silent at touchdown.
AFTER_TOUCHDOWN_S = 2.0


def parse_fault(text: str) -> tuple[str, float, str | None]:
    """'kind@t[:arg]' -> (kind, t s, arg str or None); raises ValueError naming the text.

    dds-stall takes a positive duration (s); offboard-loss and autopilot-close take no argument.
    """
    try:
        kind, rest = text.split("@", 1)
        t, _, arg = rest.partition(":")
        if kind not in FAULT_KINDS or not math.isfinite(float(t)):
            raise ValueError
    except ValueError:
        raise ValueError(f"--fault {text!r}: expected KIND@T[:ARG] with KIND one of {FAULT_KINDS}") from None
    if kind == "dds-stall":
        try:
            ok = math.isfinite(float(arg)) and float(arg) > 0
        except ValueError:
            ok = False
        if not ok:
            raise ValueError(f"--fault {text!r}: dds-stall needs its duration, dds-stall@T:S with S > 0 seconds")
    if kind in ("offboard-loss", "autopilot-close") and arg:
        raise ValueError(f"--fault {text!r}: {kind} takes no argument ({kind}@T)")
    return kind, float(t), arg or None


def check_faults(faults: Sequence[str | tuple], autopilot: str) -> None:
    """Raise ValueError naming the first fault that the chosen autopilot cannot have."""
    dds = autopilot == PX4_DDS
    for f in faults:
        kind = (parse_fault(f) if isinstance(f, str) else f)[0]
        if kind in DDS_FAULTS and not dds:
            raise ValueError(f"--fault {kind}: needs --autopilot {PX4_DDS} (the autopilot is {autopilot!r})")
        if kind in MAVLINK_FAULTS and dds:
            raise ValueError(f"--fault {kind}: a MAVLink fault; with --autopilot {PX4_DDS} use offboard-loss or dds-stall")


def check_dds_options(autopilot: str, px4_version: str | None = None, dds_domain: int | None = None,
                      com_of_loss_t: float | None = None, state_rate_hz: float | None = None) -> None:
    """Raise ValueError (one line) for a px4-dds option that is wrong, or given without px4-dds."""
    given = [n for n, v in (("--px4-version", px4_version), ("--dds-domain", dds_domain),
                            ("--com-of-loss-t", com_of_loss_t), ("--state-rate-hz", state_rate_hz))
             if v is not None]
    if autopilot != PX4_DDS:
        if given:
            raise ValueError(f"{given[0]}: only with --autopilot {PX4_DDS} (the autopilot is {autopilot!r})")
        return
    from .px4_dds import check_options

    check_options(px4_version, dds_domain, com_of_loss_t, state_rate_hz)


def check_tilts(tilts: str, autopilot: str) -> None:
    """Raise ValueError (one line) for a --tilts that is not one of TILTS, or "px4" without px4-dds."""
    if tilts not in TILTS:
        raise ValueError(f"--tilts {tilts!r}: one of {TILTS}")
    if tilts == "px4" and autopilot != PX4_DDS:
        raise ValueError(f"--tilts px4: the tilts come through PX4, which needs --autopilot {PX4_DDS}")


class _Px4Tilts:
    """The servo bus the vehicle sees when the tilt servos hang on PX4's outputs: the goals from the
    virtual PX4's ActuatorServos, in the bus's ticks; the present positions still go to the bus.

    limit_rad: the tilt at control = 1, the airframe's output range, the mission's alpha_max (the
    companion's Px4Servos, runtime/flight/px4_dds.py, writes control = alpha / DEFAULT_LIMIT_RAD,
    configs/paper.toml's alpha_max).
    """

    def __init__(self, px4, bus, limit_rad: float):
        from .vehicle import ZERO_TICKS

        self.px4, self.bus, self.limit_rad, self.zero = px4, bus, float(limit_rad), float(ZERO_TICKS)
        self.priority = getattr(bus, "priority", None)

    def goal_ticks(self) -> np.ndarray:
        """(4,) goal positions in (fractional) ticks: the centre until PX4 passes a command on."""
        alpha = self.px4.tilt_goals(self.limit_rad)
        return np.full(4, self.zero) if alpha is None else alpha / RAD_PER_TICK + self.zero

    def set_present_ticks(self, ticks) -> None:
        self.bus.set_present_ticks(ticks)

    def __getattr__(self, name):                  # the faults' hooks (corrupt_next_reply, set_error) go to the bus
        return getattr(self.bus, name)


class Faults:
    """Scheduled faults applied to the virtual devices as the vehicle's clock passes them."""

    def __init__(self, faults: Sequence[tuple], vehicle: Any, autopilot: Any, ground: Any, servos: Any) -> None:
        self.todo = sorted(faults, key=lambda f: f[1])
        self.vehicle, self.autopilot, self.ground, self.servos = vehicle, autopilot, ground, servos
        self.mocap_off_until = -1.0
        self.log: list[dict] = []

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
            elif kind == "offboard-loss":
                self.autopilot.stop_hearing("offboard_control_mode")
            elif kind == "dds-stall":
                self.autopilot.stall(time.monotonic(), float(arg))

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


def run(scenario_path: str | Path, *, overrides: Sequence[str] = (), duration: float | None = None,
        autopilot_url: str = DEFAULTS["autopilot"], mocap_url: str = DEFAULTS["mocap"],
        servo_link: str | None = DEFAULTS["servo_link"], truth: str | Path | None = None,
        faults: Sequence[str | tuple] = (), signing_key: str | Path | None = None, px4_version: str | None = None,
        dds_domain: int | None = None, com_of_loss_t: float | None = None, state_rate_hz: float | None = None,
        tilts: str = TILTS[0],
        print_fn: Callable[..., None] = print) -> dict:
    """Run the SITL vehicle; returns a summary (periods, failure, faults applied).

    autopilot_url: a MAVLink URL, or PX4_DDS for the virtual PX4 on uXRCE-DDS (px4_version, dds_domain,
    com_of_loss_t and state_rate_hz apply to it; None: the link's defaults, runtime/sitl/px4_dds.py). tilts: where
    the plant's servo goals come from, "ax12" (the AX-12A bus on the pty) or "px4" (ActuatorServos
    through the virtual PX4, the companion's ``[servos] link = "px4"``).
    """
    from ..link.mavlink_link import load_signing_key, open_link
    from .mocap import VirtualGroundStation
    from .servos import VirtualServoBus
    from .vehicle import SitlVehicle

    plan_faults = [parse_fault(f) if isinstance(f, str) else f for f in faults]
    check_faults(plan_faults, autopilot_url)
    check_tilts(tilts, autopilot_url)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", _params.ParameterWarning)
        scenario = load_scenario(scenario_path, overrides)
        params = scenario.controller_params()
        g = params["g"]                                       # m/s^2, for the touchdown speed
    key = load_signing_key(signing_key) if signing_key else None
    autopilot, ap_close, ap_line = _open_autopilot(autopilot_url, key, open_link, px4_version, dds_domain,
                                                   com_of_loss_t, state_rate_hz)
    closers = [ap_close]
    try:
        gs_link = open_link(mocap_url, source_system=GROUND_ID[0], source_component=GROUND_ID[1],
                            allowed=[COMPANION_ID], signing_key=key)
        closers.append(gs_link.close)
        servos = VirtualServoBus().start(link=servo_link)
        closers.insert(0, servos.stop)
        ground = VirtualGroundStation(gs_link)
        print_fn(f"sitl: servos on {servos.port}" + (f" (linked at {servo_link})" if servo_link else ""), flush=True)
        if ap_line:
            print_fn(ap_line, flush=True)
        tilt_source = _Px4Tilts(autopilot, servos, params["alpha_max"]) if tilts == "px4" else servos
        vehicle = SitlVehicle(scenario, autopilot, ground, tilt_source)
        if autopilot_url == PX4_DDS:              # PX4's land detector: on the stand, or at rest after touchdown
            autopilot.land_detector = lambda: not vehicle.started or vehicle.resting is not None
            _let_px4_fly(autopilot, vehicle, scenario)
        plan = Faults(plan_faults, vehicle, autopilot, ground, servos)
        vehicle.ground = _GatedGround(ground, plan, vehicle)
        periods, verdict = _loop(vehicle, plan, scenario.duration_s if duration is None else duration, g)
        summary = {"periods": periods, **verdict, "faults": plan.log, "t_end": vehicle.t,
                   "timing": vehicle.timing}
        if autopilot_url == PX4_DDS:
            summary["px4"] = autopilot.summary()
        if truth:
            np.savez(truth, **vehicle.truth_arrays())
        print_fn("sitl: " + json.dumps(summary), flush=True)
        return summary
    finally:
        for close in closers:
            try:
                close()
            except Exception:
                pass


def _let_px4_fly(px4: Any, vehicle: Any, scenario: Any) -> None:
    """The virtual PX4 flies the vehicle itself in its own modes: the stand-in for its controllers and its
    land detector on the plant's truth (runtime/sitl/px4_flight.py), the resting state after touchdown."""
    from .px4_flight import LandDetector, Px4Flight

    def plant() -> dict:
        return vehicle.flight.state if vehicle.resting is None else vehicle.resting

    px4.fly_with(Px4Flight(scenario, vehicle.T_max), LandDetector(GROUND_Z_M), plant)


def _open_autopilot(url: str, key: bytes | None, open_link: Callable[..., Any], px4_version: str | None,
                    dds_domain: int | None, com_of_loss_t: float | None,
                    state_rate_hz: float | None = None) -> tuple[Any, Callable[[], None], str | None]:
    """(the virtual autopilot, its close(), a line that says where it is or None) for a MAVLink URL or PX4_DDS."""
    if url != PX4_DDS:
        from ..link.mavlink_link import parse_url
        from .autopilot import VirtualAutopilot

        link = open_link(url, source_system=AUTOPILOT_ID[0], source_component=AUTOPILOT_ID[1],
                         allowed=[COMPANION_ID], signing_key=key)
        end = parse_url(url)                      # pty:PATH: a serial port, fly's autopilot.url serial:PATH
        return VirtualAutopilot(link), link.close, (
            f"sitl: autopilot's serial port at {end.path}" if end.mode == "pty" else None)
    from .px4_dds import VirtualPx4

    px4 = VirtualPx4.open(px4_version=px4_version, domain=dds_domain, com_of_loss_t=com_of_loss_t,
                          state_rate_hz=state_rate_hz)
    return px4, px4.close, f"sitl: autopilot {px4.describe()}"


def _loop(vehicle, plan, duration, g):
    """Real-time periods of the vehicle with the fault plan until duration (s) or touchdown (the
    vehicle's own clock, which catches up late wake-ups: runtime/sitl/vehicle.py); returns
    (periods run, the verdict: outcome, failure and, at touchdown, its speed and tilt)."""
    verdict: dict[str, Any] = {}
    landed_at = []                                # vehicle.t of a landing's touchdown

    def faults():
        if vehicle.started:
            plan.apply(plan.mission_time())

    def ended():
        px4_flies = getattr(vehicle.autopilot, "flies_itself", False)     # the virtual PX4 in a mode of its own
        if not verdict:
            verdict.update(touchdown(vehicle, g) or {})
            if verdict and px4_flies:
                from .px4_commander import mode_name  # (DDS only: cyclonedds is the link's dependency)

                verdict["flown_by"] = f"PX4 {mode_name(vehicle.autopilot.commander.nav_state)}"
            if verdict.get("outcome") == "landed":
                vehicle.rest_on_ground(GROUND_Z_M)
                landed_at.append(vehicle.t)
        if landed_at:
            if px4_flies:                           # until its land detector disarms it, then as after any landing
                landed_at[0] = vehicle.t
            return vehicle.t - landed_at[0] >= AFTER_TOUCHDOWN_S
        return bool(verdict)

    k = vehicle.run(duration, before_step=faults, until=ended)
    if not verdict:
        ended()                                   # a plant that failed stops run() by itself
    return k, verdict or {"outcome": "flying" if vehicle.started else "held", "failure": None}


def touchdown(vehicle: Any, g: float) -> dict | None:
    """None while the vehicle flies (or is held); at touchdown or divergence the verdict (module docstring)."""
    if vehicle.flight.failure is not None:
        return {"outcome": "crashed", "failure": f"the plant {vehicle.flight.failure}"}
    state = vehicle.flight.state
    q, v = np.asarray(state["q"]), np.asarray(state["u"][:3])
    if not vehicle.started or q[2] > GROUND_Z_M:
        return None
    speed, tilt = float(np.linalg.norm(v)), tilt_rad(q[3:6])
    speed_max = math.sqrt(2.0 * g * LANDED_HEIGHT_M)
    facts = {"touchdown_speed_m_s": speed, "touchdown_tilt_deg": math.degrees(tilt)}
    if speed <= speed_max and tilt <= LANDED_TILT_RAD:
        return {"outcome": "landed", "failure": None, **facts}
    return {"outcome": "crashed", **facts,
            "failure": f"crashed: touched the ground at {speed:.2f} m/s (a landing is <= {speed_max:.2f}), "
                       f"tilted {math.degrees(tilt):.0f} deg (<= {math.degrees(LANDED_TILT_RAD):.0f})"}


def exit_code(summary: dict) -> ExitCode:
    """The ExitCode of a run's summary: CRASHED when it records a failure, else OK."""
    return ExitCode.CRASHED if summary["failure"] is not None else ExitCode.OK


if __name__ == "__main__":
    sys.exit(int(exit_code(run(sys.argv[1]))))

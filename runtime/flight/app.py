"""``tiltmrac fly CONFIG``: open the links of a fly configuration, run the loop, close the log.

The links (docs/flying.md): the autopilot over MAVLink 2 (pymavlink; ``[autopilot] link =
"mavlink"``) or over PX4's uXRCE-DDS bridge (``link = "px4-dds"``, runtime/flight/px4_dds.py:
the offboard handshake runs here, after every other link is up, before the loop starts), motion
capture as MAVLink ODOMETRY, the four AX-12A over Dynamixel Protocol 1.0 (dynamixel-sdk; or
ActuatorServos through the px4-dds link, ``[servos] link = "px4"``). Failsafes
and mode changes go to DIR/events.jsonl, rejected packets and servo bus faults too, as
rate-limited counts (``rejected``, ``servo_fault``: one line per link and reason, or servo
and fault, per second at most; totals in run.json's summary); every cycle to
DIR/flight.arrows (crash-safe), then log.parquet / run.json / metrics.json on close, so
``tiltmrac report DIR`` draws a real flight as it draws a simulated one.

The outcome (``outcome``, docs/flying.md, Exit codes) is told by an ExitCode and a final
line: OK when the mission ran to its end and the landing is confirmed by measurements
(fresh motion capture within ``LANDED_HEIGHT_M`` of the ground, fresh attitude tilted
``LANDED_TILT_RAD`` at most), FAILSAFE_LANDED when a failsafe ended it and the landing is
confirmed, CRASHED when it is not (control lost), LINK_FAILED when the links never came up. A
flight handed to PX4 (runner.py, the watch) is FAILSAFE_LANDED when the watch saw PX4's failsafe
land it, else CRASHED: not confirmed within the watch's bound, or the motion capture went stale.
Nothing here imports sympy or casadi.
"""
from __future__ import annotations

import math
import time
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from .. import params as _params
from ..core.exit_codes import ExitCode
from ..core.landing import LANDED_HEIGHT_M, LANDED_TILT_RAD, tilt_rad
from ..core.logio import check_out_dir, claim_out_dir
from ..mission.scenario import load as load_scenario
from .config import load_fly_config
from .flightlog import FlightRecorder, format_loop_stats, loop_stats
from .runner import FAILSAFE, Runner

#: Wall time allowed for the links to come up before the mission starts (s).
STARTUP_S = 10.0


def open_links(cfg: dict, on_reject: Callable[..., None],
               on_servo_fault: Callable[[int, str, str], None] | None = None,
               rate_hz: float = 150.0) -> tuple[Any, Any, Any]:
    """(autopilot, mocap, servos) of a validated fly configuration; servos opened (raises naming the id).

    on_reject(link, reason, msg_type, src): each rejected packet ("autopilot" or "mocap");
    on_servo_fault(servo_id, what, text): each failed servo read or write; rate_hz: the loop's rate
    (the px4-dds link streams OffboardControlMode at it). With the px4-dds link, PX4 is put in
    offboard and armed last (px4_dds.Px4Error when it refuses or stays silent; the links opened
    so far are closed again).
    """
    from ..link.mavlink_link import load_signing_key, open_link
    from .mocap import MocapReceiver
    from .thrust_map import ThrustMap

    a, m, sec = cfg["autopilot"], cfg["mocap"], cfg["security"]
    key = load_signing_key(sec["signing_key"]) if sec["signing_key"] else None
    common = dict(source_system=a["system_id"], source_component=a["component_id"], signing_key=key,
                  require_signing=sec["require_signing"], allow_remote=sec["allow_remote"])
    mocap = MocapReceiver(open_link(m["url"], allowed=[(m["source_system"], m["source_component"])],
                                    on_reject=lambda *r: on_reject("mocap", *r), **common))
    thrust_map = ThrustMap(a["T_max"], a["hover_fraction"], model=a["thrust_model"])
    autopilot = servos = None
    try:
        if a["link"] == "px4-dds":
            autopilot = _px4_autopilot(cfg, thrust_map, rate_hz)
        else:
            from .autopilot import MavlinkAutopilot
            ap_link = open_link(a["url"], allowed=[(a["target_system"], a["target_component"])],
                                on_reject=lambda *r: on_reject("autopilot", *r), **common)
            autopilot = MavlinkAutopilot(ap_link, thrust_map, a["target_system"], a["target_component"])
        servos = _servo_sink(cfg, autopilot, on_servo_fault)
        if a["link"] == "px4-dds":
            _engage(cfg, autopilot, mocap)
    except BaseException:
        _close_links(autopilot, mocap, servos)
        raise
    return autopilot, mocap, servos


def _px4_autopilot(cfg, thrust_map, rate_hz):
    """The px4-dds autopilot of the configuration on its own participant (not engaged yet)."""
    from ..link import dds
    from .px4_dds import Px4DdsAutopilot

    a = cfg["autopilot"]
    participant = dds.Participant(a["dds_domain"], a["dds_config"] or None)
    try:
        return Px4DdsAutopilot(participant, a["px4_version"], thrust_map, target_system=a["target_system"],
                               target_component=a["target_component"], source_system=a["system_id"],
                               source_component=a["component_id"], stream_period_s=1.0 / rate_hz)
    except BaseException:
        participant.close()
        raise


def _servo_sink(cfg, autopilot, on_servo_fault):
    """The tilts' sink: the AX-12A bus (opened, retried while its port appears) or ActuatorServos via PX4."""
    from .servos import DEFAULT_LIMIT_RAD, ServoBus

    s = cfg["servos"]
    if s["link"] == "px4":
        from .px4_dds import Px4Servos
        return Px4Servos(autopilot, DEFAULT_LIMIT_RAD, direction=s["direction"])
    return _open_servos(lambda: ServoBus(s["port"], s["baud"], ids=s["ids"], zero_ticks=s["zero_ticks"],
                                         direction=s["direction"], read_every=s["read_every"],
                                         latency_ms=s["latency_ms"], on_fault=on_servo_fault))


def _engage(cfg, autopilot, mocap):
    """PX4 to offboard and armed (px4_dds.Px4DdsAutopilot.engage) once the motion capture is fresh, the
    motion capture forwarded to PX4 meanwhile; STARTUP_S for PX4 and the motion capture to answer."""
    timeout_s = cfg["mocap"]["timeout_ms"] * 1e-3

    def pump(now):
        mocap.update(now)
        autopilot.send_mocap(mocap.latest, now)

    def mocap_fresh(now):
        return mocap.latest is not None and now - mocap.latest.t_recv <= timeout_s

    autopilot.engage(STARTUP_S, ready=mocap_fresh, pump=pump)


def _open_servos(make, deadline_s=STARTUP_S):
    """Open the servo bus, retrying while its port does not exist yet or a servo does not answer (a
    vehicle still powering up, or tiltmrac sitl still starting) for up to deadline_s; then the bus's
    own error, naming the port. A port that cannot be opened, or a servo of another model, fails at once."""
    import os

    from .servos import ServoBusError

    t_end = time.monotonic() + deadline_s
    while True:
        bus = make()
        try:
            return bus.open()
        except ServoBusError as err:
            waiting = err.silent or not os.path.exists(bus.port_name)
            if not waiting or time.monotonic() > t_end:
                raise
        time.sleep(0.1)


def fly(config_path: str | Path, overrides: Sequence[str] = (), *, out: str | Path | None = None, force: bool = False, print_fn: Callable[..., None] = print) -> dict:
    """Fly the configuration; returns run.json's summary (loop statistics, counts, ``outcome``: an ExitCode
    name). out overrides the config's. Prints the loop statistics, then the outcome as the final line.

    The run directory must be new or empty unless force (logio.check_out_dir, checked
    before any link opens); it is created only once the links are up, so a flight that
    never starts leaves the file system as it was.
    """
    cfg = load_fly_config(config_path, overrides)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", _params.ParameterWarning)
        scenario = load_scenario(cfg[""]["mission"])
        scenario.controller_params(cfg[""]["law"])            # fail early, naming a bad parameter
    out_dir = check_out_dir(cfg[""]["out"] if out is None else out, force=force,
                            what="--out" if out is not None else f"{config_path}: 'out'")
    recorder, before = None, []                   # (tally, key, n, sample) of the link start-up, for the log
    tallies: dict = {}

    def note(kind, key, n=1, **sample):
        if recorder is None:
            before.append((kind, key, n, sample))
        else:
            tallies[kind].note(key, n, **sample)

    def on_reject(link, reason, msg_type, src, count=1):
        note("rejected", {"link": link, "reason": reason}, count, msg_type=msg_type, src=list(src))

    def on_servo_fault(ident, what, text):
        note("servo_fault", {"servo": ident, "what": what}, text=text)

    links = None
    try:
        links = open_links(cfg, on_reject, on_servo_fault, rate_hz=scenario.controller["rate_hz"])
        recorder = FlightRecorder(claim_out_dir(out_dir, force=force), law=cfg[""]["law"],
                                  scenario_name=scenario.name, T_max=cfg["autopilot"]["T_max"],
                                  nominal_period_s=1.0 / scenario.controller["rate_hz"])
        tallies.update(rejected=recorder.tally("rejected"), servo_fault=recorder.tally("servo_fault"))
        rejected, servo_faults = tallies["rejected"], tallies["servo_fault"]
        for kind, key, n, sample in before:
            tallies[kind].note(key, n, **sample)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", _params.ParameterWarning)
            autopilot, mocap, servos = links
            runner = Runner(cfg, scenario, autopilot, mocap, servos, recorder, log_event=recorder.event)
        budget = STARTUP_S + cfg[""]["duration_s"] + 60.0
        out_stats = runner.run(budget, startup_s=STARTUP_S)
        code, text = outcome(runner)
        stats = loop_stats(out_stats["periods"], out_stats["computes"], nominal_s=runner.dt)
        summary = dict(stats, cycles=out_stats["cycles"], rejected_packets=sum(rejected.totals.values()),
                       rejected=_by_first_key(rejected.totals), servo_faults=_by_first_key(servo_faults.totals),
                       failsafe_bits=runner.failsafe, final_mode=runner.mode, outcome=code.name)
        recorder.close(completed=code is ExitCode.OK, failure=None if code is ExitCode.OK else text,
                       summary=summary)
        print_fn(format_loop_stats(stats))
        print_fn(f"fly: {code.name} (exit {int(code)}): {text}")
        return summary
    except BaseException:
        if recorder is not None and not recorder.closed:
            recorder.close(completed=False, failure="interrupted", summary={})
        raise
    finally:
        if links is not None:
            _close_links(*links)


def outcome(runner: Runner) -> tuple[ExitCode, str]:
    """The ExitCode of a flight whose loop ended, and a sentence saying why (module docstring)."""
    if runner.mode == "idle":
        return ExitCode.LINK_FAILED, f"the links never came up ({_link_ages(runner)}); nothing flew"
    # judged as the loop ended: after it the collector's full pass and the log take their time,
    # while the vehicle's links may already be quiet (a SITL vehicle stops after its touch-down)
    ended = getattr(runner, "ended_at", None)
    measured, where = landing_confirmed(runner, runner.clock() if ended is None else ended)
    landed = runner.landed_confirmed and measured     # the loop saw the touch-down; the last samples agree
    watch = getattr(runner, "watch", None)
    if watch is not None and runner.mode == "done":
        return _watch_outcome(watch, landed, where)
    cause = _failure(runner)
    if runner.mode == "done" and landed:
        if runner.failsafe == 0:
            return ExitCode.OK, f"mission completed and landed ({where})"
        return ExitCode.FAILSAFE_LANDED, f"{cause} ended the mission; landed ({where})"
    why = cause or ("the landing ended" if runner.mode == "done" else f"the loop stopped in {runner.mode}")
    return ExitCode.CRASHED, f"control lost ({why}); landing not confirmed: {where}"


def _watch_outcome(watch: dict, landed: bool, where: str) -> tuple[ExitCode, str]:
    """The outcome of a flight handed to PX4 (runner.py, the watch): FAILSAFE_LANDED when the watch saw
    PX4's failsafe land it and the last samples agree, else CRASHED saying what was missing."""
    handed = f"failsafe:{watch['cause']} handed the vehicle to PX4"
    if landed:
        return ExitCode.FAILSAFE_LANDED, f"{handed}; PX4's failsafe landed it ({where})"
    if watch["end"] == "autopilot_touchdown_too_fast":
        return ExitCode.CRASHED, (f"{handed}; PX4's failsafe: the vehicle reached the ground sinking at "
                                  f"{watch['sink_m_s']:.2f} m/s, a fall, not a landing ({where})")
    if watch["end"] == "mocap_stale":
        return ExitCode.CRASHED, (f"{handed}; PX4's failsafe: the motion capture went stale, nothing to "
                                  f"confirm a landing with ({where})")
    return ExitCode.CRASHED, (f"{handed}; PX4's failsafe: landing not confirmed from the motion capture "
                              f"within {watch['bound_s']:.1f} s ({where})")


def landing_confirmed(runner: Runner, now: float) -> tuple[bool, str]:
    """(True, what was measured) when fresh measurements at monotonic time now (s) show the vehicle on
    the ground (within LANDED_HEIGHT_M of failsafe.ground_z_m, tilted LANDED_TILT_RAD at most); else (False, why)."""
    cfg, mc, att = runner.cfg, runner.mocap.latest, runner.autopilot.attitude
    if mc is None or now - mc.t_recv > cfg["mocap"]["timeout_ms"] * 1e-3:
        return False, "no fresh motion capture"
    height = float(mc.position[2]) - cfg["failsafe"]["ground_z_m"]
    if abs(height) > LANDED_HEIGHT_M:
        return False, f"measured {height:.2f} m above the ground"
    if att is None or now - att.t > cfg["autopilot"]["attitude_timeout_s"]:
        return False, f"measured {height:.2f} m above the ground but no fresh attitude"
    tilt = math.degrees(tilt_rad(att.euler))
    if tilt > math.degrees(LANDED_TILT_RAD):
        return False, f"tilted {tilt:.0f} deg at {height:.2f} m above the ground"
    return True, f"measured {height:.2f} m above the ground, tilt {tilt:.0f} deg"


def _link_ages(runner):
    now = runner.clock()
    mc, att = runner.mocap.latest, runner.autopilot.attitude
    ages = {"autopilot": runner.autopilot.link_age(now), "attitude": math.inf if att is None else now - att.t,
            "mocap": math.inf if mc is None else now - mc.t_recv}
    return ", ".join(f"{k} {'never heard' if math.isinf(v) else f'last {v:.1f} s ago'}" for k, v in ages.items())


def _by_first_key(totals):
    """EventTally totals keyed ((k1, a), (k2, b)) -> {a: {b: count}} (JSON-safe keys)."""
    out: dict = {}
    for ((_, a), (_, b)), n in totals.items():
        out.setdefault(str(a), {})[str(b)] = n
    return out


def _failure(runner):
    """'failsafe:CAUSE[,CAUSE]' of the runner's failsafe bits, or None."""
    names = [cause for cause, bit in FAILSAFE.items() if runner.failsafe & bit]
    return "failsafe:" + ",".join(names) if names else None


def _close_links(autopilot, mocap, servos):
    """Close what is open (any of them may be None): servos, the autopilot (the px4-dds link closes
    itself: NaN to the motors and disarm while in control), the motion capture."""
    for close in (getattr(servos, "close", None), getattr(autopilot, "close", None)
                  or getattr(getattr(autopilot, "link", None), "close", None),
                  getattr(getattr(mocap, "link", None), "close", None)):
        if close is not None:
            try:
                close()
            except Exception:                                 # closing a dead link is not an error
                pass

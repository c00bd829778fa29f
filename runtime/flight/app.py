"""``tiltmrac fly CONFIG``: open the links of a fly configuration, run the loop, close the log.

The links (docs/flying.md): the autopilot over MAVLink 2 (pymavlink), motion capture as
MAVLink ODOMETRY, the four AX-12A over Dynamixel Protocol 1.0 (dynamixel-sdk). Every
rejected packet, failsafe and mode change goes to DIR/events.jsonl; every cycle to
DIR/flight.arrows (crash-safe), then log.parquet / run.json / metrics.json on close, so
``tiltmrac report DIR`` draws a real flight as it draws a simulated one.
Nothing here imports sympy or casadi.
"""
from __future__ import annotations

import time
import warnings

from .. import params as _params
from ..sim.logio import check_out_dir, claim_out_dir
from ..sim.scenario import load as load_scenario
from .config import load_fly_config
from .flightlog import FlightRecorder, format_loop_stats, loop_stats
from .runner import Runner

#: Wall time allowed for the links to come up before the mission starts (s).
STARTUP_S = 10.0


def open_links(cfg, on_reject):
    """(autopilot, mocap, servos) of a validated fly configuration; servos opened (raises naming the id)."""
    from .autopilot import MavlinkAutopilot
    from .mavlink_link import load_signing_key, open_link
    from .mocap import MocapReceiver
    from .servos import ServoBus
    from .thrust_map import ThrustMap

    a, m, s, sec = cfg["autopilot"], cfg["mocap"], cfg["servos"], cfg["security"]
    key = load_signing_key(sec["signing_key"]) if sec["signing_key"] else None
    common = dict(source_system=a["system_id"], source_component=a["component_id"], signing_key=key,
                  require_signing=sec["require_signing"], allow_remote=sec["allow_remote"])
    ap_link = open_link(a["url"], allowed=[(a["target_system"], a["target_component"])],
                        on_reject=lambda *r: on_reject("autopilot", *r), **common)
    mocap_link = open_link(m["url"], allowed=[(m["source_system"], m["source_component"])],
                           on_reject=lambda *r: on_reject("mocap", *r), **common)
    thrust_map = ThrustMap(a["T_max"], a["hover_fraction"], model=a["thrust_model"])
    autopilot = MavlinkAutopilot(ap_link, thrust_map, a["target_system"], a["target_component"])
    servos = _open_servos(lambda: ServoBus(s["port"], s["baud"], ids=s["ids"], zero_ticks=s["zero_ticks"],
                                           direction=s["direction"], read_every=s["read_every"],
                                           latency_ms=s["latency_ms"]))
    return autopilot, MocapReceiver(mocap_link), servos


def _open_servos(make, deadline_s=STARTUP_S):
    """Open the servo bus, retrying while its port does not exist yet (a vehicle still powering up,
    or tiltmrac sitl still starting) for up to deadline_s; then the bus's own error, naming the port."""
    import os

    from .servos import ServoBusError

    t_end = time.monotonic() + deadline_s
    while True:
        bus = make()
        try:
            return bus.open()
        except ServoBusError:
            if os.path.exists(bus.port_name) or time.monotonic() > t_end:
                raise
        time.sleep(0.1)


def fly(config_path, overrides=(), *, out=None, force=False, print_fn=print) -> dict:
    """Fly the configuration; returns run.json's summary (loop statistics, counts). out overrides the config's.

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
    recorder, before = None, []                               # events of the link start-up, kept for the log
    rejected = {"count": 0}

    def on_reject(link, reason, msg_type, src):
        rejected["count"] += 1
        fields = dict(link=link, reason=reason, msg_type=msg_type, src=list(src))
        if recorder is None:
            before.append(fields)
        else:
            recorder.event("rejected", **fields)

    links = None
    try:
        links = open_links(cfg, on_reject)
        recorder = FlightRecorder(claim_out_dir(out_dir, force=force), law=cfg[""]["law"],
                                  scenario_name=scenario.name, T_max=cfg["autopilot"]["T_max"],
                                  nominal_period_s=1.0 / scenario.controller["rate_hz"])
        for fields in before:
            recorder.event("rejected", **fields)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", _params.ParameterWarning)
            runner = Runner(cfg, scenario, *links, recorder, log_event=recorder.event)
        budget = STARTUP_S + cfg[""]["duration_s"] + 60.0
        out_stats = runner.run(budget)
        stats = loop_stats(out_stats["periods"], out_stats["computes"], nominal_s=runner.dt)
        summary = dict(stats, cycles=out_stats["cycles"], rejected_packets=rejected["count"],
                       failsafe_bits=runner.failsafe, final_mode=runner.mode)
        landed = runner.mode == "done" and runner.failsafe == 0
        recorder.close(completed=landed, failure=None if landed else _failure(runner), summary=summary)
        print_fn(format_loop_stats(stats))
        return summary
    except BaseException:
        if recorder is not None and not recorder.closed:
            recorder.close(completed=False, failure="interrupted", summary={})
        raise
    finally:
        if links is not None:
            _close_links(*links)


def _failure(runner):
    names = [k for k, bit in (("mocap", 1), ("heartbeat", 2), ("attitude", 4), ("servo", 8), ("controller", 16))
             if runner.failsafe & bit]
    return "failsafe:" + ",".join(names) if names else f"stopped in {runner.mode}"


def _close_links(autopilot, mocap, servos):
    for close in (getattr(servos, "close", None), getattr(getattr(autopilot, "link", None), "close", None),
                  getattr(getattr(mocap, "link", None), "close", None)):
        if close is not None:
            try:
                close()
            except Exception:                                 # closing a dead link is not an error
                pass

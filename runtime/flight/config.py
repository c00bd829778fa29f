"""The configuration of ``tiltmrac fly CONFIG`` (docs/flying.md), validated; every key named on error.

    mission = "scenarios/paper_cart.toml"   # the controller's parameters and the reference come from it
    law = "crmrac"                           # crmrac | emod | pd | locked
    duration_s = 30.0                        # s, the mission (reference) time; then the vehicle lands
    out = "runs/flight"                      # the run directory (log, events, metrics)

    [autopilot]  url, system_id, component_id, target_system, target_component,
                 heartbeat_timeout_s, attitude_timeout_s, thrust_model ("linear-at-hover" | "quadratic"),
                 hover_fraction, T_max (N), motor_time_constant_s (the spin-rate model's lag)
    [mocap]      url, source_system, source_component, timeout_ms
    [servos]     port, baud, ids, zero_ticks, direction, read_every, latency_ms (the adapter's latency
                 timer, in the SDK's reply timeout), error_mask (names of Protocol 1.0
                 error bits that trigger the failsafe), max_comm_failures
    [security]   signing_key (path or ""), require_signing, allow_remote (bind beyond loopback)
    [failsafe]   land_rate_m_s, ground_z_m, h_violation_s, controller_errors

``--set section.key=value`` overrides a key (a TOML value), as for scenarios.
Everything is checked at load, before a link opens: types, finite numbers, ranges,
the link urls (runtime/flight/mavlink_link.py's parse_url: scheme, host, port, loopback
unless allow_remote), the MAVLink ids, and the signing key file (load_signing_key: it
exists, holds 32 bytes, is private); every error names the file and the dotted key.
Nothing here imports sympy or casadi.
"""
from __future__ import annotations

import copy
import ipaddress
import math
import os
import tomllib

SCHEMA = {
    "": {"mission": str, "law": str, "duration_s": float, "out": str},
    "autopilot": {"url": str, "system_id": int, "component_id": int, "target_system": int,
                  "target_component": int, "heartbeat_timeout_s": float, "attitude_timeout_s": float,
                  "thrust_model": str, "hover_fraction": float, "T_max": float,
                  "motor_time_constant_s": float},
    "mocap": {"url": str, "source_system": int, "source_component": int, "timeout_ms": float},
    "servos": {"port": str, "baud": int, "ids": list, "zero_ticks": list, "direction": list,
               "read_every": int, "latency_ms": float, "error_mask": list, "max_comm_failures": int},
    "security": {"signing_key": str, "require_signing": bool, "allow_remote": bool},
    "failsafe": {"land_rate_m_s": float, "ground_z_m": float, "h_violation_s": float, "controller_errors": int},
}
LAWS = ("crmrac", "emod", "pd", "locked")
THRUST_MODELS = ("linear-at-hover", "quadratic")
ERROR_BITS = ("input voltage", "angle limit", "overheating", "range", "checksum", "overload", "instruction")


class FlyConfigError(ValueError):
    """A bad fly configuration: the message names the dotted key and the reason."""


def load_fly_config(path, overrides=()) -> dict:
    """Read, override and validate a fly configuration; returns {section: {key: value}} ('' = top level)."""
    from ..sim.scenario import read_toml

    src = os.fspath(path)
    raw = copy.deepcopy(read_toml(src, lambda _key, reason, where: FlyConfigError(f"{where}: {reason}")))
    for text in overrides:
        _override(raw, text)
    cfg = _validate(raw, src)
    base = os.path.dirname(os.path.abspath(path))
    cfg[""]["mission"] = _relative(cfg[""]["mission"], base)
    if cfg["security"]["signing_key"]:
        cfg["security"]["signing_key"] = _relative(cfg["security"]["signing_key"], base)
    _check_links(cfg, src)
    return cfg


def _relative(p, base):
    """A path relative to the current directory if it exists there, else to the config file."""
    return p if os.path.isabs(p) or os.path.exists(p) else os.path.join(base, p)


def _override(raw, text):
    if "=" not in text:
        raise FlyConfigError(f"--set {text!r}: expected section.key=value")
    dotted, value = text.split("=", 1)
    section, _, key = dotted.strip().rpartition(".")
    if section and section not in SCHEMA:
        raise FlyConfigError(f"--set {text!r}: unknown section {section!r} (known: "
                             f"{', '.join(s for s in SCHEMA if s)})")
    if key not in SCHEMA[section]:
        raise FlyConfigError(f"--set {text!r}: unknown key {_dotted(section, key)!r} (known: "
                             f"{', '.join(sorted(SCHEMA[section]))})")
    try:
        parsed = tomllib.loads(f"v = {value}")["v"]
    except tomllib.TOMLDecodeError:
        parsed = value                                   # a bare word: the shell ate the quotes
    table = raw.setdefault(section, {}) if section else raw
    if not isinstance(table, dict):
        raise FlyConfigError(f"--set {text!r}: [{section}] of the file is not a table")
    table[key] = parsed


def _validate(raw, src) -> dict:
    out = {}
    for section, keys in SCHEMA.items():
        table = raw if section == "" else raw.get(section)
        if not isinstance(table, dict):
            raise FlyConfigError(f"{src}: missing section [{section}]")
        known = set(keys) | (set(SCHEMA) - {""} if section == "" else set())
        unknown = sorted(set(table) - known)
        if unknown:
            raise FlyConfigError(f"{src}: unknown key {_dotted(section, unknown[0])!r} (known: {', '.join(sorted(keys))})")
        out[section] = {k: _typed(_dotted(section, k), table.get(k), t, src) for k, t in keys.items()}
    _check_values(out, src)
    return out


def _dotted(section, key):
    return f"{section}.{key}" if section else key


def _typed(name, value, kind, src):
    if value is None:
        raise FlyConfigError(f"{src}: missing key {name!r}")
    if kind is float and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    if not isinstance(value, kind) or (kind is int and isinstance(value, bool)):
        raise FlyConfigError(f"{src}: {name!r} must be {kind.__name__}, got {value!r:.60}")
    if kind is float and not math.isfinite(value):
        raise FlyConfigError(f"{src}: {name!r} must be finite, got {value!r}")
    return value


def _check_values(c, src):
    def bad(name, why):
        raise FlyConfigError(f"{src}: {name!r} {why}")
    if c[""]["law"] not in LAWS:
        bad("law", f"must be one of {LAWS}")
    if not c[""]["duration_s"] > 0:
        bad("duration_s", "must be > 0")
    a = c["autopilot"]
    if a["thrust_model"] not in THRUST_MODELS:
        bad("autopilot.thrust_model", f"must be one of {THRUST_MODELS}")
    if not 0.0 < a["hover_fraction"] < 1.0:
        bad("autopilot.hover_fraction", "must be in (0, 1)")
    for k in ("heartbeat_timeout_s", "attitude_timeout_s", "T_max", "motor_time_constant_s"):
        if not a[k] > 0:
            bad(f"autopilot.{k}", "must be > 0")
    if not c["mocap"]["timeout_ms"] > 0:
        bad("mocap.timeout_ms", "must be > 0")
    s = c["servos"]
    for k in ("ids", "zero_ticks", "direction"):
        if len(s[k]) != 4 or not all(isinstance(v, int) for v in s[k]):
            bad(f"servos.{k}", "must be 4 integers")
    if any(d not in (-1, 1) for d in s["direction"]):
        bad("servos.direction", "entries must be +1 or -1")
    if not s["latency_ms"] > 0:
        bad("servos.latency_ms", "must be > 0")
    unknown = [b for b in s["error_mask"] if b not in ERROR_BITS]
    if unknown:
        bad("servos.error_mask", f"unknown bit names {unknown}; known: {ERROR_BITS}")
    f = c["failsafe"]
    if not f["land_rate_m_s"] > 0:
        bad("failsafe.land_rate_m_s", "must be > 0")
    _check_ranges(c, bad)


#: Integer keys -> inclusive (lo, hi): MAVLink ids are one byte (system 0 is the broadcast
#: address, so no end may take it), Dynamixel ids 0..253 (254 is the broadcast id), AX-12A
#: goal ticks 0..1023; counts at least 1 (0 would fail on the first cycle or never read).
INT_RANGES = {
    "autopilot.system_id": (1, 255), "autopilot.component_id": (0, 255),
    "autopilot.target_system": (1, 255), "autopilot.target_component": (0, 255),
    "mocap.source_system": (1, 255), "mocap.source_component": (0, 255),
    "servos.baud": (1, 10_000_000), "servos.read_every": (1, 1_000_000),
    "servos.max_comm_failures": (1, 1_000_000), "failsafe.controller_errors": (1, 1_000_000),
}
SERVO_ID_RANGE, SERVO_TICK_RANGE = (0, 253), (0, 1023)


def _check_ranges(c, bad):
    for dotted, (lo, hi) in INT_RANGES.items():
        section, _, key = dotted.partition(".")
        if not lo <= c[section][key] <= hi:
            bad(dotted, f"must be in {lo}..{hi}, got {c[section][key]}")
    for key, (lo, hi) in (("ids", SERVO_ID_RANGE), ("zero_ticks", SERVO_TICK_RANGE)):
        if any(not lo <= v <= hi for v in c["servos"][key]):
            bad(f"servos.{key}", f"entries must be in {lo}..{hi}, got {c['servos'][key]}")
    if len(set(c["servos"]["ids"])) != 4:
        bad("servos.ids", f"must be 4 distinct ids, got {c['servos']['ids']}")
    if not c["failsafe"]["h_violation_s"] > 0:
        bad("failsafe.h_violation_s", "must be > 0")
    if not c["servos"]["port"]:
        bad("servos.port", "must name the serial port (a path)")


def _check_links(c, src):
    """The urls parse and stay on loopback unless allowed; signing is consistent and its key loads."""
    from .mavlink_link import load_signing_key, parse_url

    sec = c["security"]
    for section in ("autopilot", "mocap"):
        try:
            ep = parse_url(c[section]["url"])
        except ValueError as err:
            raise FlyConfigError(f"{src}: '{section}.url': {err}") from None
        if not ipaddress.ip_address(ep.host).is_loopback and not sec["allow_remote"]:
            raise FlyConfigError(f"{src}: '{section}.url' {c[section]['url']!r} is not a loopback address; "
                                 "set security.allow_remote = true to use a network interface")
    if sec["require_signing"] and not sec["signing_key"]:
        raise FlyConfigError(f"{src}: 'security.require_signing' is true but 'security.signing_key' is empty: "
                             "name the key file")
    if sec["signing_key"]:
        try:
            load_signing_key(sec["signing_key"])
        except ValueError as err:
            raise FlyConfigError(f"{src}: 'security.signing_key': {err}") from None

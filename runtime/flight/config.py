"""The configuration of ``tiltmrac fly CONFIG`` (docs/flying.md), validated; every key named on error.

    mission = "scenarios/paper_cart.toml"   # the controller's parameters and the reference come from it
    law = "crmrac"                           # crmrac | emod | pd | locked
    duration_s = 30.0                        # s, the mission (reference) time; then the vehicle lands
    out = "runs/flight"                      # the run directory (log, events, metrics)

    [autopilot]  link ("mavlink" | "px4-dds"), url (the MAVLink link's), system_id, component_id,
                 target_system, target_component, heartbeat_timeout_s, attitude_timeout_s,
                 thrust_model ("linear-at-hover" | "quadratic"), hover_fraction, T_max (N),
                 motor_time_constant_s (the spin-rate model's lag); the px4-dds link's
                 (docs/px4-dds.md): px4_version ("1.15" | "1.16" | "1.17"), dds_domain (PX4's
                 UXRCE_DDS_DOM_ID), dds_config (Cyclone XML or a file:// URI; "" =
                 runtime/link/dds.py's loopback-only configuration)
    [mocap]      url, source_system, source_component, timeout_ms
    [servos]     port, baud, ids, zero_ticks, direction, read_every, latency_ms (the adapter's latency
                 timer, in the SDK's reply timeout), error_mask (names of Protocol 1.0
                 error bits that trigger the failsafe), max_comm_failures, link ("dynamixel": the
                 AX-12A bus | "px4": ActuatorServos through the px4-dds link)
    [security]   signing_key (path or ""), require_signing, allow_remote (bind beyond loopback)
    [failsafe]   land_rate_m_s, ground_z_m, h_violation_s, controller_errors

``--set section.key=value`` overrides a key (a TOML value), as for scenarios.
Everything is checked at load, before a link opens: types, finite numbers, ranges,
the link urls (runtime/link/mavlink_link.py's parse_url: scheme, host, port, loopback
unless allow_remote), the MAVLink ids, and the signing key file (load_signing_key: it
exists, holds 32 bytes, is private); every error names the file and the dotted key.
Nothing here imports sympy or casadi.
"""
from __future__ import annotations

import copy
import ipaddress
import os

from ..core.laws import LAWS
from ..core.schema import InputError, Rule, apply_set, check_keys, dotted, parse_set, positive, read_toml, read_value
from ..link.ax12 import ERROR_BITS as _AX12_ERROR_BITS
from ..link.dds_config import DOMAIN_IDS
from ..link.px4_msgs import VERSIONS as PX4_VERSIONS

AUTOPILOT_LINKS = ("mavlink", "px4-dds")
SERVO_LINKS = ("dynamixel", "px4")

THRUST_MODELS = ("linear-at-hover", "quadratic")
#: The names error_mask may list, in bit order (Protocol 1.0's status error byte, runtime/link/ax12.py).
ERROR_BITS = tuple(_AX12_ERROR_BITS[bit] for bit in sorted(_AX12_ERROR_BITS))


def _ids(lo, hi):
    """An integer in lo..hi (inclusive)."""
    return Rule("int", lo=lo, lo_incl=True, hi=hi)


#: Every key of a fly configuration ("" the top level), how it is read. Integer ranges: MAVLink
#: ids are one byte (system 0 is the broadcast address, so no end may take it); counts at least
#: 1 (0 would fail on the first cycle or never read). The lists are checked by ``_check_values``.
RULES = {
    "": {"mission": Rule("str"), "law": Rule("str", choices=tuple(LAWS)), "duration_s": positive("s"),
         "out": Rule("str")},
    "autopilot": {"link": Rule("str", choices=AUTOPILOT_LINKS), "url": Rule("str"),
                  "px4_version": Rule("str", choices=PX4_VERSIONS), "dds_domain": _ids(DOMAIN_IDS[0], DOMAIN_IDS[-1]),
                  "dds_config": Rule("str"), "system_id": _ids(1, 255), "component_id": _ids(0, 255),
                  "target_system": _ids(1, 255), "target_component": _ids(0, 255),
                  "heartbeat_timeout_s": positive("s"), "attitude_timeout_s": positive("s"),
                  "thrust_model": Rule("str", choices=THRUST_MODELS),
                  "hover_fraction": Rule("float", lo=0.0, hi=1.0, hi_incl=False), "T_max": positive("N"),
                  "motor_time_constant_s": positive("s")},
    "mocap": {"url": Rule("str"), "source_system": _ids(1, 255), "source_component": _ids(0, 255),
              "timeout_ms": positive("ms")},
    "servos": {"port": Rule("str"), "baud": _ids(1, 10_000_000), "ids": Rule("list"), "zero_ticks": Rule("list"),
               "direction": Rule("list"), "read_every": _ids(1, 1_000_000), "latency_ms": positive("ms"),
               "error_mask": Rule("list"), "max_comm_failures": _ids(1, 1_000_000),
               "link": Rule("str", choices=SERVO_LINKS)},
    "security": {"signing_key": Rule("str"), "require_signing": Rule("bool"), "allow_remote": Rule("bool")},
    "failsafe": {"land_rate_m_s": positive("m/s"), "ground_z_m": Rule("float"), "h_violation_s": positive("s"),
                 "controller_errors": _ids(1, 1_000_000)},
}
#: section -> key -> the Python type of its value (RULES' kinds).
SCHEMA = {section: {key: rule.type for key, rule in keys.items()} for section, keys in RULES.items()}
_SECTIONS = tuple(s for s in RULES if s)
#: Dynamixel ids 0..253 (254 is the broadcast id), AX-12A goal ticks 0..1023.
SERVO_ID_RANGE, SERVO_TICK_RANGE = (0, 253), (0, 1023)


class FlyConfigError(InputError):
    """A bad fly configuration: ``key`` (dotted), ``reason``, ``source`` (the file or the --set text)."""


def _known(section):
    return tuple(RULES[section])


def load_fly_config(path, overrides=()) -> dict:
    """Read, override and validate a fly configuration; returns {section: {key: value}} ('' = top level)."""
    src = os.fspath(path)
    raw = copy.deepcopy(read_toml(src, FlyConfigError))
    for text in overrides:
        section, key, value = parse_set(text, _known, _SECTIONS, FlyConfigError, loose=True)
        apply_set(raw, section, key, value, f"--set {text}", FlyConfigError)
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


def _validate(raw, src) -> dict:
    check_keys(raw, _SECTIONS, _known, src, FlyConfigError)
    out = {section: {k: read_value(dotted(section, k), (raw[section] if section else raw)[k], rule, src,
                                   FlyConfigError)
                     for k, rule in keys.items()}
           for section, keys in RULES.items()}
    _check_values(out, src)
    return out


def _check_dds_keys(c, bad):
    """dds_config is XML or an existing file:// URI; px4 servos need the px4-dds autopilot."""
    a = c["autopilot"]
    if a["dds_config"] and not (a["dds_config"].lstrip().startswith("<") or a["dds_config"].startswith("file://")):
        bad("autopilot.dds_config", "must be Cyclone DDS XML (starting with '<') or a file:// URI")
    if a["dds_config"].startswith("file://") and not os.path.isfile(a["dds_config"][len("file://"):]):
        bad("autopilot.dds_config", f"{a['dds_config']!r}: no such file")
    if c["servos"]["link"] == "px4" and a["link"] != "px4-dds":
        bad("servos.link", "\"px4\" sends the tilts through the PX4 link: it needs autopilot.link = \"px4-dds\"")


def _check_values(c, src):
    """The lists of [servos] and the rules across keys (the single values are RULES')."""
    def bad(name, why):
        raise FlyConfigError(name, why, src)
    _check_dds_keys(c, bad)
    s = c["servos"]
    for k in ("ids", "zero_ticks", "direction"):
        if len(s[k]) != 4 or not all(isinstance(v, int) and not isinstance(v, bool) for v in s[k]):
            bad(f"servos.{k}", "must be 4 integers")
    if any(d not in (-1, 1) for d in s["direction"]):
        bad("servos.direction", "entries must be +1 or -1")
    unknown = [b for b in s["error_mask"] if b not in ERROR_BITS]
    if unknown:
        bad("servos.error_mask", f"unknown bit names {unknown}; known: {ERROR_BITS}")
    for key, (lo, hi) in (("ids", SERVO_ID_RANGE), ("zero_ticks", SERVO_TICK_RANGE)):
        if any(not lo <= v <= hi for v in s[key]):
            bad(f"servos.{key}", f"entries must be in {lo}..{hi}, got {s[key]}")
    if len(set(s["ids"])) != 4:
        bad("servos.ids", f"must be 4 distinct ids, got {s['ids']}")
    if not s["port"]:
        bad("servos.port", "must name the serial port (a path)")


def _check_links(c, src):
    """The urls parse and stay on loopback unless allowed; signing is consistent and its key loads."""
    from ..link.mavlink_link import load_signing_key, parse_url

    sec = c["security"]
    for section in ("autopilot", "mocap") if c["autopilot"]["link"] == "mavlink" else ("mocap",):
        try:
            ep = parse_url(c[section]["url"])
        except ValueError as err:
            raise FlyConfigError(f"{section}.url", str(err), src) from None
        if not ipaddress.ip_address(ep.host).is_loopback and not sec["allow_remote"]:
            raise FlyConfigError(f"{section}.url", f"{c[section]['url']!r} is not a loopback address; "
                                 "set security.allow_remote = true to use a network interface", src)
    if sec["require_signing"] and not sec["signing_key"]:
        raise FlyConfigError("security.require_signing", "is true but 'security.signing_key' is empty: "
                             "name the key file", src)
    if sec["signing_key"]:
        try:
            load_signing_key(sec["signing_key"])
        except ValueError as err:
            raise FlyConfigError("security.signing_key", str(err), src) from None

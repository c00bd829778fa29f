"""Scenario files: what the simulator flies (docs/simulation.md, "Scenario file").

``load(path, overrides=())`` reads a TOML scenario (``scenarios/paper_cart.toml``
holds the paper's Section VI flight test), applies ``--set`` overrides, checks
every key and returns a frozen ``Scenario``:

* every key of the schema is required and an unknown one is an error naming the
  dotted key (``rope.lenght``) and listing the known keys of its section;
* a bad value is an error naming the key and the reason (type, shape, finite,
  range, or a physical rule: the true inertia must be one of a rigid body whose
  frame is left with a positive-definite inertia once the four spinning groups are
  taken out; the plant step must resolve the motor, servo and rope dynamics);
* ``[controller]`` is checked by ``runtime/params.py`` (the tr_params validator),
  with its errors re-raised under the dotted key ``controller.<field>``;
* a file may start from another: ``extends = "paper_cart.toml"`` (a path relative to
  the file) reads that scenario first and replaces the keys this file gives, key by
  key (a whole value each), so a variant states only what it changes (decision D-29).

Every failure raises ``ScenarioError`` (a ``ValueError``) with ``key``, ``reason``
and ``source`` (the file, or the ``--set`` text). Units are SI; angles in the unit
the key's name says (``_deg``) or radians.
"""
from __future__ import annotations

import dataclasses
import functools
import math
import os
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .. import params as _params
from ..core.geometry import frame_properties
from ..core.laws import LAWS
from ..core.schema import InputError, Rule, apply_set, check_keys, numeric_array, parse_set, read_number, read_toml, read_value
from ..core.schema import nonnegative as _nonneg
from ..core.schema import positive as _pos
from .reference import WaypointReference, waypoint_profile, waypoint_trajectory

__all__ = ["LAWS", "SCHEMA", "ScenarioError", "Scenario", "load", "from_dict", "parse_override"]

_SYM_RTOL = 1e-12        # symmetry of the inertia, relative to its largest entry
_TRIANGLE_RTOL = 1e-9    # a flat plate meets the triangle inequality with equality
_MULTIPLE_RTOL = 1e-9    # plant.rate_hz / controller.rate_hz must be an integer to this
_RK4_STEP_BOUND = 2.0    # h |lambda| <= 2: inside RK4's stability region (2.78 real, 2.83 imaginary)


class ScenarioError(InputError):
    """An invalid scenario: ``key`` (dotted, e.g. 'rope.length', or None), ``reason``, ``source``."""


# ------------------------------------------------------------------ schema

def _vec(n, unit, lo=None, lo_incl=True):
    return Rule("vec", n=n, lo=lo, lo_incl=lo_incl, unit=unit)


#: Every key of a scenario file; "" holds the top-level keys. [controller] holds
#: rate_hz and law plus every tr_params field except dt and law (``_CONTROLLER_PARAMS``).
SCHEMA = {
    "": {"name": Rule("str"), "duration_s": _pos("s"), "seed": Rule("int", lo=0, lo_incl=True)},
    "vehicle": {"mass": _pos("kg"), "r_C": _vec(3, "m"), "inertia": Rule("mat3", unit="kg m^2"),
                "propeller_mass": _pos("kg"), "propeller_inertia": _vec(3, "kg m^2", lo=0.0),
                "Lx": _pos("m"), "Ly": _pos("m"), "Lz": _nonneg("m"), "k": _pos("N s^2"),
                "kT": _pos("m")},
    "motors": {"T_max": _pos("N"), "time_constant_s": _pos("s"),
               "pwm_map": Rule("str", choices=("quadratic", "ideal")),
               "hover_fraction": Rule("float", lo=0.0, hi=1.0, hi_incl=False)},
    "servos": {"rate_limit_deg_s": _pos("deg/s"), "bandwidth_hz": _pos("Hz"),
               "accuracy_deg": _nonneg("deg"), "resolution_deg": _nonneg("deg"),
               "limit_deg": Rule("float", lo=0.0, hi=180.0, unit="deg")},
    "rope": {"length": _pos("m"), "stiffness": _pos("N/m"), "damping": _nonneg("N s/m"),
             "attach_body": _vec(3, "m")},
    "cart": {"mass": _pos("kg"), "position": _vec(2, "m"), "hitch_height": _nonneg("m"),
             "rolling_resistance": Rule("float", lo=0.0, lo_incl=True, hi=1.0)},
    "sensors": {"mocap_rate_hz": _pos("Hz"), "position_noise_m": _nonneg("m"), "delay_s": _nonneg("s"),
                "attitude_noise_deg": _nonneg("deg"), "rate_noise_deg_s": _nonneg("deg/s")},
    "plant": {"rate_hz": Rule("float", lo=1000.0, lo_incl=True, unit="Hz")},
    "initial": {"q": _vec(6, "m, rad"), "qdot": _vec(6, "m/s, rad/s")},
    "reference": {"waypoints": Rule("waypoints")},
    "controller": {"rate_hz": _pos("Hz"), "law": Rule("str", choices=tuple(LAWS))},
}

#: tr_params fields a scenario's [controller] carries (dt comes from rate_hz, law from law).
_CONTROLLER_PARAMS = tuple(f for f in _params.FIELDS if f not in ("dt", "law"))
_CONTROLLER_OPTIONAL = ("P",)      # computed by params.py; if given it must solve (40)
_SECTIONS = tuple(s for s in SCHEMA if s)
_WAYPOINT_KEYS = ("t", "r", "theta", "psi")


def _known_keys(section):
    keys = tuple(SCHEMA[section])
    return keys + _CONTROLLER_PARAMS if section == "controller" else keys


# ------------------------------------------------------------------ public API

@dataclass(frozen=True, eq=False)
class Scenario:
    """A validated scenario. Treat the section dicts and their arrays as read-only.

    Sections (plain dicts, keys as in the file, floats and float64 arrays):
      vehicle, motors, servos, rope, cart, sensors, plant, initial: (3,) vectors,
        (2,) cart.position, (6,) initial.q/qdot, (3, 3) vehicle.inertia;
      waypoints: the [reference] section as arrays t (K,) s, r (K, 3) m,
        theta (K,) rad, psi (K,) rad (``reference(t)`` evaluates it);
      controller: rate_hz (Hz), law (a LAWS name), and the tr_params fields the
        file gives, validated by runtime/params.py (matrices (n, n), theta_bar and
        theta0 (39, 6); P only if the file gave it).
    name, duration_s (s), seed (int), path (the file or None), overrides (the --set texts).
    """
    name: str
    duration_s: float
    seed: int
    path: str | None
    overrides: tuple
    vehicle: dict
    motors: dict
    servos: dict
    rope: dict
    cart: dict
    sensors: dict
    plant: dict
    initial: dict
    waypoints: dict
    controller: dict

    @property
    def law(self) -> str:
        """The scenario's law name (controller.law): crmrac | emod | pd | locked."""
        return self.controller["law"]

    @property
    def substeps(self) -> int:
        """Plant RK4 steps per control step, plant.rate_hz / controller.rate_hz (an integer)."""
        return int(round(self.plant["rate_hz"] / self.controller["rate_hz"]))

    def controller_params(self, law: str | None = None) -> dict:
        """The tr_params dict of runtime/params.py for this scenario's controller.

        law: a LAWS name (default controller.law), mapped to tr_params law/alloc
        (crmrac -> "mrac", emod -> "emod", pd -> "none", locked -> "mrac" with alloc
        "locked"); dt = 1 / controller.rate_hz. Raises ScenarioError naming
        controller.<field>. May warn ParameterWarning (the paper's M, see params.py).
        """
        return _controller_params(self.controller, self.law if law is None else law, self.path)

    def premise_report(self) -> str:
        """Whether controller.M meets Theorem 5.1's A_ref^T M + M A_ref <= 0, with the largest
        eigenvalue (runtime/params.py ``premise_report``); one line."""
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", _params.ParameterWarning)
            return _params.premise_report(self.controller_params())

    def with_law(self, law: str) -> "Scenario":
        """A copy flying ``law`` (a LAWS name); raises ScenarioError if the controller rejects it."""
        _check_law(law, self.path)
        controller = dict(self.controller, law=law)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", _params.ParameterWarning)
            _controller_params(controller, law, self.path)
        return dataclasses.replace(self, controller=controller)

    def reference(self, t: ArrayLike) -> dict:
        """The reference at times t (s): the fields of tr_ref (cpp/tr_controller.h).

        t: scalar or (N,). Minimum-jerk segments through the waypoints
        (runtime/mission/reference.py). Returns r, r_dot, r_ddot ((N, 3), m, m/s,
        m/s^2, inertial) and theta, theta_dot, theta_ddot, psi, psi_dot, psi_ddot
        ((N,), rad, rad/s, rad/s^2); (3,) and floats for a scalar t.
        """
        w = self.waypoints
        r, r_dot, r_ddot = waypoint_trajectory(t, w["t"], w["r"])
        th, th_d, th_dd = waypoint_profile(t, w["t"], w["theta"])
        ps, ps_d, ps_dd = waypoint_profile(t, w["t"], w["psi"])
        return dict(r=r, r_dot=r_dot, r_ddot=r_ddot, theta=th, theta_dot=th_d, theta_ddot=th_dd,
                    psi=ps, psi_dot=ps_d, psi_ddot=ps_dd)

    @functools.cached_property
    def _waypoint_reference(self) -> WaypointReference:
        w = self.waypoints
        return WaypointReference(w["t"], np.column_stack([w["r"], w["theta"], w["psi"]]))

    def reference_at(self, t: float) -> dict:
        """``reference(t)`` for one scalar t (s), on Python floats for the flight loop: the same
        values to an ulp or two (runtime/mission/reference.py, WaypointReference), r, r_dot, r_ddot as lists of
        3 floats (m, m/s, m/s^2, inertial), the angles and their rates as floats."""
        v, v_dot, v_ddot = self._waypoint_reference.at(float(t))
        return dict(r=v[:3], r_dot=v_dot[:3], r_ddot=v_ddot[:3], theta=v[3], theta_dot=v_dot[3],
                    theta_ddot=v_ddot[3], psi=v[4], psi_dot=v_dot[4], psi_ddot=v_ddot[4])

    def to_toml_dict(self) -> dict:
        """The effective values as a TOML-shaped dict of plain Python values (JSON-safe).

        Matrices as lists of rows, waypoints as a list of tables, an all-zero
        theta_bar/theta0 as "zeros". ``from_dict`` of it gives the same scenario.
        """
        out = {"name": self.name, "duration_s": self.duration_s, "seed": self.seed}
        for section in _SECTIONS:
            if section == "reference":
                w = self.waypoints
                out[section] = {"waypoints": [
                    {"t": float(w["t"][i]), "r": w["r"][i].tolist(), "theta": float(w["theta"][i]),
                     "psi": float(w["psi"][i])} for i in range(w["t"].size)]}
            else:
                out[section] = {k: _plain(k, v) for k, v in getattr(self, section).items()}
        return out


def load(path: str | Path, overrides: Sequence[str] = ()) -> Scenario:
    """Read a scenario file, apply ``overrides`` and validate it.

    path: str or os.PathLike. overrides: iterable of "section.key=value" or
    "key=value" (top-level keys) strings; value is a TOML value. Raises
    ScenarioError (naming the file or the --set text and the dotted key);
    OSError (FileNotFoundError, ...) if the file cannot be read.
    """
    source = os.fspath(path)
    raw = _extended(read_toml(source, ScenarioError), source)
    overrides = tuple(overrides)
    dotted = {}
    for text in overrides:
        section, key, value = parse_override(text)
        apply_set(raw, section, key, value, f"--set {text}", ScenarioError)
        dotted[f"{section}.{key}" if section else key] = text
    try:
        return from_dict(raw, path=source, overrides=overrides)
    except ScenarioError as err:
        base = ".".join((err.key or "").split("[")[0].split(".")[:2])   # reference.waypoints[1].t
        given = dotted.get(base)
        if given is None:
            raise
        raise ScenarioError(err.key, err.reason, f"{source} (--set {given})") from None


#: The top-level key naming the scenario a file starts from (``load``).
EXTENDS = "extends"


def _extended(raw, source):
    """raw with its ``extends`` base read first: the base's tables, this file's keys over them.

    One level only (the base may not extend another), so every value is in one of two files.
    """
    if EXTENDS not in raw:
        return raw
    base_name = raw.pop(EXTENDS)
    if not isinstance(base_name, str) or not base_name:
        raise ScenarioError(EXTENDS, f"must be a scenario file name (a string), got {base_name!r}", source)
    base_path = os.path.join(os.path.dirname(source), base_name)
    try:
        base = read_toml(base_path, ScenarioError)
    except OSError as err:
        raise ScenarioError(EXTENDS, f"cannot read {base_path}: {err.strerror or err}", source) from None
    if EXTENDS in base:
        raise ScenarioError(EXTENDS, f"{base_path} extends another scenario; only one level is allowed", source)
    for key, value in raw.items():
        if isinstance(value, dict) and isinstance(base.get(key), dict):
            base[key] = {**base[key], **value}
        else:
            base[key] = value
    return base


def parse_override(text: str) -> tuple[str, str, Any]:
    """Split "section.key=value" (or "key=value") into (section, key, value).

    section is "" for a top-level key; value is parsed as a TOML value, or taken
    as a string when it is a bare word (``controller.law=emod``) TOML would reject.
    Raises ScenarioError (source: the --set text) on a malformed text or an
    unknown section or key.
    """
    return parse_set(text, _known_keys, _SECTIONS, ScenarioError)


def from_dict(raw: dict, *, path: str | Path | None = None, overrides: Sequence[str] = ()) -> Scenario:
    """Validate a scenario dict (the TOML file's contents) and build the Scenario.

    raw: mapping as tomllib reads a scenario file (not modified). path: the file,
    used in messages. overrides: recorded in Scenario.overrides (already applied).
    Raises ScenarioError on the first invalid key.
    """
    src = path
    if not isinstance(raw, dict):
        raise ScenarioError(None, f"a scenario must be a table, got {type(raw).__name__}", src)
    check_keys(raw, _SECTIONS, _known_keys, src, ScenarioError,
               optional=lambda section: _CONTROLLER_OPTIONAL if section == "controller" else ())
    top = {k: _read(k, raw[k], SCHEMA[""][k], src) for k in SCHEMA[""]}
    if not top["name"]:
        raise ScenarioError("name", "must be a non-empty string", src)
    sec = {}
    for section in _SECTIONS:
        rules = SCHEMA[section]
        sec[section] = {k: _read(f"{section}.{k}", raw[section][k], rules[k], src)
                        for k in rules}
    sec["reference"] = sec["reference"]["waypoints"]
    sec["controller"].update(_controller_section(raw["controller"], sec["controller"], src))
    _check_physics(sec, src)
    _check_limits(top, sec, src)
    return Scenario(name=top["name"], duration_s=top["duration_s"], seed=top["seed"],
                    path=None if path is None else os.fspath(path), overrides=tuple(overrides),
                    vehicle=sec["vehicle"], motors=sec["motors"], servos=sec["servos"],
                    rope=sec["rope"], cart=sec["cart"], sensors=sec["sensors"], plant=sec["plant"],
                    initial=sec["initial"], waypoints=sec["reference"], controller=sec["controller"])


# ------------------------------------------------------------------ values

def _read(key, value, rule, src):
    """Convert one value by its rule: the toolkit's kinds, (3, 3) float64, waypoints."""
    if rule.kind == "mat3":
        return _matrix3(key, value, src)
    if rule.kind == "waypoints":
        return _waypoints(key, value, src)
    return read_value(key, value, rule, src, ScenarioError)


def _matrix3(key, value, src):
    """(3, 3) from a list of rows or { diag = [d1, d2, d3] }."""
    if isinstance(value, dict):
        if set(value) != {"diag"}:
            raise ScenarioError(key, f"must be a list of 3 rows or {{ diag = [...] }}, got a table with "
                                     f"keys {sorted(value)}", src)
        d = numeric_array(key, value["diag"], src, ScenarioError)
        if d.shape != (3,):
            raise ScenarioError(key, f"diag must have 3 entries, got shape {d.shape}", src)
        return np.diag(d)
    a = numeric_array(key, value, src, ScenarioError)
    if a.shape != (3, 3):
        raise ScenarioError(key, f"must be a 3x3 matrix (a list of 3 rows) or {{ diag = [...] }}, got "
                                 f"shape {a.shape}", src)
    return a


def _waypoints(key, value, src):
    """Waypoint tables -> dict of arrays t (K,), r (K, 3), theta (K,), psi (K,)."""
    if not isinstance(value, list) or len(value) < 2:
        raise ScenarioError(key, "must be an array of at least 2 tables { t, r, theta, psi }", src)
    rows: dict[str, list] = {k: [] for k in _WAYPOINT_KEYS}
    for i, w in enumerate(value):
        here = f"{key}[{i}]"
        if not isinstance(w, dict):
            raise ScenarioError(here, f"must be a table {{ t, r, theta, psi }}, got {w!r}", src)
        if set(w) != set(_WAYPOINT_KEYS):
            extra, missing = sorted(set(w) - set(_WAYPOINT_KEYS)), sorted(set(_WAYPOINT_KEYS) - set(w))
            raise ScenarioError(here, f"must have exactly the keys t, r, theta, psi (unknown: {extra}, "
                                      f"missing: {missing})", src)
        rows["t"].append(read_number(f"{here}.t", w["t"], src, ScenarioError))
        rows["r"].append(_read(f"{here}.r", w["r"], _vec(3, "m"), src))
        rows["theta"].append(read_number(f"{here}.theta", w["theta"], src, ScenarioError))
        rows["psi"].append(read_number(f"{here}.psi", w["psi"], src, ScenarioError))
    t = np.array(rows["t"])
    if t[0] != 0.0:
        raise ScenarioError(f"{key}[0].t", f"the first waypoint must be at t = 0, got {t[0]!r}", src)
    for i in range(1, t.size):
        if not t[i] > t[i - 1]:
            raise ScenarioError(f"{key}[{i}].t", f"waypoint times must be strictly increasing, got "
                                                 f"{t[i]!r} after {t[i - 1]!r}", src)
    return {"t": t, "r": np.array(rows["r"]), "theta": np.array(rows["theta"]), "psi": np.array(rows["psi"])}


def _plain(key, v):
    """A section value as plain Python for TOML/JSON (all-zero theta_bar/theta0 as "zeros")."""
    if isinstance(v, np.ndarray):
        if key in ("theta_bar", "theta0") and not np.any(v):
            return "zeros"
        return v.tolist()
    return v


# ------------------------------------------------------------------ controller

def _check_law(law, src):
    if law not in LAWS:
        raise ScenarioError("controller.law", f"must be one of {', '.join(LAWS)}; got {law!r}", src)


def _controller_raw(section, law):
    """The tr_params input dict of a [controller] section flown with scenario law ``law``."""
    raw = {k: v for k, v in section.items() if k not in ("rate_hz", "law")}
    raw["law"] = LAWS[law].tr_law
    if LAWS[law].alloc is not None:
        raw["alloc"] = LAWS[law].alloc
    raw["dt"] = 1.0 / section["rate_hz"]
    return raw


def _controller_params(section, law, src):
    _check_law(law, src)
    try:
        return _params.validate(_controller_raw(section, law), source=None)
    except _params.ParameterError as err:
        key = "controller.law" if law == "locked" and err.field == "alloc" else f"controller.{err.field}"
        reason = err.reason + (" (the law 'locked' needs alloc 'locked' in runtime/params.py)"
                               if key == "controller.law" else "")
        raise ScenarioError(key, reason, src) from None


def _controller_section(raw_section, own, src):
    """Validate [controller] through params.py; return its tr_params fields as validated values.

    The stored values are the file's (its own alloc, also under the law 'locked',
    which flies alloc "locked"); a 'locked' section is validated both ways.
    """
    section = dict(raw_section, rate_hz=own["rate_hz"], law=own["law"])
    with warnings.catch_warnings():
        # the paper's M = 1_12 warns (params.py); the run's controller_params() call says it again
        warnings.simplefilter("ignore", _params.ParameterWarning)
        out = _controller_params(section, "crmrac" if own["law"] == "locked" else own["law"], src)
        if own["law"] == "locked":
            _controller_params(section, "locked", src)
    return {k: out[k] for k in _CONTROLLER_PARAMS if k in raw_section}


# ------------------------------------------------------------------ physical rules

def _check_physics(sec, src):
    _check_vehicle(sec["vehicle"], src)
    _check_rates(sec, src)
    _check_resolved(sec, src)
    _check_attitudes(sec, src)
    weight = sec["vehicle"]["mass"] * sec["controller"]["g"]
    if not 4 * sec["motors"]["T_max"] > weight:
        raise ScenarioError("motors.T_max", f"4 T_max = {4 * sec['motors']['T_max']:g} N cannot lift the "
                                            f"vehicle's weight m g = {weight:g} N", src)


def _check_vehicle(v, src):
    m, mp = v["mass"], v["propeller_mass"]
    if not m > 4 * mp:
        raise ScenarioError("vehicle.mass", f"must exceed 4 propeller_mass = {4 * mp:g} kg (the frame's "
                                            f"mass), got {m:g}", src)
    J = v["propeller_inertia"]
    if not _triangle(J):
        raise ScenarioError("vehicle.propeller_inertia", f"principal moments {J.tolist()} violate the "
                                                         "triangle inequality Jx + Jy >= Jz (cyclic)", src)
    I = v["inertia"]
    scale = float(np.max(np.abs(I)))
    if float(np.max(np.abs(I - I.T))) > _SYM_RTOL * scale:
        raise ScenarioError("vehicle.inertia", f"must be symmetric, got {I.tolist()}", src)
    lam = np.linalg.eigvalsh(I)
    if not lam[0] > 0:
        raise ScenarioError("vehicle.inertia", f"must be positive definite (smallest principal moment "
                                               f"{lam[0]:.4g} kg m^2)", src)
    if not _triangle(lam):
        raise ScenarioError("vehicle.inertia", f"principal moments {np.round(lam, 6).tolist()} violate the "
                                               "triangle inequality: no rigid body has them", src)
    lam_f = np.linalg.eigvalsh(frame_properties(v)[2])
    if not lam_f[0] > 0:
        raise ScenarioError("vehicle.inertia", f"too small for the four spinning groups of "
                                               f"propeller_mass {mp:g} kg at (+-Lx, +-Ly, Lz): the frame "
                                               f"left has principal moments {np.round(lam_f, 6).tolist()}", src)


def _triangle(lam):
    a, b, c = (float(x) for x in lam)
    tol = _TRIANGLE_RTOL * max(a, b, c)
    return a + b >= c - tol and b + c >= a - tol and a + c >= b - tol


def _check_rates(sec, src):
    plant, ctrl = sec["plant"]["rate_hz"], sec["controller"]["rate_hz"]
    ratio = plant / ctrl
    if abs(ratio - round(ratio)) > _MULTIPLE_RTOL * ratio or round(ratio) < 1:
        raise ScenarioError("plant.rate_hz", f"must be an integer multiple of controller.rate_hz = {ctrl:g} "
                                             f"Hz (the plant steps between control steps), got {plant:g} Hz "
                                             f"(ratio {ratio:.6g})", src)
    if sec["sensors"]["mocap_rate_hz"] > plant:
        raise ScenarioError("sensors.mocap_rate_hz", f"must be <= plant.rate_hz = {plant:g} Hz, got "
                                                     f"{sec['sensors']['mocap_rate_hz']:g}", src)


def _check_resolved(sec, src):
    """The RK4 plant step h must resolve the fastest actuator and rope modes: h |lambda| <= 2."""
    h = 1.0 / sec["plant"]["rate_hz"]
    tau = sec["motors"]["time_constant_s"]
    if h / tau > _RK4_STEP_BOUND:
        raise ScenarioError("motors.time_constant_s", f"{tau:g} s is too fast for the plant step "
                                                      f"{h:.3g} s (h / tau must be <= {_RK4_STEP_BOUND:g})", src)
    wn = 2 * math.pi * sec["servos"]["bandwidth_hz"]
    if h * wn > _RK4_STEP_BOUND:
        raise ScenarioError("servos.bandwidth_hz", f"2 pi bandwidth_hz h = {h * wn:.3g} exceeds "
                                                   f"{_RK4_STEP_BOUND:g}: the plant step cannot resolve it", src)
    rope, mu = sec["rope"], _reduced_mass(sec)
    lam = np.abs(np.roots([mu, rope["damping"], rope["stiffness"]])).max()
    if h * lam > _RK4_STEP_BOUND:
        key = "rope.stiffness" if rope["stiffness"] / mu >= (rope["damping"] / mu) ** 2 else "rope.damping"
        raise ScenarioError(key, f"the taut rope's mode (|lambda| = {lam:.4g} 1/s with the reduced mass "
                                 f"{mu:.4g} kg) is too fast for the plant step {h:.3g} s "
                                 f"(h |lambda| = {h * lam:.3g} > {_RK4_STEP_BOUND:g})", src)


def _reduced_mass(sec):
    m, mc = sec["vehicle"]["mass"], sec["cart"]["mass"]
    return m * mc / (m + mc)


def _check_attitudes(sec, src):
    """Pitch references and the initial pitch inside the controller's theta_max (else it errors)."""
    theta_max = sec["controller"]["theta_max"]
    for i, th in enumerate(sec["reference"]["theta"]):
        if abs(th) >= theta_max:
            raise ScenarioError(f"reference.waypoints[{i}].theta", f"|theta| = {abs(th):.4g} rad must be below "
                                                                   f"controller.theta_max = {theta_max:.4g}", src)
    th0 = sec["initial"]["q"][4]
    if abs(th0) >= theta_max:
        raise ScenarioError("initial.q", f"the pitch q[4] = {th0:.4g} rad must be below "
                                         f"controller.theta_max = {theta_max:.4g}", src)


# ------------------------------------------------------------------ the simulator's limits

#: The largest seed kept exactly: the simulator holds it as a double before its uint64 (2^53).
MAX_SEED = 2 ** 53


def simulator_limits() -> dict:
    """The C simulator's fixed limits (cpp/sim/tr_sim.h, through tiltmrac.kernels.Flight).

    max_steps: control steps one run may hold (its step counter and reference
    length are int32). max_delay_periods: the mocap delay, in mocap periods, that
    its ring buffer holds. log_bytes_per_step: bytes of one log row (float64 columns).
    """
    from tiltmrac import kernels  # compiled module: imported only when a scenario loads

    flight = kernels.Flight
    return {"max_steps": int(flight.MAX_STEPS), "max_delay_periods": float(flight.MAX_DELAY_PERIODS),
            "log_bytes_per_step": 8 * len(flight.COLUMNS)}


def _physical_memory():
    """Bytes of RAM on this machine, or None where the OS does not say."""
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        return None


def _check_limits(top, sec, src):
    """What the simulator can fly: the number of steps, the log in memory, the mocap delay buffer, the seed."""
    lim = simulator_limits()
    rate = sec["controller"]["rate_hz"]
    steps = top["duration_s"] * rate                      # a float: 1e308 s stays representable
    if not steps <= lim["max_steps"]:
        raise ScenarioError("duration_s", f"{top['duration_s']:g} s is {steps:.3g} control steps at "
                                          f"controller.rate_hz = {rate:g} Hz; the simulator counts at most "
                                          f"{lim['max_steps']} (int32), i.e. {lim['max_steps'] / rate:.4g} s", src)
    need, have = steps * lim["log_bytes_per_step"], _physical_memory()
    if have is not None and need > have:
        raise ScenarioError("duration_s", f"{top['duration_s']:g} s is {steps:.3g} control steps whose log "
                                          f"alone needs {need / 2**30:.3g} GiB ({lim['log_bytes_per_step']} B "
                                          f"a step), more than this machine's {have / 2**30:.3g} GiB of memory", src)
    period = 1.0 / sec["sensors"]["mocap_rate_hz"]
    delay, most = sec["sensors"]["delay_s"], lim["max_delay_periods"] * period
    if delay / period > lim["max_delay_periods"]:       # the C test, cpp/sim/tr_sim.c check_config
        raise ScenarioError("sensors.delay_s", f"{delay:g} s exceeds the simulator's mocap delay buffer: "
                                               f"{lim['max_delay_periods']:g} samples at sensors.mocap_rate_hz = "
                                               f"{1.0 / period:g} Hz, i.e. at most {most:.4g} s", src)
    if top["seed"] > MAX_SEED:
        raise ScenarioError("seed", f"must be <= 2^53 = {MAX_SEED} (the simulator keeps it as a double), "
                                    f"got {top['seed']}", src)

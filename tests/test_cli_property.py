"""Property: malformed scenario files, fly configurations and command lines are answered with exit
code 2 and exactly one line on stderr, no traceback, and nothing written (issue 10, item 7).

Inputs are mutations of the valid files (scenarios/paper_cart.toml, configs/fly_sitl.toml): a value of
the wrong type, a non-finite or out-of-range number, an unknown or a missing key, a truncated file,
binary garbage, a bad --set text. Each mutation is invalid by construction (every key is required,
every range is closed to the mutated side). cli.main runs in-process with stderr captured, inside a
fresh working directory whose every file is compared before and after; a few cases run as
subprocesses of the installed command.
"""
from __future__ import annotations

import copy
import os
import subprocess
import sys
import tempfile
import tomllib
from pathlib import Path

from cli_inputs import PAPER, fly_config_text, run_main, snapshot, toml_dumps
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tiltmrac.runtime.flight import config as C
from tiltmrac.runtime.mission import scenario as S

SCENARIO_DOC = tomllib.loads(PAPER.read_text())
SCENARIO_TEXT = PAPER.read_text()
SETTINGS = settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow],
                    derandomize=True)


# ------------------------------------------------------------------ invalid values per rule

def _bad_for_rule(rule, current):
    """Values that the scenario rule ``rule`` must refuse (given the key's valid current value)."""
    wrong_type = {"float": ["1.0", True, [1.0], {"a": 1}], "int": [1.5, "1", True, [1]],
                  "str": [1, 1.5, True, ["a"]], "vec": ["x", 1.0, [["a"]], [True] * max(rule.n, 1)],
                  "mat3": ["x", [[1.0, 2.0], [3.0, 4.0]], {"diag": [1.0, 2.0]}, {"full": 1}],
                  "waypoints": ["x", [], [{"t": 0.0}], [1, 2]]}[rule.kind]
    out = list(wrong_type)
    if rule.kind == "float":
        out += [float("nan"), float("inf"), float("-inf")]
        if rule.lo is not None:
            out.append(rule.lo if not rule.lo_incl else rule.lo - 1.0)
        if rule.hi is not None:
            out.append(rule.hi + 1.0 if rule.hi_incl else rule.hi)
    if rule.kind == "vec":
        out += [[1.0] * (rule.n + 1), [float("nan")] * rule.n, [float("inf")] * rule.n]
        if rule.lo is not None:
            out.append([rule.lo - 1.0] * rule.n)
    if rule.kind == "str" and rule.choices:
        out.append("none-of-the-choices")
    if rule.kind == "int" and rule.lo is not None:
        out.append(int(rule.lo) - 1)
    return out


_SCENARIO_KEYS = [(sec, key, rule) for sec, rules in S.SCHEMA.items() for key, rule in rules.items()]
_TOO_LONG = [1e308, 1e15, 1e9]                      # duration_s beyond the simulator's steps / memory


@st.composite
def bad_scenario_docs(draw):
    """(a mutated scenario dict, what was done): one invalid key, value or section."""
    doc = copy.deepcopy(SCENARIO_DOC)
    kind = draw(st.sampled_from(["value", "unknown", "missing", "controller", "duration", "section"]))
    if kind == "duration":
        doc["duration_s"] = draw(st.sampled_from(_TOO_LONG))
        return doc, kind
    if kind == "section":
        sec = draw(st.sampled_from([s for s in S.SCHEMA if s]))
        doc[sec] = draw(st.sampled_from([1, "x", [1, 2], True]))
        return doc, kind
    if kind == "controller":                             # a tr_params field: params.py refuses a wrong type
        key = draw(st.sampled_from(sorted(k for k in doc["controller"] if k not in ("rate_hz", "law"))))
        doc["controller"][key] = 1.5 if isinstance(doc["controller"][key], str) else "x"
        return doc, f"controller.{key}"
    sec, key, rule = draw(st.sampled_from(_SCENARIO_KEYS))
    table = doc[sec] if sec else doc
    if kind == "missing":
        del table[key]
    elif kind == "unknown":
        name = draw(st.from_regex(r"[a-z][a-z_]{2,12}", fullmatch=True).filter(
            lambda n: n not in S._known_keys(sec) and n not in S.SCHEMA))
        table[name] = draw(st.sampled_from([1, 1.5, "x", True]))
    else:
        table[key] = draw(st.sampled_from(_bad_for_rule(rule, table[key])))
    return doc, f"{kind} {sec}.{key}"


def _last_key_offset(text):
    """Offset of the start of the last 'key =' line: truncating before it always loses a required key."""
    lines, offset, last = text.splitlines(keepends=True), 0, 0
    for line in lines:
        if "=" in line and not line.lstrip().startswith(("#", "[")) and line[:1].isalpha():
            last = offset
        offset += len(line)
    return last


@st.composite
def bad_files(draw, text):
    """Bytes of a file that is no valid TOML document of the schema: truncated, or with binary garbage."""
    data = text.encode()
    if draw(st.booleans()):
        return data[: draw(st.integers(0, _last_key_offset(text) - 1))]
    garbage = draw(st.binary(min_size=1, max_size=64))
    at = draw(st.integers(0, len(data)))
    return data[:at] + b"\xff" + garbage + data[at:]


BAD_SETS = st.one_of(
    st.text(alphabet=st.characters(blacklist_characters="=\x00", blacklist_categories=("Cs",)), max_size=30),
    st.sampled_from(["a.b.c=1", "=1", ".x=1", "nosuch.key=1", "rope.nosuch=1", "rope.length=[", "rope.length=",
                     "rope.length=\"x\"", "vehicle=1", "rope.length=nan", "rope.length=-inf",
                     "duration_s=1e308", "sensors.delay_s=1e3", "seed=-1", "seed=1.5", "controller.law=lqr",
                     "rope.length={a=1}", "initial.q=[0,0,1]", "rope.length=0x"]),
    st.builds(lambda k, v: f"{k}={v}", st.sampled_from(["rope.length", "cart.mass", "duration_s", "plant.rate_hz"]),
              st.sampled_from(["'x'", "true", "[1,2]", "{}", "-1", "0", "nan", "inf", "1e999", "\"\""])),
)


# ------------------------------------------------------------------ fly configurations

_FLY_TEXT = fly_config_text("/nonexistent/tiltmrac-servos", out="flight")
FLY_DOC = tomllib.loads(_FLY_TEXT)
_FLY_KEYS = [(sec, key, kind) for sec, keys in C.SCHEMA.items() for key, kind in keys.items()]
_FLY_WRONG = {float: ["1.0", True, [1.0], float("nan"), float("inf"), float("-inf")], int: [1.5, "1", True, [1]],
              str: [1, 1.5, True, ["a"]], list: ["x", 1, {"a": 1}], bool: ["yes", 1, 0.0]}
_FLY_BAD_VALUES = {
    "autopilot.url": ["garbage", "udpin:127.0.0.1:99999", "udpin::14550", "tcp:127.0.0.1:1", "udpin:127.0.0.1:x",
                      "udpin:10.0.0.1:14550"],
    "mocap.url": ["udpout:127.0.0.1:0", "udpin:127.0.0.1:-1", ""],
    "law": ["lqr", ""], "autopilot.thrust_model": ["cubic"], "autopilot.hover_fraction": [0.0, 1.0, -0.5],
    "autopilot.T_max": [0.0, -1.0], "duration_s": [0.0, -1.0], "servos.direction": [[1, 1, 1, 2], [1, 1, 1]],
    "servos.ids": [[1, 1, 2, 3], [1, 2, 3, 300], [1, 2, 3]], "servos.zero_ticks": [[0, 0, 0, 1024]],
    "servos.error_mask": [["fire"]], "servos.latency_ms": [0.0], "autopilot.system_id": [0, 256, -1],
    "mocap.source_component": [256], "servos.read_every": [0], "failsafe.controller_errors": [0],
    "failsafe.land_rate_m_s": [0.0], "failsafe.h_violation_s": [0.0], "servos.port": [""],
}


@st.composite
def bad_fly_docs(draw):
    doc = copy.deepcopy(FLY_DOC)
    kind = draw(st.sampled_from(["type", "range", "unknown", "missing", "signing"]))
    if kind == "signing":
        doc["security"].update(require_signing=True, signing_key="")
        return doc, kind
    if kind == "range":
        dotted = draw(st.sampled_from(sorted(_FLY_BAD_VALUES)))
        sec, _, key = dotted.rpartition(".")
        (doc[sec] if sec else doc)[key] = draw(st.sampled_from(_FLY_BAD_VALUES[dotted]))
        return doc, dotted
    sec, key, kind_t = draw(st.sampled_from(_FLY_KEYS))
    table = doc[sec] if sec else doc
    if kind == "missing":
        del table[key]
    elif kind == "unknown":
        name = draw(st.from_regex(r"[a-z][a-z_]{2,12}", fullmatch=True).filter(lambda n: n not in C.SCHEMA[sec]
                                                                                 and n not in C.SCHEMA))
        table[name] = 1
    else:
        table[key] = draw(st.sampled_from(_FLY_WRONG[kind_t]))
    return doc, f"{kind} {sec}.{key}"


# ------------------------------------------------------------------ the property

def _check_refused(files: dict, argv_of):
    """Write files (name -> bytes) into a fresh working directory, run argv_of(dir) there, check the property."""
    with tempfile.TemporaryDirectory() as d:
        d = Path(d)
        for name, data in files.items():
            (d / name).write_bytes(data)
        before, cwd = snapshot(d), os.getcwd()
        os.chdir(d)
        try:
            code, out, err = run_main(argv_of(d))
        finally:
            os.chdir(cwd)
        assert code == 2, (code, err)
        assert err.count("\n") == 1 and err.startswith("tiltmrac") and err.endswith("\n"), err
        assert "Traceback" not in err and "internal error" not in err, err
        assert out == ""
        assert snapshot(d) == before, "the command wrote into its working directory"


@SETTINGS
@given(bad_scenario_docs())
def test_malformed_scenario_files(case):
    doc, _ = case
    _check_refused({"s.toml": toml_dumps(doc).encode()}, lambda d: ["simulate", d / "s.toml", "--out", "out"])


@SETTINGS
@given(bad_files(SCENARIO_TEXT))
def test_truncated_or_binary_scenario_files(data):
    _check_refused({"s.toml": data}, lambda d: ["simulate", d / "s.toml", "--out", "out", "--quiet"])


@SETTINGS
@given(st.lists(BAD_SETS, min_size=1, max_size=3), st.sampled_from(["simulate", "paper", "campaign"]))
def test_bad_set_texts(sets, command):
    def argv(d):
        head = {"simulate": ["simulate", PAPER, "--out", "out"], "paper": ["paper", "--scenario", PAPER, "--out", "out"],
                "campaign": ["campaign", PAPER, "--n", "1", "--law", "pd", "--out", "out", "--workers", "1"]}[command]
        return head + [x for s in sets for x in ("--set", s)] + ["--quiet"]
    _check_refused({}, argv)


@SETTINGS
@given(bad_fly_docs())
def test_malformed_fly_configurations(case):
    doc, _ = case
    _check_refused({"fly.toml": toml_dumps(doc).encode()}, lambda d: ["fly", d / "fly.toml"])


@SETTINGS
@given(bad_files(_FLY_TEXT))
def test_truncated_or_binary_fly_configurations(data):
    _check_refused({"fly.toml": data}, lambda d: ["fly", d / "fly.toml"])


@SETTINGS
@given(st.sampled_from(["cart.mass", "rope.length", "vehicle.r_C[0]"]),
       st.sampled_from(["uniform(1e308,1.7e308)", "uniform(2,1)", "normal(0,-1)", "normal(1e200,1)", "[1e999]",
                        "uniform(nan,1)", "[]", "['a']", "beta(1,2)", "uniform(1,2,3)", "[True]", "uniform(1e400,2)"]))
def test_bad_campaign_draws(key, dist):
    _check_refused({}, lambda d: ["campaign", PAPER, "--n", "2", "--law", "pd", "--vary", f"{key}={dist}",
                                  "--out", "out", "--workers", "1", "--quiet"])


def test_the_unmutated_inputs_are_valid():
    """The generators mutate valid documents: the TOML writer round-trips both files."""
    assert S.from_dict(tomllib.loads(toml_dumps(SCENARIO_DOC))).name == "paper_cart"
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "fly.toml"
        p.write_text(toml_dumps(FLY_DOC))
        assert C.load_fly_config(p)["autopilot"]["T_max"] == 10.0


# ------------------------------------------------------------------ a few as subprocesses

def test_as_subprocesses(tmp_path):
    tiltmrac = Path(sys.executable).with_name("tiltmrac")
    (tmp_path / "s.toml").write_bytes(b"\xff\xfe" + SCENARIO_TEXT.encode())
    doc = copy.deepcopy(FLY_DOC)
    doc["autopilot"]["T_max"] = float("inf")
    (tmp_path / "fly.toml").write_text(toml_dumps(doc))
    before = snapshot(tmp_path)
    for argv in (["simulate", "s.toml", "--out", "out"], ["fly", "fly.toml"],
                 ["simulate", str(PAPER), "--out", "out", "--set", "rope.length=[", "--quiet"]):
        p = subprocess.run([str(tiltmrac), *argv], cwd=tmp_path, capture_output=True, text=True, timeout=60)
        assert p.returncode == 2 and p.stderr.count("\n") == 1 and "Traceback" not in p.stderr, (argv, p.stderr)
        assert p.stdout == ""
    assert snapshot(tmp_path) == before

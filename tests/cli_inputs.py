"""Inputs for the command-line tests: a fly configuration on free loopback ports, a TOML writer,
snapshots of a directory tree, and running ``cli.main`` in-process with stderr captured."""
from __future__ import annotations

import contextlib
import hashlib
import io
import json
import math
import os
import socket
from pathlib import Path

from tiltmrac.runtime import cli

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "scenarios" / "paper_cart.toml"
FLY_SITL = ROOT / "configs" / "fly_sitl.toml"


def free_udp_port() -> int:
    """A UDP port on 127.0.0.1 that nothing is bound to right now."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def fly_config_text(servo_port: str, out: str = "runs/flight") -> str:
    """configs/fly_sitl.toml with the mission by absolute path, free UDP ports, the given servo port and out."""
    text = FLY_SITL.read_text()
    text = text.replace('mission = "../scenarios/paper_cart.toml"', f'mission = "{PAPER}"')
    text = text.replace('"udpin:127.0.0.1:14550"', f'"udpin:127.0.0.1:{free_udp_port()}"')
    text = text.replace('"udpin:127.0.0.1:14551"', f'"udpin:127.0.0.1:{free_udp_port()}"')
    text = text.replace('port = "/tmp/tiltmrac-servos"', f'port = "{servo_port}"')
    text = text.replace('out = "runs/flight"', f'out = "{out}"')
    assert str(PAPER) in text and servo_port in text
    return text


def write_fly_config(d: Path, name="fly.toml", **kw) -> Path:
    path = Path(d) / name
    path.write_text(fly_config_text(str(Path(d) / "no-servos"), **kw))
    return path


# ------------------------------------------------------------------ TOML out

def toml_value(v) -> str:
    """One TOML value (inline): floats by repr (nan, inf), strings JSON-quoted, lists, inline tables."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(k)} = {toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(f"no TOML for {type(v).__name__}")


def toml_dumps(doc: dict) -> str:
    """A TOML document: scalar top-level keys first, then one [table] per dict value."""
    lines = [f"{json.dumps(k)} = {toml_value(v)}" for k, v in doc.items() if not isinstance(v, dict)]
    for k, v in doc.items():
        if isinstance(v, dict):
            lines.append(f"[{json.dumps(k)}]")
            lines += [f"{json.dumps(kk)} = {toml_value(vv)}" for kk, vv in v.items()]
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------------ running and watching

def snapshot(d: Path) -> dict:
    """relative path -> sha256 of every file (and '/' for every directory) under d."""
    d = Path(d)
    out = {}
    for root, dirs, files in os.walk(d):
        for name in dirs:
            out[os.path.relpath(os.path.join(root, name), d) + "/"] = "dir"
        for name in files:
            p = os.path.join(root, name)
            out[os.path.relpath(p, d)] = hashlib.sha256(Path(p).read_bytes()).hexdigest()
    return out


def run_main(argv) -> tuple[int, str, str]:
    """(exit code, stdout, stderr) of cli.main(argv), in-process; an argparse exit gives its code."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = cli.main([str(a) for a in argv])
        except SystemExit as exc:
            code = exc.code
    return int(code), out.getvalue(), err.getvalue()


def assert_one_line_error(code, err, *needles):
    """Exit BAD_INPUT, exactly one line on stderr, an error line (no traceback) naming every needle."""
    assert code == 2, (code, err)
    assert err.count("\n") == 1 and err.endswith("\n"), err
    assert "Traceback" not in err and "internal error" not in err, err
    assert err.startswith("tiltmrac"), err
    for n in needles:
        assert str(n) in err, (n, err)

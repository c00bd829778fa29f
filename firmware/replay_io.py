"""Parse the replay's output (firmware/replay.c) and compare two runs of it.

The replay prints every value as the hex digits of its IEEE-754 bit pattern
(8 digits: float32, 16: float64), so parsing is exact. Used by
tests/test_firmware.py and benchmarks/firmware_report.py; standard library only.
"""
from __future__ import annotations

import math
import struct
from dataclasses import dataclass, field

#: QEMU's Cortex-M4F board and the semihosting console on stdout; append ["-kernel", elf].
QEMU = ["qemu-system-arm", "-M", "mps2-an386", "-cpu", "cortex-m4", "-display", "none",
        "-monitor", "none", "-serial", "none", "-chardev", "stdio,id=semihost",
        "-semihosting-config", "enable=on,target=native,chardev=semihost"]

#: QEMU counting instructions: its virtual clock advances 2^0 ns per guest instruction,
#: so the SysTick ticks between two reads are a fixed multiple of the instructions run.
QEMU_ICOUNT = QEMU + ["-icount", "shift=0,align=off,sleep=off"]

#: The float image against the double host build: ||x_f32 - x_f64|| <= RTOL ||x_f64|| + ATOL[x]
#: for every output vector x of every step.
RTOL = 1e-3

#: Absolute floors: 1e-6 of each output's natural full scale (about 8 float32 ulps there,
#: eps = 1.19e-7), i.e. the resolution that a float computation of a quantity of that size
#: has. Only a vector whose norm falls to that level (a tilt crossing zero, phi_ref at 0,
#: V at the set point) is judged by the floor instead of relatively. Scales, for the replay's
#: vehicle (firmware/make_replay.py): T_max = 15 N; alpha_max = 0.785 rad; m g = 19.6 N for
#: u and v (N and N m); h_max = 185.5 for h; sqrt(h_max) = 13.6 for |dTheta| (the barrier
#: bounds it); 1 for the dimensionless V; 1 rad for phi_ref.
ATOL = {"T": 1.5e-5, "alpha": 7.9e-7, "u": 2.0e-5, "v": 2.0e-5, "h": 1.9e-4,
        "dtheta_norm": 1.4e-5, "V": 1e-6, "phi_ref": 1e-6}


@dataclass
class Replay:
    real: str                                   # "f32" or "f64"
    n: int
    fields: list[tuple[str, int]]               # [(name, length), ...] in print order
    init: int
    steps: list[int] = field(default_factory=list)          # k of each S line
    status: list[int] = field(default_factory=list)
    values: list[dict[str, list[float]]] = field(default_factory=list)
    ended: bool = False
    stack: int | None = None
    ticks: list[int] = field(default_factory=list)          # SysTick ticks of each step (image)
    calib: tuple[int, int] | None = None                    # (n, ticks of a 2 n instruction loop)

    def instructions(self) -> list[float]:
        """Instructions of each step, from its ticks and the calibration loop's ratio.

        Meaningful only for a run under QEMU_ICOUNT (QEMU's virtual clock counting
        instructions); the ratio is the loop's 2 n instructions per its ticks."""
        if self.calib is None or not self.ticks:
            return []
        n, ticks = self.calib
        return [t * (2 * n) / ticks for t in self.ticks]


def _real(token: str) -> float:
    if len(token) == 8:
        return struct.unpack(">f", bytes.fromhex(token))[0]
    if len(token) == 16:
        return struct.unpack(">d", bytes.fromhex(token))[0]
    raise ValueError(f"not a float32/float64 bit pattern: {token!r}")


def parse(text: str) -> Replay:
    lines = text.splitlines()
    if not lines or not lines[0].startswith("TILTMRAC-REPLAY 1 "):
        raise ValueError(f"not a replay output: {lines[:1]!r}")
    head = dict(kv.split("=", 1) for kv in lines[0].split()[2:])
    rep: Replay | None = None
    fields: list[tuple[str, int]] = []
    for line in lines[1:]:
        words = line.split()
        if not words:
            continue
        tag = words[0]
        if tag == "FIELDS":
            fields = [(w.split(":")[0], int(w.split(":")[1])) for w in words[1:]]
        elif tag == "INIT":
            rep = Replay(real=head["real"], n=int(head["n"]), fields=fields, init=int(words[1]))
        elif tag == "S":
            assert rep is not None, "S before INIT"
            nums = [_real(w) for w in words[3:]]
            want = sum(n for _, n in fields)
            if len(nums) != want:
                raise ValueError(f"step {words[1]}: {len(nums)} values, expected {want}")
            vals, i = {}, 0
            for name, n in fields:
                vals[name] = nums[i:i + n]
                i += n
            rep.steps.append(int(words[1]))
            rep.status.append(int(words[2], 16))
            rep.values.append(vals)
        elif tag == "END":
            assert rep is not None, "END before INIT"
            rep.ended = True
        elif tag == "STACK":
            assert rep is not None
            rep.stack = int(words[1])
        elif tag == "C":
            assert rep is not None
            rep.ticks.append(int(words[2]))
        elif tag == "CALIB":
            assert rep is not None
            rep.calib = (int(words[1]), int(words[2]))
        elif tag == "FAULT":
            raise RuntimeError(f"the image faulted: {line}")
    if rep is None:
        raise ValueError("no INIT line")
    return rep


def _norm(x):
    return math.sqrt(sum(v * v for v in x))


@dataclass
class Diff:
    k: int
    name: str
    err: float        # ||a - b||_2
    ref: float        # ||b||_2 (the reference's norm)
    tol: float        # rtol ||b|| + atol
    rel: float        # err / max(||b||, atol / rtol): the relative error the check uses

    @property
    def ok(self) -> bool:
        return self.err <= self.tol


def compare(a: Replay, b: Replay, rtol: float, atol: dict[str, float]) -> list[Diff]:
    """Norm-wise difference of every output vector of a against the reference b.

    Passes when ||a - b|| <= rtol ||b|| + atol[name]. Non-finite values must
    sit in the same places in both (and are then left out of the norms).
    """
    if a.fields != b.fields or a.steps != b.steps:
        raise ValueError("the two replays print different fields or steps")
    out = []
    for k, va, vb in zip(a.steps, a.values, b.values):
        for name, _ in a.fields:
            xa, xb = va[name], vb[name]
            fin_a = [math.isfinite(x) for x in xa]
            fin_b = [math.isfinite(x) for x in xb]
            if fin_a != fin_b:
                out.append(Diff(k, name, math.inf, math.nan, 0.0, math.inf))
                continue
            da = [x for x, f in zip(xa, fin_a) if f]
            db = [x for x, f in zip(xb, fin_b) if f]
            err = _norm([p - q for p, q in zip(da, db)])
            ref = _norm(db)
            floor = atol.get(name, 0.0)
            scale = max(ref, floor / rtol) if rtol > 0 else ref
            rel = err / scale if scale > 0 else (0.0 if err == 0 else math.inf)
            out.append(Diff(k, name, err, ref, rtol * ref + floor, rel))
    return out

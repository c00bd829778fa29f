"""The flight log (runtime/flight/flightlog.py): every row back exactly, NaN for what a row
lacks, a kill -9 loses at most the last 0.1 s, a stream cut anywhere is recovered, the report
reads a flight, and the loop statistics are the hand-computed percentiles."""
import json
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from tiltmrac.runtime.core import logio
from tiltmrac.runtime.core import metrics as M
from tiltmrac.runtime.flight import flightlog as F

#: Row i of the tests, the same in the test process and in the child that is killed:
#: every float column a distinct value (some -0.0, inf, NaN), a few left out of each row
#: (NaN expected), the rope and cart never given (a flight has no rope sensor).
ROW_SRC = '''
import math
from tiltmrac.runtime.core import logio

ABSENT = ("rope_tension", "cart_x", "cart_y")
FLOATS = [n for n in logio.COLUMNS[1:] if n != "status" and n not in ABSENT] + [
    "loop_period_s", "compute_s", "mocap_age_s", "attitude_age_s", "heartbeat_age_s"]


def row_of(i):
    row = {"t": i / 150.0, "status": (i * 7919) % 2 ** 31 - 2 ** 30, "mode": (i // 40) % 6,
           "failsafe": i % 32, "servo_error": (i // 7) % 128}
    for k, name in enumerate(FLOATS, 1):
        if (i + k) % 13 == 0:
            continue                                  # left out: NaN
        row[name] = math.sin(0.37 * i + k) * 10.0 ** (k % 9 - 4)
    special = (-0.0, math.inf, -math.inf, float("nan"), 5e-324, None)
    row["V"] = special[i % len(special)]              # None: NaN too
    return row
'''
_NS = {}
exec(ROW_SRC, _NS)
row_of = _NS["row_of"]

LAW, SCENARIO, T_MAX = "crmrac", "flight_test", 10.0
EXTRAS = [n for n, _ in F.FLIGHT_COLUMNS]


def expected(n):
    """The columns rows 0 .. n-1 must give: name -> array (float64 NaN where absent; int32)."""
    rows = [row_of(i) for i in range(n)]
    out = {}
    for name, dtype in F._standard_spec() + list(F.FLIGHT_COLUMNS):
        if dtype == "int32":
            out[name] = np.array([r[name] for r in rows], dtype=np.int32)
        else:
            vals = [r.get(name) for r in rows]
            out[name] = np.array([np.nan if v is None else v for v in vals], dtype=np.float64)
    return out


def assert_columns_equal(columns, n):
    """Bit-for-bit equality with the first n rows (NaN, -0.0 and subnormals included)."""
    want = expected(n)
    assert list(columns) == list(want)
    for name, a in want.items():
        assert columns[name].dtype == a.dtype and columns[name].tobytes() == a.tobytes(), name


def recorder(d, **kw):
    return F.FlightRecorder(d, law=LAW, scenario_name=SCENARIO, T_max=T_MAX, **kw)


# ---------------------------------------------------------------------- round trip

def test_rows_come_back_exactly_and_the_report_draws_them(tmp_path):
    d = tmp_path / "flight"
    rec = recorder(d, meta={"config": "test.toml"})
    for i in range(400):
        rec.append(row_of(i))
        if i == 100:
            rec.flush()
    rec.event("mode", t=0.5, old="idle", new="armed")
    summary = rec.close(True, None, {"pilot": "test"})
    log, metrics = logio.read_run(d)
    assert_columns_equal({**log.columns, **log.extra}, 400)
    assert list(log.extra) == EXTRAS and log.extra["mode"].dtype == np.int32
    assert (log.law, log.scenario, log.completed, log.failure) == (LAW, SCENARIO, True, None)
    assert log.meta["T_max"] == T_MAX and log.meta["config"] == "test.toml" and log.meta["source"] == "flight"
    rows = F.metric_rows(log.columns, log.extra)[0]          # the flying phase (docs/flying.md)
    assert metrics == json.loads(json.dumps(M.metrics(log, T_MAX, rows=rows)))
    run = json.loads((d / "run.json").read_text())
    assert run["summary"] == summary and summary["pilot"] == "test" and summary["events"] == {"mode": 1}
    assert summary["loop"]["cycles"] == 400 and run["stream"] == {"file": "flight.arrows", "ended": "eos", "rows": 400}
    assert run["extra_columns"] == EXTRAS

    from tiltmrac.runtime.report import make_report
    written = make_report([d], tmp_path / "report")
    assert all(p.is_file() and p.stat().st_size > 0 for p in written)
    assert any(p.name == "fig4_trajectory.png" for p in written)


def test_missing_values_are_nan_and_bad_rows_raise_without_being_logged(tmp_path):
    rec = recorder(tmp_path)
    ints = {"status": 0, "mode": 0, "failsafe": 0, "servo_error": 0}
    rec.append({"t": 0.0, **ints})
    with pytest.raises(KeyError, match="q_xx"):
        rec.append({"t": 1.0, "q_xx": 1.0, **ints})
    with pytest.raises(KeyError, match="'mode'"):
        rec.append({"t": 1.0, "status": 0, "failsafe": 0, "servo_error": 0})
    with pytest.raises(TypeError, match="failsafe"):
        rec.append({"t": 1.0, **ints, "failsafe": 1.5})
    with pytest.raises(ValueError, match="int32"):
        rec.append({"t": 1.0, **ints, "status": 2 ** 31})
    with pytest.raises(ValueError):
        rec.append({"t": 1.0, **ints, "h": "high"})
    rec.append({"t": 2.0, **ints, "mode": 2, "h": 0.5})
    assert rec.rows == 2
    rec.close(False, "test")
    log, _ = logio.read_run(tmp_path)
    assert log.steps == 2 and log.columns["t"].tolist() == [0.0, 2.0]
    assert log.columns["h"][1] == 0.5 and log.extra["mode"].tolist() == [0, 2]
    floats = {**log.columns, **log.extra}
    for name, a in floats.items():
        if a.dtype == np.float64 and name not in ("t", "h"):
            assert np.isnan(a).all(), name
    assert np.isnan(log.columns["h"][0])


def test_a_log_is_never_overwritten_and_a_finished_one_not_recovered(tmp_path):
    rec = recorder(tmp_path)
    rec.append(row_of(0))
    with pytest.raises(FileExistsError):
        recorder(tmp_path)
    rec.close(True)
    with pytest.raises(ValueError, match="closed"):
        rec.append(row_of(1))
    with pytest.raises(FileExistsError, match="finished"):
        F.recover(tmp_path)
    F.recover(tmp_path, force=True)
    log, _ = logio.read_run(tmp_path)
    assert log.steps == 1 and log.failure == "interrupted"


def test_summary_may_not_hide_the_computed_keys(tmp_path):
    rec = recorder(tmp_path)
    with pytest.raises(ValueError, match="loop"):
        rec.close(True, None, {"loop": 1})
    with pytest.raises(ValueError, match="metric_rows"):
        rec.close(True, None, {"metric_rows": 1})
    rec.close(True)


# ---------------------------------------------------------------------- crash safety

CHILD = ROW_SRC + '''
import sys, time
from tiltmrac.runtime.flight.flightlog import FlightRecorder

rec = FlightRecorder(sys.argv[1], law="crmrac", scenario_name="flight_test", T_max=10.0)
start, i = time.monotonic(), 0
while time.monotonic() - start < 20.0:             # the parent kills it long before
    rec.append(row_of(i))
    print("row", i + 1, repr(time.monotonic()), flush=True)
    if i % 10 == 0:
        rec.event("tick", t=i / 150.0, i=i)
        print("event", i, repr(time.monotonic()), flush=True)
    i += 1
    time.sleep(max(0.0, start + i / 150.0 - time.monotonic()))
'''


def run_and_kill(d, rows_before_kill, delay_s):
    """Run CHILD, SIGKILL it delay_s after it printed rows_before_kill; (t_kill, rows, events) printed."""
    proc = subprocess.Popen([sys.executable, "-c", CHILD, str(d)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    guard = threading.Timer(30.0, proc.kill)          # a hung child cannot hang the test
    guard.start()
    try:
        lines = []
        for line in proc.stdout:
            lines.append(line)
            if line.startswith(f"row {rows_before_kill} "):
                break
        time.sleep(delay_s)
        t_kill = time.monotonic()
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
        lines += proc.stdout.read().splitlines()
    finally:
        guard.cancel()
        proc.stdout.close()
        err = proc.stderr.read()
        proc.stderr.close()
    assert proc.returncode == -signal.SIGKILL, err
    rows = {int(w[1]): float(w[2]) for w in map(str.split, lines) if w and w[0] == "row"}
    events = [int(w[1]) for w in map(str.split, lines) if w and w[0] == "event"]
    return t_kill, rows, events


@pytest.mark.parametrize("delay_s", [0.0, 0.017, 0.036])
def test_kill_9_loses_at_most_the_last_100_ms(tmp_path, delay_s):
    t_kill, printed, events = run_and_kill(tmp_path, 150, delay_s)    # ~1 s of appends at 150 Hz
    n_printed = max(printed)
    assert n_printed >= 150
    F.recover(tmp_path)
    log, _ = logio.read_run(tmp_path)
    n = log.steps
    assert_columns_equal({**log.columns, **log.extra}, n)             # nothing corrupted
    assert n <= n_printed + 1                                         # + one appended, not yet printed
    old = [k for k, t in printed.items() if t <= t_kill - 0.1]
    assert n >= max(old), f"lost row {max(old)} appended {t_kill - printed[max(old)]:.3f} s before the kill"
    lost = [t_kill - t for k, t in printed.items() if k > n]
    print(f"\nkill -9 after {n_printed} rows: recovered {n}, lost {len(lost)}, "
          f"oldest lost {max(lost, default=0.0) * 1e3:.1f} ms before the kill")
    assert (log.completed, log.failure) == (False, "interrupted")
    run = json.loads((tmp_path / "run.json").read_text())
    assert run["stream"]["ended"] == "cut" and run["steps"] == n

    got = F.read_events(tmp_path / F.EVENTS)                          # every line whole and in order
    lines = (tmp_path / F.EVENTS).read_text().splitlines()
    assert len(got) == len(lines) and all(e["kind"] == "tick" for e in got)
    ticks = [e["i"] for e in got]
    assert ticks[:len(events)] == events and len(ticks) <= len(events) + 1
    assert run["summary"]["events"] == {"tick": len(ticks)}


def test_a_stalled_loop_still_gets_its_rows_to_disk(tmp_path):
    rec = recorder(tmp_path, flush_every_s=0.05)
    for i in range(3):
        rec.append(row_of(i))
    time.sleep(0.15)                                  # no append: the background thread writes them
    _, columns, ended = F.read_stream(tmp_path / F.STREAM)
    assert ended == "cut"
    assert_columns_equal(columns, 3)
    rec.close(True)


def test_a_stream_cut_anywhere_keeps_every_complete_batch(tmp_path):
    rec = recorder(tmp_path / "live", flush_every_s=3600.0)
    stream = tmp_path / "live" / F.STREAM
    ends, rows = [stream.stat().st_size], [0]          # after the schema, after each batch
    for size in (1, 5, 2, 7, 3):
        for j in range(size):
            rec.append(row_of(rows[-1] + j))
        rec.flush()
        ends.append(stream.stat().st_size)
        rows.append(rows[-1] + size)
    data = stream.read_bytes()
    rec.close(True)
    _, columns, ended = F.read_stream(stream)
    assert ended == "eos" and stream.read_bytes() == data + F._EOS
    assert_columns_equal(columns, rows[-1])
    cut_file = tmp_path / "cut.arrows"
    near = {e + k for e in ends for k in range(-9, 10)}
    for cut in sorted(near | set(range(0, len(data), 61)) | {len(data)}):
        cut_file.write_bytes(data[:cut])
        if cut < ends[0]:
            with pytest.raises(ValueError, match="schema"):
                F.read_stream(cut_file)
            continue
        n = rows[max(k for k, e in enumerate(ends) if e <= cut)]
        header, columns, ended = F.read_stream(cut_file)
        assert ended == "cut" and header["law"] == LAW, cut
        assert_columns_equal(columns, n)

    for cut in (ends[2] + 100, ends[3], len(data) - 1):                # the whole recovery
        d = tmp_path / f"cut{cut}"
        d.mkdir()
        (d / F.STREAM).write_bytes(data[:cut])
        F.recover(d)
        log, _ = logio.read_run(d)
        assert log.steps == rows[max(k for k, e in enumerate(ends) if e <= cut)]
        assert_columns_equal({**log.columns, **log.extra}, log.steps)
        assert json.loads((d / "run.json").read_text())["summary"]["events"] == {}


def test_events_are_json_lines_with_plain_values(tmp_path):
    rec = recorder(tmp_path)
    rec.event("failsafe", t=1.5, cause="MOCAP_STALE", age_s=np.float64(np.inf), bits={1: np.int32(3)})
    rec.event("link_reject", reason="unsigned", src=(1, 1))
    rec.close(False, "failsafe")
    got = F.read_events(tmp_path / F.EVENTS)
    assert [e["kind"] for e in got] == ["failsafe", "link_reject"]
    assert got[0]["age_s"] is None and got[0]["bits"] == {"1": 3} and got[1]["src"] == [1, 1]
    assert all(isinstance(e["t_wall"], float) for e in got)
    run = json.loads((tmp_path / "run.json").read_text())
    assert run["summary"]["events"] == {"failsafe": 1, "link_reject": 1} and run["failure"] == "failsafe"
    with pytest.raises(ValueError, match="closed"):
        rec.event("late")


# ---------------------------------------------------------------------- loop statistics

def test_loop_stats_are_the_hand_computed_percentiles():
    ms = 1e-3
    periods = np.array([np.nan, 7.0, 6.0, 9.0, 7.0, 6.5]) * ms      # the first cycle has no period
    compute = np.array([3.0, 1.0, 4.0, 2.0]) * 1e-4
    s = F.loop_stats(periods, compute, nominal_s=1.0 / 150.0)
    # sorted periods 6, 6.5, 7, 7, 9 ms: p50 the middle, p99 at index 3.96 -> 7 + 0.96 * 2
    # |period - 20/3 ms| sorted: 1/6, 1/3, 1/3, 2/3, 7/3 ms -> p50 1/3, p99 2/3 + 0.96 * 5/3
    # compute sorted 1, 2, 3, 4 (1e-4 s): p50 2.5, p99 at index 2.97 -> 3.97
    want = {"cycles": 6, "nominal_period_s": 1.0 / 150.0, "rate_hz": 1.0 / (7.1 * ms),
            "period_p50_s": 7.0 * ms, "period_p99_s": 8.92 * ms, "period_max_s": 9.0 * ms,
            "jitter_p50_s": ms / 3.0, "jitter_p99_s": (2.0 / 3.0 + 1.6) * ms,
            "compute_p50_s": 2.5e-4, "compute_p99_s": 3.97e-4, "compute_max_s": 4e-4}
    assert list(s) == list(want)
    assert s == {k: pytest.approx(v, rel=1e-12) for k, v in want.items()}
    line = F.format_loop_stats(s)
    assert "140.85 Hz" in line and "jitter p50 0.333 p99 2.267 ms" in line and "max 0.400 ms" in line


def test_loop_stats_of_no_samples_are_none():
    s = F.loop_stats([np.nan], [])
    assert s["cycles"] == 1 and s["rate_hz"] is None and s["jitter_p99_s"] is None
    assert "n/a" in F.format_loop_stats(s)


def test_importing_the_flight_log_imports_no_derivation_tools():
    code = ("import sys, tiltmrac.runtime.flight.flightlog\n"
            "bad = sorted(m for m in ('sympy', 'casadi', 'jinja2') if m in sys.modules)\n"
            "assert not bad, bad")
    subprocess.run([sys.executable, "-c", code], check=True, cwd="/", timeout=60)

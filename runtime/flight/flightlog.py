"""Crash-safe log of every control cycle of a flight, in the simulator's run-directory format.

``FlightRecorder(DIR, law=..., scenario_name=..., T_max=...)`` takes one row per
control cycle (``append(row)``: a dict of the simulator's 65 columns,
runtime/core/logio.py ``COLUMNS``, plus the flight's ``extra_columns``, by default
``FLIGHT_COLUMNS``) and writes

- ``DIR/flight.arrows``: an Arrow IPC *stream* (the schema, written when the recorder
  opens, then record batches, then the end-of-stream marker at ``close``). Rows are
  buffered and written as one batch by the first ``append`` at least
  ``flush_every_s`` of wall time after the previous batch, so while the loop runs a
  row waits at most flush_every_s + one period; a background thread writes the rows
  of a loop that stopped appending, 1.5 to 1.75 flush_every_s after the previous
  batch. Each batch goes to the kernel in one ``os.write`` (no user-space buffer, the
  equivalent of ``flush()``), which is enough against ``kill -9`` of this process:
  the data are in the page cache and reach the file whatever happens to the
  process. ``fsync=True`` also forces them to the disk after each batch, which
  protects against power loss or a kernel crash, at the cost of a disk write per
  batch (milliseconds on an SD card).
- ``DIR/events.jsonl``: ``event(kind, **fields)`` writes one JSON object per line
  (``kind``, ``t_wall`` unix time in s, the fields), flushed at each line (and
  fsync'ed with ``fsync=True``): failsafe entries, link rejections, servo errors,
  mode changes, as the runner reports them. Events that may come by the thousand (rejected
  packets, servo bus faults) go through an ``EventTally`` (``tally(kind)``): one line per
  key (e.g. link and reason) per second at most, carrying the count since the previous
  line of that key and the total, so a flood cannot grow the file or stall the loop.

``close(completed, failure, summary)`` ends the stream and writes ``DIR/log.parquet``,
``DIR/run.json`` and ``DIR/metrics.json`` through logio/metrics, so ``tiltmrac report
DIR`` reads a flight like a simulated run (the extra columns come back in
``FlightLog.extra``). ``recover(DIR)`` does the same from a stream cut anywhere
(after ``kill -9``, power loss): every complete batch is kept, the cut tail is
dropped, and the run is marked ``completed = false, failure = "interrupted"``.

Column values: float columns take any real number; a missing one, or None, is NaN
(never dropped). Integer columns (``status``, ``mode``, ``failsafe``,
``servo_error``: int32) have no NaN, so a row without one raises, as does a row
with a name that is not a column. Nothing here imports sympy or casadi.
"""
from __future__ import annotations

import json
import math
import os
import threading
import time
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from ..core import logio
from ..core.jsonio import jsonable
from ..core.metrics import metrics
from ..core.realtime import raise_priority

__all__ = ["FLIGHT_COLUMNS", "MODES", "STREAM", "EVENTS", "TALLY_PERIOD_S", "EventTally", "FlightRecorder",
           "recover", "read_stream", "read_events", "loop_stats", "format_loop_stats", "metric_rows"]

#: The flight's columns after the simulator's: (name, dtype). mode: MODES code;
#: failsafe: cause bits; loop_period_s: s since the previous cycle started;
#: compute_s: s the cycle took; command_latency_s: s from the cycle's start to its thrusts on the
#: autopilot link (NaN in a cycle that sent none); *_age_s: s since the newest sample of that link;
#: servo_error: OR of the servos' Protocol 1.0 error bits.
FLIGHT_COLUMNS = (("mode", "int32"), ("failsafe", "int32"), ("loop_period_s", "float64"),
                  ("compute_s", "float64"), ("command_latency_s", "float64"), ("mocap_age_s", "float64"), ("attitude_age_s", "float64"),
                  ("heartbeat_age_s", "float64"), ("servo_error", "int32"))

#: The state machine's codes in the ``mode`` column (runtime/flight/runner.py); new ones go at the end,
#: so that a code keeps its meaning in old logs. handed_over: the watch after a handover to PX4.
MODES = {"idle": 0, "armed": 1, "flying": 2, "landing": 3, "failsafe": 4, "done": 5, "handed_over": 6}

STREAM, EVENTS = "flight.arrows", "events.jsonl"
_META = b"tiltmrac.flight"
_EOS = b"\xff\xff\xff\xff\x00\x00\x00\x00"
_INT32 = (-2 ** 31, 2 ** 31)
_CAPACITY = 1024                    # rows buffered at most before a batch is written anyway
#: s: an EventTally key writes one line per period at most (its first occurrence at once).
TALLY_PERIOD_S = 1.0


class EventTally:
    """Rate-limited events with counts: at most one line per key per period_s.

    ``note(key, n=1, **sample)`` counts n occurrences of key (a dict of JSON-safe fields,
    e.g. {"link": "mocap", "reason": "bad_data"}). The first occurrence of a key, and
    the first one at least period_s after that key's previous line, is written at once
    through emit(kind, **key, count=, total=, **sample): count is the occurrences since
    the previous line of the key, total all of them so far, sample the newest
    occurrence's fields. ``flush_due()`` writes the keys whose count waited period_s
    (the recorder's watch thread calls it), ``flush()`` every waiting count (at close),
    so no occurrence goes uncounted. ``totals``: key tuple -> count. Thread-safe.
    """

    def __init__(self, emit, kind: str, period_s: float = TALLY_PERIOD_S, clock=time.monotonic):
        self._emit, self.kind, self.period_s, self.clock = emit, str(kind), float(period_s), clock
        self._lock = threading.Lock()
        self._pending: dict = {}            # key tuple -> (count since the last line, newest sample)
        self._last: dict = {}               # key tuple -> clock time of its last line
        self.totals: dict = {}              # key tuple -> count

    def note(self, key: dict, n: int = 1, **sample: object) -> None:
        """Count n occurrences of key; write a line now when the key has none from the last period_s."""
        k = tuple(key.items())
        with self._lock:
            self.totals[k] = self.totals.get(k, 0) + n
            self._pending[k] = (self._pending.get(k, (0, None))[0] + n, sample)
            last = self._last.get(k)
            if last is None or self.clock() - last >= self.period_s:
                self._write(k)

    def flush_due(self) -> None:
        """Write the waiting counts of keys whose last line is period_s old."""
        with self._lock:
            now = self.clock()
            for k in [k for k in self._pending if now - self._last.get(k, -math.inf) >= self.period_s]:
                self._write(k)

    def flush(self) -> None:
        """Write every waiting count now."""
        with self._lock:
            for k in list(self._pending):
                self._write(k)

    def _write(self, k):
        """Under the lock: key k's waiting count as one line."""
        count, sample = self._pending.pop(k)
        self._last[k] = self.clock()
        self._emit(self.kind, **dict(k), count=count, total=self.totals[k], **(sample or {}))


class FlightRecorder:
    """The log of one flight; see the module docstring.

    out_dir: the run directory (created; a directory that already holds a flight
    stream is refused, a log is never overwritten). law: crmrac | emod | pd | locked.
    scenario_name: the mission's name (the report's label). T_max: N, per-propeller
    thrust limit (metrics, Fig. 8). extra_columns: names (float64) or (name, dtype)
    pairs, dtype "float64" or "int32". flush_every_s: s of wall time between batches
    at most. nominal_period_s: s, the loop's period (jitter reference). fsync: also
    fsync each batch and event line. meta: JSON-safe facts kept in the log's meta.
    ``rows``: the number of rows appended so far.
    """

    def __init__(self, out_dir, *, law, scenario_name, T_max, extra_columns=FLIGHT_COLUMNS,
                 flush_every_s=0.05, nominal_period_s=1.0 / 150.0, fsync=False, meta=None):
        import pyarrow as pa

        self.dir = Path(out_dir)
        self.flush_every_s, self.fsync = float(flush_every_s), bool(fsync)
        self._t0 = time.monotonic()
        extras = _extra_spec(extra_columns)
        self._schema = _schema(pa, extras, _header(law, scenario_name, T_max, nominal_period_s,
                                                   self.flush_every_s, self.fsync, meta))
        self._setup_buffers(extras)
        self.dir.mkdir(parents=True, exist_ok=True)
        self._fd = os.open(self.dir / STREAM, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        self._events = open(self.dir / EVENTS, "x", encoding="utf-8")
        self._write(self._schema.serialize())            # the stream's first message, on disk now
        self._lock, self._event_lock = threading.Lock(), threading.Lock()
        self._last_flush, self._error, self.closed = time.monotonic(), None, False
        self.rows = 0
        self._tallies: list[EventTally] = []
        self._stop = threading.Event()
        self.watch_priority: str | None = None
        self._thread = threading.Thread(target=self._watch, name="flightlog-flush", daemon=True)
        self._thread.start()

    def _setup_buffers(self, extras):
        spec = _standard_spec() + extras
        self._fnames = [n for n, d in spec if d == "float64"]
        self._inames = [n for n, d in spec if d == "int32"]
        self._known = frozenset(n for n, _ in spec)
        self._order = [(d == "int32", (self._inames if d == "int32" else self._fnames).index(n)) for n, d in spec]
        self._fbuf = np.empty((_CAPACITY, len(self._fnames)))
        self._ibuf = np.empty((_CAPACITY, len(self._inames)), dtype=np.int32)
        self._n = 0

    # ------------------------------------------------------------------ rows
    def append(self, row: dict) -> None:
        """Add one cycle's row: column name -> value (units of docs/simulation.md and FLIGHT_COLUMNS).

        A missing float column, or None, is NaN. Raises KeyError for a name that is
        not a column or a missing int32 column, TypeError / ValueError for a value
        that is not a number (int32 columns: an integer in range); the row is then
        not logged. Writes a batch when flush_every_s has passed since the last one.
        """
        if not row.keys() <= self._known:
            raise KeyError(f"FlightRecorder: unknown column(s) {sorted(set(row) - self._known)}")
        ints = [_int32(n, row) for n in self._inames]
        with self._lock:
            self._raise_if_failed()
            i = self._n
            self._fbuf[i] = [row.get(n, math.nan) for n in self._fnames]    # None -> NaN, text raises
            self._ibuf[i] = ints
            self._n = i + 1
            self.rows += 1
            if self._n == _CAPACITY or time.monotonic() - self._last_flush >= self.flush_every_s:
                self._flush()

    def flush(self) -> None:
        """Write the buffered rows now (one batch) and hand them to the kernel."""
        with self._lock:
            self._raise_if_failed()
            self._flush()

    def _flush(self):
        """Under the lock: the buffered rows as one record batch, handed to the kernel."""
        import pyarrow as pa

        n, self._last_flush = self._n, time.monotonic()
        if n == 0 or self.closed:
            return
        cols = (_columns(pa, pa.float64(), self._fbuf[:n], 8), _columns(pa, pa.int32(), self._ibuf[:n], 4))
        arrays = [cols[is_int][k] for is_int, k in self._order]
        self._write(pa.RecordBatch.from_arrays(arrays, schema=self._schema).serialize())
        self._n = 0

    def _write(self, data):
        """Hand data (bytes-like) to the kernel in full, then fsync if asked."""
        view = memoryview(data)
        while view.nbytes:
            view = view[os.write(self._fd, view):]
        if self.fsync:
            os.fsync(self._fd)

    def _watch(self):
        """Background thread: write the rows of a loop that stopped appending (1.5 flush_every_s stale),
        and the tallies' counts that are due.

        It runs at the control loop's real-time priority (``raise_priority``; ``watch_priority``
        says what it got): it takes the interpreter's lock every flush_every_s / 4, and a thread of
        ordinary priority that a busy machine preempts while holding that lock stalls the loop
        until it runs again (the lock has no priority inheritance)."""
        self.watch_priority = raise_priority()
        while not self._stop.wait(self.flush_every_s / 4.0):
            self._flush_tallies(due_only=True)
            with self._lock:
                stale = time.monotonic() - self._last_flush >= 1.5 * self.flush_every_s
                if self._n and self._error is None and stale:
                    try:
                        self._flush()
                    except Exception as err:        # noqa: BLE001 - raised again by the next append
                        self._error = err

    def _raise_if_failed(self):
        if self.closed:
            raise ValueError(f"FlightRecorder {self.dir}: closed")
        if self._error is not None:
            raise OSError(f"FlightRecorder {self.dir}: writing the log failed") from self._error

    # ------------------------------------------------------------------ events
    def tally(self, kind: str, period_s: float = TALLY_PERIOD_S) -> EventTally:
        """A new EventTally writing kind events here, flushed by the watch thread and at close."""
        t = EventTally(self.event, kind, period_s)
        self._tallies.append(t)
        return t

    def _flush_tallies(self, due_only: bool) -> None:
        for t in list(self._tallies):
            try:
                t.flush_due() if due_only else t.flush()
            except ValueError:                       # closed meanwhile: close() flushed them first
                pass

    def event(self, kind: str, **fields: object) -> None:
        """Append one event line to events.jsonl: kind, t_wall (unix s) and fields (JSON-safe; t: flight s)."""
        line = json.dumps(jsonable({"kind": kind, "t_wall": time.time(), **fields}), allow_nan=False)
        with self._event_lock:
            if self._events.closed:
                raise ValueError(f"FlightRecorder {self.dir}: closed")
            self._events.write(line + "\n")
            self._events.flush()
            if self.fsync:
                os.fsync(self._events.fileno())

    # ------------------------------------------------------------------ the end
    def close(self, completed: bool, failure: str | None = None, summary: dict | None = None) -> dict:
        """End the stream and write log.parquet, run.json, metrics.json; return run.json's summary.

        completed: the flight ended as planned; failure: None or why not. summary:
        JSON-safe facts for run.json's "summary", beside the computed "loop"
        (loop_stats of the logged loop_period_s and compute_s), "events" (count
        per kind) and "metric_rows" (``metric_rows``'s counts); it may not use those keys.
        """
        _check_summary(summary)
        self._stop.set()
        self._thread.join()
        self._flush_tallies(due_only=False)
        with self._lock:
            self._raise_if_failed()
            self._flush()
            self.closed = True
            self._write(_EOS)
            os.close(self._fd)
        with self._event_lock:
            self._events.close()
        return _finish(self.dir, completed, failure, summary, time.monotonic() - self._t0)


def recover(out_dir: str | Path, *, force: bool = False) -> dict:
    """Turn DIR/flight.arrows, however cut, into log.parquet, run.json, metrics.json; return the summary.

    Every complete batch is kept; the run is completed = false, failure =
    "interrupted"; wall_s is the stream file's last write minus the flight's start.
    Refuses (FileExistsError) a directory already finished unless force.
    Raises ValueError when the stream does not hold its schema (cut in its first bytes).
    """
    d = Path(out_dir)
    if not force and all((d / n).is_file() for n in ("log.parquet", "run.json", "metrics.json")):
        raise FileExistsError(f"{d}: the flight log is already finished (recover(force=True) redoes it)")
    header = read_stream(d / STREAM)[0]
    wall = os.stat(d / STREAM).st_mtime - header["start_unix"]
    return _finish(d, False, "interrupted", None, wall)


# ---------------------------------------------------------------------- reading back

def read_stream(path: str | Path) -> tuple[dict, dict[str, np.ndarray], str]:
    """Read a flight stream, keeping every complete batch: (header dict, columns dict, ended).

    columns: name -> array in schema order (the standard then the extra ones).
    ended: "eos" when the stream was closed, "cut" when it stops without the
    end-of-stream marker (the incomplete tail, if any, is dropped).
    """
    import pyarrow as pa

    path = Path(path)
    with pa.OSFile(os.fspath(path), "rb") as source:         # reads copy: nothing points into the file
        try:
            reader = pa.ipc.open_stream(source)
        except (pa.ArrowException, OSError) as err:
            raise ValueError(f"{path}: no complete stream schema ({err})") from None
        batches, end = _complete_batches(reader, source)
    schema = reader.schema
    table = pa.Table.from_batches(batches, schema=schema)
    columns = {name: table.column(name).to_numpy() for name in schema.names}
    return json.loads(schema.metadata[_META]), columns, "eos" if _eos_at(path, end) else "cut"


def _complete_batches(reader, source):
    """(every batch that reads and validates whole, byte offset where the last one ends)."""
    import pyarrow as pa

    batches: list = []
    end = source.tell()
    while True:
        try:
            batch = reader.read_next_batch()
            batch.validate(full=True)
        except (StopIteration, pa.ArrowException, OSError):    # the end, or the tail cut mid-message
            return batches, end
        batches.append(batch)
        end = source.tell()


def _eos_at(path, offset):
    """True when the file is exactly its first offset bytes and the end-of-stream marker."""
    with open(path, "rb") as f:
        f.seek(offset)
        return f.read() == _EOS


def read_events(path: str | Path) -> list[dict]:
    """The events of DIR/events.jsonl as dicts, in order; a cut last line is dropped."""
    path = Path(path)
    if not path.is_file():
        return []
    out = []
    for line in path.read_text(encoding="utf-8").splitlines():
        try:
            out.append(json.loads(line))
        except json.JSONDecodeError:
            continue                               # only a write cut by the kill can be incomplete
    return out


def _finish(d, completed, failure, summary, wall_s):
    """Write the run directory from the stream and the events; return run.json's summary."""
    _check_summary(summary)
    header, columns, ended = read_stream(d / STREAM)
    std = {n: columns[n] for n in logio.COLUMNS}
    extra = {n: v for n, v in columns.items() if n not in logio.COLUMNS}
    nan = np.full(std["t"].size, np.nan)
    loop = loop_stats(extra.get("loop_period_s", nan), extra.get("compute_s", nan), header["nominal_period_s"])
    counts: dict = {}
    for e in read_events(d / EVENTS):
        counts[str(e.get("kind"))] = counts.get(str(e.get("kind")), 0) + 1
    rows, row_counts = metric_rows(std, extra)
    full = {"loop": loop, "events": counts, "metric_rows": row_counts, **(summary or {})}
    meta = {**header["meta"], "T_max": header["T_max"], "source": "flight",
            **{k: header[k] for k in ("nominal_period_s", "flush_every_s", "fsync", "start_unix")}}
    log = logio.FlightLog(columns=std, law=header["law"], scenario=header["scenario"], completed=bool(completed),
                          failure=failure, wall_s=float(wall_s), meta=meta, extra=extra)
    record = {"source": "flight", "stream": {"file": STREAM, "ended": ended, "rows": log.steps},
              "summary": full}
    logio.write_flight_run(d, log, metrics=metrics(log, T_max=header["T_max"], rows=rows), record=record)
    return full


#: The q columns: a row of the flying phase without a finite measurement does not count.
_Q_COLUMNS = tuple(f"q_{a}" for a in ("x", "y", "z", "phi", "theta", "psi"))


def metric_rows(columns: dict[str, np.ndarray], extra: dict[str, np.ndarray]) -> tuple[np.ndarray, dict]:
    """The rows a flight's metrics count (docs/flying.md, "Metrics of a flight"): (mask, counts).

    columns: the standard columns (name -> (N,)); extra: the flight's, with ``mode``.
    The flying phase is the rows logged in mode "flying": from the mission clock's start
    (t = 0, the cycle after the first command, sent in "armed") up to the cycle before the
    landing or a failsafe begins. Idle, armed, landing, failsafe and done rows do not count;
    nor does a flying row whose q is not finite (a link that had no sample), which is
    counted. mask: bool (N,). counts: JSON-safe {"phase", "rows", "flying", "counted",
    "excluded_nonfinite_q"}; a log without a mode column counts no row.
    """
    n = columns["t"].size
    mode = extra.get("mode")
    flying = np.zeros(n, bool) if mode is None else np.asarray(mode) == MODES["flying"]
    finite_q = np.all([np.isfinite(columns[name]) for name in _Q_COLUMNS], axis=0) if n else np.zeros(0, bool)
    rows = flying & finite_q
    return rows, {"phase": "mode == flying, q finite", "rows": int(n), "flying": int(np.sum(flying)),
                  "counted": int(np.sum(rows)), "excluded_nonfinite_q": int(np.sum(flying & ~finite_q))}


def _check_summary(summary):
    clash = sorted({"loop", "events", "metric_rows"} & set(summary or {}))
    if clash:
        raise ValueError(f"summary keys {clash} are computed by the flight log")


# ---------------------------------------------------------------------- loop statistics

def loop_stats(periods_s: ArrayLike, compute_s: ArrayLike, nominal_s: float = 1.0 / 150.0) -> dict:
    """Loop timing: rate, period and jitter percentiles, compute time percentiles.

    periods_s: s between consecutive cycle starts; compute_s: s each cycle took;
    non-finite entries (the first cycle's NaN period) are left out. nominal_s: s,
    the intended period. rate_hz = 1 / mean(period); jitter = |period - nominal_s|;
    percentiles by linear interpolation (numpy's default). A statistic of no
    samples is None.
    """
    p, c = _finite(periods_s), _finite(compute_s)
    jitter = np.abs(p - nominal_s)
    return {"cycles": int(np.asarray(periods_s).size), "nominal_period_s": float(nominal_s),
            "rate_hz": float(1.0 / np.mean(p)) if p.size else None,
            "period_p50_s": _pct(p, 50), "period_p99_s": _pct(p, 99), "period_max_s": _pct(p, 100),
            "jitter_p50_s": _pct(jitter, 50), "jitter_p99_s": _pct(jitter, 99),
            "compute_p50_s": _pct(c, 50), "compute_p99_s": _pct(c, 99), "compute_max_s": _pct(c, 100)}


def format_loop_stats(stats: dict) -> str:
    """One line for the end of a flight: rate (Hz), jitter and compute percentiles (ms)."""
    def ms(key):
        v = stats.get(key)
        return "n/a" if v is None else f"{v * 1e3:.3f}"

    rate = stats.get("rate_hz")
    return (f"loop {'n/a' if rate is None else f'{rate:.2f}'} Hz over {stats.get('cycles', 0)} cycles; "
            f"jitter p50 {ms('jitter_p50_s')} p99 {ms('jitter_p99_s')} ms; "
            f"compute p50 {ms('compute_p50_s')} p99 {ms('compute_p99_s')} max {ms('compute_max_s')} ms")


def _finite(x):
    a = np.asarray(x, dtype=float).ravel()
    return a[np.isfinite(a)]


def _pct(a, q):
    return float(np.percentile(a, q)) if a.size else None


# ---------------------------------------------------------------------- construction helpers

def _standard_spec():
    """(name, dtype) of logio.COLUMNS: float64, status int32."""
    return [(n, a.dtype.name) for n, a in logio.zeros_columns(0).items()]


def _extra_spec(extra_columns):
    spec: list = []
    for c in extra_columns:
        name, dtype = (c, "float64") if isinstance(c, str) else tuple(c)
        if dtype not in ("float64", "int32"):
            raise ValueError(f"FlightRecorder: extra column {name!r} dtype must be float64 or int32, got {dtype!r}")
        if name in logio.COLUMNS or name in (n for n, _ in spec):
            raise ValueError(f"FlightRecorder: extra column {name!r} repeats a column")
        spec.append((name, dtype))
    return spec


def _header(law, scenario_name, T_max, nominal_period_s, flush_every_s, fsync, meta):
    return {"law": str(law), "scenario": str(scenario_name), "T_max": float(T_max),
            "nominal_period_s": float(nominal_period_s), "flush_every_s": flush_every_s, "fsync": fsync,
            "start_unix": time.time(), "meta": jsonable(dict(meta or {}))}


def _schema(pa, extras, header):
    types = {"float64": pa.float64(), "int32": pa.int32()}
    fields = [pa.field(n, types[d]) for n, d in _standard_spec() + extras]
    return pa.schema(fields, metadata={_META: json.dumps(header, allow_nan=False).encode()})


def _columns(pa, arrow_type, block, itemsize):
    """The columns of a (rows, cols) block as Arrow arrays sharing one contiguous copy."""
    rows = block.shape[0]
    buf = pa.py_buffer(np.ascontiguousarray(block.T))
    size = rows * itemsize
    return [pa.Array.from_buffers(arrow_type, rows, [None, buf.slice(k * size, size)])
            for k in range(block.shape[1])]


def _int32(name, row):
    """row[name] as an int32-range Python int; KeyError when missing, TypeError/ValueError when not one."""
    try:
        v = row[name]
    except KeyError:
        raise KeyError(f"FlightRecorder: int32 column {name!r} missing (it has no NaN)") from None
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, np.integer)):
        raise TypeError(f"FlightRecorder: column {name!r} must be an integer, got {v!r}")
    if not _INT32[0] <= v < _INT32[1]:
        raise ValueError(f"FlightRecorder: column {name!r} = {v} is outside int32")
    return int(v)

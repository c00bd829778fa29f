"""Summary of a campaign: violation rates, error percentiles and paired law comparisons.

``summarize(runs, meta)`` reduces the rows of ``DIR/runs.parquet`` (one per (run, law),
columns of docs/simulation.md's metrics plus ``run``, ``law``, ``seed``, the varied keys,
``failure`` and ``error``) to a JSON-safe dict; ``write_summary(out, runs, meta)`` writes

- ``summary.json``: that dict;
- ``summary.md``: a table per law (violation rate with its Wilson 95 % interval,
  percentiles, crashes, errors), the paired comparison and the campaign's meta;
- ``h_min_vs_<key>.png``: h_min against each varied key, per law, crashes marked x;
- ``errors_by_law.png``: box plots of pos_err_Linf, pitch_Linf_deg, thrust_ratio_Linf;
- ``violations_by_law.png``: the violation rate per law with its interval.

Definitions, per law:

- *errored*: ``error`` not null (the run raised). Excluded from every rate and
  percentile below, and listed.
- *rated* runs: the others. *completed*: ``completed`` true; *crashed*: not completed.
- *violation*: ``h_first_violation_s`` not NaN (h <= 0 at some sample; a crash after
  h <= 0 counts too). Rate = violations / rated runs.
- percentiles (numpy's linear interpolation) over the rated runs, NaN ignored; a run
  that stopped early is normed over its logged part only.

Paired comparison, for each pair of laws (A, B), over the draws (``run``) both flew
without error: the share where A's pos_err_Linf < B's, and the draws that one law
violated and the other did not.

Figures are drawn on ``matplotlib.figure.Figure`` objects (Agg canvas, no pyplot), in
the report's colours and line styles per law (runtime/report.py).
"""
from __future__ import annotations

import itertools
import json
import math
import re
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from ..core.jsonio import fmt as _fmt
from ..core.jsonio import jsonable
from ..core.laws import LAW_LABEL, LAW_STYLE, LAWS
from ..report import DPI

#: The two-sided 95 % normal quantile, Φ⁻¹(0.975).
Z95 = 1.959963984540054

#: Key of the parquet schema metadata that holds the campaign's meta (JSON).
META_KEY = b"tiltmrac.campaign"

#: Metrics summarized by percentiles, in the order tabulated.
PERCENTILE_KEYS = ("pos_err_Linf", "pos_err_L2", "pitch_Linf_deg", "thrust_ratio_Linf", "h_min")
PERCENTILES = (5, 50, 95)

#: Panels of errors_by_law.png: metric key -> axis label.
ERROR_PANELS = {
    "pos_err_Linf": "pos_err_Linf (m)",
    "pitch_Linf_deg": "pitch_Linf_deg (deg)",
    "thrust_ratio_Linf": "thrust_ratio_Linf",
}

#: Style of a law the report does not know.
OTHER_STYLE = {"color": "0.4", "linestyle": "-"}


# ----------------------------------------------------------------------------- statistics

def wilson_interval(k: float, n: float, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval of a proportion k/n (95 % for the default z); n = 0 -> (nan, nan).

    (p + z²/2n ± z √(p(1−p)/n + z²/4n²)) / (1 + z²/n), p = k/n, clipped to [0, 1].
    """
    k, n = float(k), float(n)
    if n <= 0:
        return (math.nan, math.nan)
    if not 0 <= k <= n:
        raise ValueError(f"wilson_interval: need 0 <= k <= n, got k={k:g}, n={n:g}")
    p, z2 = k / n, z * z
    centre = p + z2 / (2 * n)
    half = z * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n))
    denom = 1 + z2 / n
    return (max(0.0, (centre - half) / denom), min(1.0, (centre + half) / denom))


def percentiles(x: Sequence[float] | np.ndarray) -> dict:
    """p5, p50, p95, max and the count of the non-NaN values of x (None when there are none)."""
    a = np.asarray(x, dtype=float)
    a = a[~np.isnan(a)]
    out: dict[str, float | int | None] = {**{f"p{q}": None for q in PERCENTILES}, "max": None, "n": int(a.size)}
    if a.size:
        out.update({f"p{q}": float(v) for q, v in zip(PERCENTILES, np.percentile(a, PERCENTILES))})
        out["max"] = float(np.max(a))
    return out


def _share(k: int, n: int) -> dict:
    """k of n with its share and Wilson 95 % interval."""
    lo, hi = wilson_interval(k, n)
    return {"k": int(k), "n": int(n), "share": k / n if n else None, "ci95": [lo, hi]}


# ----------------------------------------------------------------------------- columns

def _is_null(x) -> bool:
    return x is None or (isinstance(x, float) and math.isnan(x))


def _texts(runs: dict, name: str, n: int) -> np.ndarray:
    """A string column as an object array, None for null (an absent column is all null)."""
    if name not in runs:
        return np.full(n, None, dtype=object)
    return np.array([None if _is_null(x) else str(x) for x in runs[name]], dtype=object)


def table_columns(table: Any) -> dict[str, np.ndarray]:
    """A pyarrow Table's columns as numpy arrays (nulls: NaN in floats, None otherwise)."""
    return {name: table.column(name).to_numpy(zero_copy_only=False) for name in table.column_names}


def table_meta(table: Any) -> dict:
    """The campaign's meta from a table's schema metadata (``{}`` when absent)."""
    raw = (table.schema.metadata or {}).get(META_KEY)
    return json.loads(raw) if raw else {}


def read_runs(path: str | Path) -> tuple[dict[str, np.ndarray], dict]:
    """Read ``runs.parquet`` (or a directory holding it): (columns, meta)."""
    import pyarrow.parquet as pq
    path = Path(path)
    table = pq.read_table(path / "runs.parquet" if path.is_dir() else path)
    return table_columns(table), table_meta(table)


def normalize(runs: Any) -> dict[str, np.ndarray]:
    """The runs (dict of arrays or a pyarrow Table) with typed key columns.

    ``run``, ``seed``: int64; ``law``, ``failure``, ``error``: object (None for null);
    ``completed``: bool (null -> False); every other column unchanged.
    """
    cols = table_columns(runs) if hasattr(runs, "column_names") else dict(runs)
    n = len(cols["law"])
    bad = [k for k, v in cols.items() if len(v) != n]
    if bad:
        raise ValueError(f"runs: columns {', '.join(bad)} differ in length from `law` ({n} rows)")
    cols["run"] = np.asarray(cols["run"], dtype=np.int64)
    cols["seed"] = np.asarray(cols.get("seed", np.full(n, -1)), dtype=np.int64)
    for name in ("law", "failure", "error"):
        cols[name] = _texts(cols, name, n)
    done = cols.get("completed", np.zeros(n, dtype=bool))
    cols["completed"] = np.array([not _is_null(x) and bool(x) for x in done], dtype=bool).reshape(n)
    return cols


def rated(cols: dict) -> np.ndarray:
    """Rows whose run did not raise (``error`` null)."""
    return np.array([e is None for e in cols["error"]], dtype=bool).reshape(len(cols["error"]))


def floats(cols: dict, name: str) -> np.ndarray:
    """A column as float64 (None -> NaN); an absent column is all NaN."""
    if name not in cols:
        return np.full(len(cols["law"]), np.nan)
    return np.asarray(cols[name], dtype=float)


def law_order(cols: dict, meta: dict) -> list[str]:
    """The meta's laws, then any other law of the rows; known laws in the report's order."""
    laws = list(dict.fromkeys(list(meta.get("laws") or []) + list(cols["law"])))
    rank = {law: i for i, law in enumerate(LAWS)}
    return sorted(laws, key=lambda law: (rank.get(law, len(rank)), laws.index(law)))


# ----------------------------------------------------------------------------- summary

def law_summary(cols: dict, law: str) -> dict:
    """Counts, violation rate and percentiles of one law's rows."""
    mine = cols["law"] == law
    ok = rated(cols)
    errored, mine_ok = mine & ~ok, mine & ok
    crashed = mine_ok & ~cols["completed"]
    violated = mine_ok & ~np.isnan(floats(cols, "h_first_violation_s"))
    failures = [f or "unknown" for f in cols["failure"][crashed]]
    return {
        "label": LAW_LABEL.get(law, law),
        "n_runs": int(mine.sum()), "n_errored": int(errored.sum()), "n_rated": int(mine_ok.sum()),
        "n_completed": int((mine_ok & cols["completed"]).sum()), "n_crashed": int(crashed.sum()),
        "failures": {f: failures.count(f) for f in sorted(set(failures))},
        "violations": _share(int(violated.sum()), int(mine_ok.sum())),
        "percentiles": {k: percentiles(floats(cols, k)[mine_ok]) for k in PERCENTILE_KEYS},
        "errored": [{"run": int(r), "seed": int(s), "error": e} for r, s, e in
                    zip(cols["run"][errored], cols["seed"][errored], cols["error"][errored])],
    }


def _by_run(cols: dict, law: str) -> dict[int, int]:
    """Row index of each run that law flew without error; a repeated (run, law) is an error."""
    rows = np.flatnonzero(cols["law"] == law)
    runs = cols["run"][rows]
    if len(set(runs.tolist())) != len(runs):
        raise ValueError(f"runs: law {law!r} has more than one row for some run")
    keep = rated(cols)[rows]
    return dict(zip(runs[keep].tolist(), rows[keep].tolist()))


def paired(cols: dict, a: str, b: str) -> dict:
    """Law a against law b on the draws both flew without error."""
    ra, rb = _by_run(cols, a), _by_run(cols, b)
    common = sorted(set(ra) & set(rb))
    ia, ib = np.array([ra[r] for r in common], int), np.array([rb[r] for r in common], int)
    ea, eb = floats(cols, "pos_err_Linf")[ia], floats(cols, "pos_err_Linf")[ib]
    both = ~np.isnan(ea) & ~np.isnan(eb)
    va = ~np.isnan(floats(cols, "h_first_violation_s")[ia])
    vb = ~np.isnan(floats(cols, "h_first_violation_s")[ib])
    n_cmp, a_lower, b_lower = int(both.sum()), int((ea < eb).sum()), int((eb < ea).sum())
    return {
        "a": a, "b": b, "n_draws": len(common), "n_compared": n_cmp,
        "a_lower": a_lower, "b_lower": b_lower, "ties": n_cmp - a_lower - b_lower,
        "a_lower_share": a_lower / n_cmp if n_cmp else None,
        "a_lower_ci95": list(wilson_interval(a_lower, n_cmp)),
        "a_only_violated": int((va & ~vb).sum()), "b_only_violated": int((vb & ~va).sum()),
        "both_violated": int((va & vb).sum()),
    }


def summarize(runs: Any, meta: dict | None = None) -> dict:
    """The campaign's summary (JSON-safe): per-law counts, rates, percentiles; paired comparisons.

    runs: dict of column arrays or a pyarrow Table (rows of runs.parquet).
    meta: the campaign's meta; None takes it from the table's schema metadata.
    """
    if meta is None:
        meta = table_meta(runs) if hasattr(runs, "schema") else {}
    cols = normalize(runs)
    laws = law_order(cols, meta)
    return jsonable({
        "campaign": meta,
        "laws": laws,
        "n_draws": len(set(cols["run"].tolist())),
        "per_law": {law: law_summary(cols, law) for law in laws},
        "paired": [paired(cols, a, b) for a, b in itertools.combinations(laws, 2)],
    })


# ----------------------------------------------------------------------------- Markdown

def rate_text(v: dict) -> str:
    """'k/n = x.x % [lo %, hi %]' (Wilson 95 %), or 'k/0' when no run was rated."""
    if not v["n"]:
        return f"{v['k']}/0 (no rated run)"
    lo, hi = v["ci95"]
    return f"{v['k']}/{v['n']} = {100 * v['share']:.1f} % [{100 * lo:.1f} %, {100 * hi:.1f} %]"


def _cell(text: str, limit: int = 160) -> str:
    """One line of text, safe inside a Markdown table cell."""
    line = " ".join(str(text).split())
    line = line if len(line) <= limit else line[:limit - 1] + "…"
    return line.replace("|", "\\|")


def _law_md(law: str, s: dict) -> list[str]:
    """One law's section: counts and rates, percentiles, errored runs."""
    fails = ", ".join(f"{f} {k}" for f, k in s["failures"].items())
    lines = [f"## {s['label']}", "", "| quantity | value |", "|---|---|",
             f"| runs | {s['n_runs']} |", f"| errored (excluded) | {s['n_errored']} |",
             f"| completed | {s['n_completed']}/{s['n_rated']} |",
             f"| crashed | {s['n_crashed']}/{s['n_rated']}{f' ({fails})' if fails else ''} |",
             f"| violations (h ≤ 0 at some sample) | {rate_text(s['violations'])} |", "",
             "| metric | p5 | p50 | p95 | max | n |", "|---|---|---|---|---|---|"]
    for key, p in s["percentiles"].items():
        lines.append(f"| `{key}` | " + " | ".join(_fmt(p[f"p{q}"]) for q in PERCENTILES)
                     + f" | {_fmt(p['max'])} | {p['n']} |")
    if s["errored"]:
        lines += ["", "Errored runs:", ""]
        lines += [f"- run {e['run']} (seed {e['seed']}): {_cell(e['error'], 300)}" for e in s["errored"]]
    return lines + [""]


def _paired_md(pairs: list[dict]) -> list[str]:
    """The paired comparison table."""
    lines = ["## Paired comparison (same draws)", "",
             "Over the draws both laws flew without error; A < B counts pos_err_Linf strictly smaller.", "",
             "| A | B | draws | A < B (pos_err_Linf) | B < A | ties | only A violated | only B violated | both violated |",
             "|---|---|---|---|---|---|---|---|---|"]
    for p in pairs:
        share = "—" if p["a_lower_share"] is None else f"{100 * p['a_lower_share']:.1f} %"
        lines.append(f"| {p['a']} | {p['b']} | {p['n_draws']} | {p['a_lower']}/{p['n_compared']} = {share} "
                     f"| {p['b_lower']} | {p['ties']} | {p['a_only_violated']} | {p['b_only_violated']} "
                     f"| {p['both_violated']} |")
    return lines + [""]


def _meta_md(meta: dict, n_draws: int) -> list[str]:
    """The campaign's scenario, seed, size and varied keys."""
    dists = meta.get("dists") or {}
    lines = ["## Campaign", "", f"- scenario: `{meta.get('scenario', '—')}`",
             f"- seed: {meta.get('seed', '—')}", f"- n: {meta.get('n', '—')} (draws in the rows: {n_draws})",
             f"- laws: {', '.join(meta.get('laws') or []) or '—'}", "", "| varied key | distribution |", "|---|---|"]
    lines += [f"| `{k}` | `{_cell(dists.get(k, '—'))}` |" for k in meta.get("varied") or []]
    return lines + [""]


def summary_markdown(summary: dict) -> str:
    """The whole summary.md text."""
    meta = summary["campaign"]
    lines = [f"# Campaign summary: {meta.get('scenario', 'runs')}", "",
             "Errored runs (the run raised) are excluded from rates and percentiles. A violation is "
             "h ≤ 0 at some sample (`h_first_violation_s` not null), a crash after h ≤ 0 included; "
             "intervals are Wilson 95 %. Percentiles interpolate linearly over the rated runs; a "
             "crashed run is normed over its logged part only.", ""]
    for law in summary["laws"]:
        lines += _law_md(law, summary["per_law"][law])
    lines += _paired_md(summary["paired"]) + _meta_md(meta, summary["n_draws"])
    return "\n".join(lines)


# ----------------------------------------------------------------------------- figures

def style(law: str) -> dict:
    """The report's colour and line style of a law."""
    return LAW_STYLE.get(law, OTHER_STYLE)


def sanitize(key: str) -> str:
    """A key as a file-name part: every non-alphanumeric character becomes '_'."""
    return re.sub(r"[^0-9A-Za-z]", "_", key)


def plot_names(keys: Iterable[str]) -> dict[str, str]:
    """Varied key -> h_min plot file name; sanitized names that collide get a numeric suffix."""
    names, used = {}, set()
    for key in keys:
        base = f"h_min_vs_{sanitize(key)}"
        name, i = f"{base}.png", 2
        while name in used:
            name, i = f"{base}_{i}.png", i + 1
        used.add(name)
        names[key] = name
    return names


def _symlog_if_runaway(ax, y: np.ndarray, label: str):
    """Linear over ±(largest positive value), logarithmic beyond it when a value falls below."""
    y = y[np.isfinite(y)]
    top = float(np.max(y[y > 0])) if (y > 0).any() else 1.0
    if y.size and y.min() < -top:
        ax.set_yscale("symlog", linthresh=top)
        ax.set_ylim(2.0 * float(y.min()), 1.15 * top)
        label += f" (log scale below −{top:.3g})"
    ax.set_ylabel(label)


def _log_if_wide(ax, y: np.ndarray):
    """Log y axis when the positive values span more than two decades (symlog when zeros occur)."""
    y = y[np.isfinite(y)]
    pos = y[y > 0]
    if pos.size and pos.max() > 100 * pos.min() and (y >= 0).all():
        if (y == 0).any():
            ax.set_yscale("symlog", linthresh=float(pos.min()))
        else:
            ax.set_yscale("log")


def _marker_handles() -> list:
    return [Line2D([], [], color="0.3", marker="o", linestyle="none", label="completed"),
            Line2D([], [], color="0.3", marker="x", linestyle="none", label="crashed (stopped early)")]


def h_min_figure(cols: dict, laws: list[str], key: str) -> Figure:
    """h_min against one varied key, per law; crashed runs as x, h = 0 line."""
    fig = Figure(figsize=(7.5, 4.8), layout="constrained")
    ax = fig.subplots()
    ok, x, h = rated(cols), floats(cols, key), floats(cols, "h_min")
    for law in laws:
        mine = ok & (cols["law"] == law)
        done, bad = mine & cols["completed"], mine & ~cols["completed"]
        c = style(law)["color"]
        ax.scatter(x[done], h[done], s=18, color=c, alpha=0.7, label=LAW_LABEL.get(law, law))
        ax.scatter(x[bad], h[bad], s=40, color=c, marker="x", linewidths=1.4)
    ax.axhline(0.0, color="black", linewidth=1.0)
    _symlog_if_runaway(ax, h[ok], "h_min")
    n_err = int((~ok).sum())
    note = f" ({n_err} errored run{'s' * (n_err != 1)} not shown)" if n_err else ""
    ax.set_title(f"h_min against {key}{note}")
    ax.set_xlabel(key)
    ax.grid(True, alpha=0.3)
    handles = ax.get_legend_handles_labels()[0] + _marker_handles()
    fig.legend(handles=handles, loc="outside lower center", ncol=3, fontsize="small")
    return fig


def _error_panel(ax, cols: dict, laws: list[str], key: str, label: str):
    """Box plots (whiskers 5-95 %) of one metric per law, the runs on top, crashes as x."""
    ok, y = rated(cols), floats(cols, key)
    data, rng = [], np.random.default_rng(0)
    for i, law in enumerate(laws):
        mine = ok & (cols["law"] == law) & ~np.isnan(y)
        data.append(y[mine])
        jitter = i + 1 + rng.uniform(-0.12, 0.12, int(mine.sum()))
        crashed = ~cols["completed"][mine]
        c = style(law)["color"]
        ax.scatter(jitter[~crashed], y[mine][~crashed], s=8, color=c, alpha=0.45, zorder=3)
        ax.scatter(jitter[crashed], y[mine][crashed], s=30, color=c, marker="x", zorder=3)
    box = ax.boxplot(data, whis=(5, 95), showfliers=False, patch_artist=True, widths=0.5,
                     medianprops={"color": "black"})
    for patch, law in zip(box["boxes"], laws):
        patch.set(facecolor=style(law)["color"], alpha=0.25)
    ax.set_xticks(range(1, len(laws) + 1), laws)
    _log_if_wide(ax, np.concatenate(data) if data else np.array([]))
    ax.set_ylabel(label)
    ax.grid(True, axis="y", alpha=0.3)


def errors_figure(cols: dict, laws: list[str]) -> Figure:
    """Three panels: pos_err_Linf, pitch_Linf_deg, thrust_ratio_Linf per law."""
    fig = Figure(figsize=(11.0, 4.4), layout="constrained")
    axes = fig.subplots(1, len(ERROR_PANELS))
    for ax, (key, label) in zip(axes, ERROR_PANELS.items()):
        _error_panel(ax, cols, laws, key, label)
    fig.suptitle("Errors per law over the rated runs (box: quartiles and median, whiskers 5–95 %)")
    fig.legend(handles=_marker_handles(), loc="outside lower center", ncol=2, fontsize="small")
    return fig


def violations_figure(summary: dict) -> Figure:
    """The violation rate per law as a bar, its Wilson 95 % interval as an error bar."""
    fig = Figure(figsize=(6.5, 4.4), layout="constrained")
    ax = fig.subplots()
    laws = summary["laws"]
    for i, law in enumerate(laws):
        v = summary["per_law"][law]["violations"]
        if not v["n"]:
            ax.text(i, 2, "no rated run", ha="center", fontsize="small")
            continue
        share, lo, hi = 100 * v["share"], 100 * v["ci95"][0], 100 * v["ci95"][1]
        ax.bar(i, share, color=style(law)["color"], alpha=0.75, width=0.6)
        # the Wilson bounds can sit a rounding error on the wrong side of the share (0/n, n/n)
        ax.errorbar(i, share, yerr=[[max(share - lo, 0.0)], [max(hi - share, 0.0)]], color="black", capsize=6)
        ax.text(i, hi + 2, f"{v['k']}/{v['n']}", ha="center", fontsize="small")
    ax.set_xticks(range(len(laws)), [LAW_LABEL.get(law, law) for law in laws], fontsize="small")
    ax.set_ylim(0, 108)
    ax.set_ylabel("runs with h ≤ 0 at some sample (%)")
    ax.set_title("Constraint violations per law (Wilson 95 % interval)")
    ax.grid(True, axis="y", alpha=0.3)
    return fig


# ----------------------------------------------------------------------------- entry point

def _save(fig: Figure, path: Path) -> Path:
    fig.savefig(path, dpi=DPI)
    return path


def write_summary(out_dir: str | Path, runs: Any, meta: dict | None = None) -> list[Path]:
    """Write summary.json, summary.md and the plots into out_dir (created); return the paths."""
    if meta is None:
        meta = table_meta(runs) if hasattr(runs, "schema") else {}
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    summary, cols = summarize(runs, meta), normalize(runs)
    missing = [k for k in meta.get("varied") or [] if k not in cols]
    if missing:
        raise ValueError(f"runs: no column for varied key(s) {', '.join(missing)}")
    js, md = out / "summary.json", out / "summary.md"
    js.write_text(json.dumps(summary, indent=2, ensure_ascii=False) + "\n", encoding="utf-8")
    md.write_text(summary_markdown(summary), encoding="utf-8")
    paths = [js, md]
    for key, name in plot_names(meta.get("varied") or []).items():
        paths.append(_save(h_min_figure(cols, summary["laws"], key), out / name))
    paths.append(_save(errors_figure(cols, summary["laws"]), out / "errors_by_law.png"))
    paths.append(_save(violations_figure(summary), out / "violations_by_law.png"))
    return paths

"""Robustness campaigns on Dask: N parameter draws, every law flown on each, results kept as they come.

    tiltmrac campaign SCENARIO --n N --law crmrac --law emod [--law pd] --vary KEY=DIST ...
                      --seed S [--scheduler local | tcp://HOST:PORT] [--workers W] --out DIR

One task is one draw (runtime/campaign/draws.py) flown with every law, so the laws always
meet the same payload, errors and noise. The client writes each finished run to
``DIR/parts/run_<k>.json`` (write to a temporary name, then rename: a file is complete or
absent) the moment its future completes, so a worker that dies loses only the runs it had
in hand, which the scheduler gives to another worker, and a rerun into the same DIR flies
only the runs without a part. A run that raises is recorded with its error (and its
flights' metric fields empty); a flight that crashes or diverges is a result like any
other. At the end the parts are gathered into ``DIR/runs.parquet`` and the summary
(runtime/campaign/summary.py) is written beside it.

Importing this module imports neither Dask nor sympy/casadi; Dask is imported when a
campaign starts.
"""
from __future__ import annotations

import json
import math
import os
import time
import warnings
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .. import params as _params
from ..core.schema import InputError
from ..mission.scenario import load as load_scenario
from .draws import draw, overrides, parse_vary

METRIC_KEYS = ("pos_err_L2", "pos_err_Linf", "pitch_L2_deg", "pitch_Linf_deg", "e_L2", "e_Linf", "Fx_L2",
               "Fx_Linf", "Fz_L2", "Fz_Linf", "thrust_ratio_L2", "thrust_ratio_Linf", "h_min",
               "h_first_violation_s", "t_taut_s", "completed", "wall_s")


class CampaignError(InputError):
    """A campaign that cannot start (bad arguments, a DIR holding another campaign): ``source`` names
    the option or file, ``reason`` the problem."""


# ------------------------------------------------------------------ one task (runs on a worker)

def fly_draw(scenario_path: str, base_overrides: list, vary_texts: list, seed: int, run: int, laws: list) -> list:
    """The rows of one draw: one dict per law (drawn values, every metric, failure, error)."""
    from ..core.metrics import metrics
    from ..sim.flight import fly

    varies = [parse_vary(t) for t in vary_texts]
    values, noise_seed = draw(varies, seed, run)
    head = {"run": run, "seed": noise_seed, **values}
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", _params.ParameterWarning)
            base = load_scenario(scenario_path, base_overrides)
            scenario = load_scenario(scenario_path, list(base_overrides) + overrides(varies, values, base.to_toml_dict())
                                     + [f"seed={noise_seed}"])
    except Exception as err:                              # a draw the loader refuses: recorded, not fatal
        return [_failed_row(head, law, err) for law in laws]
    rows = []
    for law in laws:
        try:
            log = fly(scenario, law)
            m = metrics(log, scenario.motors["T_max"])
            rows.append({**head, "law": law, **m, "failure": log.failure, "error": None})
        except Exception as err:
            rows.append(_failed_row(head, law, err))
    return rows


def _failed_row(head, law, err):
    row = {**head, "law": law, **{k: None for k in METRIC_KEYS}, "failure": None,
           "error": f"{type(err).__name__}: {err}"}
    row["completed"] = False
    return row


# ------------------------------------------------------------------ the client side

def part_path(out: Path, run: int) -> Path:
    return out / "parts" / f"run_{run:06d}.json"


def write_part(out: Path, run: int, rows: list) -> None:
    """Write one run's rows atomically (a part is complete or absent)."""
    path = part_path(out, run)
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(rows, default=_json_default))
    os.replace(tmp, path)


def _json_default(x):
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    if isinstance(x, np.bool_):
        return bool(x)
    raise TypeError(f"not JSON: {type(x).__name__}")


def finished_runs(out: Path) -> set:
    return {int(p.stem.split("_")[1]) for p in (out / "parts").glob("run_*.json")}


def check_or_write_meta(out: Path, meta: dict) -> None:
    """Write DIR/campaign.json, or check that a rerun flies the same campaign (n may grow)."""
    path = out / "campaign.json"
    old = same_campaign(out, meta)
    if old is not None:
        meta = dict(meta, n=max(meta["n"], old.get("n", 0)))
    path.write_text(json.dumps(meta, indent=1))


def same_campaign(out: Path, meta: dict) -> dict | None:
    """The campaign.json of ``out`` if it holds this campaign (all but n equal), None if ``out`` is new or empty.

    Raises CampaignError for a directory that holds anything else: another campaign,
    an unreadable campaign.json, or files without one (a run directory, a report, ...).
    """
    path = out / "campaign.json"
    if not path.exists():
        if out.exists() and (not out.is_dir() or any(out.iterdir())):
            raise CampaignError(None, source=f"--out {out}",
                                reason="exists and holds no campaign (no campaign.json); choose a new "
                                "directory or pass --force to replace it")
        return None
    try:
        old = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise CampaignError(None, source=path,
                            reason=f"unreadable ({' '.join(str(err).split())}); pass --force to start "
                            "the campaign anew") from None
    if not isinstance(old, dict):
        raise CampaignError(None, source=path,
                            reason="not a campaign (a JSON object expected); pass --force to start anew")
    same = {k: old.get(k) for k in meta if k != "n"} == {k: v for k, v in meta.items() if k != "n"}
    if not same:
        raise CampaignError(None, source=out,
                            reason=f"holds another campaign ({path}); use a new --out, or --force to replace it")
    return old


def client_for(scheduler: str, workers: int | None) -> tuple[Any, Any]:
    """A Dask client: a LocalCluster sized to the machine (one single-threaded worker per core), or
    the scheduler at tcp://HOST:PORT. Returns (client, cluster or None)."""
    from dask.distributed import Client, LocalCluster

    if scheduler == "local":
        n = workers or os.cpu_count() or 1
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None)
        return Client(cluster), cluster
    if not scheduler.startswith("tcp://"):
        raise CampaignError(None, source=f"--scheduler {scheduler!r}", reason="expected 'local' or tcp://HOST:PORT")
    return Client(scheduler, timeout="20s"), None


def campaign_meta(scenario: str, *, n: int, laws: list, vary: list, seed: int, base_overrides: Sequence[str] = ()) -> dict:
    """DIR/campaign.json of a campaign: what a rerun into DIR must match (n may grow)."""
    return {"scenario": str(scenario), "varied": [parse_vary(t).column for t in vary],
            "dists": {parse_vary(t).column: t.split("=", 1)[1].strip() for t in vary},
            "seed": int(seed), "laws": list(laws), "n": int(n), "base_overrides": list(base_overrides)}


def run_campaign(scenario: str, *, n: int, laws: list, vary: list, seed: int, out: str | Path, scheduler: str = "local",
                 workers: int | None = None, base_overrides: Sequence[str] = (), progress: bool = True, print_fn: Callable[..., None] = print,
                 force: bool = False) -> dict:
    """Fly the campaign into ``out``; returns {"flown": runs flown now, "skipped": runs already there,
    "runs": path of runs.parquet, "summary": paths written, "rows": rows of runs.parquet, "errors": rows
    whose run raised}.

    ``out`` is resumed when it holds this campaign; any other non-empty directory is
    refused (CampaignError) unless ``force``, which deletes it first.
    """
    laws, vary_texts = list(laws), list(vary)
    _check(n, laws, vary_texts, seed, scenario, base_overrides)
    if not str(out).strip():
        raise CampaignError(None, source="--out ''", reason="empty path (name a directory)")
    out = Path(out)
    meta = campaign_meta(scenario, n=n, laws=laws, vary=vary_texts, seed=seed, base_overrides=base_overrides)
    try:
        same_campaign(out, meta)
    except CampaignError:
        if not force:
            raise
        _remove(out)
    out.mkdir(parents=True, exist_ok=True)
    check_or_write_meta(out, meta)                          # campaign.json first: DIR is a campaign from now on
    (out / "parts").mkdir(exist_ok=True)
    done = finished_runs(out)
    todo = [k for k in range(n) if k not in done]
    t0 = time.perf_counter()
    if todo:
        _fly_all(out, todo, scenario, list(base_overrides), vary_texts, seed, laws, scheduler, workers, progress)
    wall = time.perf_counter() - t0
    runs_path = gather(out, range(n), meta)
    import pyarrow.parquet as pq

    from .summary import write_summary

    table = pq.read_table(runs_path)
    written = write_summary(out, table, meta)
    errors = sum(e is not None for e in table.column("error").to_pylist())
    print_fn(f"campaign: {len(todo)} run(s) flown in {wall:.1f} s ({len(done & set(range(n)))} already there); "
             f"{runs_path}; summary in {out / 'summary.md'}")
    return {"flown": len(todo), "skipped": n - len(todo), "wall_s": wall, "runs": runs_path, "summary": written,
            "rows": table.num_rows, "errors": errors}


def _remove(out: Path) -> None:
    """Delete ``out`` (--force): a file, a symlink or a directory tree."""
    import shutil

    if out.is_dir() and not out.is_symlink():
        shutil.rmtree(out)
    else:
        out.unlink()


def _check(n, laws, vary_texts, seed, scenario, base_overrides):
    from ..core.laws import LAWS

    if n < 1:
        raise CampaignError(None, "--n must be >= 1")
    if not laws or any(law not in LAWS for law in laws) or len(set(laws)) != len(laws):
        raise CampaignError(None, source="--law",
                            reason=f"give each of {tuple(LAWS)} at most once, at least one; got {laws}")
    if seed < 0:
        raise CampaignError(None, "--seed must be >= 0")
    varies = [parse_vary(t) for t in vary_texts]            # raises DrawError naming a bad text
    if len({v.column for v in varies}) != len(varies):
        raise CampaignError(None, source="--vary", reason="each key at most once")
    with warnings.catch_warnings():                         # an unknown key fails now, by name; a drawn
        warnings.simplefilter("ignore", _params.ParameterWarning)   # value the loader refuses fails its run only
        base = load_scenario(scenario, list(base_overrides))
        table = base.to_toml_dict()
        for v in varies:
            section, _, name = v.key.rpartition(".")
            holder = table.get(section, {}) if section else table
            if name not in holder:
                raise CampaignError(None, source=f"--vary {v.text!r}", reason=f"{v.key!r} is not a key of {scenario}")
            try:
                current = np.array(holder[name], dtype=float)
            except (TypeError, ValueError):
                raise CampaignError(None, source=f"--vary {v.text!r}", reason=f"{v.key!r} is not numeric") from None
            if current.ndim != len(v.index):
                raise CampaignError(None, source=f"--vary {v.text!r}",
                                    reason=f"{v.key!r} has shape {current.shape}; give one entry "
                                    f"with {'[i]' * current.ndim}" if current.ndim else
                                    f"--vary {v.text!r}: {v.key!r} is a number, it takes no index")
            if any(i >= d for i, d in zip(v.index, current.shape)):
                raise CampaignError(None, source=f"--vary {v.text!r}",
                                    reason=f"index {list(v.index)} outside shape {current.shape}")
            value = float(current[v.index]) if v.index else float(current)
            overrides([v], {v.column: value}, table)


def _fly_all(out, todo, scenario, base_overrides, vary_texts, seed, laws, scheduler, workers, progress):
    from dask.distributed import as_completed
    from tqdm import tqdm

    client, cluster = client_for(scheduler, workers)
    try:
        futures = {client.submit(fly_draw, str(scenario), base_overrides, vary_texts, seed, k, laws, pure=False,
                                 key=f"tiltmrac-run-{seed}-{k}"): k for k in todo}
        bar = tqdm(total=len(todo), unit="run", desc="campaign", disable=not progress, delay=1.0)
        for fut in as_completed(futures):
            k = futures[fut]
            try:
                rows = fut.result()
            except Exception as err:                        # the task itself failed (e.g. its worker died
                rows = [_failed_row({"run": k, "seed": -1}, law, err) for law in laws]   # too often)
            write_part(out, k, rows)
            bar.update(1)
        bar.close()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def gather(out: Path, runs: Iterable[int], meta: dict) -> Path:
    """Collect the parts of ``runs`` into DIR/runs.parquet (one row per run and law); returns its path."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    rows = []
    for k in runs:
        path = part_path(out, k)
        if path.exists():
            rows.extend(json.loads(path.read_text()))
    columns = ["run", "law", "seed", *meta["varied"], *METRIC_KEYS, "failure", "error"]
    data = {c: [r.get(c) for r in rows] for c in columns}
    arrays = {}
    for c in columns:
        if c in ("law", "failure", "error"):
            arrays[c] = pa.array(data[c], type=pa.string())
        elif c in ("run", "seed"):
            arrays[c] = pa.array(data[c], type=pa.int64())
        elif c == "completed":
            arrays[c] = pa.array([bool(v) for v in data[c]], type=pa.bool_())
        else:
            arrays[c] = pa.array([math.nan if v is None else float(v) for v in data[c]], type=pa.float64())
    table = pa.table(arrays).replace_schema_metadata({b"tiltmrac.campaign": json.dumps(meta).encode()})
    path = out / "runs.parquet"
    pq.write_table(table, path)
    return path

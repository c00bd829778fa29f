"""Run directories (runtime/core/logio.py): the Parquet round trip is exact, every column of
docs/simulation.md is there in order, run.json and metrics.json say what was flown."""
import json
import re
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from tiltmrac.runtime.core import logio
from tiltmrac.runtime.core import metrics as M
from tiltmrac.runtime.mission import scenario as S

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "scenarios" / "paper_cart.toml"


def write_run(out, log, scenario):
    """logio.write_run with the run's metrics (the scenario's motors.T_max)."""
    return logio.write_run(out, log, scenario, M.metrics(log, T_max=scenario.motors["T_max"]))


def docs_columns():
    """The column names of docs/simulation.md's FlightLog table, in order."""
    text = (ROOT / "docs" / "simulation.md").read_text()
    table = text.split("## FlightLog columns")[1].split("\n## ")[0]
    names = []
    for row in re.findall(r"^\| (.+?) \|", table, re.M)[1:]:      # after the header
        for cell in re.findall(r"`([^`]+)`", row):
            words = cell.split()
            if "..." in words:                      # `qdot_x ... qdot_psi`, `e_1 ... e_12`
                first, last = words[0], words[-1]
                prefix = first.rsplit("_", 1)[0]
                axis = ["x", "y", "z", "phi", "theta", "psi"]
                if first.endswith("_1"):
                    words = [f"{prefix}_{i}" for i in range(1, int(last.rsplit("_", 1)[1]) + 1)]
                else:
                    words = [f"{prefix}_{a}" for a in axis]
            names += words
    return tuple(names)


def random_log(n=500, seed=0, completed=True, failure=None):
    rng = np.random.default_rng(seed)
    cols = logio.zeros_columns(n)
    cols["t"] = np.arange(n) / 150.0
    for name in logio.COLUMNS[1:-1]:
        cols[name] = rng.standard_normal(n) * 10.0 ** rng.integers(-100, 100, n)   # squares stay finite
    cols["status"] = rng.integers(-2 ** 31, 2 ** 31, n, dtype=np.int64).astype(np.int32)
    # values a lossy path would change: signed zero, subnormals, extremes, NaN, infinities
    special = [-0.0, 5e-324, -5e-324, np.finfo(float).max, np.finfo(float).tiny, np.nan, np.inf, -np.inf]
    cols["h"][:8] = special[:n]
    return logio.FlightLog(columns=cols, law="crmrac", scenario="paper_cart", completed=completed,
                           failure=failure, wall_s=1.25, meta={"sim": "test", "n": np.int64(3)})


@pytest.fixture(scope="module")
def paper():
    return S.load(PAPER)


def test_columns_are_the_docs_table():
    assert logio.COLUMNS == docs_columns()
    assert len(logio.COLUMNS) == 65 and len(set(logio.COLUMNS)) == 65
    cols = logio.zeros_columns(3)
    assert tuple(cols) == logio.COLUMNS
    assert cols["status"].dtype == np.int32 and cols["t"].dtype == np.float64


def test_round_trip_is_exact(tmp_path, paper):
    log = random_log()
    paths = write_run(tmp_path / "run", log, paper)
    assert [p.name for p in paths] == ["log.parquet", "run.json", "metrics.json"]
    assert all(p.is_file() for p in paths)
    back, metrics = logio.read_run(tmp_path / "run")
    assert tuple(back.columns) == logio.COLUMNS
    for name in logio.COLUMNS:
        a, b = log.columns[name], back.columns[name]
        assert a.dtype == b.dtype and a.shape == b.shape, name
        assert a.tobytes() == b.tobytes(), name                      # bit for bit, NaN and -0.0 too
    assert (back.law, back.scenario, back.completed, back.failure, back.wall_s) == \
        (log.law, log.scenario, log.completed, log.failure, log.wall_s)
    assert back.meta == {"sim": "test", "n": 3}
    assert metrics == json.loads(json.dumps(M.metrics(log, paper.motors["T_max"])))


def test_parquet_holds_one_typed_column_per_name_and_the_run_in_its_metadata(tmp_path, paper):
    write_run(tmp_path, random_log(n=10), paper)
    table = pq.read_table(tmp_path / "log.parquet")
    assert tuple(table.column_names) == logio.COLUMNS and table.num_rows == 10
    types = {f.name: str(f.type) for f in table.schema}
    assert types["status"] == "int32"
    assert {t for n, t in types.items() if n != "status"} == {"double"}
    meta = table.schema.metadata
    assert meta[b"tiltmrac.law"] == b"crmrac" and meta[b"tiltmrac.scenario"] == b"paper_cart"


def test_run_json_records_what_was_flown(tmp_path):
    scenario = S.load(PAPER, ["rope.length=2.0", "seed=5"]).with_law("emod")
    log = random_log(n=20, completed=False, failure="ground")
    log.law = "emod"
    write_run(tmp_path, log, scenario)
    run = json.loads((tmp_path / "run.json").read_text())
    assert run["scenario"] == "paper_cart" and run["law"] == "emod"
    assert run["overrides"] == ["rope.length=2.0", "seed=5"] and run["seed"] == 5
    assert run["steps"] == 20 and run["completed"] is False and run["failure"] == "ground"
    assert run["columns"] == list(logio.COLUMNS) and run["scenario_path"] == str(PAPER)
    assert run["effective"]["rope"]["length"] == 2.0
    assert run["effective"]["controller"]["law"] == "emod"
    assert S.from_dict(run["effective"]).to_toml_dict() == run["effective"]


def test_run_json_effective_values_follow_the_log_law(tmp_path, paper):
    log = random_log(n=5)
    log.law = "pd"
    write_run(tmp_path, log, paper)                       # scenario says crmrac, the log pd
    assert json.loads((tmp_path / "run.json").read_text())["effective"]["controller"]["law"] == "pd"


def test_json_files_are_strict_json(tmp_path, paper):
    log = random_log(n=50)
    log.columns["q_x"][3] = np.nan                             # a non-finite norm becomes null
    write_run(tmp_path, log, paper)
    for name in ("run.json", "metrics.json"):
        text = (tmp_path / name).read_text()
        json.loads(text, parse_constant=lambda c, name=name: pytest.fail(f"{name} holds {c}"))
    assert json.loads((tmp_path / "metrics.json").read_text())["pos_err_L2"] is None


def test_write_run_refuses_another_scenarios_log(tmp_path, paper):
    log = random_log(n=5)
    log.scenario = "other"
    with pytest.raises(ValueError, match="other"):
        write_run(tmp_path, log, paper)


def test_read_run_notices_disagreeing_files(tmp_path, paper):
    write_run(tmp_path, random_log(n=5), paper)
    run = json.loads((tmp_path / "run.json").read_text())
    (tmp_path / "run.json").write_text(json.dumps(dict(run, law="emod")))
    with pytest.raises(ValueError, match="log.parquet"):
        logio.read_run(tmp_path)
    (tmp_path / "run.json").write_text(json.dumps(dict(run, steps=6)))
    with pytest.raises(ValueError, match="rows"):
        logio.read_run(tmp_path)
    with pytest.raises(FileNotFoundError):
        logio.read_run(tmp_path / "nothing")


def test_empty_log_round_trips(tmp_path, paper):
    log = logio.FlightLog(columns=logio.zeros_columns(0), law="crmrac", scenario="paper_cart",
                          completed=False, failure="diverged", wall_s=0.0)
    write_run(tmp_path, log, paper)
    back, metrics = logio.read_run(tmp_path)
    assert back.steps == 0 and tuple(back.columns) == logio.COLUMNS
    assert metrics["pos_err_L2"] is None and metrics["completed"] is False


# ------------------------------------------------------------------ FlightLog checks

def test_flightlog_requires_exactly_the_columns_in_order():
    cols = logio.zeros_columns(4)
    del cols["rope_tension"]
    with pytest.raises(ValueError, match="rope_tension"):
        logio.FlightLog(cols, "crmrac", "s", True, None, 0.0)
    cols = logio.zeros_columns(4)
    cols["extra"] = np.zeros(4)
    with pytest.raises(ValueError, match="extra"):
        logio.FlightLog(cols, "crmrac", "s", True, None, 0.0)
    cols = dict(reversed(list(logio.zeros_columns(4).items())))
    with pytest.raises(ValueError, match="order"):
        logio.FlightLog(cols, "crmrac", "s", True, None, 0.0)


def test_flightlog_checks_lengths_and_types():
    cols = logio.zeros_columns(4)
    cols["h"] = np.zeros(5)
    with pytest.raises(ValueError, match="'h' has 5 rows"):
        logio.FlightLog(cols, "crmrac", "s", True, None, 0.0)
    cols = logio.zeros_columns(4)
    cols["status"] = np.array([0.0, 1.5, 0.0, 0.0])
    with pytest.raises(ValueError, match="status"):
        logio.FlightLog(cols, "crmrac", "s", True, None, 0.0)
    cols = logio.zeros_columns(4)
    cols["t"] = np.zeros((4, 1))
    with pytest.raises(ValueError, match="1-D"):
        logio.FlightLog(cols, "crmrac", "s", True, None, 0.0)
    with pytest.raises(ValueError, match="completed"):
        logio.FlightLog(logio.zeros_columns(4), "crmrac", "s", True, "ground", 0.0)


def test_flightlog_converts_exactly_convertible_columns():
    cols = logio.zeros_columns(3)
    cols["t"] = np.array([0.0, 0.5, 1.0], dtype=np.float32)
    cols["status"] = [0, 1, 256]
    log = logio.FlightLog(cols, "crmrac", "s", True, None, 0.0)
    assert log.columns["t"].dtype == np.float64 and log.columns["status"].dtype == np.int32
    assert log.columns["status"].tolist() == [0, 1, 256] and log.steps == 3


# ------------------------------------------------------------------ extra columns (a flight's)

def with_extra(log, n):
    rng = np.random.default_rng(1)
    log.extra = logio._checked_extra({
        "loop_period_s": np.r_[np.nan, -0.0, 5e-324, np.inf, rng.standard_normal(n - 4)],
        "mode": rng.integers(0, 6, n).astype(np.int32),
        "servo_ok": rng.integers(0, 2, n).astype(bool)}, n)
    return log


def test_extra_columns_round_trip_exactly_after_the_standard_ones(tmp_path, paper):
    log = with_extra(random_log(n=50), 50)
    write_run(tmp_path, log, paper)
    table = pq.read_table(tmp_path / "log.parquet")
    assert tuple(table.column_names) == logio.COLUMNS + ("loop_period_s", "mode", "servo_ok")
    back, metrics = logio.read_run(tmp_path)
    assert tuple(back.columns) == logio.COLUMNS and list(back.extra) == ["loop_period_s", "mode", "servo_ok"]
    for name, a in log.extra.items():
        b = back.extra[name]
        assert a.dtype == b.dtype and a.tobytes() == b.tobytes(), name
    assert json.loads((tmp_path / "run.json").read_text())["extra_columns"] == list(log.extra)
    assert metrics == json.loads(json.dumps(M.metrics(random_log(n=50), paper.motors["T_max"])))


def test_extra_columns_are_checked():
    cols = logio.zeros_columns(4)
    for extra, message in [({"h": np.zeros(4)}, "'h'"), ({"mode": np.zeros(5)}, "5 rows"),
                           ({"mode": np.zeros((4, 1))}, "1-D"), ({"mode": np.array(list("abcd"))}, "numeric")]:
        with pytest.raises(ValueError, match=message):
            logio.FlightLog(cols, "crmrac", "s", True, None, 0.0, extra=extra)


def test_read_run_notices_extra_columns_run_json_does_not_list(tmp_path, paper):
    write_run(tmp_path, with_extra(random_log(n=10), 10), paper)
    run = json.loads((tmp_path / "run.json").read_text())
    (tmp_path / "run.json").write_text(json.dumps(dict(run, extra_columns=["mode"])))
    with pytest.raises(ValueError, match="extra columns"):
        logio.read_run(tmp_path)


def test_write_flight_run_needs_no_scenario(tmp_path):
    log = with_extra(random_log(n=30, completed=False, failure="interrupted"), 30)
    log.meta = {"T_max": 8.0}
    paths = logio.write_flight_run(tmp_path, log, metrics=M.metrics(log, 8.0), record={"source": "flight", "summary": {"x": 1}})
    assert all(p.is_file() for p in paths)
    run = json.loads((tmp_path / "run.json").read_text())
    assert run["source"] == "flight" and run["summary"] == {"x": 1} and run["steps"] == 30
    assert "effective" not in run and run["columns"] == list(logio.COLUMNS)
    back, metrics = logio.read_run(tmp_path)
    assert (back.completed, back.failure, back.meta) == (False, "interrupted", {"T_max": 8.0})
    assert metrics == json.loads(json.dumps(M.metrics(log, 8.0)))
    with pytest.raises(ValueError, match="steps"):
        logio.write_flight_run(tmp_path, log, metrics=M.metrics(log, 8.0), record={"steps": 1})

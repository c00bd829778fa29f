"""The tiltmrac command (runtime/cli.py), with a fake flight and a fake report so that it does
not depend on the simulator: errors exit 2 with one line, runs land in their directories."""
import json
import sys
import time
import types
import warnings
from pathlib import Path

import numpy as np
import pytest

from tiltmrac.runtime import cli
from tiltmrac.runtime import params as P
from tiltmrac.runtime.core import logio

ROOT = Path(__file__).resolve().parents[1]
PAPER = str(ROOT / "scenarios" / "paper_cart.toml")


class FakeFlight:
    """Stands in for tiltmrac.runtime.sim.flight: records the calls, returns a small log."""

    def __init__(self, steps=30, completed=True, sleep=0.0, raises=None, warn=False):
        self.calls, self.steps, self.completed = [], steps, completed
        self.sleep, self.raises, self.warn = sleep, raises, warn

    def fly(self, scenario, law, progress=None):
        self.calls.append((scenario, law))
        if self.raises is not None:
            raise self.raises
        if self.warn:
            scenario.controller_params()                  # the paper's M warns
        n = self.steps
        cols = logio.zeros_columns(n)
        cols["t"] = np.arange(n) / scenario.controller["rate_hz"]
        for k in range(3):
            if progress is not None:
                progress(scenario.duration_s * (k + 1) / 3, scenario.duration_s)
            time.sleep(self.sleep / 3)
        return logio.FlightLog(cols, law, scenario.name, self.completed,
                               None if self.completed else "attitude", 0.01)


@pytest.fixture
def flight(monkeypatch):
    fake = FakeFlight()
    module = types.ModuleType("tiltmrac.runtime.sim.flight")
    module.fly = lambda *a, **k: fake.fly(*a, **k)
    monkeypatch.setitem(sys.modules, "tiltmrac.runtime.sim.flight", module)
    return fake


@pytest.fixture
def report(monkeypatch):
    calls = []

    def make_report(dirs, out):
        calls.append((list(dirs), out))
        Path(out).mkdir(parents=True, exist_ok=True)
        paths = [Path(out) / f"fig{i}.png" for i in range(4, 11)] + [Path(out) / "table1.md"]
        for p in paths:
            p.write_text("x")
        return paths

    module = types.ModuleType("tiltmrac.runtime.report")
    module.make_report = make_report
    monkeypatch.setitem(sys.modules, "tiltmrac.runtime.report", module)
    return calls


def run(capsys, *argv):
    code = cli.main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


# ------------------------------------------------------------------ argument errors

@pytest.mark.parametrize("argv, message", [
    ([], "required"),
    (["hover"], "invalid choice"),
    (["fly"], "CONFIG"),
    (["simulate", PAPER], "--out"),
    (["simulate", "--out", "x"], "SCENARIO"),
    (["simulate", PAPER, "--out", "x", "--law", "lqr"], "invalid choice: 'lqr'"),
    (["report", "--out", "r"], "DIR"),
    (["report", "a"], "--out"),
    (["paper", "--bogus"], "unrecognized arguments"),
])
def test_argument_errors_exit_2_with_the_message(capsys, argv, message):
    with pytest.raises(SystemExit) as info:
        cli.main(argv)
    assert info.value.code == 2
    assert message in capsys.readouterr().err


@pytest.mark.parametrize("extra, message", [
    (["--set", "rope.lenght=2"], "'rope.lenght': unknown key; did you mean 'length'?"),
    (["--set", "rope.length=0"], "(--set rope.length=0): 'rope.length': must be > 0"),
    (["--set", "vehicle.inertia={diag=[0.01,0.01,0.05]}"], "triangle inequality"),
    (["--set", "controller.KP={diag=[1,1,1,1,1,-1]}"], "'controller.KP': must be positive definite"),
    (["--set", "rope.length"], "expected section.key=value"),
    (["--set", "controller.rate_hz=160"], "'plant.rate_hz': must be an integer multiple"),
])
def test_scenario_errors_exit_2_with_one_line(capsys, flight, tmp_path, extra, message):
    code, out, err = run(capsys, "simulate", PAPER, "--out", str(tmp_path / "run"), *extra)
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith("tiltmrac: error: ")
    assert message in err, err
    assert "Traceback" not in err and not flight.calls and not (tmp_path / "run").exists()


def test_missing_scenario_file_exits_2(capsys, flight, tmp_path):
    code, _, err = run(capsys, "simulate", str(tmp_path / "nope.toml"), "--out", str(tmp_path / "o"))
    assert code == 2 and err == f"tiltmrac: error: {tmp_path / 'nope.toml'}: No such file or directory\n"


def test_parameter_error_from_the_flight_exits_2(capsys, flight, tmp_path):
    flight.raises = P.ParameterError("kappa", "must be > 0, got 0.0")
    code, _, err = run(capsys, "simulate", PAPER, "--out", str(tmp_path))
    assert code == 2 and err == "tiltmrac: error: parameter 'kappa': must be > 0, got 0.0\n"


def test_report_of_a_directory_without_a_run_exits_2(capsys, report, tmp_path):
    code, _, err = run(capsys, "report", str(tmp_path), "--out", str(tmp_path / "r"))
    assert code == 2 and "not a run directory" in err and not report


# ------------------------------------------------------------------ simulate

def test_simulate_writes_the_run_and_prints_its_paths(capsys, flight, tmp_path):
    out_dir = tmp_path / "emod"
    code, out, err = run(capsys, "simulate", PAPER, "--law", "emod", "--out", str(out_dir),
                         "--set", "rope.length=2.0", "--set", "seed=3", "--quiet")
    assert code == 0 and err == ""
    assert out.split() == [str(out_dir / n) for n in ("log.parquet", "run.json", "metrics.json")]
    (scenario, law), = flight.calls
    assert law == "emod" and scenario.law == "emod" and scenario.rope["length"] == 2.0
    run_json = json.loads((out_dir / "run.json").read_text())
    assert run_json["law"] == "emod" and run_json["overrides"] == ["rope.length=2.0", "seed=3"]
    assert run_json["seed"] == 3 and run_json["steps"] == 30
    back, metrics = logio.read_run(out_dir)
    assert back.law == "emod" and metrics["completed"] is True


def test_simulate_defaults_to_the_files_law(capsys, flight, tmp_path):
    assert run(capsys, "simulate", PAPER, "--out", str(tmp_path), "--quiet")[0] == 0
    assert flight.calls[0][1] == "crmrac"
    assert run(capsys, "simulate", PAPER, "--out", str(tmp_path), "--quiet", "--force",
               "--set", "controller.law=pd")[0] == 0
    assert flight.calls[1][1] == "pd"


def test_simulate_reports_a_run_that_stopped_early(capsys, flight, tmp_path):
    flight.completed = False
    code, out, err = run(capsys, "simulate", PAPER, "--out", str(tmp_path), "--quiet")
    assert code == 4 and "stopped at t = 0.193 s (attitude)" in err          # CRASHED, the run kept
    assert json.loads((tmp_path / "run.json").read_text())["failure"] == "attitude"


def test_warnings_are_one_line_each(capsys, flight, tmp_path):
    flight.warn = True
    with warnings.catch_warnings():
        warnings.simplefilter("always")
        code, _, err = run(capsys, "simulate", PAPER, "--out", str(tmp_path), "--quiet")
    assert code == 0
    lines = [line for line in err.splitlines() if line]
    assert len(lines) == 1 and lines[0].startswith("tiltmrac: warning: parameter 'M'")


def test_progress_bar_only_for_runs_longer_than_a_second(capsys, flight, tmp_path):
    run(capsys, "simulate", PAPER, "--out", str(tmp_path))
    assert capsys.readouterr().err == ""                          # fast: no bar
    flight.sleep = 1.5
    _, _, err = run(capsys, "simulate", PAPER, "--out", str(tmp_path), "--force")
    assert "s simulated" in err and "paper_cart crmrac" in err
    _, _, err = run(capsys, "simulate", PAPER, "--out", str(tmp_path), "--quiet", "--force")
    assert err == ""


# ------------------------------------------------------------------ report and paper

def test_report_passes_the_directories(capsys, flight, report, tmp_path):
    dirs = []
    for law in ("crmrac", "emod"):
        dirs.append(tmp_path / law)
        assert run(capsys, "simulate", PAPER, "--law", law, "--out", str(dirs[-1]), "--quiet")[0] == 0
    code, out, err = run(capsys, "report", *map(str, dirs), "--out", str(tmp_path / "rep"))
    assert code == 0 and err == ""
    (called, staged), = report                     # written into a sibling, renamed to --out at the end
    assert called == dirs and staged.parent == tmp_path and not staged.exists()
    assert out.split()[-1] == str(tmp_path / "rep" / "table1.md") and (tmp_path / "rep" / "table1.md").is_file()


def test_paper_flies_every_law_then_reports(capsys, flight, report, tmp_path):
    code, out, err = run(capsys, "paper", "--out", str(tmp_path), "--scenario", PAPER, "--quiet")
    assert code == 0
    laws = ["crmrac", "emod", "pd", "locked"]
    assert [law for _, law in flight.calls] == laws
    (called, staged), = report
    assert called == [tmp_path / law for law in laws] and (tmp_path / "report" / "table1.md").is_file()
    for law in laws:
        assert json.loads((tmp_path / law / "run.json").read_text())["law"] == law
    assert f"table: {tmp_path / 'report' / 'table1.md'}" in out
    assert f"figures: {tmp_path / 'report' / 'fig4.png'}" in out


def test_paper_without_the_default_scenario_says_where_to_run(capsys, flight, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, _, err = run(capsys, "paper", "--out", str(tmp_path / "p"))
    assert code == 2 and "scenarios/paper_cart.toml" in err and "--scenario" in err


def test_console_script_is_declared():
    import tomllib
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert project["scripts"]["tiltmrac"] == "tiltmrac.runtime.cli:main"
    pins = {d.split("==")[0] for d in project["dependencies"]}
    assert {"pyarrow", "matplotlib", "tqdm"} <= pins

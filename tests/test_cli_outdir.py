"""No command overwrites or deletes an existing run directory unless --force (issue 10, item 2),
and a command that fails before it flies leaves the file system as it was."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from cli_inputs import PAPER, ROOT, assert_one_line_error, fly_config_text, run_main, snapshot, write_fly_config

from tiltmrac.runtime import cli
from tiltmrac.runtime.core import logio

TILTMRAC = Path(sys.executable).with_name("tiltmrac")
SHORT = ["--set", "duration_s=0.3", "--quiet"]


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("sim") / "run"
    code, _, err = run_main(["simulate", PAPER, "--out", d, *SHORT])
    assert code == 0, err
    return d


def _holding_a_run(tmp_path, run_dir, name="D"):
    import shutil
    d = tmp_path / name
    shutil.copytree(run_dir, d)
    return d, snapshot(d)


# ------------------------------------------------------------------ simulate

def test_simulate_refuses_a_non_empty_out_and_leaves_it(tmp_path, run_dir):
    d, before = _holding_a_run(tmp_path, run_dir)
    code, _, err = run_main(["simulate", PAPER, "--law", "pd", "--out", d, *SHORT])
    assert_one_line_error(code, err, f"--out {d}", "not empty", "--force")
    assert snapshot(d) == before and sorted(os.listdir(tmp_path)) == ["D"]


def test_simulate_force_replaces_the_directory_as_a_whole(tmp_path, run_dir):
    d, _ = _holding_a_run(tmp_path, run_dir)
    (d / "notes.txt").write_text("an old file")
    code, out, err = run_main(["simulate", PAPER, "--law", "pd", "--out", d, "--force", *SHORT])
    assert code == 0, err
    assert json.loads((d / "run.json").read_text())["law"] == "pd"
    assert not (d / "notes.txt").exists() and sorted(os.listdir(tmp_path)) == ["D"]
    assert out.split() == [str(d / "log.parquet"), str(d / "run.json"), str(d / "metrics.json")]


def test_simulate_into_an_empty_directory_or_a_new_path(tmp_path):
    (tmp_path / "empty").mkdir()
    for d in (tmp_path / "empty", tmp_path / "a" / "b" / "new"):
        code, _, err = run_main(["simulate", PAPER, "--out", d, *SHORT])
        assert code == 0, err
        assert sorted(os.listdir(d)) == ["log.parquet", "metrics.json", "run.json"]
    mask = os.umask(0o022)
    os.umask(mask)
    assert os.stat(tmp_path / "a" / "b" / "new").st_mode & 0o777 == 0o777 & ~mask     # not mkdtemp's 0700


@pytest.mark.parametrize("argv", [
    ["simulate", PAPER, "--out", ""],
    ["simulate", PAPER, "--out", "  "],
    ["paper", "--scenario", PAPER, "--out", ""],
    ["campaign", PAPER, "--n", "1", "--law", "pd", "--out", "", "--workers", "1"],
])
def test_an_empty_out_is_refused(tmp_path, monkeypatch, argv):
    monkeypatch.chdir(tmp_path)
    code, _, err = run_main(argv)
    assert_one_line_error(code, err, "--out", "empty path")
    assert os.listdir(tmp_path) == []


def test_report_and_fly_refuse_an_empty_out(tmp_path, monkeypatch, run_dir):
    cfg = write_fly_config(tmp_path)
    monkeypatch.chdir(tmp_path)
    for argv in (["report", run_dir, "--out", ""], ["fly", cfg, "--out", ""]):
        code, _, err = run_main(argv)
        assert_one_line_error(code, err, "--out", "empty path")
    assert os.listdir(tmp_path) == ["fly.toml"]


def test_simulate_that_fails_while_writing_leaves_nothing(tmp_path, monkeypatch):
    def half_written(log, scenario, out):
        Path(out, "log.parquet").write_bytes(b"partial")
        raise OSError(28, "No space left on device", str(Path(out, "run.json")))
    monkeypatch.setattr(cli, "_write", half_written)
    code, _, err = run_main(["simulate", PAPER, "--out", tmp_path / "p" / "D", *SHORT])
    assert_one_line_error(code, err, "No space left on device")
    assert os.listdir(tmp_path) == []                    # no D, no partial sibling, no parent p


def test_simulate_that_fails_while_writing_keeps_the_old_run_under_force(tmp_path, run_dir, monkeypatch):
    d, before = _holding_a_run(tmp_path, run_dir)

    def broken(log, scenario, out):
        raise OSError(28, "No space left on device", str(out))
    monkeypatch.setattr(cli, "_write", broken)
    code, _, err = run_main(["simulate", PAPER, "--out", d, "--force", *SHORT])
    assert code == 2 and snapshot(d) == before and sorted(os.listdir(tmp_path)) == ["D"]


def test_a_file_is_not_a_run_directory(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    code, _, err = run_main(["simulate", PAPER, "--out", f, "--force", *SHORT])
    assert_one_line_error(code, err, str(f), "not a directory")
    assert f.read_text() == "x"


# ------------------------------------------------------------------ report and paper

def test_report_refuses_a_non_empty_out(tmp_path, run_dir):
    d, before = _holding_a_run(tmp_path, run_dir)
    code, _, err = run_main(["report", run_dir, "--out", d])
    assert_one_line_error(code, err, f"--out {d}", "not empty")
    assert snapshot(d) == before
    code, out, err = run_main(["report", run_dir, "--out", d, "--force"])
    assert code == 0, err
    assert (d / "table1.md").is_file() and not (d / "log.parquet").exists()
    assert str(d / "table1.md") in out and ".partial" not in out


def test_paper_refuses_a_non_empty_out_before_flying(tmp_path, run_dir, monkeypatch):
    d, before = _holding_a_run(tmp_path, run_dir)
    flown = []
    monkeypatch.setattr(cli, "_fly_log", lambda *a: flown.append(a))
    code, _, err = run_main(["paper", "--scenario", PAPER, "--out", d, "--quiet"])
    assert_one_line_error(code, err, f"--out {d}", "not empty")
    assert not flown and snapshot(d) == before


def test_paper_report_names_the_final_run_directories(tmp_path):
    out = tmp_path / "paper"
    code, _, err = run_main(["paper", "--scenario", PAPER, "--out", out, *SHORT])
    assert code == 0, err
    table = (out / "report" / "table1.md").read_text()
    assert f"`{out / 'crmrac'}`" in table and ".partial" not in table
    assert sorted(os.listdir(tmp_path)) == ["paper"]


# ------------------------------------------------------------------ sitl --truth

def test_sitl_refuses_an_existing_truth_file(tmp_path):
    truth = tmp_path / "truth.npz"
    np.savez(truth, x=np.arange(3))
    before = snapshot(tmp_path)
    code, _, err = run_main(["sitl", PAPER, "--truth", truth, "--servo-link", tmp_path / "servos",
                             "--autopilot", "udpout:127.0.0.1:9", "--mocap", "udpout:127.0.0.1:9"])
    assert_one_line_error(code, err, f"--truth {truth}", "exists", "--force")
    assert snapshot(tmp_path) == before
    code, _, err = run_main(["sitl", PAPER, "--truth", tmp_path / "truth", "--servo-link", tmp_path / "s"])
    assert_one_line_error(code, err, f"--truth {truth}", "exists")    # numpy's name: .npz appended


# ------------------------------------------------------------------ campaign

def test_campaign_refuses_a_directory_that_holds_no_campaign(tmp_path, run_dir):
    d, before = _holding_a_run(tmp_path, run_dir)
    code, _, err = run_main(["campaign", PAPER, "--n", "1", "--law", "pd", "--vary", "cart.mass=uniform(5,6)",
                             "--out", d, "--workers", "1", "--quiet"])
    assert_one_line_error(code, err, f"--out {d}", "no campaign", "--force")
    assert snapshot(d) == before


def test_campaign_refuses_another_campaign_and_force_starts_anew(tmp_path):
    d = tmp_path / "c"
    d.mkdir()
    (d / "campaign.json").write_text(json.dumps({"scenario": "other", "n": 1}))
    argv = ["campaign", PAPER, "--n", "1", "--law", "pd", "--vary", "cart.mass=uniform(5,6)", "--out", d,
            "--workers", "1", "--quiet", "--set", "duration_s=0.5"]
    before = snapshot(d)
    code, _, err = run_main(argv)
    assert_one_line_error(code, err, "holds another campaign", "--force")
    assert snapshot(d) == before
    code, _, err = run_main(argv + ["--force"])
    assert code == 0, err
    assert json.loads((d / "campaign.json").read_text())["scenario"] == str(PAPER)
    assert (d / "runs.parquet").is_file()


# ------------------------------------------------------------------ fly: the reproduction

def _fly_subprocess(cfg, out, *extra, timeout=60):
    return subprocess.run([str(TILTMRAC), "fly", str(cfg), "--out", str(out), *extra], capture_output=True,
                          text=True, timeout=timeout, cwd=ROOT)


def test_fly_into_a_simulated_run_with_no_sitl_leaves_it_byte_for_byte(tmp_path):
    """The issue: `simulate ... --out D; fly configs/fly_sitl.toml --out D` with no sitl running."""
    d = tmp_path / "D"
    sim = subprocess.run([str(TILTMRAC), "simulate", str(PAPER), "--out", str(d), "--quiet"], capture_output=True,
                         text=True, timeout=120, cwd=ROOT)
    assert sim.returncode == 0, sim.stderr
    before = snapshot(d)
    cfg = tmp_path / "fly.toml"
    cfg.write_text(fly_config_text(str(tmp_path / "no-servos")))
    fly = _fly_subprocess(cfg, d)
    assert fly.returncode == 2 and fly.stderr.count("\n") == 1 and "not empty" in fly.stderr, fly.stderr
    assert "Traceback" not in fly.stderr
    assert snapshot(d) == before


def test_fly_that_cannot_open_its_links_creates_no_run_directory(tmp_path):
    """A servo port that exists but is no serial port fails at once; the run directory never appears."""
    port = tmp_path / "not-a-tty"
    port.write_text("")
    cfg = tmp_path / "fly.toml"
    cfg.write_text(fly_config_text(str(port)))
    before = snapshot(tmp_path)
    fly = _fly_subprocess(cfg, tmp_path / "flight")
    assert fly.returncode not in (0, 1), fly.stderr
    assert fly.stderr.count("\n") == 1 and "Traceback" not in fly.stderr, fly.stderr
    assert snapshot(tmp_path) == before


def test_fly_refuses_a_directory_holding_an_earlier_flight_unless_forced(tmp_path):
    out = tmp_path / "flight"
    out.mkdir()
    (out / "events.jsonl").write_text('{"event": "old"}\n')
    cfg = write_fly_config(tmp_path)
    before = snapshot(tmp_path)
    code, _, err = run_main(["fly", cfg, "--out", out])
    assert_one_line_error(code, err, f"--out {out}", "not empty", "--force")
    assert snapshot(tmp_path) == before


def test_claim_out_dir_creates_only_when_called_and_force_clears(tmp_path):
    out = tmp_path / "f"
    out.mkdir()
    (out / "old").write_text("x")
    with pytest.raises(logio.RunDirError, match="not empty"):
        logio.claim_out_dir(out)
    assert logio.claim_out_dir(out, force=True) == out and os.listdir(out) == []
    assert logio.claim_out_dir(tmp_path / "g" / "h").is_dir()

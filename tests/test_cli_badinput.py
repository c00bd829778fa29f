"""Bad input answered with one line and exit 2 (issue 10, item 7), the safety net of cli.main, and the
exit codes of simulate, paper and campaign (item 5). Everything runs the real loaders and simulator
in-process through cli.main; nothing here opens a link (the fly cases fail at the configuration)."""
from __future__ import annotations

import json
import os
import shutil

import pytest
from cli_inputs import PAPER, assert_one_line_error, run_main, snapshot, write_fly_config

from tiltmrac.runtime import cli
from tiltmrac.runtime.core.exit_codes import ExitCode
from tiltmrac.runtime.mission import scenario as S


@pytest.fixture(scope="module")
def base_run(tmp_path_factory):
    """A real run directory: 0.5 s of the paper's mission (crmrac)."""
    d = tmp_path_factory.mktemp("base") / "run"
    code, _, err = run_main(["simulate", PAPER, "--out", d, "--set", "duration_s=0.5", "--quiet"])
    assert code == 0, err
    return d


# ------------------------------------------------------------------ the tracebacks, simulate

@pytest.mark.parametrize("extra, needles", [
    (["--set", "duration_s=1e308"], ["'duration_s'", "control steps", "int32"]),
    (["--set", "duration_s=1e15"], ["'duration_s'", "control steps"]),
    (["--set", "duration_s=1e9"], ["'duration_s'", "control steps"]),
    (["--set", "sensors.delay_s=0.5"], ["'sensors.delay_s'", "mocap delay buffer", "61 samples"]),
])
def test_simulate_limits_of_the_simulator_are_checked_at_load(tmp_path, extra, needles):
    out = tmp_path / "run"
    code, stdout, err = run_main(["simulate", PAPER, "--out", out, "--quiet", *extra])
    assert_one_line_error(code, err, str(PAPER), *needles)
    assert stdout == "" and not out.exists()


def test_a_run_whose_log_cannot_fit_in_memory_is_refused(tmp_path, monkeypatch):
    """1e5 s is 1.5e7 steps, 7.3 GiB of log: refused on a machine said to have 1 GiB."""
    monkeypatch.setattr(S, "_physical_memory", lambda: 2 ** 30)
    code, _, err = run_main(["simulate", PAPER, "--out", tmp_path / "run", "--quiet", "--set", "duration_s=1e5"])
    assert_one_line_error(code, err, "'duration_s'", "7.26 GiB", "520 B a step", "1 GiB of memory")
    assert not (tmp_path / "run").exists()


def test_the_delay_limit_is_the_simulators_own(tmp_path):
    """Just inside the buffer flies; just beyond is refused by the loader, not by the C check."""
    lim = S.simulator_limits()
    rate = 150.0
    most = lim["max_delay_periods"] / rate
    ok = tmp_path / "ok"
    code, _, err = run_main(["simulate", PAPER, "--out", ok, "--quiet", "--set", "duration_s=0.2",
                             "--set", f"sensors.delay_s={most!r}"])
    assert code == 0, err
    code, _, err = run_main(["simulate", PAPER, "--out", tmp_path / "no", "--quiet",
                             "--set", f"sensors.delay_s={most * (1 + 1e-9)!r}"])
    assert_one_line_error(code, err, "sensors.delay_s")


def test_simulate_of_a_binary_file(tmp_path):
    garbage = tmp_path / "garbage.toml"
    garbage.write_bytes(bytes(range(256)) * 4)
    code, _, err = run_main(["simulate", garbage, "--out", tmp_path / "run"])
    assert_one_line_error(code, err, str(garbage), "UTF-8")
    assert not (tmp_path / "run").exists()


# ------------------------------------------------------------------ report on damaged run directories

def _truncate(d):
    p = d / "log.parquet"
    p.write_bytes(p.read_bytes()[: p.stat().st_size // 2])


def _corrupt(d):
    p = d / "log.parquet"
    data = bytearray(p.read_bytes())
    data[-200:-8] = b"\xa5" * 192                 # the footer (Thrift metadata) before its length and magic
    p.write_bytes(bytes(data))


@pytest.mark.parametrize("damage, needles", [
    (_truncate, ["log.parquet", "not a readable Parquet file"]),
    (_corrupt, ["log.parquet", "not a readable Parquet file"]),
    (lambda d: (d / "log.parquet").write_bytes(b""), ["log.parquet", "Parquet"]),
    (lambda d: (d / "metrics.json").write_text(""), ["metrics.json", "empty"]),
    (lambda d: (d / "metrics.json").write_text('{"pos_err_L2": 1.0,'), ["metrics.json", "not valid JSON"]),
    (lambda d: (d / "metrics.json").write_text('{"pos_err_L2": "big"}'), ["metrics.json", "'pos_err_L2'"]),
    (lambda d: (d / "metrics.json").write_bytes(b"\xff\xfe{}"), ["metrics.json", "UTF-8"]),
    (lambda d: (d / "run.json").write_text("[1, 2"), ["run.json", "not valid JSON"]),
    (lambda d: (d / "run.json").write_text('{"law": 3}'), ["run.json"]),
    (lambda d: (d / "run.json").write_text("[]"), ["run.json", "JSON object"]),
    (lambda d: (d / "metrics.json").unlink(), ["metrics.json", "No such file"]),
])
def test_report_on_a_damaged_run_directory(tmp_path, base_run, damage, needles):
    d = tmp_path / "run"
    shutil.copytree(base_run, d)
    damage(d)
    code, _, err = run_main(["report", d, "--out", tmp_path / "rep"])
    assert_one_line_error(code, err, str(d), *needles)
    assert not (tmp_path / "rep").exists() and sorted(os.listdir(tmp_path)) == ["run"]


def test_report_of_the_undamaged_run_still_works(tmp_path, base_run):
    code, out, err = run_main(["report", base_run, "--out", tmp_path / "rep"])
    assert code == 0, err
    assert (tmp_path / "rep" / "table1.md").is_file() and str(tmp_path / "rep" / "table1.md") in out


# ------------------------------------------------------------------ fly: the configuration's links and keys

def _key(d, data, mode):
    p = d / "key"
    p.write_bytes(data)
    p.chmod(mode)
    return p


@pytest.mark.parametrize("sets, needles", [
    (["autopilot.url=garbage"], ["'autopilot.url'", "udpin:HOST:PORT"]),
    (["autopilot.url=udpin:127.0.0.1:99999"], ["'autopilot.url'", "port out of range"]),
    (["mocap.url=udpout:127.0.0.1:0"], ["'mocap.url'", "port out of range"]),
    (["mocap.url=udpin:10.1.2.3:14551"], ["'mocap.url'", "loopback", "allow_remote"]),
    (["security.require_signing=true"], ["'security.require_signing'", "signing_key"]),
    (["autopilot.T_max=inf"], ["'autopilot.T_max'", "finite"]),
    (["autopilot.heartbeat_timeout_s=nan"], ["'autopilot.heartbeat_timeout_s'", "finite"]),
    (["autopilot.system_id=0"], ["'autopilot.system_id'", "1..255"]),
    (["servos.ids=[1, 2, 3, 254]"], ["'servos.ids'", "0..253"]),
    (["servos.max_comm_failures=0"], ["'servos.max_comm_failures'"]),
    (["mission.x=1"], ["--set", "unknown section"]),
    (["autopilot.urll=x"], ["--set", "'autopilot.urll'"]),
])
def test_fly_configuration_errors_are_one_line_before_any_link(tmp_path, sets, needles):
    cfg = write_fly_config(tmp_path)
    before = snapshot(tmp_path)
    argv = ["fly", cfg, "--out", tmp_path / "flight"]
    for s in sets:
        argv += ["--set", s]
    code, _, err = run_main(argv)
    assert_one_line_error(code, err, *needles)
    if "--set" not in needles:
        assert str(cfg) in err
    assert snapshot(tmp_path) == before


@pytest.mark.parametrize("make, needles", [
    (lambda d: d / "missing.key", ["cannot read"]),
    (lambda d: _key(d, b"0123456789", 0o600), ["32"]),
    (lambda d: _key(d, os.urandom(32), 0o644), ["mode 644", "chmod 600"]),
])
def test_fly_signing_key_files_are_checked_at_load(tmp_path, make, needles):
    key = make(tmp_path)
    cfg = write_fly_config(tmp_path)
    before = snapshot(tmp_path)
    code, _, err = run_main(["fly", cfg, "--out", tmp_path / "flight", "--set", f'security.signing_key="{key}"',
                             "--set", "security.require_signing=true"])
    assert_one_line_error(code, err, str(cfg), "'security.signing_key'", str(key), *needles)
    assert snapshot(tmp_path) == before


def test_fly_binary_configuration(tmp_path):
    cfg = tmp_path / "fly.toml"
    cfg.write_bytes(b"\x00\xff" * 100)
    code, _, err = run_main(["fly", cfg, "--out", tmp_path / "flight"])
    assert_one_line_error(code, err, str(cfg), "UTF-8")
    assert sorted(os.listdir(tmp_path)) == ["fly.toml"]


# ------------------------------------------------------------------ campaign --vary

@pytest.mark.parametrize("vary, needles", [
    ("cart.mass=uniform(1e308,1.7e308)", ["at most 1e+150"]),
    ("cart.mass=normal(5,1e300)", ["at most 1e+150"]),
    ("cart.mass=[1e400]", ["finite"]),
    ("cart.mass=[1" + "0" * 400 + "]", ["DIST must be"]),
])
def test_campaign_vary_with_overflowing_bounds(tmp_path, vary, needles):
    code, _, err = run_main(["campaign", PAPER, "--n", "1", "--law", "pd", "--vary", vary,
                             "--out", tmp_path / "c", "--workers", "1", "--quiet"])
    assert_one_line_error(code, err, "--vary", *needles)
    assert not (tmp_path / "c").exists()


# ------------------------------------------------------------------ the safety net

def test_an_unexpected_exception_is_one_line_and_internal(tmp_path, monkeypatch):
    def boom(args):
        raise RuntimeError("something\nbroke")
    monkeypatch.setattr(cli, "_simulate", boom)
    code, _, err = run_main(["simulate", PAPER, "--out", tmp_path / "x"])
    assert code == ExitCode.INTERNAL == 1
    assert err == "tiltmrac: internal error: RuntimeError: something broke (run with --debug for the traceback)\n"
    code, _, err = run_main(["--debug", "simulate", PAPER, "--out", tmp_path / "x"])
    assert code == 1 and "Traceback" in err and err.endswith("something broke\n")
    code, _, err = run_main(["simulate", PAPER, "--out", tmp_path / "x", "--debug"])
    assert code == 1 and "Traceback" in err


def test_ctrl_c_exits_interrupted(tmp_path, monkeypatch):
    def interrupted(args):
        raise KeyboardInterrupt
    monkeypatch.setattr(cli, "_simulate", interrupted)
    code, _, err = run_main(["simulate", PAPER, "--out", tmp_path / "x"])
    assert code == ExitCode.INTERRUPTED == 130 and err == "tiltmrac: interrupted\n"


def test_argument_errors_are_one_line(tmp_path):
    code, _, err = run_main(["simulate", PAPER, "--out", tmp_path / "x", "--law", "lqr"])
    assert_one_line_error(code, err, "invalid choice: 'lqr'", "--help")


def test_main_returns_the_subcommands_code(tmp_path, monkeypatch):
    monkeypatch.setattr(cli, "_simulate", lambda args: ExitCode.FAILSAFE_LANDED)
    assert cli.main(["simulate", str(PAPER), "--out", str(tmp_path)]) is ExitCode.FAILSAFE_LANDED
    monkeypatch.setattr(cli, "_simulate", lambda args: None)
    assert cli.main(["simulate", str(PAPER), "--out", str(tmp_path)]) is ExitCode.OK


# ------------------------------------------------------------------ outcomes (item 5)

def test_simulate_of_a_run_that_stops_early_exits_crashed_and_keeps_it(tmp_path):
    out = tmp_path / "locked"
    code, stdout, err = run_main(["simulate", PAPER, "--law", "locked", "--out", out, "--quiet"])
    assert code == ExitCode.CRASHED == 4
    assert "the run stopped at t = " in err
    run = json.loads((out / "run.json").read_text())
    assert run["completed"] is False and run["failure"] and (out / "log.parquet").is_file()
    assert str(out / "run.json") in stdout


def test_paper_exits_0_with_the_report_and_says_which_runs_stopped(tmp_path):
    out = tmp_path / "paper"
    code, stdout, err = run_main(["paper", "--out", out, "--scenario", PAPER, "--quiet", "--set", "duration_s=2"])
    assert code == 0, err
    assert (out / "report" / "table1.md").is_file()
    assert "stopped early: locked at t = " in err and "D-24" in err
    assert sorted(p.name for p in out.iterdir()) == sorted(["crmrac", "emod", "pd", "locked", "report"])


def test_campaign_whose_runs_raise_exits_runs_failed(tmp_path):
    """Every draw is refused by the loader (a negative rope length): the rows record it, the exit code tells."""
    out = tmp_path / "c"
    code, stdout, err = run_main(["campaign", PAPER, "--n", "2", "--law", "pd", "--vary",
                                  "rope.length=uniform(-2,-1)", "--out", out, "--workers", "1", "--quiet",
                                  "--set", "duration_s=1"])
    assert code == ExitCode.RUNS_FAILED == 6, err
    assert err.strip().splitlines()[-1].startswith("tiltmrac: campaign: 2 of 2 run(s) raised")
    assert (out / "runs.parquet").is_file()


def test_sitl_with_a_bad_signing_key_is_bad_input(tmp_path):
    key = tmp_path / "key"
    key.write_bytes(os.urandom(300))
    key.chmod(0o600)
    code, _, err = run_main(["sitl", PAPER, "--signing-key", key, "--servo-link", tmp_path / "servos",
                             "--duration", "1"])
    assert_one_line_error(code, err, str(key), "300 bytes")


@pytest.mark.parametrize("option, url, why", [("--autopilot", "pty:", "no path"),
                                              ("--autopilot", "tcp:127.0.0.1:5760", "expected udpin"),
                                              ("--mocap", "udpout:x", "expected udpin")])
def test_sitl_with_a_bad_link_url_is_bad_input(tmp_path, option, url, why):
    code, _, err = run_main(["sitl", PAPER, option, url, "--servo-link", tmp_path / "servos", "--duration", "1"])
    assert_one_line_error(code, err, option, why)


def test_sitl_never_replaces_a_file_with_its_serial_port(tmp_path):
    keep = tmp_path / "keep"
    keep.write_text("x")
    code, _, err = run_main(["sitl", PAPER, "--autopilot", f"pty:{keep}", "--servo-link", tmp_path / "servos",
                             "--duration", "1"])
    assert_one_line_error(code, err, str(keep), "not a symlink")
    assert keep.read_text() == "x"

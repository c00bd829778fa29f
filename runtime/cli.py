"""The ``tiltmrac`` command (docs/simulation.md).

    tiltmrac simulate SCENARIO [--law LAW] --out DIR [--set section.key=value ...] [--quiet]
    tiltmrac report DIR [DIR ...] --out REPORT
    tiltmrac paper [--out DIR] [--scenario FILE] [--set ...] [--quiet]
    tiltmrac sweep SCENARIO KEY START:STOP:STEP [--laws crmrac,emod,...] [--set ...]
    tiltmrac fly CONFIG [--set section.key=value ...] [--out DIR]
    tiltmrac campaign SCENARIO --n N --law LAW [--law LAW ...] --vary KEY=DIST [...] --seed S
                      [--scheduler local | tcp://HOST:PORT] [--workers W] --out DIR [--set ...]
    tiltmrac sitl SCENARIO [--duration S] [--autopilot URL] [--mocap URL] [--servo-link PATH]
                  [--truth FILE] [--fault KIND@T[:ARG] ...] [--set ...]

``simulate`` flies one scenario (``runtime/sim/flight.py``) and writes DIR/log.parquet,
DIR/run.json, DIR/metrics.json; ``report`` draws the figures and the table
(``runtime/sim/report.py``); ``paper`` flies the paper's scenario with every law into
DIR/<law>/ and reports into DIR/report/; ``sweep`` flies every law at each value of one
key and prints a Markdown table (``runtime/sim/sweep.py``); ``fly`` is the companion
computer's control loop over the real links and ``sitl`` the simulated vehicle behind the
same protocols (docs/flying.md); ``campaign`` flies N random draws with every law on
Dask (``runtime/campaign/``). A bad scenario, parameter or path prints one
line to stderr and exits 2.
"""
from __future__ import annotations

import argparse
import importlib
import sys
import warnings
from pathlib import Path

from .flight.config import FlyConfigError
from .params import ParameterError
from .sim.scenario import LAWS, ScenarioError

__all__ = ["main"]

PAPER_SCENARIO = "scenarios/paper_cart.toml"
PAPER_OUT = "runs/paper"


def main(argv=None) -> int:
    """Run the command line ``argv`` (default sys.argv[1:]); return the exit status (0, or 2 on errors)."""
    args = _parser().parse_args(argv)
    old_show = warnings.showwarning
    warnings.showwarning = _show_warning
    try:
        args.run(args)
    except (ScenarioError, ParameterError, FlyConfigError, CommandError, OSError) as err:
        print(f"tiltmrac: error: {_one_line(err)}", file=sys.stderr)
        return 2
    finally:
        warnings.showwarning = old_show
    return 0


def _parser():
    p = argparse.ArgumentParser(prog="tiltmrac", description="Simulate the tilt-rotor flight test and "
                                                             "report it (docs/simulation.md).")
    sub = p.add_subparsers(dest="command", required=True, metavar="{simulate,report,paper,sweep,fly,sitl,campaign}")

    s = sub.add_parser("simulate", help="fly one scenario, write DIR/log.parquet, run.json, metrics.json")
    s.add_argument("scenario", metavar="SCENARIO", help="scenario file (TOML)")
    s.add_argument("--law", choices=tuple(LAWS), help="control law (default: the file's controller.law)")
    s.add_argument("--out", required=True, metavar="DIR", help="run directory (created)")
    _common(s)
    s.set_defaults(run=_simulate)

    r = sub.add_parser("report", help="draw the figures and the table of run directories")
    r.add_argument("dirs", nargs="+", metavar="DIR", help="run directories written by simulate")
    r.add_argument("--out", required=True, metavar="REPORT", help="report directory (created)")
    r.set_defaults(run=_report)

    a = sub.add_parser("paper", help="fly the paper's scenario with every law, then report")
    a.add_argument("--out", default=PAPER_OUT, metavar="DIR", help=f"output directory (default {PAPER_OUT})")
    a.add_argument("--scenario", default=PAPER_SCENARIO, metavar="FILE",
                   help=f"scenario file (default {PAPER_SCENARIO}, from the repository root)")
    _common(a)
    a.set_defaults(run=_paper)

    w = sub.add_parser("sweep", help="fly every law at each value of one key; print a Markdown table")
    w.add_argument("scenario", metavar="SCENARIO", help="scenario file (TOML)")
    w.add_argument("key", metavar="KEY", help="the swept key, section.key (e.g. motors.time_constant_s)")
    w.add_argument("values", metavar="START:STOP:STEP", help="values: START:STOP:STEP (STOP included) or v1,v2,...")
    w.add_argument("--laws", default=",".join(LAWS), help="comma-separated laws (default: all)")
    w.add_argument("--set", action="append", default=[], dest="overrides", metavar="section.key=value",
                   help="override one more key (repeatable)")
    w.set_defaults(run=_sweep)

    f = sub.add_parser("fly", help="the companion computer's control loop (autopilot, mocap, servos)")
    f.add_argument("config", metavar="CONFIG", help="fly configuration (TOML), e.g. configs/fly_sitl.toml")
    f.add_argument("--out", metavar="DIR", help="run directory (default: the config's out)")
    f.add_argument("--set", action="append", default=[], dest="overrides", metavar="section.key=value",
                   help="override one key of the configuration (repeatable)")
    f.set_defaults(run=_fly)

    v = sub.add_parser("sitl", help="the simulated vehicle behind the real protocols, in real time")
    v.add_argument("scenario", metavar="SCENARIO", help="scenario file (TOML)")
    v.add_argument("--duration", type=float, help="s of wall time (default: the scenario's duration_s)")
    v.add_argument("--autopilot", default="udpout:127.0.0.1:14550", metavar="URL")
    v.add_argument("--mocap", default="udpout:127.0.0.1:14551", metavar="URL")
    v.add_argument("--servo-link", default="/tmp/tiltmrac-servos", metavar="PATH",
                   help="symlink to the servos' pseudo-terminal")
    v.add_argument("--truth", metavar="FILE", help="write the plant's truth (NPZ) here at the end")
    v.add_argument("--signing-key", metavar="FILE", help="sign the virtual devices' MAVLink with this key")
    v.add_argument("--fault", action="append", default=[], metavar="KIND@T[:ARG]",
                   help="mocap-drop@T:S, servo-corrupt@T:N, servo-overload@T:ID, autopilot-close@T")
    v.add_argument("--set", action="append", default=[], dest="overrides", metavar="section.key=value",
                   help="override one scenario key (repeatable)")
    v.set_defaults(run=_sitl)

    c = sub.add_parser("campaign", help="fly N random parameter draws with every law on Dask")
    c.add_argument("scenario", metavar="SCENARIO", help="scenario file (TOML)")
    c.add_argument("--n", type=int, required=True, help="number of draws")
    c.add_argument("--law", action="append", required=True, choices=tuple(LAWS), dest="laws",
                   help="a law to fly on every draw (repeatable)")
    c.add_argument("--vary", action="append", default=[], metavar="KEY=DIST",
                   help="KEY=uniform(a,b) | normal(mu,sigma) | [v1,v2,...]; KEY may take [i] (repeatable)")
    c.add_argument("--seed", type=int, default=0, help="campaign seed: run k draws from (seed, k)")
    c.add_argument("--scheduler", default="local", help="'local' (a LocalCluster, one worker per core) or "
                                                          "tcp://HOST:PORT of a running scheduler")
    c.add_argument("--workers", type=int, help="LocalCluster workers (default: one per core)")
    c.add_argument("--out", required=True, metavar="DIR", help="campaign directory (a rerun resumes it)")
    c.add_argument("--set", action="append", default=[], dest="overrides", metavar="section.key=value",
                   help="override one scenario key for every run (repeatable)")
    c.add_argument("--quiet", action="store_true", help="no progress bar")
    c.set_defaults(run=_campaign)
    return p


def _common(p):
    p.add_argument("--set", action="append", default=[], dest="overrides", metavar="section.key=value",
                   help="override one key with a TOML value (repeatable), e.g. --set rope.length=1.7")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


# ------------------------------------------------------------------ subcommands

def _simulate(args):
    from .sim.scenario import load

    scenario = load(args.scenario, args.overrides)
    law = args.law or scenario.law
    paths = _fly_one(scenario.with_law(law), law, args.out, args.quiet)
    for path in paths:
        print(path)


def _report(args):
    for d in args.dirs:
        if not Path(d, "run.json").is_file():
            raise FileNotFoundError(f"{d}: not a run directory (no run.json)")
    make_report = importlib.import_module("tiltmrac.runtime.sim.report").make_report
    for path in make_report([Path(d) for d in args.dirs], Path(args.out)):
        print(path)


def _paper(args):
    from .sim.scenario import load

    if args.scenario == PAPER_SCENARIO and not Path(PAPER_SCENARIO).is_file():
        raise FileNotFoundError(2, "No such file (run from the repository root, or pass --scenario)",
                                PAPER_SCENARIO)
    scenario = load(args.scenario, args.overrides)
    out = Path(args.out)
    dirs = []
    for law in LAWS:
        _fly_one(scenario.with_law(law), law, out / law, args.quiet)
        dirs.append(out / law)
    make_report = importlib.import_module("tiltmrac.runtime.sim.report").make_report
    written = [Path(p) for p in make_report(dirs, out / "report")]
    print(f"runs: {', '.join(str(d) for d in dirs)}")
    figures = [p for p in written if p.suffix == ".png"]
    others = [p for p in written if p.suffix != ".png"]
    if figures:
        print(f"figures: {', '.join(str(p) for p in figures)}")
    for p in others:
        print(f"table: {p}" if p.suffix == ".md" else str(p))


def _sweep(args):
    from .sim import sweep

    laws = [x.strip() for x in args.laws.split(",") if x.strip()]
    bad = [x for x in laws if x not in LAWS]
    if bad or not laws:
        raise ScenarioError(None, f"--laws: unknown law(s) {bad}; known: {', '.join(LAWS)}")
    rows = sweep.sweep(args.scenario, args.key, sweep.parse_range(args.values), laws, args.overrides)
    print(sweep.table(args.key, laws, rows), end="")


class CommandError(RuntimeError):
    """A command that cannot run: a link of fly or sitl that does not open, a bad --fault or --vary, ..."""


def _fly(args):
    from .exit_codes import ExitCode
    from .flight import app
    from .flight.servos import ServoBusError

    try:
        summary = app.fly(args.config, args.overrides, out=args.out)
    except ServoBusError as err:                     # the servos never answered: nothing flew
        print(f"tiltmrac: error: servos: {_one_line(err)}", file=sys.stderr)
        return ExitCode.LINK_FAILED
    return ExitCode[summary["outcome"]]


def _sitl(args):
    from .sitl import app

    for text in args.fault:
        try:
            app.parse_fault(text)
        except ValueError as err:
            raise CommandError(str(err)) from None
    summary = app.run(args.scenario, overrides=args.overrides, duration=args.duration,
                      autopilot_url=args.autopilot, mocap_url=args.mocap, servo_link=args.servo_link,
                      truth=args.truth, faults=args.fault, signing_key=args.signing_key)
    return app.exit_code(summary)


def _campaign(args):
    from .campaign.draws import DrawError
    from .campaign.driver import CampaignError, run_campaign

    try:
        run_campaign(args.scenario, n=args.n, laws=args.laws, vary=args.vary, seed=args.seed, out=args.out,
                     scheduler=args.scheduler, workers=args.workers, base_overrides=args.overrides,
                     progress=not args.quiet)
    except (DrawError, CampaignError) as err:
        raise CommandError(str(err)) from None


def _fly_one(scenario, law, out, quiet):
    """Fly scenario with law, write the run into out; return the written paths."""
    from .sim.logio import write_run

    fly = importlib.import_module("tiltmrac.runtime.sim.flight").fly
    with _Progress(scenario.duration_s, f"{scenario.name} {law}", quiet) as progress:
        log = fly(scenario, law, progress=progress)
    if not log.completed:
        t_end = float(log.columns["t"][-1]) if log.steps else 0.0
        print(f"tiltmrac: {law}: the run stopped at t = {t_end:.3f} s ({log.failure})", file=sys.stderr)
    return write_run(out, log, scenario)


class _Progress:
    """progress(t_done, t_total) callback drawing a tqdm bar in simulated seconds.

    The bar shows only when the run lasts longer than a second of wall time
    (tqdm's delay), never with quiet.
    """

    def __init__(self, total, desc, quiet):
        self.total, self.desc, self.quiet, self.bar = float(total), desc, quiet, None

    def __enter__(self):
        if not self.quiet:
            from tqdm import tqdm
            self.bar = tqdm(total=self.total, desc=self.desc, unit="s", delay=1.0, leave=False,
                            bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.1f}/{total:.1f} s simulated "
                                       "[{elapsed}<{remaining}]")
        return self

    def __call__(self, t_done, t_total):
        if self.bar is not None:
            if t_total != self.bar.total:
                self.bar.total = float(t_total)
            self.bar.update(float(t_done) - self.bar.n)

    def __exit__(self, *exc):
        if self.bar is not None:
            self.bar.close()
        return False


# ------------------------------------------------------------------ messages

def _one_line(err):
    if isinstance(err, OSError) and err.filename is not None and err.strerror:
        return f"{err.filename}: {err.strerror}"
    return " ".join(str(err).split())


_SHOWN = set()


def _show_warning(message, category, filename, lineno, file=None, line=None):
    """One line per distinct warning (the paper's M warns at every controller_params call)."""
    text = " ".join(str(message).split())
    if text in _SHOWN:
        return
    _SHOWN.add(text)
    print(f"tiltmrac: warning: {text}", file=sys.stderr if file is None else file)


if __name__ == "__main__":
    sys.exit(main())

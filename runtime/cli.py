"""The ``tiltmrac`` command (docs/simulation.md).

    tiltmrac simulate SCENARIO [--law LAW] --out DIR [--set section.key=value ...] [--quiet]
    tiltmrac report DIR [DIR ...] --out REPORT
    tiltmrac paper [--out DIR] [--scenario FILE] [--set ...] [--quiet]
    tiltmrac sweep SCENARIO KEY START:STOP:STEP [--laws crmrac,emod,...] [--set ...]
    tiltmrac fly CONFIG [--set section.key=value ...] [--out DIR]
    tiltmrac campaign SCENARIO --n N --law LAW [--law LAW ...] --vary KEY=DIST [...] --seed S
                      [--scheduler local | tcp://HOST:PORT] [--workers W] --out DIR [--set ...]
    tiltmrac sitl SCENARIO [--duration S] [--autopilot URL | px4-dds] [--mocap URL] [--servo-link PATH]
                  [--px4-version V] [--dds-domain N] [--com-of-loss-t S] [--state-rate-hz HZ] [--tilts ax12|px4]
                  [--truth FILE] [--fault KIND@T[:ARG] ...] [--set ...]

``simulate`` flies one scenario (``runtime/sim/flight.py``) and writes DIR/log.parquet,
DIR/run.json, DIR/metrics.json; ``report`` draws the figures and the table
(``runtime/report.py``); ``paper`` flies the paper's scenario with every law into
DIR/<law>/ and reports into DIR/report/; ``sweep`` flies every law at each value of one
key and prints a Markdown table (``runtime/sim/sweep.py``); ``fly`` is the companion
computer's control loop over the real links and ``sitl`` the simulated vehicle behind the
same protocols (docs/flying.md); ``campaign`` flies N random draws with every law on
Dask (``runtime/campaign/``).

Outcomes (runtime/core/exit_codes.py holds the one table; docs/simulation.md, docs/flying.md):

* bad input (a scenario, configuration, parameter, option, path or run directory that
  is rejected) prints one line ``tiltmrac: error: FILE: 'KEY': PROBLEM`` and exits
  BAD_INPUT (2) before anything is written; an argument error of the command line too;
* ``simulate`` exits OK (0) when the run flew its duration and CRASHED (4) when it
  stopped early (the vehicle crashed or diverged; the run is written all the same);
* ``paper`` exits OK once the report is written, and says on stderr which runs stopped
  early (the law ``locked`` does by design, decision D-24);
* ``campaign`` exits RUNS_FAILED (6) when any run raised, and its last line says how many;
* any other exception is a bug: one line ``tiltmrac: internal error: ...`` and INTERNAL
  (1); ``--debug`` shows its traceback. Ctrl-C exits INTERRUPTED (130).

No command overwrites or deletes an existing run directory: ``--out`` must be new or
empty (``--out ""`` is refused) unless ``--force``, which replaces it as a whole once
the new one is complete. ``simulate``, ``report`` and ``paper`` write into a temporary
sibling renamed into place at the end; ``fly`` creates its directory only when the links
are up and the flight starts; ``sitl --truth`` refuses an existing file; ``campaign``
resumes a directory holding the same campaign and refuses any other.
"""
from __future__ import annotations

import argparse
import importlib
import os
import sys
import traceback
import warnings
from pathlib import Path

from .core.exit_codes import ExitCode
from .core.laws import LAWS
from .core.logio import check_out_dir, staged_dir
from .core.schema import InputError
from .mission.scenario import ScenarioError

__all__ = ["main"]

PAPER_SCENARIO = "scenarios/paper_cart.toml"
PAPER_OUT = "runs/paper"


def main(argv: list[str] | None = None) -> ExitCode:
    """Run the command line ``argv`` (default sys.argv[1:]); return its ExitCode (the module docstring).

    An argument error exits through SystemExit(BAD_INPUT) with one line, as argparse does.
    """
    args = _parser().parse_args(argv)
    old_show = warnings.showwarning
    warnings.showwarning = _show_warning
    try:
        code = args.run(args)
    except KeyboardInterrupt:
        print("tiltmrac: interrupted", file=sys.stderr)
        return ExitCode.INTERRUPTED
    except Exception as err:                            # the safety net: a bug, never a traceback by default
        if _is_bad_input(err):
            print(f"tiltmrac: error: {_one_line(err)}", file=sys.stderr)
            return ExitCode.BAD_INPUT
        if args.debug:
            traceback.print_exc()
        print(f"tiltmrac: internal error: {type(err).__name__}: {_one_line(err)}"
              + ("" if args.debug else " (run with --debug for the traceback)"), file=sys.stderr)
        return ExitCode.INTERNAL
    finally:
        warnings.showwarning = old_show
    return ExitCode.OK if code is None else ExitCode(code)


class CommandError(RuntimeError):
    """A command that cannot run: a link of fly or sitl that does not open, a bad --fault or --vary, ..."""


#: What a rejected input raises: every validator's error (core/schema.py's InputError: a scenario, the
#: controller's parameters, a fly configuration, a run directory, a --vary, a campaign), a command
#: that cannot run, a file that cannot be read.
_BAD_INPUT = (InputError, CommandError, OSError)


def _is_bad_input(err) -> bool:
    """Whether err is a rejected input (one line, BAD_INPUT) rather than a bug."""
    return isinstance(err, _BAD_INPUT)


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors: ``tiltmrac simulate: error: ... (see --help)``, exit BAD_INPUT."""

    def error(self, message):
        self.exit(ExitCode.BAD_INPUT, f"{self.prog}: error: {' '.join(message.split())} (see {self.prog} --help)\n")


def _parser():
    p = _Parser(prog="tiltmrac", description="Simulate the tilt-rotor flight test and report it "
                                             "(docs/simulation.md).")
    p.add_argument("--debug", action="store_true", help="show the traceback of an internal error")
    sub = p.add_subparsers(dest="command", required=True, metavar="{simulate,report,paper,sweep,fly,sitl,campaign}",
                           parser_class=_Parser)

    s = sub.add_parser("simulate", help="fly one scenario, write DIR/log.parquet, run.json, metrics.json")
    s.add_argument("scenario", metavar="SCENARIO", help="scenario file (TOML)")
    s.add_argument("--law", choices=tuple(LAWS), help="control law (default: the file's controller.law)")
    s.add_argument("--out", required=True, metavar="DIR", help="run directory (created; must be new or empty)")
    _force(s)
    _common(s)
    s.set_defaults(run=_simulate)

    r = sub.add_parser("report", help="draw the figures and the table of run directories")
    r.add_argument("dirs", nargs="+", metavar="DIR", help="run directories written by simulate")
    r.add_argument("--out", required=True, metavar="REPORT", help="report directory (created; must be new or empty)")
    _force(r)
    r.set_defaults(run=_report)

    a = sub.add_parser("paper", help="fly the paper's scenario with every law, then report")
    a.add_argument("--out", default=PAPER_OUT, metavar="DIR", help=f"output directory (default {PAPER_OUT})")
    a.add_argument("--scenario", default=PAPER_SCENARIO, metavar="FILE",
                   help=f"scenario file (default {PAPER_SCENARIO}, from the repository root)")
    _force(a)
    _common(a)
    a.set_defaults(run=_paper)

    w = sub.add_parser("sweep", help="fly every law at each value of one key; print a Markdown table")
    w.add_argument("scenario", metavar="SCENARIO", help="scenario file (TOML)")
    w.add_argument("key", metavar="KEY", help="the swept key, section.key (e.g. motors.time_constant_s)")
    w.add_argument("values", metavar="START:STOP:STEP", help="values: START:STOP:STEP (STOP included) or v1,v2,...")
    w.add_argument("--laws", default=",".join(LAWS), help="comma-separated laws (default: all)")
    _set_option(w, "override one more key (repeatable)")
    _debug(w)
    w.set_defaults(run=_sweep)

    f = sub.add_parser("fly", help="the companion computer's control loop (autopilot, mocap, servos)")
    f.add_argument("config", metavar="CONFIG", help="fly configuration (TOML), e.g. configs/fly_sitl.toml")
    f.add_argument("--out", metavar="DIR", help="run directory (default: the config's out)")
    _set_option(f, "override one key of the configuration (repeatable)")
    _force(f)
    f.set_defaults(run=_fly)

    v = sub.add_parser("sitl", help="the simulated vehicle behind the real protocols, in real time")
    v.add_argument("scenario", metavar="SCENARIO", help="scenario file (TOML)")
    v.add_argument("--duration", type=float, help="s of wall time (default: the scenario's duration_s)")
    v.add_argument("--autopilot", default="udpout:127.0.0.1:14550", metavar="URL",
                   help="udpout:HOST:PORT (fly's autopilot.url udpin:...), pty:PATH: a serial port at PATH "
                        "(fly's autopilot.url serial:PATH), or px4-dds: a virtual PX4 on uXRCE-DDS")
    v.add_argument("--mocap", default="udpout:127.0.0.1:14551", metavar="URL")
    v.add_argument("--servo-link", default="/tmp/tiltmrac-servos", metavar="PATH",
                   help="symlink to the servos' pseudo-terminal")
    v.add_argument("--truth", metavar="FILE", help="write the plant's truth (NPZ) here at the end")
    v.add_argument("--signing-key", metavar="FILE", help="sign the virtual devices' MAVLink with this key")
    v.add_argument("--px4-version", metavar="V", help="px4-dds: the PX4 release whose topics and types to speak "
                                                       "(1.15, 1.16, 1.17; default: the link's)")
    v.add_argument("--dds-domain", type=int, metavar="N", help="px4-dds: the DDS domain id (default: the link's)")
    v.add_argument("--com-of-loss-t", type=float, metavar="S",
                   help="px4-dds: PX4's COM_OF_LOSS_T, s without OffboardControlMode before offboard is lost (1.0)")
    v.add_argument("--state-rate-hz", type=float, metavar="HZ",
                   help="px4-dds: the rate_limit a firmware build sets on vehicle_attitude, vehicle_angular_velocity "
                        "and vehicle_odometry (default PX4's 100 Hz cap; at most 150)")
    v.add_argument("--tilts", default="ax12", metavar="SOURCE",
                   help="the tilts' goals: ax12 (the AX-12A bus, default) or px4 (ActuatorServos via px4-dds)")
    v.add_argument("--fault", action="append", default=[], metavar="KIND@T[:ARG]",
                   help="mocap-drop@T:S, servo-corrupt@T:N, servo-overload@T:ID, autopilot-close@T; "
                        "px4-dds: offboard-loss@T, dds-stall@T:S")
    _set_option(v, "override one scenario key (repeatable)")
    _force(v, "--truth FILE")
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
    _set_option(c, "override one scenario key for every run (repeatable)")
    c.add_argument("--quiet", action="store_true", help="no progress bar")
    c.add_argument("--force", action="store_true",
                   help="replace an --out that holds anything but this campaign (default: refuse)")
    _debug(c)
    c.set_defaults(run=_campaign)
    return p


def _common(p):
    _set_option(p, "override one key with a TOML value (repeatable), e.g. --set rope.length=1.7")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def _set_option(p, help):
    """--set section.key=value, repeatable, into args.overrides (the loaders parse each text alike)."""
    p.add_argument("--set", action="append", default=[], dest="overrides", metavar="section.key=value", help=help)


def _force(p, what="--out DIR"):
    p.add_argument("--force", action="store_true",
                   help=f"replace an existing {what} (default: refuse anything but a new or empty one)")
    _debug(p)


def _debug(p):
    """--debug after the subcommand too (default SUPPRESS keeps the top-level value)."""
    p.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help="show the traceback of an "
                                                                                   "internal error")


# ------------------------------------------------------------------ subcommands

def _simulate(args):
    """Fly, then write the run in one rename; CRASHED when it stopped early (the run is kept)."""
    from .mission.scenario import load

    check_out_dir(args.out, force=args.force)            # refuse before the flight, not after it
    scenario = load(args.scenario, args.overrides)
    law = args.law or scenario.law
    log = _fly_log(scenario.with_law(law), law, args.quiet)
    with staged_dir(args.out, force=args.force) as tmp:
        paths = _write(log, scenario, tmp)
    for path in paths:
        print(Path(args.out) / path.relative_to(tmp))
    return ExitCode.OK if log.completed else ExitCode.CRASHED


def _report(args):
    for d in args.dirs:
        if not Path(d, "run.json").is_file():
            raise FileNotFoundError(f"{d}: not a run directory (no run.json)")
    check_out_dir(args.out, force=args.force)
    make_report = importlib.import_module("tiltmrac.runtime.report").make_report
    with staged_dir(args.out, force=args.force) as tmp:
        written = [Path(p) for p in make_report([Path(d) for d in args.dirs], tmp)]
    for path in written:
        print(Path(args.out) / path.relative_to(tmp))


def _paper(args):
    """Every law into DIR/<law>/ (staged, renamed in once all flew), then the report into DIR/report/."""
    from .mission.scenario import load

    if args.scenario == PAPER_SCENARIO and not Path(PAPER_SCENARIO).is_file():
        raise FileNotFoundError(2, "No such file (run from the repository root, or pass --scenario)",
                                PAPER_SCENARIO)
    check_out_dir(args.out, force=args.force)
    scenario = load(args.scenario, args.overrides)
    out = Path(args.out)
    logs = {law: _fly_log(scenario.with_law(law), law, args.quiet) for law in LAWS}
    with staged_dir(out, force=args.force) as tmp:
        for law, log in logs.items():
            _write(log, scenario, tmp / law)
    dirs = [out / law for law in LAWS]
    make_report = importlib.import_module("tiltmrac.runtime.report").make_report
    with staged_dir(out / "report") as tmp:
        written = [out / "report" / Path(p).relative_to(tmp) for p in make_report(dirs, tmp)]
    stopped = [f"{law} at t = {_t_end(log):.3f} s ({log.failure})" for law, log in logs.items() if not log.completed]
    print(f"runs: {', '.join(str(d) for d in dirs)}")
    if stopped:
        print(f"stopped early: {'; '.join(stopped)} (reported as flown; the law locked stops by design, D-24)",
              file=sys.stderr)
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


def _fly(args):
    from .flight import app
    from .flight.servos import ServoBusError

    try:
        summary = app.fly(args.config, args.overrides, out=args.out, force=args.force)
    except ServoBusError as err:                     # the servos never answered: nothing flew
        print(f"tiltmrac: error: servos: {_one_line(err)}", file=sys.stderr)
        return ExitCode.LINK_FAILED
    except Exception as err:                         # PX4 refused offboard or arming, or stayed silent
        px4 = sys.modules.get(f"{__package__}.flight.px4_dds")
        if px4 is None or not isinstance(err, px4.Px4Error):
            raise
        print(f"tiltmrac: error: autopilot: {_one_line(err)}", file=sys.stderr)
        return ExitCode.LINK_FAILED
    return ExitCode[summary["outcome"]]


def _sitl(args):
    from .link.mavlink_link import parse_url
    from .sitl import app

    try:
        for text in args.fault:
            app.parse_fault(text)
        app.check_faults(args.fault, args.autopilot)
        dds = {"px4_version": args.px4_version, "dds_domain": args.dds_domain, "com_of_loss_t": args.com_of_loss_t,
               "state_rate_hz": args.state_rate_hz}
        app.check_dds_options(args.autopilot, **dds)
        app.check_tilts(args.tilts, args.autopilot)
    except ValueError as err:
        raise CommandError(str(err)) from None
    for option, url in (("--autopilot", args.autopilot), ("--mocap", args.mocap)):
        if option == "--autopilot" and url == app.PX4_DDS:
            continue
        try:
            parse_url(url)
        except ValueError as err:
            raise CommandError(f"{option}: {err}") from None
    with _staged_truth(args.truth, args.force) as truth:
        summary = app.run(args.scenario, overrides=args.overrides, duration=args.duration,
                          autopilot_url=args.autopilot, mocap_url=args.mocap, servo_link=args.servo_link,
                          truth=truth, faults=args.fault, signing_key=args.signing_key, tilts=args.tilts, **dds)
    return app.exit_code(summary)


class _staged_truth:
    """The NPZ path sitl writes its truth to: a temporary sibling renamed to FILE when the run returns.

    FILE (numpy's name: ``.npz`` appended when missing) must not exist unless force;
    None when no --truth was given. On an exception the temporary file is removed.
    """

    def __init__(self, truth, force):
        self.final = None
        if truth is not None:
            if not str(truth).strip():
                raise CommandError("--truth '': empty path (name an .npz file)")
            self.final = Path(truth if str(truth).endswith(".npz") else f"{truth}.npz")
            if self.final.is_dir():
                raise CommandError(f"--truth {self.final}: is a directory")
            if self.final.exists() and not force:
                raise CommandError(f"--truth {self.final}: exists; choose a new file or pass --force to replace it")
            if not self.final.parent.is_dir():
                raise CommandError(f"--truth {self.final}: no directory {self.final.parent}")
            self.tmp = self.final.with_name(f".{self.final.stem}.{os.getpid()}.partial.npz")

    def __enter__(self):
        return None if self.final is None else str(self.tmp)

    def __exit__(self, exc_type, exc, tb):
        if self.final is not None:
            if exc_type is None and self.tmp.exists():
                os.replace(self.tmp, self.final)
            else:
                self.tmp.unlink(missing_ok=True)
        return False


def _campaign(args):
    from .campaign.driver import run_campaign

    done = run_campaign(args.scenario, n=args.n, laws=args.laws, vary=args.vary, seed=args.seed, out=args.out,
                        scheduler=args.scheduler, workers=args.workers, base_overrides=args.overrides,
                        progress=not args.quiet, force=args.force)
    if done["errors"]:
        print(f"tiltmrac: campaign: {done['errors']} of {done['rows']} run(s) raised (their rows in "
              f"{done['runs']} say why)", file=sys.stderr)
        return ExitCode.RUNS_FAILED
    return ExitCode.OK


def _fly_log(scenario, law, quiet):
    """Fly scenario with law (a progress bar unless quiet); say on stderr when the run stopped early."""
    fly = importlib.import_module("tiltmrac.runtime.sim.flight").fly
    with _Progress(scenario.duration_s, f"{scenario.name} {law}", quiet) as progress:
        log = fly(scenario, law, progress=progress)
    if not log.completed:
        print(f"tiltmrac: {law}: the run stopped at t = {_t_end(log):.3f} s ({log.failure})", file=sys.stderr)
    return log


def _t_end(log):
    return float(log.columns["t"][-1]) if log.steps else 0.0


def _write(log, scenario, out):
    """logio.write_run of log and its metrics into out; returns the written paths."""
    from .core.logio import write_run
    from .core.metrics import metrics

    return write_run(out, log, scenario, metrics(log, T_max=scenario.motors["T_max"]))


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


_SHOWN: set[str] = set()


def _show_warning(message, category, filename, lineno, file=None, line=None):
    """One line per distinct warning (the paper's M warns at every controller_params call)."""
    text = " ".join(str(message).split())
    if text in _SHOWN:
        return
    _SHOWN.add(text)
    print(f"tiltmrac: warning: {text}", file=sys.stderr if file is None else file)


if __name__ == "__main__":
    sys.exit(main())

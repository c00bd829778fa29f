"""The exit codes of the ``tiltmrac`` command: each outcome has one code (docs/flying.md).

The codes tell the outcome, not only whether the program ran: a flight that a failsafe
ended exits non-zero although every line of code did its job. Scripts and the campaign
tooling test them, so they never change meaning; add new ones at the end.

=====  ==================  ==========================================================
code   name                meaning
=====  ==================  ==========================================================
0      OK                  the command did what was asked: the mission was flown to its
                           end and the vehicle landed (fly), the vehicle ran its duration
                           without crashing (sitl), every run finished (simulate, paper,
                           campaign), the report was written (report)
1      INTERNAL            a bug: an exception nobody expected (shown with ``--debug``)
2      BAD_INPUT           a file, key, option or value was rejected before anything
                           flew; one line on stderr names the file, the key and the problem
3      FAILSAFE_LANDED     a failsafe ended the mission and the vehicle landed (fly)
4      CRASHED             control was lost: the vehicle crashed or the landing could not
                           be confirmed from measurements (fly, sitl); a simulated run
                           stopped before its end (simulate)
5      LINK_FAILED         a link did not come up or failed before the mission started:
                           nothing flew (fly, sitl)
6      RUNS_FAILED         a campaign in which at least one run raised (its row records why)
130    INTERRUPTED         stopped by SIGINT / Ctrl-C (the shell's 128 + 2)
=====  ==================  ==========================================================
"""
from __future__ import annotations

import enum

__all__ = ["ExitCode"]


class ExitCode(enum.IntEnum):
    """The exit status of a ``tiltmrac`` command; the table in this module's docstring says when."""

    OK = 0
    INTERNAL = 1
    BAD_INPUT = 2
    FAILSAFE_LANDED = 3
    CRASHED = 4
    LINK_FAILED = 5
    RUNS_FAILED = 6
    INTERRUPTED = 130

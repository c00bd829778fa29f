"""Real-time scheduling of the calling thread: the companion's control loop, the SITL vehicle's threads.

Linux only where permitted (SCHED_FIFO needs CAP_SYS_NICE or an rtprio limit); everywhere else
the functions fall back quietly and say what they got, so a flight logs how it was scheduled.
"""
from __future__ import annotations

import os
from collections.abc import Collection
from typing import Any

__all__ = ["RT_PRIORITY", "NICE", "scheduling", "restore_scheduling", "raise_priority", "threads_named"]

#: SCHED_FIFO priority asked for by the control loop and the SITL vehicle's threads (1..99;
#: low, so kernel threads still come first).
RT_PRIORITY = 10
#: The nice value asked for where SCHED_FIFO is not permitted.
NICE = -10


def scheduling() -> tuple | None:
    """The calling thread's (policy, priority, nice), for ``restore_scheduling``."""
    try:
        return os.sched_getscheduler(0), os.sched_getparam(0).sched_priority, os.getpriority(os.PRIO_PROCESS, 0)
    except (OSError, AttributeError):
        return None


def restore_scheduling(saved: Any) -> None:
    """Put the calling thread back to ``saved`` (from ``scheduling``); never raises."""
    if saved is None:
        return
    policy, priority, nice = saved
    try:
        os.sched_setscheduler(0, policy, os.sched_param(priority))
        os.setpriority(os.PRIO_PROCESS, 0, nice)
    except (OSError, AttributeError):
        pass


def raise_priority(priority: int = RT_PRIORITY, tid: int = 0) -> str:
    """Give a thread real-time scheduling where the system permits it: the calling thread, or the
    thread ``tid`` of this process (a Linux thread id, e.g. a library's own thread).

    Tries SCHED_FIFO at ``priority``, else the nice value NICE, else leaves the thread as it
    is; never raises. Returns what it got: "SCHED_FIFO 10", "nice -10" or "unchanged (why)".
    Processes started from the thread afterwards inherit it (``restore_scheduling`` undoes it).
    """
    try:
        os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(priority))
        return f"SCHED_FIFO {priority}"
    except (OSError, AttributeError) as err:
        why = str(err)
    try:
        os.setpriority(os.PRIO_PROCESS, tid, NICE)       # on Linux, a thread id (0: the calling thread)
        return f"nice {NICE}"
    except (OSError, AttributeError) as err:
        return f"unchanged ({why}; {err})"


def threads_named(names: Collection[str]) -> dict[str, list[int]]:
    """This process's threads whose name (Linux /proc/self/task/TID/comm) is one of names: name ->
    thread ids; empty where /proc is not there."""
    found: dict[str, list[int]] = {}
    try:
        tids = os.listdir("/proc/self/task")
    except OSError:
        return found
    for tid in tids:
        try:
            with open(f"/proc/self/task/{tid}/comm", encoding="utf-8") as f:
                name = f.read().strip()
        except OSError:                     # the thread ended meanwhile
            continue
        if name in names:
            found.setdefault(name, []).append(int(tid))
    return found

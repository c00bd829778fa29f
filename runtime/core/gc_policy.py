"""Python's garbage collector under a real-time loop: never a full collection in flight.

CPython's cyclic collector runs when allocations pass a threshold, at whatever point of the
loop that happens, and a full (generation 2) collection walks every tracked object of the
process: measured 61 ms in an 8 s sitl + fly flight on this project's CI machine, 120 ms
under load. A 120 ms pause in the control loop holds the last thrusts and tilts for 18
periods; in a hover it rolled the SITL vehicle to 11 degrees and the flight was lost. A pause
in the SITL vehicle's loop delays the sensors it reports by as much.

``paused_collector()`` is the policy of both loops (fly's ``Runner.run`` and the SITL
vehicle's ``run``): everything allocated before the loop (imports, links, the controller) is
collected once and then frozen out of later collections (``gc.freeze``), the automatic
collector is off for the loop, and the loop calls ``young(slack_s)`` after each cycle, which
collects the two young generations (objects made since the loop began) at most every
YOUNG_PERIOD_S and only when the cycle's slack before its next deadline is at least
YOUNG_SLACK_S. Old objects made in flight are left for after the loop, when the previous
state of the collector is restored and one full collection runs. The loop allocates little
cyclic garbage (a flight's log rows and messages are acyclic), so memory stays bounded.
"""
from __future__ import annotations

import contextlib
import gc
import time
from collections.abc import Callable, Iterator

#: Collect the young generations at most this often (s) ...
YOUNG_PERIOD_S = 0.5
#: ... and only in a cycle with at least this much time before its next deadline (s).
YOUNG_SLACK_S = 0.002


class Collector:
    """The loop's handle on the collector (see the module docstring); ``stats`` for the log."""

    def __init__(self, clock=time.monotonic):
        self.clock = clock
        self.last = clock()
        self.stats = {"gc_collections": 0, "gc_worst_s": 0.0}

    def young(self, slack_s: float) -> None:
        """Collect generations 0 and 1 if YOUNG_PERIOD_S passed and slack_s (s before the
        next deadline) is at least YOUNG_SLACK_S."""
        now = self.clock()
        if slack_s < YOUNG_SLACK_S or now - self.last < YOUNG_PERIOD_S:
            return
        gc.collect(1)
        end = self.clock()
        self.last = end
        self.stats["gc_collections"] += 1
        self.stats["gc_worst_s"] = max(self.stats["gc_worst_s"], end - now)


@contextlib.contextmanager
def paused_collector(clock: Callable[[], float] = time.monotonic) -> Iterator[Collector]:
    """Within: no automatic collection, setup's objects frozen; yields a Collector. After: the
    collector as it was, the frozen objects back in the old generation, one full collection."""
    was_enabled = gc.isenabled()
    gc.collect()
    gc.freeze()
    gc.disable()
    try:
        yield Collector(clock)
    finally:
        gc.unfreeze()
        if was_enabled:
            gc.enable()
        gc.collect()

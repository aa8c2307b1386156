"""The agent's growing table beside its executor: a ``GrowingDispatcher``'s jobs on a thread of their own.

A growing dispatcher (``chaski_core.dispatch.grow``) has work beside its calls: at each growth point
the successor's build (the draw, its table, the replay; a few ms to a few hundred on six balls),
then bringing it up to the executions since. The executor must not wait for that between its
callbacks, so ``GrowthThread`` runs each job the dispatcher hands out (``build_job``, its inputs
taken on the executor's thread) on a thread while the calls go on; the switch's first call waits
for a job still out (``GrowthStats.late_builds``), which a lead long enough for the build avoids.

The jobs are mostly Python, so they share the interpreter with the callbacks: the interpreter's
switch interval is lowered while growth is on (``SWITCH_INTERVAL``), else a callback could wait
the default 5 ms for each turn it takes back from a build; and the thread runs at a lower
priority (``NICE``), so that where the cores are shared it takes what the calls leave.
"""

from __future__ import annotations

import os
import sys
import threading
import time as _wall
from typing import Any

from chaski_core.dispatch.grow import GrowingDispatcher

__all__ = ["GrowthThread", "SWITCH_INTERVAL"]

#: the build thread's nice value (Linux sets it per thread): the calls, the robot and the peers'
#: processes come first where the cores are shared (two agents on two cores, launched together,
#: build at the same growth point). ``$CHASKI_GROW_NICE`` overrides it (``bench/ros_growth.py``)
NICE = int(os.environ.get("CHASKI_GROW_NICE", "10"))

#: seconds a thread holds the interpreter before another may take it, while growth is on
SWITCH_INTERVAL = 0.0005


class GrowthThread:
    """Hands a growing dispatcher's jobs to a thread, one at a time, and times them."""

    def __init__(self) -> None:
        self.thread: threading.Thread | None = None
        self.jobs = 0
        self.max_job_s = 0.0
        self.total_job_s = 0.0
        self._was = sys.getswitchinterval()
        sys.setswitchinterval(min(self._was, SWITCH_INTERVAL))

    def step(self, disp: GrowingDispatcher) -> None:
        """Start the dispatcher's next job, if it has one and none is running (call between calls)."""
        if self.thread is not None and self.thread.is_alive():
            return
        job = disp.build_job()
        if job is None:
            return

        def timed() -> None:
            t0 = _wall.perf_counter()
            try:
                if NICE and hasattr(os, "setpriority"):
                    os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), NICE)
            except OSError:
                pass  # a nice value this process may not take: the job runs at the thread's priority
            finally:
                job()  # always: the switch waits for it
            took = _wall.perf_counter() - t0
            self.max_job_s = max(self.max_job_s, took)
            self.total_job_s += took

        self.jobs += 1
        self.thread = threading.Thread(target=timed, name="chaski-growth", daemon=True)
        try:
            self.thread.start()
        except RuntimeError:
            self.thread = None
            job()  # no thread to be had: the job runs here, between calls

    def close(self, timeout: float = 5.0) -> None:
        """Wait a little for a job still running (it touches nothing the node keeps), then give the
        interpreter its switch interval back."""
        if self.thread is not None:
            self.thread.join(timeout)
        sys.setswitchinterval(self._was)

    def summary(self, disp: GrowingDispatcher) -> dict[str, Any]:
        """What growing did, for the trace: the dispatcher's counts and this thread's job times."""
        g = disp.growth_stats
        builds = g.build_seconds
        return {
            "switches": g.switches,
            "nothing_new": g.nothing_new,
            "abandoned": g.abandoned,
            "late_builds": g.late_builds,
            "late_wait_s": g.late_wait_seconds,
            "failed_jobs": g.failed_jobs,
            "added": g.added,
            "switch_times": list(g.switch_times),
            "builds": len(builds),
            "max_build_s": max(builds, default=0.0),
            "jobs": self.jobs,
            "max_job_s": self.max_job_s,
            "total_job_s": self.total_job_s,
            "candidates": int(disp.table.K),
        }

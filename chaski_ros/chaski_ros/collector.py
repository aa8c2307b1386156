"""The garbage collector's passes, timed: how much of a dispatcher call was the collector's.

Python's collector runs inside whichever call allocates past its threshold, so a long call on
a node may be the dispatcher's work or a pass of the collector over what the process holds. The
agent freezes its plan after configuring (``gc.freeze``) so that no pass scans it; what a run
makes is still scanned. ``CollectorClock`` sums the wall time of every pass (``gc.callbacks``),
so the agent can say, per call, how much of it was the collector's.
"""

from __future__ import annotations

import gc
import time
from typing import Any

__all__ = ["CollectorClock"]


class CollectorClock:
    """The passes of the garbage collector from ``install`` to ``remove``: their count and their
    summed wall time (``passes``, ``total_s``), read before and after a call to see its share."""

    def __init__(self) -> None:
        self.passes = 0
        self.total_s = 0.0
        self._began: float | None = None

    def install(self) -> None:
        if self._on_pass not in gc.callbacks:
            gc.callbacks.append(self._on_pass)

    def remove(self) -> None:
        while self._on_pass in gc.callbacks:
            gc.callbacks.remove(self._on_pass)

    def _on_pass(self, phase: str, info: dict[str, Any]) -> None:
        if phase == "start":
            self._began = time.perf_counter()
        elif self._began is not None:
            self.passes += 1
            self.total_s += time.perf_counter() - self._began
            self._began = None

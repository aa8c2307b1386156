"""The collector's clock (``chaski_ros.collector``): it sees the passes of the garbage collector
made while it is installed, and none after it is removed."""

from __future__ import annotations

import gc

from chaski_ros.collector import CollectorClock


def _cycles(n: int) -> None:
    for _ in range(n):
        a: list[object] = []
        a.append(a)  # garbage only a pass of the collector frees


def test_the_clock_counts_the_passes_made_while_installed() -> None:
    clock = CollectorClock()
    clock.install()
    clock.install()  # once is enough: not counted twice
    was_on = gc.isenabled()
    try:
        gc.disable()  # the one pass below is ours
        _cycles(1000)
        freed = gc.collect()
        assert freed >= 1000
        assert clock.passes == 1 and clock.total_s > 0.0
        # passes the collector makes by itself, past its threshold, count too
        gc.enable()
        _cycles(20 * gc.get_threshold()[0])
        assert clock.passes > 1
    finally:
        clock.remove()
        (gc.enable if was_on else gc.disable)()
    passes, total = clock.passes, clock.total_s
    gc.collect()
    assert (clock.passes, clock.total_s) == (passes, total)
    assert clock._on_pass not in gc.callbacks

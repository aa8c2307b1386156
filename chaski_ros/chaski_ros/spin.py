"""The Jazzy node main shared by every Chaski process: one node on a SingleThreadedExecutor, spun
until it says it is done; SIGINT and SIGTERM stop it cleanly (``stop`` first, then a few spins so its
last words go out), and the node and rclpy are shut down in every case."""

from __future__ import annotations

import signal
import time
from collections.abc import Callable
from typing import Any

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

__all__ = ["spin_until"]


def spin_until(make: Callable[[], Any]) -> int:
    """Run the node ``make()`` returns; it has ``begin() -> int``, ``should_exit() -> bool``,
    ``stop(why)`` and ``exit_code() -> int``; optionally a ``fresh`` clock reader to close, and
    ``spun(seconds)``, told the wall time of every spin (a long one is a callback that blocked).
    rclpy must be initialised with ``SignalHandlerOptions.NO``. Returns the exit code (130 on a signal)."""
    stop: list[int] = []

    def on_signal(signum: int, _frame: Any) -> None:
        stop.append(signum)

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    node = None
    code = 0
    try:
        node = make()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        code = node.begin()
        spun = getattr(node, "spun", None)
        while code == 0 and rclpy.ok() and not stop and not node.should_exit():
            w0 = time.monotonic()
            executor.spin_once(timeout_sec=0.05)
            if spun is not None:
                spun(time.monotonic() - w0)
        if stop:
            node.stop("interrupted by signal")
            for _ in range(5):  # let the cancel request and the last status go out
                executor.spin_once(timeout_sec=0.02)
            code = 130
        elif code == 0:
            code = node.exit_code()
    except (KeyboardInterrupt, ExternalShutdownException):
        code = 130
    finally:
        if node is not None:
            fresh = getattr(node, "fresh", None)
            node.destroy_node()
            if fresh is not None:
                fresh.close()
        rclpy.try_shutdown()
    return code

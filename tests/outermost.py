"""A ``Dispatcher`` factory for ``chaski_core.sim`` that sees every outermost call each agent gets.

``simulate`` makes its dispatchers through ``sim.Dispatcher``; a test puts ``OutermostCalls.factory``
there, and each call ``simulate`` makes (``start``, ``on_message``, ``on_robot_done``, ``tick``)
reaches ``on_call(agent, name, args, output)`` once it returns. Calls a call makes of the others
(``on_message`` ends in ``tick``) are not handed on: only what the driver asked and got.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from chaski_core.dispatch import Dispatcher, Output

__all__ = ["ENTRY_POINTS", "OutermostCalls"]

#: The calls a driver makes of a dispatcher.
ENTRY_POINTS = ("start", "on_message", "on_robot_done", "tick")


class OutermostCalls:
    """Makes dispatchers as ``Dispatcher(*args, **kwargs)`` does, each entry point wrapped."""

    def __init__(self, on_call: Callable[[str, str, tuple[Any, ...], Output], None]) -> None:
        self.on_call = on_call
        self.made: dict[str, tuple[tuple[Any, ...], dict[str, Any], Dispatcher]] = {}
        self.depth: dict[str, int] = {}

    def factory(self, *args: Any, **kwargs: Any) -> Dispatcher:
        d = Dispatcher(*args, **kwargs)
        self.made[d.agent] = (args, kwargs, d)
        for name in ENTRY_POINTS:
            fn = getattr(d, name)

            def call(*a: Any, _fn: Any = fn, _name: str = name, _agent: str = d.agent) -> Output:
                self.depth[_agent] = self.depth.get(_agent, 0) + 1
                try:
                    out: Output = _fn(*a)
                finally:
                    self.depth[_agent] -= 1
                if not self.depth[_agent]:
                    self.on_call(_agent, _name, a, out)
                return out

            setattr(d, name, call)
        return d

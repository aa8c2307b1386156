"""One exception hierarchy for everything Chaski raises on purpose."""

from __future__ import annotations

from collections.abc import Sequence

__all__ = [
    "ChaskiError",
    "CompiledPlanError",
    "InfeasiblePlanError",
    "NegativeCycle",
    "PlanError",
    "PlanIssue",
    "TraceError",
]


class ChaskiError(Exception):
    """Root of every error Chaski raises deliberately."""


class PlanIssue:
    """One problem found in a plan file: where it is and what is wrong."""

    __slots__ = ("message", "place")

    def __init__(self, place: str, message: str) -> None:
        self.place = place
        self.message = message

    def __repr__(self) -> str:
        return f"PlanIssue({self.place!r}, {self.message!r})"

    def __str__(self) -> str:
        return f"{self.place}: {self.message}" if self.place else self.message


class PlanError(ChaskiError):
    """A malformed plan: every issue found, each naming its place in the file."""

    def __init__(self, source: str, issues: Sequence[PlanIssue]) -> None:
        self.source = source
        self.issues = list(issues)
        lines = [f"{source}: {issue}" for issue in self.issues]
        super().__init__("\n".join(lines))


class NegativeCycle:
    """A negative cycle of a distance graph, in the plan's own event names.

    ``events`` is the cycle's event sequence (first event not repeated at the end);
    ``reasons`` names, for each edge ``events[i] -> events[i+1]``, the constraint that made it.
    """

    __slots__ = ("events", "reasons", "weights")

    def __init__(self, events: Sequence[str], weights: Sequence[float], reasons: Sequence[str]) -> None:
        self.events = list(events)
        self.weights = list(weights)
        self.reasons = list(reasons)

    @property
    def length(self) -> float:
        return float(sum(self.weights))

    def __str__(self) -> str:
        path = " -> ".join([*self.events, self.events[0]]) if self.events else ""
        parts = [f"negative cycle {path} (total {self.length:g})"]
        parts += [f"  {r}" for r in dict.fromkeys(self.reasons)]
        return "\n".join(parts)


class InfeasiblePlanError(ChaskiError):
    """A well-formed plan with no feasible component STN."""

    def __init__(self, reason: str, cycle: NegativeCycle | None = None) -> None:
        self.reason = reason
        self.cycle = cycle
        super().__init__(reason if cycle is None else f"{reason}\n{cycle}")


class CompiledPlanError(ChaskiError):
    """A compiled-plan file that is unreadable, of another version, or fails its hash."""


class TraceError(ChaskiError):
    """A malformed chaski-trace/1 document."""

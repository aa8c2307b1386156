"""A textbook STN dispatcher, written here independently of chaski_core, to test dispatchability.

A network is dispatchable when one-step propagation over its own edges never leads a greedy
dispatcher into a dead end and every execution it produces satisfies the full STN. This one
follows Muscettola, Morris & Tsamardinos (1998), made fit for robots: an event that must come
at or before another (an edge of weight <= 0, not only < 0) is executed first, so no pending
event is ever forced to "now" by a zero edge (a robot's activity end cannot be); events that
must be simultaneous (zero distance both ways) execute together as one group. Executing X at t
sets ub(Y) <= t + w(X,Y) and lb(Y) >= t - w(Y,X); time never passes a pending deadline.
"""

from __future__ import annotations

import math
import random
from collections.abc import Sequence

Matrix = Sequence[Sequence[float]]
TOL = 1e-9


def _apsp(w: Matrix) -> list[list[float]]:
    n = len(w)
    d = [[0.0 if i == j else w[i][j] for j in range(n)] for i in range(n)]
    for k in range(n):
        dk = d[k]
        for i in range(n):
            dik = d[i][k]
            if dik == math.inf:
                continue
            di = d[i]
            for j in range(n):
                di[j] = min(di[j], dik + dk[j])
    return d


def rigid_groups(w: Matrix) -> list[list[tuple[int, float]]]:
    """Groups of events that must be simultaneous (zero distance both ways), as [(event, 0.0)]."""
    n = len(w)
    d = _apsp(w)
    seen: set[int] = set()
    groups = []
    for i in range(n):
        if i in seen:
            continue
        members = [j for j in range(n) if abs(d[i][j]) <= TOL and abs(d[j][i]) <= TOL]
        seen.update(members)
        first = min(members, key=lambda j: (d[i][j], j))  # smallest t(j) - t(i)
        groups.append([(j, d[first][j]) for j in members])
    return groups


def random_dispatch(w: Matrix, epoch: int, rng: random.Random, open_span: float = 5.0) -> list[float] | None:
    """Dispatch the network ``w`` (``w[u][v]``: ``t(v) - t(u) <= w``, inf for none) at random.

    Returns execution times per event, or None if the dispatcher reached a dead end.
    """
    n = len(w)
    lb = [0.0] * n
    ub = [math.inf] * n
    lb[epoch] = ub[epoch] = 0.0
    times: list[float | None] = [None] * n
    groups = rigid_groups(w)
    pending = list(range(len(groups)))
    now = 0.0
    while pending:
        options = []
        for g in pending:
            members = {m for m, _ in groups[g]}
            if any(times[y] is None and y not in members for m in members for y in range(n) if w[m][y] <= 0):
                continue
            lo = max(now, *(lb[m] - off for m, off in groups[g]))
            hi = min(ub[m] - off for m, off in groups[g])
            others = [ub[y] for h in pending if h != g for y, _ in groups[h]]
            hi = min(hi, *others) if others else hi
            if lo <= hi + TOL:
                options.append((g, lo, hi))
        if not options:
            return None
        g, lo, hi = rng.choice(options)
        if math.isinf(hi):
            hi = lo + open_span
        r = rng.random()
        t = lo if r < 0.25 else hi if r < 0.5 else rng.uniform(lo, hi)
        t = min(max(t, lo), max(lo, hi))
        pending.remove(g)
        for m, off in groups[g]:
            times[m] = t + off
        now = t
        for m, off in groups[g]:
            tm = t + off
            for y in range(n):
                if times[y] is None:
                    if w[m][y] < math.inf:
                        ub[y] = min(ub[y], tm + w[m][y])
                    if w[y][m] < math.inf:
                        lb[y] = max(lb[y], tm - w[y][m])
                    if lb[y] > ub[y] + TOL:
                        return None
    return [t for t in times if t is not None]

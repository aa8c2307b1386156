"""How much of ICA-MAP's search tree repeats itself: search nodes against distinct keys per depth.

A copy of ``chaski_core.compile.ica_map``'s depth-first search (no trie kept) that, at every
search node of depth k, hashes three candidate keys of the residual subproblem:

* ``d``: k and the APSP matrix (not exact: the sequences are ignored);
* ``d+seq``: k, the APSP matrix and each agent's sequence as far as the remaining insertions
  can read it (exact for the APSP of every candidate below: chaski_core.diagram's docstring);
* ``d+w+seq``: the same plus the dispatchable weights (exact for the records too);
* ``proj``: chaski_core.diagram.residual_key, the live prefixes and the APSP matrix restricted to
  the events the remaining decisions can touch (exact for the candidates and their APSP).

Usage: nice -n 19 .venv/bin/python bench/diagram_keys.py plans/barrett_two_arm.yaml ...
"""

from __future__ import annotations

import hashlib
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np

from chaski_core.compile import CompileStats, _Network, _search_order, relaxed_edges
from chaski_core.diagram import live_prefix, residual_key
from chaski_core.plan import Activity, load_plan
from chaski_core.stn import distance_matrix, floyd_warshall, minimal_dispatchable


def measure(path: str) -> None:
    plan = load_plan(Path(path))
    n = len(plan.events)
    d0 = floyd_warshall(distance_matrix(n, relaxed_edges(plan)))
    s_w = minimal_dispatchable(d0)
    np.fill_diagonal(s_w, np.inf)
    ix = plan.index
    acts = _search_order(plan, d0)
    seqs: dict[str, list[Activity]] = {a: [] for a in plan.agents}
    nodes: Counter[int] = Counter()
    keys: dict[str, list[set[bytes]]] = {
        name: [set() for _ in range(len(acts) + 1)] for name in ("d", "d+seq", "d+w+seq", "proj")
    }
    stats = CompileStats()
    leaves = 0
    t0 = time.perf_counter()

    def digest(*parts: bytes) -> bytes:
        h = hashlib.blake2b(digest_size=16)
        for p in parts:
            h.update(p)
        return h.digest()

    def place(k: int, net: _Network) -> None:
        nonlocal leaves
        nodes[k] += 1
        db = net.d.tobytes()
        sq = repr([[x.id for x in p] for p in live_prefix(plan, acts, k, net.d, seqs)]).encode()
        keys["d"][k].add(digest(db))
        keys["d+seq"][k].add(digest(db, sq))
        keys["d+w+seq"][k].add(digest(db, np.array(net.w).tobytes(), sq))
        keys["proj"][k].add(residual_key(plan, acts, k, net.d, seqs))
        if k == len(acts):
            leaves += 1
            return
        act = acts[k]
        for agent, (lo, hi) in act.options.items():
            child = net.copy()
            if not (child.tighten(ix[act.start], ix[act.end], hi, []) and child.tighten(ix[act.end], ix[act.start], -lo, [])):
                continue
            seq = seqs[agent]
            for pos in range(len(seq) + 1):
                grand = child.copy()
                ok = pos == 0 or grand.tighten(ix[act.start], ix[seq[pos - 1].end], 0.0, [])
                ok = ok and (pos == len(seq) or grand.tighten(ix[seq[pos].start], ix[act.end], 0.0, []))
                if ok:
                    seq.insert(pos, act)
                    place(k + 1, grand)
                    del seq[pos]

    place(0, _Network(d0.copy(), s_w.tolist(), stats))
    secs = time.perf_counter() - t0
    print(f"{path}: {len(acts)} activities, {leaves} components, {sum(nodes.values())} search nodes, {secs:.1f} s")
    print(f"{'depth':>5} {'nodes':>9} {'d':>9} {'d+seq':>9} {'d+w+seq':>9} {'proj':>9}")
    for k in range(len(acts) + 1):
        print(
            f"{k:>5} {nodes[k]:>9} {len(keys['d'][k]):>9} {len(keys['d+seq'][k]):>9} {len(keys['d+w+seq'][k]):>9} {len(keys['proj'][k]):>9}"
        )
    total = {name: sum(len(s) for s in v) for name, v in keys.items()}
    print(f"{'all':>5} {sum(nodes.values()):>9} {total['d']:>9} {total['d+seq']:>9} {total['d+w+seq']:>9} {total['proj']:>9}")
    print()


if __name__ == "__main__":
    for arg in sys.argv[1:]:
        measure(arg)

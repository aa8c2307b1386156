"""Labeled constraints: every derived constraint of a compiled plan stored once, with a label.

The record trie of ICA-MAP (``chaski_core.compile``) stores a derived constraint once per
branch of the search that derives it, and the same (from, to, weight) recurs on hundreds of
branches. Here each distinct derived constraint is stored once, with a *label*: a small set of
conjunctions of decision literals, each literal one of

* ``X by A``: activity X is assigned to agent A;
* ``X before Y on A``: X and Y are both assigned to A, and A does X (not necessarily
  immediately) before Y.

A candidate (a feasible task assignment T_i with one of its synchronizations y_j) *activates*
a labeled constraint when it satisfies one of the label's conjunctions. Two properties make S
plus the active constraints exactly the candidate's component network (same APSP):

* soundness: every feasible candidate satisfying a conjunction has a component network that
  implies the constraint (an infeasible combination of decisions has no network: it implies
  everything, and ICA-MAP's candidates are every feasible combination);
* completeness: each of the candidate's trie records, the tightest per pair on its path, is
  itself active for it (so the looser records are implied too).

So S plus the active constraints is the trie's network for the candidate plus constraints that
network implies: the same APSP, and dispatchable wherever the trie's network is.

Labels are found by greedy sequential covering per constraint: seed with an uncovered candidate
that needs the constraint, add the seed's literal that keeps the most uncovered candidates per
unsound candidate admitted, until no candidate that does not imply the constraint satisfies the
conjunction; then drop every literal the conjunction stays sound without (so each conjunction is
irredundant: removing any one literal admits a candidate whose network does not imply the
constraint), and finally drop every conjunction the others already cover. That is minimal per
conjunction, not a minimum set cover: the number of conjunctions per constraint is greedy.

What this module owns: the literal vocabulary, the labeling of a ``CompiledPlan``, evaluating
labels for a candidate, and the encoding's size (constraints, literals, bytes) beside the trie's
and the component STNs'.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from .compile import CompiledPlan, EdgeList
from .errors import ChaskiError
from .plan import Plan
from .stn import EPS, Matrix

__all__ = [
    "EDGE_BYTES",
    "INDEX_BYTES",
    "LabeledPlan",
    "Literal",
    "candidate_literals",
    "component_stn_bytes",
    "label_plan",
    "literal_universe",
    "trie_bytes",
]

#: Bytes of one stored edge: from and to as int32, weight as float64 (``EdgeList``'s arrays).
EDGE_BYTES = 16
#: Bytes of one index (a literal id, an offset, a parent pointer): int32.
INDEX_BYTES = 4

Int32s = npt.NDArray[np.int32]
Floats = npt.NDArray[np.float64]
Progress = Callable[[float], None]


@dataclass(frozen=True, order=True)
class Literal:
    """A decision: ``activity`` by ``agent``, or (with ``before``) ``activity`` before ``before`` on ``agent``."""

    activity: str
    agent: str
    before: str | None = None

    def holds(self, agents: Mapping[str, str], orders: Mapping[str, Sequence[str]]) -> bool:
        if agents.get(self.activity) != self.agent:
            return False
        if self.before is None:
            return True
        if agents.get(self.before) != self.agent:
            return False
        seq = list(orders.get(self.agent, ()))
        return seq.index(self.activity) < seq.index(self.before)

    def describe(self) -> str:
        if self.before is None:
            return f"{self.activity} by {self.agent}"
        return f"{self.activity} before {self.before} on {self.agent}"


def literal_universe(plan: Plan) -> tuple[Literal, ...]:
    """Every literal that can tell candidates apart: ``X by A`` for activities with a choice of
    agent, ``X before Y on A`` for every ordered pair of activities A can both do."""
    out: list[Literal] = []
    for act in plan.activities:
        if len(act.options) > 1:
            out.extend(Literal(act.id, agent) for agent in act.options)
    for agent in plan.agents:
        mine = [a.id for a in plan.activities if agent in a.options]
        out.extend(Literal(x, agent, y) for x in mine for y in mine if x != y)
    return tuple(out)


def candidate_literals(
    index: Mapping[tuple[str, str, str | None], int], agents: Mapping[str, str], orders: Mapping[str, Sequence[str]]
) -> list[int]:
    """The ids of the literals a candidate satisfies; ``index`` maps (activity, agent, before) to an id."""
    out: list[int] = []
    get = index.get
    for act, agent in agents.items():
        k = get((act, agent, None))
        if k is not None:
            out.append(k)
    for agent, seq in orders.items():
        for p, x in enumerate(seq):
            for y in seq[p + 1 :]:
                k = get((x, agent, y))
                if k is not None:
                    out.append(k)
    return out


def component_stn_bytes(constraints: int, components: int) -> int:
    """Bytes of the component STNs by the same measure: every network's edges, an offset per network."""
    return EDGE_BYTES * constraints + INDEX_BYTES * components


def trie_bytes(compiled: CompiledPlan) -> int:
    """Bytes of the trie encoding by the same measure: S's and every record's edges, and per node
    its parent and the offset of its records."""
    return EDGE_BYTES * compiled.constraints_compact + 2 * INDEX_BYTES * len(compiled.nodes)


@dataclass(frozen=True)
class LabeledPlan:
    """S plus each distinct derived constraint once, with its label.

    Arrays: the distinct constraints ``u -> v <= w``; conjunction ``c`` labels constraint
    ``conj_of[c]`` and holds the literals ``conj_lits[conj_ptr[c]:conj_ptr[c + 1]]``.
    """

    plan: Plan
    s: EdgeList
    u: Int32s
    v: Int32s
    w: Floats
    literals: tuple[Literal, ...]
    conj_of: Int32s
    conj_ptr: Int32s
    conj_lits: Int32s
    candidates: int
    seconds: float = 0.0

    @property
    def distinct(self) -> int:
        """Distinct derived constraints stored (each once)."""
        return int(self.u.shape[0])

    @property
    def conjunctions(self) -> int:
        return int(self.conj_of.shape[0])

    @property
    def constraints_labeled(self) -> int:
        """Constraints stored, each labeled constraint (a constraint with one conjunction) as one, S included."""
        return len(self.s) + self.conjunctions

    @property
    def literal_count(self) -> int:
        return int(self.conj_lits.shape[0])

    @property
    def bytes(self) -> int:
        """Bytes stored, labels included: S and the distinct constraints as edges; per conjunction
        its constraint's index and its offset; each literal's id; the literal table (three ids each)."""
        return (
            EDGE_BYTES * (len(self.s) + self.distinct)
            + INDEX_BYTES * (2 * self.conjunctions + 1 + self.literal_count)
            + 3 * INDEX_BYTES * len(self.literals)
        )

    def labels(self, t: int) -> list[tuple[Literal, ...]]:
        """The conjunctions labeling constraint ``t``."""
        out = []
        for c in np.flatnonzero(self.conj_of == t).tolist():
            lo, hi = int(self.conj_ptr[c]), int(self.conj_ptr[c + 1])
            out.append(tuple(self.literals[k] for k in self.conj_lits[lo:hi].tolist()))
        return out

    def active(self, agents: Mapping[str, str], orders: Mapping[str, Sequence[str]]) -> list[int]:
        """The constraints (indices) whose label the candidate satisfies."""
        truth = np.array([lit.holds(agents, orders) for lit in self.literals], dtype=bool)
        false = (~truth[self.conj_lits]).astype(np.int64)
        owner = np.repeat(np.arange(self.conjunctions), np.diff(self.conj_ptr))
        misses = np.bincount(owner, weights=false, minlength=self.conjunctions)
        return sorted(set(self.conj_of[misses == 0].tolist()))

    def network(self, agents: Mapping[str, str], orders: Mapping[str, Sequence[str]]) -> Matrix:
        """S tightened by the constraints active for the candidate (no diagonal, +inf for no edge)."""
        m = np.full((len(self.plan.events), len(self.plan.events)), np.inf)
        self.s.apply(m)
        on = np.array(self.active(agents, orders), dtype=np.intp)
        np.minimum.at(m, (self.u[on], self.v[on]), self.w[on])
        return m

    def summary(self) -> dict[str, int]:
        return {
            "constraints_labeled": self.constraints_labeled,
            "labeled_distinct": self.distinct,
            "labeled_conjunctions": self.conjunctions,
            "labeled_literals": self.literal_count,
            "bytes_labeled": self.bytes,
        }


# --------------------------------------------------------------------------- building the labels


def _leaves(compiled: CompiledPlan) -> list[tuple[int, int, int]]:
    """Every candidate as (trie leaf, assignment, synchronization), leaves in preorder."""
    out = [(y.node, i, j) for i, a in enumerate(compiled.assignments) for j, y in enumerate(a.syncs)]
    return sorted(out)


def _triples(compiled: CompiledPlan) -> tuple[Int32s, Int32s, Floats]:
    """Every distinct (from, to, weight) among the trie's records, sorted."""
    parts = [np.stack([x.edges.u.astype(np.float64), x.edges.v.astype(np.float64), x.edges.w], axis=1) for x in compiled.nodes]
    rows = np.unique(np.concatenate(parts, axis=0), axis=0) if parts else np.zeros((0, 3))
    return rows[:, 0].astype(np.int32), rows[:, 1].astype(np.int32), rows[:, 2].copy()


def _batched_apsp(w: Matrix) -> Matrix:
    """Floyd-Warshall over a stack of matrices (B, n, n), diagonal already 0."""
    d = w.copy()
    for k in range(d.shape[1]):
        np.minimum(d, d[:, :, k : k + 1] + d[:, k : k + 1, :], out=d)
    return d


Words = npt.NDArray[np.uint64]


def _words(packed: list[npt.NDArray[np.uint8]], width: int, k_count: int) -> Words:
    """Columns of row-packed (little-endian) bool matrices as rows of 64-bit words (bit k = row k)."""
    n_words = (k_count + 63) // 64
    out = np.zeros((width, 8 * n_words), dtype=np.uint8)
    if packed:
        full = np.concatenate(packed, axis=0).T
        out[:, : full.shape[1]] = full
    return out.view("<u8").astype(np.uint64, copy=False)


def _mask_words(mask: npt.NDArray[np.bool_]) -> Words:
    """A bool vector over candidates as 64-bit words."""
    padded = np.zeros(-(-mask.shape[0] // 64) * 64, dtype=bool)
    padded[: mask.shape[0]] = mask
    return np.packbits(padded, bitorder="little").view("<u8").astype(np.uint64, copy=False)


def _count(words: Words) -> npt.NDArray[np.int64]:
    """Set bits along the last axis."""
    counts: npt.NDArray[np.int64] = np.bitwise_count(words).sum(axis=-1, dtype=np.int64)
    return counts


def _scan(
    compiled: CompiledPlan,
    leaves: Sequence[tuple[int, int, int]],
    tu: Int32s,
    tv: Int32s,
    tw: Floats,
    chunk: int,
    progress: Progress | None,
) -> tuple[Words, Words]:
    """Per distinct constraint: the candidates that need it (it is the tightest record of its pair
    on their path) and those whose network implies it, as bitsets over candidates."""
    n = compiled.n
    s = compiled.s_matrix()
    np.fill_diagonal(s, 0.0)
    # a record's (pair, weight) to its id: weights ranked, so one int64 key per triple
    ranks = np.unique(tw)
    keys = (tu.astype(np.int64) * n + tv) * len(ranks) + np.searchsorted(ranks, tw)
    leaf_of = {node: k for k, (node, _, _) in enumerate(leaves)}
    need_packed: list[npt.NDArray[np.uint8]] = []
    implied_packed: list[npt.NDArray[np.uint8]] = []
    batch = np.empty((chunk, n, n))
    filled = 0
    t_count = int(tu.shape[0])

    def flush() -> None:
        nonlocal filled
        w = batch[:filled]
        rec = w < s[None, :, :]  # where a record on the path is tighter than S: the tightest record
        kk, uu, vv = np.nonzero(rec)
        ww = w[kk, uu, vv]
        r = np.searchsorted(ranks, ww)
        if np.any(r >= len(ranks)) or np.any(ranks[np.minimum(r, len(ranks) - 1)] != ww):
            raise ChaskiError("internal: a path weight is not among the trie's records")
        q = (uu.astype(np.int64) * n + vv) * len(ranks) + r
        tid = np.searchsorted(keys, q)
        need = np.zeros((filled, t_count), dtype=bool)
        need[kk, tid] = True
        d = _batched_apsp(w)
        implied = d[:, tu, tv] <= tw[None, :] + EPS
        if np.any(need & ~implied):
            raise ChaskiError("internal: a candidate's record is not implied by its own network")
        pad = (-filled) % 8
        if pad:
            need = np.concatenate([need, np.zeros((pad, t_count), dtype=bool)])
            implied = np.concatenate([implied, np.zeros((pad, t_count), dtype=bool)])
        need_packed.append(np.packbits(need, axis=0, bitorder="little"))
        implied_packed.append(np.packbits(implied, axis=0, bitorder="little"))
        if progress:
            progress(filled)
        filled = 0

    stack: list[tuple[int, Matrix]] = []
    for j, node in enumerate(compiled.nodes):
        while stack and stack[-1][0] != node.parent:
            stack.pop()
        m = stack[-1][1].copy() if stack else s.copy()
        node.edges.apply(m)
        k = leaf_of.get(j)
        if k is None:
            stack.append((j, m))
            continue
        batch[filled] = m
        filled += 1
        if filled == chunk:
            flush()
    if filled:
        flush()
    k_count = len(leaves)
    return _words(need_packed, t_count, k_count), _words(implied_packed, t_count, k_count)


def _cover(need: Words, implied: Words, everyone: Words, lits: Words, cand_lits: Sequence[Sequence[int]]) -> list[list[int]]:
    """Greedy sequential covering of ``need`` by conjunctions sound for ``implied`` (bitsets over
    candidates as 64-bit words; ``lits[l]`` the candidates satisfying literal ``l``)."""
    unsound = everyone & ~implied
    uncovered = need.copy()
    chosen: list[tuple[list[int], Words]] = []  # (literals, the needing candidates satisfying them)
    while uncovered.any():
        w = int(np.flatnonzero(uncovered)[0])
        low = int(uncovered[w])
        seed = 64 * w + (low & -low).bit_length() - 1
        conj: list[int] = []
        sat = everyone
        options = list(cand_lits[seed])
        while (sat & unsound).any():
            opts = np.array(options, dtype=np.intp)
            cand = lits[opts] & sat
            bad = _count(cand & unsound)
            good = _count(cand & uncovered)
            # most uncovered candidates kept per unsound one admitted; then fewer unsound; then first
            pick = int(np.lexsort((np.arange(len(options)), bad, -(good / (bad + 1.0))))[0])
            conj.append(options.pop(pick))
            sat = cand[pick]
        for lit in list(reversed(conj)):  # drop what soundness does not need
            rest = [x for x in conj if x != lit]
            s2 = np.bitwise_and.reduce(lits[rest], axis=0) if rest else everyone
            if not (s2 & unsound).any():
                conj, sat = rest, s2
        chosen.append((sorted(conj), sat & need))
        uncovered &= ~sat
    if len(chosen) == 1:
        return [chosen[0][0]]
    # a conjunction whose needing candidates the others cover is dropped (smallest coverage first)
    covers = np.unpackbits(np.stack([c for _, c in chosen]).view(np.uint8), axis=1, bitorder="little").astype(bool)
    times = covers.sum(axis=0, dtype=np.int64)
    alive = []
    for c in np.argsort(covers.sum(axis=1), kind="stable").tolist():
        mine = covers[c]
        if mine.any() and times[mine].min() >= 2:
            times[mine] -= 1
        else:
            alive.append(c)
    return [chosen[c][0] for c in sorted(alive)]


def label_plan(compiled: CompiledPlan, chunk: int = 2048, progress: Progress | None = None) -> LabeledPlan:
    """Label every distinct derived constraint of ``compiled`` (see the module docstring).

    ``progress`` is called with the number of candidates scanned (the labeling itself comes after).
    """
    t0 = time.perf_counter()
    plan = compiled.plan
    leaves = _leaves(compiled)
    k_count = len(leaves)
    literals = literal_universe(plan)
    index = {(lit.activity, lit.agent, lit.before): k for k, lit in enumerate(literals)}
    cand_lits: list[list[int]] = []
    lit_rows: list[list[int]] = [[] for _ in literals]
    for k, (_, i, j) in enumerate(leaves):
        a = compiled.assignments[i]
        mine = candidate_literals(index, a.agents, a.syncs[j].orders)
        cand_lits.append(mine)
        for lit in mine:
            lit_rows[lit].append(k)
    lits = (
        np.stack([_mask_words(np.isin(np.arange(k_count), rows)) for rows in lit_rows])
        if literals
        else np.zeros((0, 1), np.uint64)
    )
    tu, tv, tw = _triples(compiled)
    need, implied = _scan(compiled, leaves, tu, tv, tw, max(8, chunk - chunk % 8), progress)
    everyone = _mask_words(np.ones(k_count, dtype=bool))
    keep: list[int] = []
    conj_of: list[int] = []
    conj_ptr = [0]
    conj_lits: list[int] = []
    covers: dict[bytes, list[list[int]]] = {}
    for t in range(int(tu.shape[0])):
        if not need[t].any():
            continue  # never the tightest record on a path: nothing needs it
        t_new = len(keep)
        keep.append(t)
        # constraints needed and implied by the same candidates get the same label: cover once
        key = need[t].tobytes() + implied[t].tobytes()
        label = covers.get(key)
        if label is None:
            label = covers[key] = _cover(need[t], implied[t], everyone, lits, cand_lits)
        for conj in label:
            conj_of.append(t_new)
            conj_lits.extend(conj)
            conj_ptr.append(len(conj_lits))
    sel = np.array(keep, dtype=np.intp)
    return LabeledPlan(
        plan=plan,
        s=compiled.s,
        u=tu[sel],
        v=tv[sel],
        w=tw[sel],
        literals=literals,
        conj_of=np.array(conj_of, dtype=np.int32),
        conj_ptr=np.array(conj_ptr, dtype=np.int32),
        conj_lits=np.array(conj_lits, dtype=np.int32),
        candidates=k_count,
        seconds=time.perf_counter() - t0,
    )

"""Compiled plans cached by plan hash, so every agent (and every restart) compiles a plan at most once.

The cache folder (created private, mode 0700) holds ``<plan hash>.compiled.json`` (chaski-compiled/1)
and, beside it, the dispatch table laid out from it as a pickle (``<plan hash>.<code>.table.pickle``,
``code`` a hash of the chaski_core modules that define the table, so a changed core never reads a
stale one): reading the JSON and laying out the two-arm table takes seconds, the pickle a tenth of
one. Files are written to a temporary name and renamed, so concurrent agents never read half a file.
A cached or given compiled file is used only if it was compiled from this very plan (same plan hash).
A table of candidates drawn from the decision diagram (``candidates``) is cached under their number,
with the components it was built from (a growing dispatcher draws more beside them).
"""

from __future__ import annotations

import hashlib
import os
import pickle
import tempfile
from collections.abc import Callable
from pathlib import Path

import chaski_core
from chaski_core.baseline import ComponentSTNSet
from chaski_core.compile import CompiledPlan, ica_map, load_compiled, plan_hash
from chaski_core.diagram import decision_diagram
from chaski_core.dispatch import CandidateTable
from chaski_core.errors import ChaskiError
from chaski_core.plan import Plan
from chaski_core.sample import sampled_components

__all__ = ["default_cache_dir", "cached_path", "compiled_for", "table_for", "drawn_for"]


def default_cache_dir() -> Path:
    """``$CHASKI_CACHE``, else ``$XDG_CACHE_HOME/chaski``, else ``~/.cache/chaski``."""
    if os.environ.get("CHASKI_CACHE"):
        return Path(os.environ["CHASKI_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "chaski"


def cached_path(plan: Plan, cache_dir: Path) -> Path:
    return cache_dir / f"{plan_hash(plan).replace(':', '_')}.compiled.json"


def compiled_for(plan: Plan, cache_dir: Path | None = None, compiled: str | Path | None = None) -> tuple[CompiledPlan, str]:
    """The compiled plan and where it came from (``given``, ``cache`` or ``compiled``)."""
    want = plan_hash(plan)
    if compiled:
        got = load_compiled(compiled)
        if plan_hash(got.plan) != want:
            raise ChaskiError(f"{compiled} was compiled from another plan than {plan.source}")
        return got, "given"
    cache_dir = cache_dir or default_cache_dir()
    path = cached_path(plan, cache_dir)
    if path.is_file():
        try:
            got = load_compiled(path)
            if plan_hash(got.plan) == want:
                return got, "cache"
        except ChaskiError:
            pass  # a corrupt cache entry is recompiled and replaced
    got = ica_map(plan)
    _atomic(cache_dir, path, got.save)
    return got, "compiled"


def _atomic(cache_dir: Path, path: Path, write: Callable[[str], None]) -> None:
    cache_dir.mkdir(mode=0o700, parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=cache_dir, suffix=".tmp")
    os.close(fd)
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def _code_hash() -> str:
    base = Path(chaski_core.__file__).parent
    h = hashlib.sha256()
    # every module of the core, so a layout moved between modules never reads a stale pickle
    for path in sorted(base.rglob("*.py")):
        h.update(path.relative_to(base).as_posix().encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


def _pickled(plan: Plan, cache_dir: Path, candidates: int) -> Path:
    drawn = f".n{candidates}" if candidates else ""
    return cache_dir / f"{plan_hash(plan).replace(':', '_')}{drawn}.{_code_hash()}.table.pickle"


def _write_pickle(cache_dir: Path, path: Path, obj: object) -> None:
    def write(tmp: str) -> None:
        Path(tmp).write_bytes(pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL))

    _atomic(cache_dir, path, write)


def _read_pickle(path: Path) -> object | None:
    """What ``path`` holds, if it is ours and readable (a stale or corrupt one is rebuilt)."""
    if not (path.is_file() and path.stat().st_uid == os.getuid()):
        return None
    try:
        got: object = pickle.loads(path.read_bytes())
    except Exception:
        return None
    return got


def table_for(
    plan: Plan, cache_dir: Path | None = None, compiled: str | Path | None = None, candidates: int = 0
) -> tuple[CandidateTable, str]:
    """The dispatch table of ``plan`` and where it came from (``table cache``, or as ``compiled_for``).

    With ``candidates`` N > 0 the table holds N components drawn from the decision diagram
    (chaski_core.sample: for plans too large for the trie; sound, not maximally flexible), cached
    under N, so every agent of a team given the same N holds the same table (``drawn_for``).
    """
    if candidates < 0:
        raise ChaskiError(f"candidates {candidates}: give 0 (every component) or a positive number")
    if candidates and compiled:
        raise ChaskiError("candidates are drawn from the decision diagram: give no compiled file with them")
    if candidates:
        table, _, source = drawn_for(plan, cache_dir, candidates)
        return table, source
    cache_dir = cache_dir or default_cache_dir()
    pick = _pickled(plan, cache_dir, 0)
    got = _read_pickle(pick)
    if isinstance(got, CandidateTable) and got.plan_hash == plan_hash(plan):
        return got, "table cache"
    plan_compiled, source = compiled_for(plan, cache_dir, compiled)
    table = CandidateTable.from_compiled(plan_compiled)
    _write_pickle(cache_dir, pick, table)
    return table, source


def drawn_for(plan: Plan, cache_dir: Path | None, candidates: int) -> tuple[CandidateTable, ComponentSTNSet, str]:
    """``candidates`` components drawn from the decision diagram, the table laid out on them, and
    where they came from (``table cache``, or the draw), cached together under their number."""
    if candidates < 1:
        raise ChaskiError(f"candidates {candidates}: draw at least one")
    cache_dir = cache_dir or default_cache_dir()
    pick = _pickled(plan, cache_dir, candidates)
    got = _read_pickle(pick)
    if isinstance(got, tuple) and len(got) == 2:
        table, comps = got
        if isinstance(table, CandidateTable) and isinstance(comps, ComponentSTNSet) and table.plan_hash == plan_hash(plan):
            return table, comps, "table cache"
    dg = decision_diagram(plan)
    comps = sampled_components(dg, candidates)
    table = CandidateTable.from_components(comps)
    _write_pickle(cache_dir, pick, (table, comps))
    return table, comps, f"{table.K} of {dg.components_feasible} components drawn from the decision diagram"

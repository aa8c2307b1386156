"""Compiled plans cached by plan hash, so every agent (and every restart) compiles a plan at most once.

The cache folder (created private, mode 0700) holds ``<plan hash>.compiled.json`` (chaski-compiled/1)
and, beside it, the dispatch table laid out from it as a pickle (``<plan hash>.<code>.table.pickle``,
``code`` a hash of the chaski_core modules that define the table, so a changed core never reads a
stale one): reading the JSON and laying out the two-arm table takes seconds, the pickle a tenth of
one. Files are written to a temporary name and renamed, so concurrent agents never read half a file.
A cached or given compiled file is used only if it was compiled from this very plan (same plan hash).
A table of candidates drawn from the decision diagram (``candidates``) is cached under their number.
"""

from __future__ import annotations

import hashlib
import os
import pickle
import tempfile
from collections.abc import Callable
from pathlib import Path

import chaski_core
from chaski_core.compile import CompiledPlan, ica_map, load_compiled, plan_hash
from chaski_core.diagram import decision_diagram
from chaski_core.dispatch import CandidateTable
from chaski_core.errors import ChaskiError
from chaski_core.plan import Plan
from chaski_core.sample import sampled_components

__all__ = ["default_cache_dir", "cached_path", "compiled_for", "table_for"]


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


def table_for(
    plan: Plan, cache_dir: Path | None = None, compiled: str | Path | None = None, candidates: int = 0
) -> tuple[CandidateTable, str]:
    """The dispatch table of ``plan`` and where it came from (``table cache``, or as ``compiled_for``).

    With ``candidates`` N > 0 the table holds N components drawn from the decision diagram
    (chaski_core.sample: for plans too large for the trie; sound, not maximally flexible), cached
    under N, so every agent of a team given the same N holds the same table.
    """
    if candidates < 0:
        raise ChaskiError(f"candidates {candidates}: give 0 (every component) or a positive number")
    if candidates and compiled:
        raise ChaskiError("candidates are drawn from the decision diagram: give no compiled file with them")
    cache_dir = cache_dir or default_cache_dir()
    drawn = f".n{candidates}" if candidates else ""
    pick = cache_dir / f"{plan_hash(plan).replace(':', '_')}{drawn}.{_code_hash()}.table.pickle"
    if pick.is_file() and pick.stat().st_uid == os.getuid():
        try:
            table = pickle.loads(pick.read_bytes())
            if isinstance(table, CandidateTable) and table.plan_hash == plan_hash(plan):
                return table, "table cache"
        except Exception:
            pass
    if candidates:
        dg = decision_diagram(plan)
        table = CandidateTable.from_components(sampled_components(dg, candidates))
        source = f"{table.K} of {dg.components_feasible} components drawn from the decision diagram"
    else:
        got, source = compiled_for(plan, cache_dir, compiled)
        table = CandidateTable.from_compiled(got)

    def write(tmp: str) -> None:
        Path(tmp).write_bytes(pickle.dumps(table, protocol=pickle.HIGHEST_PROTOCOL))

    _atomic(cache_dir, pick, write)
    return table, source

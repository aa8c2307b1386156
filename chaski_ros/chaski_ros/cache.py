"""Compiled plans cached by plan hash, so every agent (and every restart) compiles a plan at most once.

The cache folder holds ``<plan hash>.compiled.json`` (chaski-compiled/1); a file is written to a
temporary name and renamed, so concurrent agents never read half a file. A cached or given
compiled file is used only if it was compiled from this very plan (same plan hash).
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from chaski_core.compile import CompiledPlan, ica_map, load_compiled, plan_hash
from chaski_core.errors import ChaskiError
from chaski_core.plan import Plan

__all__ = ["default_cache_dir", "cached_path", "compiled_for"]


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
    cache_dir.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=cache_dir, suffix=".tmp")
    os.close(fd)
    try:
        got.save(tmp)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return got, "compiled"

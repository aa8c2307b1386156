"""Point the ROS wheels' exported rosidl_generator_py CMake targets at this interpreter's include folders.

The Jazzy wheels were built on another machine; their ``share/*/cmake/*rosidl_generator_pyExport.cmake``
files name that machine's Python and numpy include folders, so an interface package that depends on
another one (``builtin_interfaces``, every action) fails at configure. Rewriting the two paths to this
interpreter's is idempotent: a second run finds nothing to change.

Usage: python scripts/fix_rosidl_exports.py PREFIX   (PREFIX: the venv the wheels are installed in)
"""

from __future__ import annotations

import re
import sys
import sysconfig
from pathlib import Path

import numpy

__all__ = ["fix_exports", "main"]

_PY_INCLUDE = re.compile(r"[^;\"]*/include/python3\.\d+")
_NP_INCLUDE = re.compile(r"[^;\"]*/numpy/(?:_core|core)/include")


def fix_exports(prefix: Path) -> list[Path]:
    """Rewrite the foreign include paths under ``prefix``; return the files changed."""
    py_inc = sysconfig.get_paths()["include"]
    np_inc = numpy.get_include()
    changed = []
    for path in sorted(prefix.glob("share/*/cmake/*rosidl_generator_pyExport*.cmake")):
        text = path.read_text()
        new = _NP_INCLUDE.sub(np_inc, _PY_INCLUDE.sub(py_inc, text))
        if new != text:
            path.write_text(new)
            changed.append(path)
    return changed


def main(argv: list[str]) -> int:
    if len(argv) != 1:
        print(__doc__.strip().splitlines()[-1], file=sys.stderr)
        return 2
    changed = fix_exports(Path(argv[0]))
    print(f"fix_rosidl_exports: {len(changed)} file(s) rewritten")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))

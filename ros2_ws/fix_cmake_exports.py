"""Point the ROS wheels' exported CMake targets at this interpreter's include dirs.

The PyPI ROS 2 wheels were built in a manylinux image, so their exported
``*Export.cmake`` files name include directories of that machine, e.g.
``/opt/python/cp311-cp311/include/python3.11`` and ``.../numpy/_core/include``.
CMake's generate step rejects non-existent paths in INTERFACE_INCLUDE_DIRECTORIES,
so every such entry is rewritten to the real directory of the running Python
(``sysconfig``) and of its numpy (``numpy.get_include()``).

Idempotent: entries that exist are left alone, so a second run changes nothing.
Usage: python fix_cmake_exports.py PREFIX   (PREFIX = the venv, i.e. the ROS prefix)
"""

import os
import re
import sys
import sysconfig
from pathlib import Path

import numpy

PY_INCLUDE = sysconfig.get_paths()["include"]
NUMPY_INCLUDE = numpy.get_include()
PROPERTY = re.compile(r'(INTERFACE_INCLUDE_DIRECTORIES\s+")([^"]*)(")')


def replacement(entry: str) -> str:
    """Return the local equivalent of one include dir, or the entry unchanged."""
    if not entry or "$" in entry or os.path.isdir(entry):
        return entry
    if re.search(r"/include/python3\.\d+$", entry):
        return PY_INCLUDE
    if re.search(r"/numpy/(_core|core)/include$", entry):
        return NUMPY_INCLUDE
    return entry


def fix_file(path: Path) -> bool:
    text = path.read_text()

    def fix(match: re.Match) -> str:
        entries = [replacement(e) for e in match.group(2).split(";")]
        return match.group(1) + ";".join(dict.fromkeys(entries)) + match.group(3)

    new = PROPERTY.sub(fix, text)
    if new != text:
        path.write_text(new)
    return new != text


def main() -> int:
    prefix = Path(sys.argv[1] if len(sys.argv) > 1 else sys.prefix)
    for d in (PY_INCLUDE, NUMPY_INCLUDE):
        if not os.path.isfile(os.path.join(d, "Python.h" if d == PY_INCLUDE else "numpy/arrayobject.h")):
            print(f"fix_cmake_exports: missing headers in {d}", file=sys.stderr)
            return 1
    changed = [p for p in sorted(prefix.glob("share/*/cmake/*.cmake")) if fix_file(p)]
    print(f"fix_cmake_exports: rewrote {len(changed)} file(s) under {prefix}/share")
    return 0


if __name__ == "__main__":
    sys.exit(main())

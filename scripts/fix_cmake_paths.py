"""Rewrite the build-machine include paths in the ROS wheels' exported CMake files.

The ros-jazzy wheels were built under /opt/python/cp3XX-cp3XX; their exported
``share/*/cmake/*.cmake`` files name that interpreter's Python and numpy include
directories. rosidl builds of the project's interfaces need this interpreter's instead.
Usage: python fix_cmake_paths.py VENV
"""

from __future__ import annotations

import pathlib
import re
import sys
import sysconfig

import numpy

PY_INCLUDE = re.compile(r"/opt/python/cp3\d+-cp3\d+t?/include/python3\.\d+t?")
NUMPY_INCLUDE = re.compile(
    r"/opt/python/cp3\d+-cp3\d+t?/lib/python3\.\d+t?/site-packages/numpy/(?:_core|core)/include"
)


def fix(venv: pathlib.Path) -> int:
    """Rewrite every exported CMake file under ``venv/share``; return how many changed."""
    py_include = sysconfig.get_paths()["include"]
    np_include = numpy.get_include()
    changed = 0
    for path in sorted(venv.glob("share/*/cmake/*.cmake")):
        text = path.read_text()
        new = NUMPY_INCLUDE.sub(np_include, text)
        new = PY_INCLUDE.sub(py_include, new)
        if new != text:
            path.write_text(new)
            changed += 1
    return changed


if __name__ == "__main__":
    n = fix(pathlib.Path(sys.argv[1]))
    print(f"setup: CMake fix-up rewrote {n} files")

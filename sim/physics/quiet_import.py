"""PyBullet without its build banner.

``import pybullet`` prints "pybullet build time: <date>" to the C library's stderr when the
module initialises, so every ``playground`` command (``--help`` and ``scenarios`` included: the
scenario loader reads physics constants) began with that line. The package ``sim.physics``
imports PyBullet first through :func:`import_pybullet`, with file descriptor 2 pointed at the
null device while the module initialises (and the C buffers flushed there); every later
``import pybullet`` gets the initialised module and prints nothing. An error of the import
itself is raised as usual, after stderr is back.
"""

from __future__ import annotations

import ctypes
import importlib
import os
import sys
from types import ModuleType


def import_pybullet() -> ModuleType:
    """``pybullet``, imported with its banner sent to the null device (once per process)."""
    if "pybullet" in sys.modules:
        return sys.modules["pybullet"]
    try:
        sys.stderr.flush()  # what Python wrote before stays before
    except (AttributeError, OSError, ValueError):
        pass
    try:
        saved = os.dup(2)
    except OSError:  # no standard error to protect
        return importlib.import_module("pybullet")
    null = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 2)
        module = importlib.import_module("pybullet")
        try:
            ctypes.CDLL(None).fflush(None)  # anything still in a C buffer goes there too
        except (OSError, AttributeError, TypeError):  # no C library to ask: stderr is unbuffered
            pass
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(null)
    return module

"""pybullet, imported once without its build-time banner.

The C extension prints "pybullet build time: ..." through C stdio when it is first
imported, which would land in the middle of the CLI's output (and of any script that
pipes it). File descriptors 1 and 2 are pointed at /dev/null for the import only, and
C stdio is flushed before they are restored. Import errors are Python exceptions and
still propagate.
"""

from __future__ import annotations

import os
import sys


def _flush_c_stdio() -> None:
    try:
        import ctypes

        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError):  # no C library to flush through: the banner may show
        pass


def _import_quietly():
    try:
        sys.stdout.flush()
        sys.stderr.flush()
        saved = (os.dup(1), os.dup(2))
    except (OSError, ValueError):  # no real fds 1/2 (e.g. an embedded interpreter)
        import pybullet

        return pybullet
    try:
        with open(os.devnull, "wb") as null:
            os.dup2(null.fileno(), 1)
            os.dup2(null.fileno(), 2)
            import pybullet

            _flush_c_stdio()
    finally:
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        os.close(saved[0])
        os.close(saved[1])
    return pybullet


p = _import_quietly()

__all__ = ["p"]

"""pybullet, imported once without its build-time banner on stdout.

The C extension prints "pybullet build time: ..." straight to file descriptor 1 when it
is first imported, which would land in the middle of the CLI's output (and of any
script that pipes it). The banner is diverted to /dev/null for the import only.
"""

from __future__ import annotations

import os
import sys


def _import_quietly():
    try:
        sys.stdout.flush()
        saved = os.dup(1)
    except (OSError, ValueError):  # no real fd 1 (e.g. an embedded interpreter)
        import pybullet

        return pybullet
    try:
        with open(os.devnull, "wb") as null:
            os.dup2(null.fileno(), 1)
            import pybullet

            # The banner sits in C stdio's buffer: flush it while fd 1 is still /dev/null.
            _flush_c_stdout()
    finally:
        os.dup2(saved, 1)
        os.close(saved)
    return pybullet


def _flush_c_stdout() -> None:
    try:
        import ctypes

        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError):  # no C library to flush through: banner may show
        pass


p = _import_quietly()

__all__ = ["p"]

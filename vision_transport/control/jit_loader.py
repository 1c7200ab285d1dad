"""Loading the compiled kernels of the optional extra ``fast`` (numba), or a one-line
error naming it: the one place that turns a missing numba into a
:class:`~vision_transport.errors.ConfigError`; and the points as the kernels take them.
Nothing here imports numba itself.
"""

from __future__ import annotations

import importlib
import sys
from types import ModuleType

import numpy as np

from vision_transport.errors import ConfigError

#: How to install the extra, for the error.
EXTRA_HINT = "pip install vision-transport[fast]"
_F64 = np.dtype(np.float64)
_NO_POINTS = np.empty((0, 2))
_NO_POINTS.flags.writeable = False


def load_kernels(module: str, key: str) -> ModuleType:
    """The kernel module ``module`` (dotted name), imported on first use.

    Args:
        module: e.g. ``"vision_transport.control._jit_kernels"``.
        key: the configuration key that chose ``"jit"`` (named by the error).

    Raises:
        ConfigError: numba is not installed.
    """
    loaded = sys.modules.get(module)  # the per-step path: no import machinery
    if loaded is not None:
        return loaded
    try:
        return importlib.import_module(module)
    except ImportError:
        raise ConfigError("<environment>", key, "'jit' needs the optional extra 'fast' "
                          f"(module 'numba' is missing): {EXTRA_HINT}") from None


def kernel_points(a) -> np.ndarray:
    """(k, 2) C-contiguous float64 points as the kernels take them, m: ``a`` itself when
    it is one (another dtype or layout would be another compilation), else a copy; None:
    no points."""
    if a is None:
        return _NO_POINTS
    # ``is``: dtype == float64 costs 0.1 us a call; another float64 dtype object (rare)
    # only takes the copy below.
    if type(a) is np.ndarray and a.dtype is _F64 and a.ndim == 2 and a.flags.c_contiguous:
        return a
    return np.ascontiguousarray(np.asarray(a, dtype=float).reshape(-1, 2))

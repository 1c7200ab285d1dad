"""Loading the compiled kernels of the optional extra ``fast`` (numba), or a one-line
error naming it: the one place that turns a missing numba into a
:class:`~vision_transport.errors.ConfigError`. Nothing here imports numba itself.
"""

from __future__ import annotations

import importlib
import sys
from types import ModuleType

from vision_transport.errors import ConfigError

#: How to install the extra, for the error.
EXTRA_HINT = "pip install vision-transport[fast]"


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

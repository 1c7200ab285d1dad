"""Gymnasium environments over the closed loop (the optional extra ``rl``).

:class:`~vision_transport.envs.pan_tracking.PanTrackingEnv` lets an agent drive one
follower's pan camera, or choose the camera gains of a whole run; importing this package
registers it as ``"vision_transport/PanTracking-v0"``::

    import gymnasium
    import vision_transport.envs  # noqa: F401  (registers the id)

    env = gymnasium.make("vision_transport/PanTracking-v0", scenario="paper-experiment",
                         overrides=["camera.width_px=320", "camera.height_px=240"])

Nothing else in the package imports this one: gymnasium is needed only here.

Raises:
    ConfigError: on import, when gymnasium is not installed (one line naming the extra).
"""

from __future__ import annotations

from vision_transport.errors import ConfigError

EXTRA_HINT = "pip install vision-transport[rl]"

#: The id :func:`gymnasium.make` knows :class:`PanTrackingEnv` by.
ENV_ID = "vision_transport/PanTracking-v0"

try:
    import gymnasium
except ImportError:
    raise ConfigError("<environment>", "", "vision_transport.envs needs the optional extra "
                      f"'rl' (module 'gymnasium' is missing): {EXTRA_HINT}") from None

from vision_transport.envs.pan_tracking import PanTrackingEnv  # noqa: E402

# Guarded: importing again (importlib.reload) must neither fail nor warn of an override.
if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point="vision_transport.envs.pan_tracking:PanTrackingEnv")

__all__ = ["ENV_ID", "EXTRA_HINT", "PanTrackingEnv"]

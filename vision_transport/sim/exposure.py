"""Motion blur's exposure path: where every robot and pan was over an exposure (truth).

The simulation takes the path while the truth is readable (before the sealed control
phase), so a render inside the control phase (a window's full-frame fallback) blurs the
same way; :func:`place_exposure` puts the bodies back along it for each sub-render of
:meth:`~vision_transport.sim.camera.PanCamera.render`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vision_transport.control.geometry import unicycle_integrate


@dataclass(frozen=True)
class ExposureSample:
    """One instant of an exposure.

    Attributes:
        tau_s: time before the exposure's end, s (<= 0).
        poses: every robot's (x, y, theta) in G then, (n_robots, 3), m and rad.
        pans: every follower's pan angle then, (n_followers,), rad.
    """

    tau_s: float
    poses: np.ndarray
    pans: np.ndarray


def exposure_path(poses: np.ndarray, applied: np.ndarray, pans: np.ndarray,
                  pan_rates: np.ndarray, exposure_ms: float, samples: int
                  ) -> tuple[ExposureSample, ...]:
    """``samples`` instants evenly from ``-exposure_ms`` to 0 before the exposure's end,
    each robot integrated back along the velocities it applied over the last step (exact
    unicycle) and each pan along its last rate.

    Args:
        poses: the robots' poses at the exposure's end, (n_robots, 3).
        applied: the (v, omega) each robot applied over the last step, (n_robots, 2),
            m/s and rad/s (0 for a robot that stood).
        pans: the followers' pan angles at the end, (n_followers,), rad.
        pan_rates: their pan rates over the last step, (n_followers,), rad/s.
        exposure_ms: the exposure, ms (> 0). samples: instants (>= 2).
    """
    out = []
    for tau in np.linspace(-exposure_ms * 1e-3, 0.0, int(samples)):
        at = np.array([unicycle_integrate(*poses[r], *applied[r], float(tau))
                       for r in range(len(poses))])
        out.append(ExposureSample(float(tau), at, pans + pan_rates * float(tau)))
    return tuple(out)


def sample_at(path: tuple[ExposureSample, ...], tau_s: float) -> ExposureSample:
    """The sample of ``path`` nearest ``tau_s``."""
    return min(path, key=lambda e: abs(e.tau_s - tau_s))


__all__ = ["ExposureSample", "exposure_path", "sample_at"]

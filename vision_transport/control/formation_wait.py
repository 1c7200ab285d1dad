"""The formation wait (``LeaderParams.wait_stop`` > 0; an addition, the paper's leader
never waits).

The leader's own motion is what stretches the formation when a follower cannot keep up
(it stands at an obstacle in the preservation process, has not heard T_l through a burst
of lost messages, or its motor stalls), and (2a)'s upper bound r+ ||c_ij|| is then the
first constraint to break. From the followers' shared positions the leader computes
the share u of (2a)'s upper band each robot pair uses, u = (||p_i - p_j|| / ||c_ij|| -
1) / (r+ - 1), and scales both velocities of Algorithm 1 by
w = sat((wait_stop - max u) / (wait_stop - wait_start)) (:func:`formation_wait`).
Scaling v_l and omega_l together keeps the leader's path and slows its progress along
it, so the avoidance geometry of Section III-A is unchanged. A follower knows where it
is only through its belief of the leader, and a belief that ran on odometry through a
2.7 s occlusion put F3's share 0.15 m short of where it was (paper-sim, harsh, seed 8:
(2a) broken while the leader saw the pair inside the band), so each share can count
``wait_sigma`` of its shared 1-sigma uncertainty further out (default 0: off; on, a
follower that lost the tag for good shared a sigma that only grew and the leader stood
for good, the README's "The leader waits for its followers").

Used by :class:`~vision_transport.onboard.leader.LeaderAgent` on Algorithm 1's command
(:func:`.leader.leader_step`).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from vision_transport.control.leader import LeaderCommand


def scale_band_use(positions, desired_dist, r_plus: float, uncertainty=None) -> float:
    """The largest share of (2a)'s upper band that a robot pair uses, (-).

    Paper: eq. (2a) (its upper bound ||p_ij|| <= r+ ||c_ij^d||)

    Args:
        positions: every robot's position in one frame, (R, 2), m (rows may be NaN:
            a robot whose position is unknown is left out).
        desired_dist: desired pair distances ||c_i - c_j||, (R, R), m; pairs with 0 are
            left out.
        r_plus: the maximum scale ratio r+ (> 1).
        uncertainty: how far each robot may be from ``positions``, (R,), m, or None (0):
            a pair's distance is taken that much longer (u_i + u_j).

    Returns:
        max over pairs of ((||p_i - p_j|| + u_i + u_j) / ||c_ij|| - 1) / (r+ - 1): 0 at
        the desired distance, 1 on the bound, negative when every pair is closer than
        desired; -inf with no pair to compare.
    """
    pos = np.asarray(positions, dtype=float)
    dd = np.asarray(desired_dist, dtype=float)
    iu, ju = np.triu_indices(pos.shape[0], k=1)
    keep = dd[iu, ju] > 1e-12
    if not np.any(keep) or r_plus <= 1.0:
        return -math.inf
    d = np.linalg.norm(pos[iu[keep]] - pos[ju[keep]], axis=-1)
    if uncertainty is not None:
        unc = np.asarray(uncertainty, dtype=float)
        d = d + unc[iu[keep]] + unc[ju[keep]]
    use = (d / dd[iu[keep], ju[keep]] - 1.0) / (r_plus - 1.0)
    use = use[np.isfinite(use)]
    return float(np.max(use)) if use.size else -math.inf


def formation_wait(band_use: float, wait_start: float, wait_stop: float) -> float:
    """The formation wait's factor w on the leader's velocities, in [0, 1].

    ``sat((wait_stop - band_use) / (wait_stop - wait_start))``: 1 (no wait) while every
    pair uses at most ``wait_start`` of (2a)'s upper band (:func:`scale_band_use`),
    0 (the leader stands) from ``wait_stop`` on, linear between; 1 with ``wait_stop = 0``
    (the wait off). See the module docstring.
    """
    if wait_stop <= 0.0:
        return 1.0
    return min(1.0, max(0.0, (wait_stop - band_use) / (wait_stop - wait_start)))


def wait_command(cmd: LeaderCommand, w: float) -> LeaderCommand:
    """``cmd`` with both velocities scaled by the formation wait ``w`` (same path, slower
    along it); ``cmd`` itself when ``w == 1``."""
    if w >= 1.0:
        return cmd
    return replace(cmd, v_mps=w * cmd.v_mps, omega_radps=w * cmd.omega_radps, wait=w)

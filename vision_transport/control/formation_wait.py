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

A wait can deadlock. With the leader standing, every follower's reference stands too
(v_r = omega_r = 0): Section IV-A's law loses its c2 v_r lateral term, and a follower
whose slot lies in a Q band settles in Algorithm 3's transition blend where v^n and the
preservation term v^o cancel. The stretched pair then never closes and the wait never
ends: on a crossing layout the shared F1-F2 pair sat at 0.851 of the band (wait_stop
0.85) for 125 s, and a wedge's turn left a pair at 0.85-0.92 for 190 s. So a wait that
has stood the leader for ``wait_patience_s`` without the band use falling by
:data:`WAIT_PROGRESS` is *released* (:func:`release_wait`): the leader moves on at no
less than ``wait_release`` of its speed, which gives the followers a moving reference
again, until the use falls below ``wait_start``. The start handshake is never released.
The scenarios leave it off (``leader.wait_patience_s = 0``): in the first pilots it
traded the stall for (2a) broken (docs/decisions.md).

A turn stretches the slots themselves, and a wait on it stood the leader for good (a
wedge's F1 and F3, each on its slot, at 0.85-0.92 of the band for 190 s): standing keeps
the path bent. So with ``wait_bend_floor`` > 0 the factor is at least ``min(w_lag,
wait_bend_floor)``, w_lag the wait on each pair's use beyond what its own slots use
(:func:`lag_band_use`): the bent path alone slows the leader, down to the floor, but
only followers that lag behind their slots stand it. Counting only the lag without the
slowing let paper-sim's leader take a turn at full speed, and (2a) broke behind it. The
scenarios leave the floor off: on a wedge whose outer slots break (2a) themselves on the
avoidance turns, moving on broke the formation (docs/decisions.md).

Used by :class:`~vision_transport.onboard.leader.LeaderAgent` on Algorithm 1's command
(:func:`.leader.leader_step`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from vision_transport.control.leader import LeaderCommand


def lag_band_use(positions, slots, desired_dist, r_plus: float, uncertainty=None) -> float:
    """The largest share of (2a)'s upper band that a robot pair uses beyond what its own
    slots use, (-).

    Paper: eq. (2a), Algorithm 2 (the slots)

    On a turn the slots themselves stretch a pair: each slot lies s_k behind on the path
    and q_k beside it, so a wedge's F1 (s 1.05 m) and F3 (s 2.1 m, q 2.1 m) on the two
    sides of a 1 rad avoidance turn sat 0.85-0.92 of the band apart *at their slots*, and
    a wait on :func:`scale_band_use` stood the leader for good: standing, it keeps the
    bent path and the slots where they are; moving on straightens both. The wait is for
    followers that lag, so each pair's use counts only beyond its slots' (when those
    stretch it): ``max over pairs of u(positions) - max(u(slots), 0)``.

    Args:
        positions: every robot's position in one frame, (R, 2), m (rows may be NaN).
        slots: where each robot's slot is in the same frame, (R, 2), m (row 0 the leader
            itself; NaN: the pair's slot use counts 0).
        desired_dist, r_plus, uncertainty: as :func:`scale_band_use`.

    Returns:
        The largest lag use; -inf with no pair to compare.
    """
    use = _pair_uses(positions, desired_dist, r_plus, uncertainty)
    if use is None:
        return -math.inf
    at_slots = np.nan_to_num(_pair_uses(slots, desired_dist, r_plus), nan=0.0)
    lag = use - np.maximum(at_slots, 0.0)
    lag = lag[np.isfinite(lag)]
    return float(np.max(lag)) if lag.size else -math.inf


def _pair_uses(positions, desired_dist, r_plus: float, uncertainty=None):
    """Each pair's use of (2a)'s upper band, (P,) over the pairs i < j with a desired
    distance (NaN where a position is), or None with no such pair."""
    pos = np.asarray(positions, dtype=float)
    dd = np.asarray(desired_dist, dtype=float)
    iu, ju = np.triu_indices(pos.shape[0], k=1)
    keep = dd[iu, ju] > 1e-12
    if not np.any(keep) or r_plus <= 1.0:
        return None
    d = np.linalg.norm(pos[iu[keep]] - pos[ju[keep]], axis=-1)
    if uncertainty is not None:
        unc = np.asarray(uncertainty, dtype=float)
        d = d + unc[iu[keep]] + unc[ju[keep]]
    return (d / dd[iu[keep], ju[keep]] - 1.0) / (r_plus - 1.0)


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
    use = _pair_uses(positions, desired_dist, r_plus, uncertainty)
    if use is None:
        return -math.inf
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


#: A standing wait whose band use falls by this much is making progress: its patience
#: starts again (-).
WAIT_PROGRESS = 0.01


@dataclass(frozen=True)
class WaitHold:
    """The state of :func:`release_wait` between steps.

    Attributes:
        since_s: when the leader last stood (w = 0) with no progress since, s (nan: it
            is not standing).
        use: the band use at ``since_s`` (-).
        released: the wait is released (until the use falls below ``wait_start``).
    """

    since_s: float = math.nan
    use: float = math.nan
    released: bool = False


def release_wait(w: float, band_use: float, hold: WaitHold, t_s: float, patience_s: float,
                 release: float, wait_start: float) -> tuple[float, WaitHold]:
    """The formation wait's factor after the deadlock release (module docstring), and the
    new state.

    Args:
        w: this step's :func:`formation_wait` factor, in [0, 1].
        band_use: this step's :func:`scale_band_use`, (-).
        hold: the state after the last step (``WaitHold()`` at the start).
        t_s: this step's time, s.
        patience_s: how long the leader stands without progress before the release, s
            (0: never released).
        release: the release's floor on w, in [0, 1].
        wait_start: below this use the release ends (``LeaderParams.wait_start``).

    Returns:
        ``(w', hold')``: ``max(w, release)`` while released, else ``w``.
    """
    if patience_s <= 0.0:
        return w, hold
    if hold.released:
        if band_use < wait_start:
            return w, WaitHold()
        return max(w, release), hold
    if w > 0.0:
        return w, WaitHold()
    if math.isnan(hold.since_s) or band_use <= hold.use - WAIT_PROGRESS:
        return w, WaitHold(since_s=t_s, use=band_use)
    if t_s - hold.since_s >= patience_s:
        return max(w, release), WaitHold(since_s=hold.since_s, use=hold.use, released=True)
    return w, hold

"""What each follower's camera sees of the leader's back tag from its formation slot.

The paper's followers measure the leader only through the AprilTag (Algorithm 2, line 2),
so a slot is only as good as its view of the tag. Two things spoil it before any run:
the tag seen too far off its normal (edge-on), and another robot's body on the line from
the camera to the tag. On a V whose arms are straight lines through the leader, every
outer slot's line passes through the inner slot's centre (the first crowd runs: the outer
followers lost the tag for the whole run). Both are checked with the formation on a
straight path (:func:`~vision_transport.control.formation.formation_slots`), the camera's
pan axis ``mount_x`` ahead of its robot's centre, the tag ``tag_x`` along the leader's x
axis (behind it: negative), facing -x.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["TAG_STANDOFF_M", "TAG_VIEW_MAX_RAD", "back_tag_x", "sightline_clearances",
           "tag_view_angles"]

#: How far the leader's tag panels stand off its body's surface, m (the URDF puts the
#: back tag at -(radius + this) on x, the side panels at +-(radius + this) on y).
TAG_STANDOFF_M = 0.01

#: Beyond this angle between the back tag's normal and the line to a follower's camera
#: (at its formation slot), rad, the tag is seen too obliquely to be found reliably: the
#: ``edge_on`` losses of the five-follower hexagon's side slots (issue 31).
TAG_VIEW_MAX_RAD = math.radians(60.0)


def back_tag_x(leader_radius_m: float) -> float:
    """The back tag's centre on the leader's x axis, m (negative: behind its centre)."""
    return -(leader_radius_m + TAG_STANDOFF_M)


def tag_view_angles(slots, tag_x: float, mount_x: float) -> np.ndarray:
    """Angle between the back tag's normal (-x) and the line from the tag to each
    follower's camera, (n_f,), rad in [0, pi].

    Args:
        slots: (n_f + 1, 2) every robot's slot in the leader frame, row 0 the leader, m.
        tag_x: the tag's centre on the leader's x axis, m (negative: behind its centre).
        mount_x: the pan axis ahead of each follower's centre, m.
    """
    s = np.asarray(slots, dtype=float)[1:]
    along = tag_x - (s[:, 0] + mount_x)  # distance behind the tag, along its normal
    return np.arctan2(np.abs(s[:, 1]), along)


def sightline_clearances(slots, radii, tag_x: float, mount_x: float) -> np.ndarray:
    """Gap between the camera-to-tag segment of follower i and the nearest other
    follower's body, (n_f,), m (inf with no other follower; negative: the body crosses
    the line).

    For follower i the segment runs from its camera (its slot plus ``mount_x`` along x)
    to the tag point (``tag_x``, 0); for each other follower j the gap is the distance
    from j's centre to that segment minus j's body radius. The leader's own body is left
    out (the tag is on it).

    Args:
        slots: (n_f + 1, 2) every robot's slot in the leader frame, row 0 the leader, m.
        radii: (n_f,) the followers' body radii, m.
        tag_x, mount_x: as :func:`tag_view_angles`, m.
    """
    s = np.asarray(slots, dtype=float)[1:]
    r = np.asarray(radii, dtype=float).reshape(-1)
    n = s.shape[0]
    out = np.full(n, np.inf)
    tag = np.array([tag_x, 0.0])
    for i in range(n):
        a = s[i] + np.array([mount_x, 0.0])
        d = tag - a
        length2 = float(d @ d)
        for j in range(n):
            if j == i:
                continue
            t = 0.0 if length2 <= 0.0 else min(1.0, max(0.0, float((s[j] - a) @ d) / length2))
            gap = float(np.hypot(*(a + t * d - s[j]))) - r[j]
            out[i] = min(out[i], gap)
    return out

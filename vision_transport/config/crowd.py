"""The ``crowd`` family's teams: larger formations in ``mixed`` or ``wall`` worlds.

:func:`crowd_team` replaces a scenario's ``[[followers]]`` with one of
:data:`CROWD_TEAMS` (a V of 4, a wedge of 5, two columns of 3, the leader and 5 followers
on a hexagon) at unit spacing u; the world is then drawn for that team by
:mod:`vision_transport.config.families` (``crowd_world``). Two things change with the
team besides the slots, each because the first crowd runs broke on it: the leader's goal
turn radius grows with the team's width, and a formation with a slot that sees the back
tag edge-on carries the side panels.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from vision_transport.config.families import family_corridor
from vision_transport.config.passage import passage_widths
from vision_transport.config.placement import round_to as _r
from vision_transport.config.schema import FollowerConfig, Scenario
from vision_transport.errors import ConfigError

__all__ = ["CROWD_TEAMS", "constraint_misfit", "crowd_formation", "crowd_team"]

#: The crowd's formations: (s, q) of each follower in units of u (the leader at the
#: origin heading +x; a follower s behind and q to the left).
CROWD_TEAMS: dict[str, tuple[tuple[float, float], ...]] = {
    # The V's arms are bent (the inner pair at 0.4 u): on straight arms through the
    # leader each outer slot's line of sight to the tag ran through the inner slot's
    # centre (the outer followers lost the tag for whole runs); bent, it clears the
    # inner body by 0.17 m (paper-experiment).
    "v4": ((1.0, -0.4), (1.0, 0.4), (2.0, -2.0), (2.0, 2.0)),
    "wedge5": ((1.0, -0.4), (1.0, 0.4), (2.0, -2.0), (2.0, 2.0), (2.0, 0.0)),
    "columns6": ((1.0, -1.0), (1.0, 1.0), (2.0, -1.0), (2.0, 1.0), (3.0, -1.0), (3.0, 1.0)),
    # The leader on the front vertex of a hexagon of radius u, the followers on the rest.
    "hexagon5": tuple((1.0 - math.cos(math.radians(a)), math.sin(math.radians(a)))
                      for a in (60, 300, 120, 240, 180)),
}


def _team(sc: Scenario, name: str) -> tuple[FollowerConfig, ...]:
    """Formation ``name`` at unit spacing u (``crowd_spacing_m``, or the first follower's
    distance from the leader over sqrt 2), each follower as the first one (body radius)
    with no initial error."""
    first = sc.followers[0]
    u = sc.layout.crowd_spacing_m or math.hypot(first.s_m, first.q_m) / math.sqrt(2.0)
    return tuple(dataclasses.replace(first, s_m=_r(u * s), q_m=_r(u * q), dx0_m=0.0,
                                     dy0_m=0.0, dtheta0_rad=0.0)
                 for s, q in CROWD_TEAMS[name])


def constraint_misfit(sc: Scenario, team: tuple[FollowerConfig, ...]) -> str | None:
    """Why ``team`` cannot hold ``sc``'s scalable constraints (2g) at its own slots, or
    None when it can.

    Paper: eq. (2g), eq. (4a)

    Every ``[[constraints]]`` applies to every pair of robots (N_i is all the others), so
    each is bounded over the velocity box (:meth:`~vision_transport.control.expressions.
    Expression.interval`) at every pair distance of the formation on a straight path; a
    bound broken there is broken from the first step. paper-sim's ``v_bar^2 + |omega|
    dist <= 8`` and ``omega_bar + dist^2 <= 8`` allow no pair beyond 2.64 and 2.49 m,
    which of the crowd's teams only the hexagon keeps."""
    from vision_transport.control.expressions import expression_constraint
    from vision_transport.control.formation import desired_pair_distances

    dd = desired_pair_distances([(f.s_m, f.q_m) for f in team])
    dist = dd[np.triu_indices(dd.shape[0], k=1)]
    for c in sc.constraints:
        ec = expression_constraint(c.expr, c.lower, c.upper, c.gamma, c.name)
        lo, hi = ec.expression.interval(dist, sc.limits.v_bar_mps, sc.limits.omega_bar_radps)
        bad = (lo < ec.lower) | (hi > ec.upper)
        if np.any(bad):
            return (f"constraint {c.name!r} is broken at its slots (pair distance "
                    f"{float(np.max(dist[bad])):.2f} m)")
    return None


def crowd_formation(sc: Scenario, source: str = "<layout>") -> str:
    """The crowd's formation of layout ``layout.seed``: ``crowd_formation``, or with
    ``cycle`` the (seed mod n)-th of the n :data:`CROWD_TEAMS` that hold ``sc``'s
    scalable constraints (:func:`constraint_misfit`).

    Raises:
        ConfigError: the named formation, or every one with ``cycle``, breaks them
            (``layout.crowd_formation``).
    """
    lay = sc.layout
    if lay.crowd_formation != "cycle":
        why = constraint_misfit(sc, _team(sc, lay.crowd_formation))
        if why:
            raise ConfigError(source, "layout.crowd_formation",
                              f"{lay.crowd_formation}: {why}; choose another formation or "
                              "set layout.crowd_spacing_m")
        return lay.crowd_formation
    names = [n for n in CROWD_TEAMS if constraint_misfit(sc, _team(sc, n)) is None]
    if not names:
        raise ConfigError(source, "layout.crowd_formation",
                          "no crowd formation holds the scenario's [[constraints]] at its "
                          "slots; set layout.crowd_spacing_m")
    return names[lay.seed % len(names)]


def crowd_team(sc: Scenario, source: str = "<layout>") -> Scenario:
    """``sc`` with its ``[[followers]]`` replaced by the crowd's formation
    (:func:`crowd_formation`), the leader's goal turn radius grown with the team's width,
    the side panels on where a slot sees the back tag edge-on, its world's family
    ``crowd_world``, and the family corridor (:func:`family_corridor`) for the larger
    team, mixed world or not (module docstring)."""
    lay = sc.layout
    team = _team(sc, crowd_formation(sc, source))
    out = dataclasses.replace(sc, followers=team, leader=dataclasses.replace(
        sc.leader, goal_turn_radius_m=_crowd_turn_radius(sc, team)))
    out = dataclasses.replace(out, tag=dataclasses.replace(
        out.tag, side_panels=out.tag.side_panels or _grazing(out)))
    # The larger team needs a corridor to match, in a mixed world too.
    corridor = family_corridor(lay, passage_widths(out))
    return dataclasses.replace(out, layout=dataclasses.replace(
        lay, family=lay.crowd_world, corridor_m=corridor))


def _crowd_turn_radius(sc: Scenario, team) -> float:
    """The leader's goal turn radius for the crowd, m: the scenario's, grown so that the
    inner follower's turn keeps the scenario's radius (R - max|q|). On a turn tighter
    than |q| a follower's offset path on the inside runs backwards; with
    paper-experiment's 1 m radius and the V's 2.1 m the inner followers met (2a)'s r-
    and the outer ones lagged, and the leader's formation wait stood it for 98 % of the
    run."""
    q_old = max(abs(f.q_m) for f in sc.followers)
    q_new = max(abs(f.q_m) for f in team)
    radius = sc.leader.goal_turn_radius_m
    return radius if radius <= 0.0 else _r(max(radius, q_new + max(radius - q_old, 0.0)))


def _grazing(sc: Scenario) -> bool:
    """Whether a slot of ``sc``'s formation sees the back tag more than
    :data:`~vision_transport.control.sightlines.TAG_VIEW_MAX_RAD` off its normal: the
    crowd then carries the side panels the loader's warning names (the hexagon)."""
    from vision_transport.control.formation import formation_slots
    from vision_transport.control.sightlines import (
        TAG_VIEW_MAX_RAD,
        back_tag_x,
        tag_view_angles,
    )

    slots = formation_slots([(f.s_m, f.q_m) for f in sc.followers])
    angles = tag_view_angles(slots, back_tag_x(sc.leader.body_radius_m), sc.camera.mount_x_m)
    return bool(np.any(angles > TAG_VIEW_MAX_RAD))

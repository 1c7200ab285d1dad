"""The ``crowd`` family's teams: larger formations in ``mixed`` or ``wall`` worlds.

:func:`crowd_team` replaces a scenario's ``[[followers]]`` with one of
:data:`CROWD_TEAMS` (a V of 4, a wedge of 5, two columns of 3, the leader and 5 followers
on a hexagon, the leader and 4 on a pentagon) at unit spacing u, grown until the
formation fits the scenario's constraints at its slots (:func:`fitted_team`); the world
is then drawn for that team by :mod:`vision_transport.config.families`
(``crowd_world``). Two things change with the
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

__all__ = ["CROWD_TEAMS", "constraint_misfit", "crowd_formation", "crowd_team",
           "fitted_team", "formation_misfit"]

#: A regular pentagon's circumradius over its side.
_PENTAGON_R = 1.0 / (2.0 * math.sin(math.radians(36.0)))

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
    # The leader on the front vertex of a regular pentagon of side u, the followers on the
    # rest: every pair within 1..1.62 u, the narrowest spread of five points, which is
    # what fits paper-sim's (2a) band (pairs >= 1.25 m) and its (2g) (pairs <= 2.49 m).
    "pentagon4": tuple((_PENTAGON_R * (1.0 - math.cos(math.radians(a))),
                        _PENTAGON_R * math.sin(math.radians(a)))
                       for a in (72, 288, 144, 216)),
}

#: The auto spacing (``crowd_spacing_m = 0``) grows in these steps of the base spacing
#: until the formation fits (:func:`formation_misfit`), at most :data:`SPACING_STEPS`.
SPACING_STEP = 0.05
SPACING_STEPS = 20


def _team(sc: Scenario, name: str, grow: float = 1.0) -> tuple[FollowerConfig, ...]:
    """Formation ``name`` at unit spacing u (``crowd_spacing_m``, or ``grow`` times the
    first follower's distance from the leader over sqrt 2), each follower as the first
    one (body radius) with no initial error."""
    first = sc.followers[0]
    u = sc.layout.crowd_spacing_m or grow * math.hypot(first.s_m, first.q_m) / math.sqrt(2.0)
    return tuple(dataclasses.replace(first, s_m=_r(u * s), q_m=_r(u * q), dx0_m=0.0,
                                     dy0_m=0.0, dtheta0_rad=0.0)
                 for s, q in CROWD_TEAMS[name])


def formation_misfit(sc: Scenario, team: tuple[FollowerConfig, ...]) -> str | None:
    """Why ``team`` does not fit ``sc``'s constraints at its own slots, or None.

    Paper: eq. (2a)-(2g), Section IV (the Q bands)

    Broken: a scalable constraint (2g) breaks there (:func:`constraint_misfit`). In a
    band: a follower's constraint set has a term inside its Q band gamma with every robot
    on its slot (:func:`~vision_transport.config.control_params.nominal_band_warnings`),
    so that follower never tracks in the normal process. paper-sim's hexagon at 1 m did
    this to (2a): its 1 m pairs leave (r+ - 1) 1 m = 0.2 m of the band's 0.25 m, and its
    followers pushed off their slots for whole runs.
    """
    from vision_transport.config.control_params import nominal_band_warnings

    why = constraint_misfit(sc, team)
    if why:
        return why
    bands = nominal_band_warnings(dataclasses.replace(sc, followers=team))
    return bands[0] if bands else None


def fitted_team(sc: Scenario, name: str) -> tuple[tuple[FollowerConfig, ...], str | None]:
    """Formation ``name`` at the smallest auto spacing that fits (:func:`formation_misfit`),
    and None; or at the base spacing with the reason none of :data:`SPACING_STEPS` fits.
    A ``crowd_spacing_m`` given is taken as it is."""
    steps = 1 if sc.layout.crowd_spacing_m > 0.0 else SPACING_STEPS + 1
    for k in range(steps):
        team = _team(sc, name, 1.0 + SPACING_STEP * k)
        if formation_misfit(sc, team) is None:
            return team, None
    team = _team(sc, name)
    why = formation_misfit(sc, team)
    if steps > 1:
        grown = formation_misfit(sc, _team(sc, name, 1.0 + SPACING_STEP * SPACING_STEPS))
        why = f"{why}; grown {1.0 + SPACING_STEP * SPACING_STEPS:g} x: {grown}"
    return team, why


def constraint_misfit(sc: Scenario, team: tuple[FollowerConfig, ...]) -> str | None:
    """Why ``team`` cannot hold ``sc``'s scalable constraints (2g) at its own slots, or
    None when it can.

    Paper: eq. (2g), eq. (4a)

    Every ``[[constraints]]`` applies to every pair of robots (N_i is all the others), so
    each is bounded over the velocity box (:meth:`~vision_transport.control.expressions.
    Expression.interval`) at every pair distance of the formation on a straight path; a
    bound broken there is broken from the first step. paper-sim's ``v_bar^2 + |omega|
    dist <= 8`` and ``omega_bar + dist^2 <= 8`` allow no pair beyond 2.64 and 2.49 m,
    which of the crowd's teams only the hexagon and the pentagon keep."""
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
    ``cycle`` the (seed mod n)-th of the n :data:`CROWD_TEAMS` that fit ``sc``
    (:func:`fitted_team`).

    Raises:
        ConfigError: the named formation, or every one with ``cycle``, does not fit
            (``layout.crowd_formation``).
    """
    return _chosen(sc, source)[0]


def _chosen(sc: Scenario, source: str) -> tuple[str, tuple[FollowerConfig, ...]]:
    """:func:`crowd_formation`'s name and its fitted team, each formation fitted once."""
    lay = sc.layout
    if lay.crowd_formation != "cycle":
        team, why = fitted_team(sc, lay.crowd_formation)
        if why:
            raise ConfigError(source, "layout.crowd_formation",
                              f"{lay.crowd_formation}: {why}; choose another formation or "
                              "set layout.crowd_spacing_m")
        return lay.crowd_formation, team
    fits = [(n, team) for n in CROWD_TEAMS
            for team, why in (fitted_team(sc, n),) if why is None]
    if not fits:
        raise ConfigError(source, "layout.crowd_formation",
                          "no crowd formation fits the scenario's constraints at its "
                          "slots; set layout.crowd_spacing_m")
    return fits[lay.seed % len(fits)]


def crowd_team(sc: Scenario, source: str = "<layout>") -> tuple[Scenario, str]:
    """``sc`` with its ``[[followers]]`` replaced by the crowd's formation
    (:func:`crowd_formation`), the leader's goal turn radius grown with the team's width,
    the side panels on where a slot sees the back tag edge-on, its world's family
    ``crowd_world``, and the family corridor (:func:`family_corridor`) for the larger
    team, mixed world or not (module docstring); and the formation's name."""
    lay = sc.layout
    name, team = _chosen(sc, source)
    out = dataclasses.replace(sc, followers=team, leader=dataclasses.replace(
        sc.leader, goal_turn_radius_m=_crowd_turn_radius(sc, team)))
    out = dataclasses.replace(out, tag=dataclasses.replace(
        out.tag, side_panels=out.tag.side_panels or _grazing(out)))
    # The larger team needs a corridor to match, in a mixed world too.
    corridor = family_corridor(lay, passage_widths(out))
    return dataclasses.replace(out, layout=dataclasses.replace(
        lay, family=lay.crowd_world, corridor_m=corridor)), name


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
    crowd then carries the side panels the loader's warning names (the hexagon, the pentagon)."""
    from vision_transport.control.formation import formation_slots
    from vision_transport.control.sightlines import (
        TAG_VIEW_MAX_RAD,
        back_tag_x,
        tag_view_angles,
    )

    slots = formation_slots([(f.s_m, f.q_m) for f in sc.followers])
    angles = tag_view_angles(slots, back_tag_x(sc.leader.body_radius_m), sc.camera.mount_x_m)
    return bool(np.any(angles > TAG_VIEW_MAX_RAD))

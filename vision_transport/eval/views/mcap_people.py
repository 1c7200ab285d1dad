"""The people topic of an MCAP export (:mod:`vision_transport.eval.views.mcap_export`).

``/scene/people``, ``foxglove.SceneUpdate``, frame ``world``: one per control step with an
entity ``person<k>`` per person of ``[[people]]`` (log.csv's ``person<k>`` rows): a
cylinder of the person's radius and height standing on the ground. On its own topic, as
the payload is, so that a seek in Foxglove replays it. Only where the log has people:
other exports have no such topic and keep their bytes.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Any

import numpy as np

from vision_transport.eval.views.mcap_encoding import t_ns

#: The people's topic.
PEOPLE_TOPIC = "/scene/people"
#: RGBA of a person (the simulation's muted blue).
PERSON_RGBA = (0.25, 0.35, 0.6, 1.0)


def people_events(log: Any, sc: Any, fx: Any, stamp: Callable[[int], Any], world: str
                  ) -> Iterator[tuple[int, str, bytes]]:
    """(log time ns, topic, serialised SceneUpdate) of the people at every step.

    Args:
        log: the run's :class:`~vision_transport.eval.rundir.read.RunLog` (its ``people``).
        sc: the run's scenario (the people's radii and heights).
        fx: :func:`~vision_transport.eval.views.mcap_export.require_mcap`'s namespace.
        stamp: ns -> a protobuf Timestamp.
        world: the frame the people are in (G).
    """
    people = log.people
    if people.shape[1] == 0:
        return
    r, g, b, a = PERSON_RGBA
    colour = fx.Color(r=r, g=g, b=b, a=a)
    for s, t_s in enumerate(log.t_s):
        t = t_ns(t_s)
        entities = []
        for k, cfg in enumerate(sc.people[:people.shape[1]]):
            x, y = (float(v) for v in people[s, k, :2])
            if not np.isfinite(x) or not np.isfinite(y):
                continue
            h, d = float(cfg.height_m), 2.0 * float(cfg.radius_m)
            pose = fx.Pose(position=fx.Vector3(x=x, y=y, z=h / 2),
                           orientation=fx.Quaternion(x=0.0, y=0.0, z=0.0, w=1.0))
            prim = fx.CylinderPrimitive(pose=pose, size=fx.Vector3(x=d, y=d, z=h),
                                        bottom_scale=1.0, top_scale=1.0, color=colour)
            entities.append(fx.SceneEntity(
                timestamp=stamp(t), frame_id=world, id=f"person{k + 1}",
                lifetime=fx.Duration(seconds=0, nanos=0), frame_locked=False,
                cylinders=[prim]))
        yield t, PEOPLE_TOPIC, fx.SceneUpdate(entities=entities).SerializeToString()


__all__ = ["PEOPLE_TOPIC", "PERSON_RGBA", "people_events"]

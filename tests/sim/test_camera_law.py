"""camera.law in the closed loop: the feedforward law holds the leader's bearing where
the paper's lets it drift to the dead zone's edge (ideal sensing, paper-experiment)."""

from __future__ import annotations

import numpy as np

from vision_transport.config import load_scenario
from vision_transport.sim.simulation import Simulation


def _bearings(law: str) -> np.ndarray:
    sc = load_scenario("paper-experiment", [
        "camera.width_px=160", "camera.height_px=120", 'sensing.mode="ideal"',
        "scenario.duration_s=20", f'camera.law="{law}"'])
    out = []
    with Simulation(sc) as sim:
        while not sim.done:
            rec = sim.step()
            out += [abs(f.delta_rad) for f in rec.followers if f.delta_rad is not None]
    return np.array(out)


def test_feedforward_keeps_the_bearing_inside_the_dead_zone():
    paper, ff = _bearings("paper"), _bearings("feedforward")
    dead_zone = 0.4  # paper-experiment's camera.delta_c_rad
    assert paper.size == ff.size > 500
    assert paper.max() > 0.9 * dead_zone  # the paper's law lets it drift to the edge
    assert ff.max() < 0.25 * dead_zone

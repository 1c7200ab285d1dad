"""camera.latency_s in the closed loop: late measurements carried forward keep the belief
as good as without latency; taken as if of now they would not (ideal sensing,
paper-experiment)."""

from __future__ import annotations

import numpy as np

from vision_transport.config import load_scenario
from vision_transport.sim.simulation import Simulation

FAST = ["plant.model=ideal", "camera.width_px=160", "camera.height_px=120", 'sensing.mode="ideal"',
        "scenario.duration_s=15"]


def _belief_errors(latency_s: float, carry: bool = True) -> np.ndarray:
    sc = load_scenario("paper-experiment", [*FAST, f"camera.latency_s={latency_s}"])
    out = []
    with Simulation(sc) as sim:
        if not carry:  # the same latency, the measurement fused as if of now
            for agent in sim._followers:
                agent.estimator.carried = lambda z, t0, t1: np.asarray(z, dtype=float)
        while not sim.done:
            rec = sim.step()
            for k, agent in enumerate(sim._followers):
                m = agent.estimator.pose()
                if m is not None and rec.t_s > 1.0:
                    out.append(np.hypot(*(m[:2] - rec.truth.relative[k, :2])))
    return np.array(out)


def test_late_measurements_are_carried_forward():
    none, late, naive = _belief_errors(0.0), _belief_errors(0.2), _belief_errors(0.2, False)
    assert none.size == late.size == naive.size > 400
    # ideal measurements carried through the exact compositions: the belief is exact
    assert np.percentile(none, 95) < 1e-9 and np.percentile(late, 95) < 1e-9
    assert np.median(naive) > 0.005  # 200 ms of relative motion ignored: 1.7 cm

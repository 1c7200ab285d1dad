"""The control phase of a step: the robots' software on sensor records and messages only.

:class:`~vision_transport.sim.simulation.Simulation` runs it with the truth sealed. The
messages due are delivered; the leader runs Algorithm 1 and broadcasts T_l(t); each
follower detects the tag, solves PnP, updates its estimator, runs Algorithms 2 and 3 and
the camera law, and shares its position estimate. A window that missed the tag is
followed by the full frame of the same exposure, so a window never loses a tag the full
frame shows.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from vision_transport.onboard.follower import FollowerAgent
from vision_transport.onboard.leader import LeaderAgent
from vision_transport.records import FollowerStep, Frame, LeaderStep, RelativePose, SensorRecords
from vision_transport.sim.faults import FaultInjector
from vision_transport.sim.network import Network
from vision_transport.sim.sensing import SensingPhase


class ControlPhase:
    """One run's robots' software in the loop.

    Args:
        names: ("leader", "f1", ...). dt_s: control period, s. net: the network.
        leader, followers: the agents. sensing: the full-frame fallback and display
        frames. faults: the run's faults (None: none).
    """

    def __init__(self, names: Sequence[str], dt_s: float, net: Network, leader: LeaderAgent,
                 followers: Sequence[FollowerAgent], sensing: SensingPhase,
                 faults: FaultInjector | None) -> None:
        self._names, self._dt, self._net = tuple(names), dt_s, net
        self._leader, self._followers = leader, list(followers)
        self._sensing, self._faults = sensing, faults

    def run(self, t: float, sensors: SensorRecords
            ) -> tuple[LeaderStep, tuple[FollowerStep, ...]]:
        """Every agent's step at ``t`` on ``sensors`` and the messages due."""
        net, names = self._net, self._names
        inbox = net.deliver(t)
        self._leader.receive(inbox.pop("leader", []))
        lcmd, broadcast = self._leader.step(t, sensors.scans[0])
        if broadcast is not None:
            net.send(t, list(names[1:]), broadcast, sender="leader")
        # What the followers shared last step, then (zero latency) T_l(t).
        for dst, msgs in net.deliver(t).items():
            inbox.setdefault(dst, []).extend(msgs)
        steps = []
        for k, agent in enumerate(self._followers):
            agent.receive(inbox.get(f"f{agent.number}", []))
            steps.append(self._follower_step(k, t, sensors))
        for agent in self._followers:
            share = agent.share(t)
            if share is not None:
                net.send(t, [n for n in names if n != f"f{agent.number}"], share,
                         sender=f"f{agent.number}")
        return LeaderStep(lcmd, broadcast is not None, self._leader.step_us), tuple(steps)

    def _follower_step(self, k: int, t: float, sensors: SensorRecords) -> FollowerStep:
        """Follower k's perception, Algorithms 2-3 and camera law on this step's records."""
        agent, first = self._followers[k], sensors.frames[k]
        if sensors.ideal_poses is None:
            frame, meas, detect_ms, fallback = self._perceive(k, first)
        else:
            frame, meas, detect_ms, fallback = None, sensors.ideal_poses[k], math.nan, False
        out = agent.step(t, meas, sensors.scans[k + 1], self._dt)
        renders = [f for f in (first, frame if fallback else None) if f is not None]
        # A culled full frame is a full frame to the follower: no window was asked for.
        window = first.window_px if first is not None and not first.culled else None
        return FollowerStep(agent.number, frame, meas, detect_ms, out.command, agent.v,
                            agent.omega, agent.pan_rad, out.pan_rate_radps, out.delta_rad,
                            out.step_us, window, fallback,
                            sum((f.render_ms for f in renders), 0.0),
                            sum((f.noise_ms for f in renders), 0.0),
                            self._sensing.display_frame(k, frame) if frame else None,
                            out.searching, out.sigma_m, out.trusted,
                            sum(0 if f.frozen else f.rgb.shape[0] * f.rgb.shape[1]
                                for f in renders), **_belief(agent))

    def _perceive(self, k: int, frame: Frame | None
                  ) -> tuple[Frame | None, RelativePose | None, float, bool]:
        """Follower k's detection and PnP on this step's exposure, with the full-frame
        fallback after a missed window. Returns (frame used, measurement, detect ms,
        fallback)."""
        if frame is None:
            return None, None, math.nan, False
        if frame.dropped:
            return frame, None, math.nan, False
        agent = self._followers[k]
        meas, detect_ms = agent.perceive(frame)
        # A frozen camera has only its old image to give.
        if meas is not None or frame.window_px is None or frame.frozen or frame.culled:
            if self._faults is not None:
                self._faults.delivered(frame)
            return frame, meas, detect_ms, False
        full = self._sensing.full_exposure(k, frame.t_s, same_exposure=True)
        meas, more_ms = agent.perceive(full)
        if self._faults is not None:
            self._faults.delivered(full)
        return full, meas, detect_ms + more_ms, True


def _belief(agent: FollowerAgent) -> dict:
    """The belief of the leader after the follower's step, as FollowerStep's fields
    ``belief_xy_m``, ``belief_cov_m2``, ``lost_for_s`` (the estimator's own, no truth) and
    ``leader_sigma_m`` (the leader's broadcast)."""
    est = agent.estimator
    pose = est.pose()
    if pose is None:
        return {"lost_for_s": est.lost_for_s, "leader_sigma_m": agent.leader_sigma_m}
    p = est.covariance
    return {"belief_xy_m": (float(pose[0]), float(pose[1])),
            "belief_cov_m2": (float(p[0, 0]), float(p[0, 1]), float(p[1, 1])),
            "lost_for_s": est.lost_for_s, "leader_sigma_m": agent.leader_sigma_m}

"""Inter-robot messages with latency and drops.

The payloads are the robots' messages (:mod:`vision_transport.onboard.messages`); the
network only delays and drops them.

Drops are drawn per receiver from the run's ``numpy.random.Generator`` at send time, so a
run is reproducible for a given seed. The faults of ``[faults]`` add a bursty channel
(:class:`GilbertElliott`, per link) and latency jitter, each from its own Generator, so
the independent drops keep their draws. Pure Python + numpy: no pybullet here.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass(order=True)
class _Queued:
    deliver_s: float
    seq: int
    dst: str = field(compare=False)
    payload: Any = field(compare=False)


class GilbertElliott:
    """A two-state loss channel per link (Gilbert-Elliott, the bad state losing every
    message, the good state none).

    With stationary loss L and mean burst length b (messages lost in a row), the chain
    leaves the bad state with probability r = 1/b per message and enters it with
    p = L r / (1 - L), so that p / (p + r) = L. Each link starts in a state drawn from the
    stationary distribution.

    Args:
        loss_rate: L in [0, 1). burst_mean: b >= 1, with p <= 1.
        rng: the channel's own Generator (one uniform per message, one per new link).
    """

    def __init__(self, loss_rate: float, burst_mean: float, rng: np.random.Generator) -> None:
        self.loss_rate = float(loss_rate)
        self.p_recover = 1.0 / float(burst_mean)
        self.p_fail = self.loss_rate * self.p_recover / (1.0 - self.loss_rate)
        if not 0.0 <= self.p_fail <= 1.0:
            raise ValueError("burst_mean too short for this loss rate")
        self._rng = rng
        self._bad: dict[tuple[str, str], bool] = {}

    def lost(self, link: tuple[str, str]) -> bool:
        """Whether the next message on ``link`` (sender, receiver) is lost."""
        bad = self._bad.get(link)
        if bad is None:
            bad = bool(self._rng.random() < self.loss_rate)
        lost = bad
        u = self._rng.random()
        self._bad[link] = (u >= self.p_recover) if bad else (u < self.p_fail)
        return lost


class Network:
    """A lossy, delayed message bus between named robots ("leader", "f1", ...).

    Args:
        latency_s: delay of every message, s (>= 0).
        drop_rate: probability in [0, 1] that one receiver misses one message.
        rng: the run's Generator; drops consume one uniform draw per (message, receiver).
        burst: a bursty channel on top (fault), or None.
        jitter_s: extra latency per message, uniform in [0, jitter_s] (fault), s.
        jitter_rng: the jitter's Generator (needed when ``jitter_s`` > 0).

    Attributes:
        sent, dropped: messages (per receiver) sent, and lost by the independent drops.
        lost: (t_s, sender, receiver) of every message the bursty channel lost since the
            caller last cleared it.
    """

    def __init__(self, latency_s: float, drop_rate: float, rng: np.random.Generator,
                 burst: GilbertElliott | None = None, jitter_s: float = 0.0,
                 jitter_rng: np.random.Generator | None = None) -> None:
        self._latency = float(latency_s)
        self._drop = float(drop_rate)
        self._rng = rng
        self._burst = burst
        self._jitter = float(jitter_s)
        self._jitter_rng = jitter_rng
        if self._jitter > 0.0 and jitter_rng is None:
            raise ValueError("latency jitter needs its Generator")
        self._queue: list[_Queued] = []
        self._seq = 0
        self.sent = 0
        self.dropped = 0
        self.lost: list[tuple[float, str, str]] = []

    def send(self, t_s: float, receivers: list[str], payload: Any, sender: str = "") -> None:
        """Queue ``payload`` from ``sender`` for every receiver, each dropped
        independently (and by the bursty channel of its link, when there is one)."""
        for dst in receivers:
            self.sent += 1
            if self._drop > 0.0 and self._rng.random() < self._drop:
                self.dropped += 1
                continue
            if self._burst is not None and self._burst.lost((sender, dst)):
                self.lost.append((t_s, sender, dst))
                continue
            delay = self._latency
            if self._jitter > 0.0:
                delay += float(self._jitter_rng.uniform(0.0, self._jitter))
            self._seq += 1
            heapq.heappush(self._queue, _Queued(t_s + delay, self._seq, dst, payload))

    def deliver(self, t_s: float) -> dict[str, list[Any]]:
        """Pop every message due by ``t_s``, grouped by receiver, in sending order."""
        out: dict[str, list[Any]] = {}
        # A small epsilon so a zero-latency message sent at t is due at t despite rounding.
        while self._queue and self._queue[0].deliver_s <= t_s + 1e-9:
            item = heapq.heappop(self._queue)
            out.setdefault(item.dst, []).append(item.payload)
        return out

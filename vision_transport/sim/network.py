"""Inter-robot messages with latency and drops.

The payloads are the robots' messages (:mod:`vision_transport.onboard.messages`); the
network only delays and drops them.

Drops are drawn per receiver from the run's ``numpy.random.Generator`` at send time, so a
run is reproducible for a given seed. Pure Python + numpy: no pybullet here.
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


class Network:
    """A lossy, delayed message bus between named robots ("leader", "f1", ...).

    Args:
        latency_s: delay of every message, s (>= 0).
        drop_rate: probability in [0, 1] that one receiver misses one message.
        rng: the run's Generator; drops consume one uniform draw per (message, receiver).
    """

    def __init__(self, latency_s: float, drop_rate: float, rng: np.random.Generator) -> None:
        self._latency = float(latency_s)
        self._drop = float(drop_rate)
        self._rng = rng
        self._queue: list[_Queued] = []
        self._seq = 0
        self.sent = 0
        self.dropped = 0

    def send(self, t_s: float, receivers: list[str], payload: Any) -> None:
        """Queue ``payload`` for every receiver, each dropped independently."""
        for dst in receivers:
            self.sent += 1
            if self._drop > 0.0 and self._rng.random() < self._drop:
                self.dropped += 1
                continue
            self._seq += 1
            heapq.heappush(self._queue, _Queued(t_s + self._latency, self._seq, dst, payload))

    def deliver(self, t_s: float) -> dict[str, list[Any]]:
        """Pop every message due by ``t_s``, grouped by receiver, in sending order."""
        out: dict[str, list[Any]] = {}
        # A small epsilon so a zero-latency message sent at t is due at t despite rounding.
        while self._queue and self._queue[0].deliver_s <= t_s + 1e-9:
            item = heapq.heappop(self._queue)
            out.setdefault(item.dst, []).append(item.payload)
        return out

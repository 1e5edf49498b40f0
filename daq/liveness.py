"""Which nodes' heartbeats have stopped (docs/can-protocol.md, "Heartbeats and timeouts").

Each node's heartbeat carries its own clock. A node is lost when another node's clock
has run on by more than the timeout since the node was last heard: judged in rig time,
this holds whether the rig runs in real time or faster (the simulated rig). When the
whole bus falls silent there is no clock left, so silence is judged in wall time.
"""

from __future__ import annotations

import time
from collections.abc import Iterable

NODE_TIMEOUT_S = 0.1
SILENCE_TIMEOUT_S = 1.0


class Liveness:
    def __init__(self, nodes: Iterable[str], timeout_s: float = NODE_TIMEOUT_S,
                 silence_s: float = SILENCE_TIMEOUT_S):
        self.nodes = tuple(nodes)
        self.timeout_s = timeout_s
        self.silence_s = silence_s
        self._clock: dict[str, float] = {}
        """Latest node time heard from each node."""
        self._others_when_heard: dict[str, dict[str, float]] = {}
        self._lost: set[str] = set()
        self._last_frame_wall_s = time.monotonic()

    def heard(self, node: str, node_time_s: float) -> None:
        self._clock[node] = node_time_s
        self._others_when_heard[node] = dict(self._clock)
        self._lost.discard(node)
        self.frame_arrived()

    def frame_arrived(self) -> None:
        self._last_frame_wall_s = time.monotonic()

    def alive(self, node: str) -> bool:
        return node in self._clock and node not in self._lost

    def newly_lost(self) -> list[str]:
        """Nodes found lost since the last call."""
        silent = time.monotonic() - self._last_frame_wall_s > self.silence_s
        found = [node for node in self._clock
                 if node not in self._lost and (silent or self._overdue(node))]
        self._lost.update(found)
        return found

    def _overdue(self, node: str) -> bool:
        then = self._others_when_heard[node]
        return any(self._clock[other] - then.get(other, self._clock[other]) > self.timeout_s for other in self._clock)

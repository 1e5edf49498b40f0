"""What every simulated node shares (docs/can-protocol.md, "Commands and answers",
"Heartbeats and timeouts", "Faults"): command bookkeeping, latched faults, the safe
state, the heartbeat.

A command is answered at once by a status message (last_counter, last_result) and a
heartbeat, besides the periodic ones.
While a fault is latched the node refuses every command but CLEAR_FAULTS and the ones
that lead to its safe state.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping

import can

from daq.codec import Codec, SignalValue, numeric
from daq.hal import CommandResult, Fault

CLEAR_FAULTS = "CLEAR_FAULTS"


class Node(ABC):
    prefix: str = ""
    """Message name prefix in regen.dbc: ACT, LB, DRIVE, SENSOR."""
    safe_commands: frozenset[str] = frozenset()
    """Commands accepted while a fault is latched."""

    def __init__(self, codec: Codec):
        self.codec = codec
        self.faults = Fault.NONE
        self.last_counter = 0
        self.last_result = CommandResult.NONE
        self.answer_pending = False
        self._heartbeat_counter = 0

    @property
    @abstractmethod
    def state(self) -> str:
        """The state's name in the DBC's value table."""

    @abstractmethod
    def execute(self, command: str, signals: Mapping[str, float]) -> CommandResult:
        """Carry out an accepted command, or say why not."""

    @abstractmethod
    def go_safe(self) -> None:
        """The node's safe state (docs/can-protocol.md, "Heartbeats and timeouts")."""

    @abstractmethod
    def status(self) -> can.Message:
        """The node's <prefix>_STATUS frame."""

    def command(self, signals: Mapping[str, SignalValue]) -> None:
        """Handle <prefix>_COMMAND (or another message answered like one)."""
        name = str(signals["command"])
        numbers = numeric(signals)
        if name == CLEAR_FAULTS:
            self.faults = Fault.NONE
            result = CommandResult.ACCEPTED
        elif self.faults and name not in self.safe_commands:
            result = CommandResult.REJECTED_FAULT
        else:
            result = self.execute(name, numbers)
        self.answer(int(numbers["counter"]), result)

    def answer(self, counter: int, result: CommandResult) -> None:
        self.last_counter, self.last_result = counter, result
        self.answer_pending = True

    def answer_frames(self, node_time_s: float) -> list[can.Message]:
        """Status and heartbeat at once after a command, besides the periodic ones."""
        if not self.answer_pending:
            return []
        self.answer_pending = False
        return [self.status(), self.heartbeat(node_time_s)]

    def trip(self, fault: Fault) -> None:
        """Latch a fault and go to the safe state."""
        self.faults |= fault
        self.go_safe()

    def heartbeat(self, node_time_s: float) -> can.Message:
        self._heartbeat_counter = (self._heartbeat_counter + 1) % 256
        return self.codec.encode(f"{self.prefix}_HEARTBEAT", counter=self._heartbeat_counter, state=self.state,
                                 faults=int(self.faults), node_time_s=round(node_time_s, 3) % 4294967.296)

    def status_tail(self) -> dict[str, SignalValue]:
        return {"last_counter": self.last_counter, "last_result": self.last_result.name}

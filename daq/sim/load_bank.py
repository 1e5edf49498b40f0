"""The simulated electronic load bank (docs/can-protocol.md, "Load bank").

It sets the generator's load resistance (1 to 500 Ohm) or opens the circuit, its safe
state. Above the generator's 10 A rating (paper Table 1) it opens and latches
OVER_CURRENT.
"""

from __future__ import annotations

from collections.abc import Mapping

import can

from daq.codec import Codec
from daq.hal import CommandResult, Fault, LoadBankState, RigLimits
from daq.sim.node import Node

RESISTANCE_RANGE_OHM = (1.0, 500.0)


class LoadBankNode(Node):
    prefix = "LB"
    safe_commands = frozenset({"OPEN_CIRCUIT"})

    def __init__(self, codec: Codec, limits: RigLimits):
        super().__init__(codec)
        self.limits = limits
        self.load_ohm: float | None = None
        """What the simulator sees: None is open circuit."""
        self._set_ohm = 0.0
        self._voltage_v = 0.0
        self._current_a = 0.0

    @property
    def state(self) -> str:
        return (LoadBankState.OPEN_CIRCUIT if self.load_ohm is None else LoadBankState.LOADED).name

    def execute(self, command: str, signals: Mapping[str, float]) -> CommandResult:
        if command == "OPEN_CIRCUIT":
            self.go_safe()
        elif command == "SET_RESISTANCE":
            low, high = RESISTANCE_RANGE_OHM
            if not low <= signals["resistance_ohm"] <= high:
                return CommandResult.REJECTED_RANGE
            self._set_ohm = self.load_ohm = float(signals["resistance_ohm"])
        else:
            return CommandResult.UNKNOWN_COMMAND
        return CommandResult.ACCEPTED

    def go_safe(self) -> None:
        self.load_ohm = None

    def observe(self, voltage_v: float, peak_current_a: float, current_a: float) -> None:
        """After each block: the last voltage and current, and the over-current trip."""
        self._voltage_v, self._current_a = voltage_v, current_a
        if peak_current_a > self.limits.current_max_a:
            self.trip(Fault.OVER_CURRENT)

    def status(self) -> can.Message:
        return self.codec.encode_measurement("LB_STATUS", voltage_v=self._voltage_v, current_a=self._current_a,
                                             resistance_ohm=self._set_ohm, **self.status_tail())

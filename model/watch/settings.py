"""What a watch is set to: how many good cycles it learns from and how often it may be wrong."""

from __future__ import annotations

from dataclasses import dataclass

SECONDS_PER_HOUR = 3600.0


@dataclass(frozen=True)
class Settings:
    good_cycles: int = 60
    """The run's first whole cycles, taken as good: the reference the watch looks for change against."""
    warn_hours: float = 1.0
    """Mean time between false warnings, in hours of running."""
    stop_hours: float = 10.0
    """Mean time between false stops, in hours of running."""
    shift: float = 1.0
    """The shift, in per-cycle noise of a signature, the CUSUMs detect soonest (k = shift / 2)."""
    signature_cycles: int = 3
    """Good cycles (the last ones) whose signatures are averaged."""
    seed: int = 0
    """The threshold bootstrap's draws."""
    unexplained_shift: float = 3.0
    """The size, in per-cycle noise, of a departure no cause explains that its CUSUM is
    tuned to: its k is shift^2 / (2 sqrt(2 q)) in q unexplained dimensions."""

    def __post_init__(self) -> None:
        if self.good_cycles < 16:
            raise ValueError(f"good_cycles = {self.good_cycles}: at least 16 are needed to whiten and calibrate")
        if not 0 < self.warn_hours <= self.stop_hours:
            raise ValueError(f"warn_hours = {self.warn_hours}, stop_hours = {self.stop_hours}: "
                             "need 0 < warn_hours <= stop_hours (a stop is rarer than a warning)")
        if not self.shift > 0:
            raise ValueError(f"shift = {self.shift}: must be > 0 (in per-cycle noise)")
        if not 1 <= self.signature_cycles <= self.good_cycles:
            raise ValueError(f"signature_cycles = {self.signature_cycles}: must be within 1..good_cycles")

    @property
    def k(self) -> float:
        return 0.5 * self.shift

    def cycles(self, hours: float, frequency_hz: float) -> float:
        """Hours of running at an excitation frequency, in cycles."""
        return hours * SECONDS_PER_HOUR * frequency_hz

"""Plausible values at the boundary: within the rig's limits and the sensors' ranges.

A value far outside is usually a unit slip (millimetres written into ``amplitude_m``);
`unit_slip` names the prefix that would make it plausible, so a message can say
"25 m; did you mean 25 mm = 0.025 m?".
"""

from __future__ import annotations

PREFIXES = (("m", 1e-3), ("c", 1e-2), ("µ", 1e-6), ("k", 1e3))
"""Prefixes a value may have been written in by mistake, with their factor to SI."""
PREFIXED_UNITS = {"m": ("m", "c", "µ"), "L": ("m",), "Hz": ("k",), "V": ("m", "k"), "A": ("m",), "ohm": ("k", "m")}
"""Which prefixes are slips one makes with each unit (centimetres, but no centi-ohms)."""
SENSOR_RANGE_MARGIN = 0.1
"""A value may lie this fraction of the sensor's span outside its range (an imported run's
sensor is not the one daq/channels.py names) before it is called implausible."""


SLIP_FACTOR = 10.0
"""A value is taken for a unit slip only when it misses its range by more than this factor
(120 mm on a 100 mm stroke is a wrong amplitude, not 0.12 mm)."""


def unit_slip(value: float, unit: str, low: float, high: float) -> str:
    """``"; did you mean 25 mm = 0.025 m?"`` when `value` misses [low, high] by more than
    SLIP_FACTOR and a prefix puts it inside; else ""."""
    size = max(abs(low), abs(high))
    for prefix, factor in PREFIXES:
        far = abs(value) > SLIP_FACTOR * size if factor < 1 else SLIP_FACTOR * abs(value) < low
        if prefix in PREFIXED_UNITS.get(unit, ()) and far and low < value * factor <= high:
            return f"; did you mean {value:g} {prefix}{unit} = {value * factor:g} {unit}?"
    return ""


def out_of_range(value: float, unit: str, low: float, high: float) -> str:
    """Why `value` (SI, in `unit`) is implausible for the range [low, high], or ""."""
    if low <= value <= high:
        return ""
    return f"{value:g} {unit} is outside [{low:g}, {high:g}] {unit}{unit_slip(value, unit, low, high)}"

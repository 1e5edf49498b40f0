"""regen's shared words: the run kinds, the channels the model is judged on, and the units
channels are shown in, each written once.

model/, daq/ and campaign/ all read this module (the one module of model/ that daq/
outside its simulated rig may import: tests/test_layout.py), so it imports nothing of
regen but model/run_kinds.py (the run kinds, which model/experiment.py reads too). Compiled
code never reads it (it is not among model.compiled.compiled_sources): editing it
recompiles nothing.
"""

from __future__ import annotations

from dataclasses import dataclass

from model.run_kinds import RUN_KINDS

__all__ = [
    "BLOCK_KINDS", "CAMPAIGN_RUN_KINDS", "CHANNEL_LABELS", "COMPARED_CHANNELS", "DISPLAY_UNITS", "HYDRAULIC_KINDS",
    "PERCENT", "RUN_KINDS", "RUN_KIND_OF_BLOCK", "SINE_KINDS", "DisplayUnit", "axis_label", "display_unit", "shown", "unit_of",
]

HYDRAULIC_KINDS = tuple(k for k in RUN_KINDS if k != "offline_generator")
"""Run kinds whose displacement drives the hydraulics (the offline set-up has none)."""

SINE_KINDS = ("sine", "open_circuit")
"""Run kinds driven by a sine, loaded or not: periodic, with a rest window recorded
before the motion."""

RUN_KIND_OF_BLOCK = {"sweep": "sine", "open_circuit": "open_circuit", "offline_generator": "offline_generator"}
"""A campaign file's block kind (docs/campaign.md) -> the kind of the runs it records:
a sweep point is a sine run into its load."""

BLOCK_KINDS = tuple(RUN_KIND_OF_BLOCK)
"""The campaign file's block kinds."""

CAMPAIGN_RUN_KINDS = tuple(RUN_KIND_OF_BLOCK.values())
"""The run kinds a campaign records."""

COMPARED_CHANNELS = (
    "force_n", "p_cap_pa", "p_rod_pa", "p_acc_pa", "p_motor_pa", "speed_rad_s", "voltage_v", "current_a",
)
"""Channels prediction and measurement are compared on, and a sensor skew can shift:
every measured one but the displacement that drives the model and the velocity derived
from it."""


@dataclass(frozen=True)
class DisplayUnit:
    """The unit an engineer reads a quantity in: shown = SI value * per_si."""

    si: str
    unit: str
    per_si: float


DISPLAY_UNITS = {
    "_pa": DisplayUnit("Pa", "bar", 1e-5),
    "_n": DisplayUnit("N", "kN", 1e-3),
    "_nm": DisplayUnit("N*m", "N·m", 1.0),
    "_rad_s": DisplayUnit("rad/s", "rad/s", 1.0),
    "_m_s": DisplayUnit("m/s", "m/s", 1.0),
    "_m": DisplayUnit("m", "mm", 1e3),
    "_v": DisplayUnit("V", "V", 1.0),
    "_a": DisplayUnit("A", "A", 1.0),
    "_w": DisplayUnit("W", "W", 1.0),
}
"""By the SI unit a name ends in (docs/DESIGN.md: units in every name); the longest
ending a name has decides (``velocity_m_s`` is m/s, not mm)."""

PERCENT = DisplayUnit("1", "%", 100.0)
"""A ratio (an efficiency), shown in percent."""

CHANNEL_LABELS = {
    "displacement_m": "piston displacement",
    "velocity_m_s": "piston velocity",
    "force_n": "damping force",
    "p_cap_pa": "cap-end pressure",
    "p_rod_pa": "rod-end pressure",
    "p_acc_pa": "line pressure",
    "p_motor_pa": "motor inlet pressure",
    "speed_rad_s": "shaft speed",
    "voltage_v": "load voltage",
    "current_a": "load current",
    "power_reg_w": "regenerated power",
}
"""What a figure's axis calls a channel."""


def display_unit(name: str) -> DisplayUnit | None:
    """The display unit of a unit-named quantity (None: the name carries no unit)."""
    endings = [e for e in DISPLAY_UNITS if name.endswith(e)]
    return DISPLAY_UNITS[max(endings, key=len)] if endings else None


def unit_of(name: str) -> DisplayUnit:
    """The display unit of a quantity that must carry one in its name."""
    unit = display_unit(name)
    if unit is None:
        raise ValueError(f"{name} carries no unit in its name; end it in one of {', '.join(DISPLAY_UNITS)}")
    return unit


def shown(name: str, value_si: float, digits: int = 3) -> str:
    """A value as an engineer reads it: ``shown("p_acc_pa", 41.2e5)`` is ``41.2 bar``."""
    unit = display_unit(name)
    if unit is None:
        return f"{value_si:.{digits}g}"
    return f"{value_si * unit.per_si:.{digits}g} {unit.unit}"


def axis_label(channel: str) -> str:
    """``motor inlet pressure (bar)``."""
    unit = display_unit(channel)
    return CHANNEL_LABELS[channel] + (f" ({unit.unit})" if unit else "")

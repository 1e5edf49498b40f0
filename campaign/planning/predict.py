"""What the model expects a run to do to the rig: its peak pressure, speed, current, force.

Cheap on purpose: each distinct condition is simulated once (repetitions and blocks that
share a condition share the simulation), at a modest sample rate, from rest over a few
excitation cycles, doubled until the last two cycles' peaks agree (a large accumulator
takes a dozen cycles to charge, and stopping early would under-predict its peaks). Peaks
are taken over the whole window, the spin-up included, since the real run starts so too.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from campaign.planning.runs import Conditions, Run, known
from model import Experiment, Hold, ParameterSet, Sine, simulate
from model.design.candidates import OFFLINE_ACCUMULATOR_L
from model.units import rpm_to_rad_s
from model.vocabulary import RUN_KIND_OF_BLOCK

FIRST_CYCLES = 4
MAX_CYCLES = 64
PERIODIC_TOLERANCE = 0.01
"""Peaks of the last two cycles within 1 % of each other: the run has settled."""
OFFLINE_PREDICTION_S = 0.5
"""Offline runs hold an imposed speed; the generator current settles within milliseconds."""
PREDICTION_SAMPLE_RATE_HZ = 2_000.0
PRESSURE_CHANNELS = ("p_cap_pa", "p_rod_pa", "p_acc_pa", "p_motor_pa")


@dataclass(frozen=True)
class Prediction:
    peak_pressure_pa: float | None
    """Highest gauge pressure anywhere in the circuit; None offline (no hydraulics)."""
    peak_speed_rad_s: float
    peak_current_a: float
    peak_force_n: float | None
    """Largest absorber force magnitude, compression or extension; None offline."""

    def as_dict(self) -> dict[str, float | None]:
        return asdict(self)


def experiment(kind: str, conditions: Conditions, cycles: int = FIRST_CYCLES) -> Experiment:
    """The model experiment that predicts a run of this kind under these conditions."""
    c = conditions
    if kind == "offline_generator":
        return Experiment(
            kind="offline_generator",
            excitation=Hold(),
            load_ohm=c.load_ohm,
            accumulator_l=OFFLINE_ACCUMULATOR_L,
            duration_s=OFFLINE_PREDICTION_S,
            drive_speed_rad_s=rpm_to_rad_s(known(c.drive_speed_rpm, "drive_speed_rpm")),
        )
    frequency_hz = known(c.frequency_hz, "frequency_hz")
    return Experiment(
        kind=RUN_KIND_OF_BLOCK[kind],
        excitation=Sine(frequency_hz=frequency_hz, amplitude_m=known(c.amplitude_m, "amplitude_m")),
        load_ohm=c.load_ohm,
        accumulator_l=known(c.accumulator_l, "accumulator_l"),
        duration_s=cycles / frequency_hz,
    )


def _peak(values: np.ndarray) -> float | None:
    finite = np.abs(values[np.isfinite(values)])
    return float(finite.max()) if finite.size else None


def peaks(channels: dict[str, np.ndarray], window: slice = slice(None)) -> Prediction:
    pressures = [p for name in PRESSURE_CHANNELS if (p := _peak(np.maximum(channels[name][window], 0.0))) is not None]
    return Prediction(
        peak_pressure_pa=max(pressures) if pressures else None,
        peak_speed_rad_s=_peak(channels["speed_rad_s"][window]) or 0.0,
        peak_current_a=_peak(channels["current_a"][window]) or 0.0,
        peak_force_n=_peak(channels["force_n"][window]),
    )


def _settled(channels: dict[str, np.ndarray], samples_per_cycle: int) -> bool:
    last = peaks(channels, slice(-samples_per_cycle, None)).as_dict()
    before = peaks(channels, slice(-2 * samples_per_cycle, -samples_per_cycle)).as_dict()
    return all(_agree(peak, before[k]) for k, peak in last.items() if peak is not None)


def _agree(last: float, before: float | None) -> bool:
    """Two cycles' peaks within PERIODIC_TOLERANCE of each other (a peak missing before: not yet)."""
    return before is not None and abs(last - before) <= PERIODIC_TOLERANCE * max(abs(last), 1e-9)


def predict(params: ParameterSet, kind: str, conditions: Conditions) -> Prediction:
    """Peaks of one run; hydraulic runs simulated until periodic (at most MAX_CYCLES)."""
    if kind == "offline_generator":
        return peaks(simulate(params, experiment(kind, conditions), PREDICTION_SAMPLE_RATE_HZ).channels)
    samples_per_cycle = round(PREDICTION_SAMPLE_RATE_HZ / known(conditions.frequency_hz, "frequency_hz"))
    cycles = FIRST_CYCLES
    while True:
        channels = simulate(params, experiment(kind, conditions, cycles), PREDICTION_SAMPLE_RATE_HZ).channels
        if cycles >= MAX_CYCLES or _settled(channels, samples_per_cycle):
            return peaks(channels)
        cycles *= 2


class Predictor:
    """Predictions for runs under one parameter set, one prediction per distinct condition."""

    def __init__(self, params: ParameterSet) -> None:
        self.params = params
        self._cache: dict[tuple[str, Conditions], Prediction] = {}

    @property
    def predictions_made(self) -> int:
        """How many distinct conditions have been predicted so far."""
        return len(self._cache)

    def __call__(self, run: Run) -> Prediction:
        key = (run.kind, run.conditions)
        if key not in self._cache:
            self._cache[key] = predict(self.params, *key)
        return self._cache[key]

"""The motor's volumetric efficiency measured as in the paper's Fig 18, and the model's
prediction beside it (Fig 19).

    Q_T = A_cap v during compression (v > 0),  A_rod |v| during extension    (Fig 18)
    Q_m = D_m omega / (2 pi)                    from the measured shaft speed
    eta_v = mean(Q_m) / mean(Q_T)               over whole settled cycles

The piston velocity comes from the measured displacement, which is 14-bit quantised
(12 um steps over the 200 mm stroke) and noisy: differenced sample to sample at 10 kHz a
single step reads as 0.12 m/s, as large as the signal. The displacement is therefore
low-pass filtered with a zero-phase Butterworth filter (4th order at 30 Hz, run forwards
and backwards so the velocity has no phase lag) and then differentiated by central
differences (model/differentiate.py, applied by model.identification.records.reduce_run).
The filter passes the 0.5-2 Hz excitation and its harmonics unchanged and leaves a
velocity error of about 0.15 % of its amplitude (two counts of noise); this matters
because Q_T rectifies v, so noise left in v biases mean(Q_T) upwards: differenced raw,
the blind check's 83 % reads 42 % (tests/test_etav.py).

Whole cycles after settling (records.settled_window): while a run settles the
accumulator takes in oil that never reaches the motor. Q_m is geometric, so eta_v < 1
holds everything that leaves the piston's flow on its way to the shaft: the motor's
leakage, the oil compressed in the chambers' dead volumes each stroke, the valves'
reverse leakage.

The prediction is the model at the run's conditions (sine, load, accumulator), simulated
from rest until its per-cycle eta_v settles, the same ratio from its own flows.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, cast

import numpy as np

from model.components import cylinder, motor
from model.excitation import Sine
from model.experiment import Experiment
from model.parameters import ParameterSet
from model.solver import simulate
from model.thinning import thinned
from model.vocabulary import SINE_KINDS

if TYPE_CHECKING:
    from model.identification.records import RunRecord

PREDICTION_RATE_HZ = 2_000.0
FIRST_CYCLES = 16
MAX_CYCLES = 64
PREDICTION_TOLERANCE = 1e-3
"""The prediction has settled when eta_v over the third and the last quarter of the
simulated cycles differ by less; it is then eta_v over the second half."""


def theoretical_flow_m3_s(velocity_m_s: np.ndarray, a_cap_m2: float, a_rod_m2: float) -> np.ndarray:
    """Flow the piston drives out of the cylinder (Fig 18): cylinder.swept_flow at each velocity."""
    return cylinder.swept_flow_array(np.asarray(velocity_m_s, dtype=float), a_cap_m2, a_rod_m2)


def motor_flow_m3_s(speed_rad_s: np.ndarray, d_m_m3_rev: float) -> np.ndarray:
    """Geometric motor flow D_m omega / (2 pi) (Eq 17 without leakage)."""
    # Annotated for the compiled right-hand side's scalars; numba compiles it for an array too.
    flow = cast(Callable[[np.ndarray, float], np.ndarray], motor.geometric_flow)
    return flow(np.asarray(speed_rad_s, dtype=float), d_m_m3_rev)


@dataclass(frozen=True)
class VolumetricEfficiency:
    """Fig 18 for one run; per_cycle is eta_v of each settled cycle."""

    run_id: str
    kind: str
    frequency_hz: float
    amplitude_m: float | None
    load_ohm: float | None
    accumulator_l: float | None
    eta_v: float
    per_cycle: np.ndarray = field(repr=False)
    mean_q_theoretical_m3_s: float
    mean_q_motor_m3_s: float
    window_s: tuple[float, float]
    figure: dict = field(repr=False, default_factory=dict)
    """time_s, q_theoretical_m3_s, q_motor_m3_s over the settled cycles, thinned."""


def flow_runs(records: Sequence[RunRecord]) -> list[RunRecord]:
    """Runs of the shock absorber with a displacement, a speed and a frequency."""
    return [r for r in records if r.kind in SINE_KINDS and r.frequency_hz
            and r.has("displacement_m", "speed_rad_s")]


def measured_volumetric_efficiency(record: RunRecord, *, a_cap_m2: float, a_rod_m2: float,
                                   d_m_m3_rev: float) -> VolumetricEfficiency:
    """eta_v of one run from its displacement and speed (Fig 18)."""
    q_t = theoretical_flow_m3_s(record.channels["velocity_m_s"], a_cap_m2, a_rod_m2)
    q_m = motor_flow_m3_s(record.channels["speed_rad_s"], d_m_m3_rev)
    sl = record.settled
    if record.frequency_hz is None:
        raise ValueError(f"run {record.run_id} has no frequency_hz: eta_v is for runs of the shock absorber (flow_runs)")
    return VolumetricEfficiency(
        run_id=record.run_id, kind=record.kind, frequency_hz=record.frequency_hz, amplitude_m=record.amplitude_m,
        load_ohm=record.load_ohm, accumulator_l=record.accumulator_l,
        eta_v=record.mean(q_m) / record.mean(q_t),
        per_cycle=np.array([record.mean(q_m, c) / record.mean(q_t, c) for c in record.cycles()]),
        mean_q_theoretical_m3_s=record.mean(q_t), mean_q_motor_m3_s=record.mean(q_m), window_s=record.window_s,
        figure=thinned({"time_s": record.time_s[sl], "q_theoretical_m3_s": q_t[sl], "q_motor_m3_s": q_m[sl]}),
    )


def predicted_volumetric_efficiency(
    params: ParameterSet, *, frequency_hz: float, amplitude_m: float, load_ohm: float | None, accumulator_l: float,
) -> float:
    """The model's eta_v at these conditions, over the second half of a simulation from
    rest long enough for its last two quarters to agree (at most MAX_CYCLES cycles)."""
    kind = "open_circuit" if load_ohm is None else "sine"
    cycles = FIRST_CYCLES
    while True:
        experiment = Experiment(kind, Sine(frequency_hz, amplitude_m), load_ohm, accumulator_l, cycles / frequency_hz)
        solution = simulate(params, experiment, PREDICTION_RATE_HZ)
        q_t = theoretical_flow_m3_s(solution.channels["velocity_m_s"], params["a_cap_m2"], params["a_rod_m2"])
        q_m = motor_flow_m3_s(solution.channels["speed_rad_s"], params["d_m_m3_rev"])
        n = q_t.size - 1
        third_quarter, last_quarter = _flow_ratio(q_m, q_t, n // 2, 3 * n // 4), _flow_ratio(q_m, q_t, 3 * n // 4, n)
        if abs(third_quarter - last_quarter) < PREDICTION_TOLERANCE or cycles >= MAX_CYCLES:
            return _flow_ratio(q_m, q_t, n // 2, n)
        cycles *= 2


def _flow_ratio(q_motor: np.ndarray, q_theoretical: np.ndarray, start: int, stop: int) -> float:
    """eta_v over samples start:stop (whole cycles, equal weights)."""
    return float(q_motor[start:stop].sum() / q_theoretical[start:stop].sum())


def by_accumulator(rows: Sequence[dict]) -> list[dict]:
    """Fig 19: mean measured and predicted eta_v of the loaded runs at each accumulator
    capacity (open-circuit runs, with eta_v near 1, are left out).

    rows: dicts with load_ohm, accumulator_l, eta_v_measured, eta_v_predicted."""
    groups: dict[float, list[dict]] = {}
    for row in rows:
        if row["load_ohm"] is not None:
            groups.setdefault(row["accumulator_l"], []).append(row)
    return [
        {"accumulator_l": acc, "runs": len(group),
         "eta_v_measured": float(np.mean([g["eta_v_measured"] for g in group])),
         "eta_v_predicted": float(np.mean([g["eta_v_predicted"] for g in group]))}
        for acc, group in sorted(groups.items())
    ]

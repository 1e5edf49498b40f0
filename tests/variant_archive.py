"""Archives recorded by random rig variants, for blind identification tests.

A rig is drawn at random (seeded): daq/sim/variants.py's draw_variant (tank pressure from
an open tank to 3 bar, refill-valve preload, closed-valve leakage, the accumulator's
switch-on, node volume, hose loss on delivery, C_gen, J_t, eta_v), a few per cent of
scatter on k_V, k_T, R_in and C_v, and, where asked, a hidden Coulomb torque and a
rectifier drop (draw_mechanisms). Windage (quadratic_drag) is left out: it is not a
listed cause, and a drag growing with speed goes into C_v's slope whatever the fit
(the diagnosis's job, docs/identification.md).

The runs are recorded through the simulated run writer at the rig's tolerance (RIG_RTOL), not the CAN path (which is too
slow for ten rigs of fourteen runs; tests/test_identify_rig.py covers that path): the
model at the rig's parameters, from rest, every measured channel with 2 counts of noise
and the 14-bit quantisation, a transducer on its rail reading the rail's value, written
by campaign.execution.simulated_run.write_solution with the parameter snapshot removed.
The truth is returned to the test and written nowhere the identification reads.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import h5py
import numpy as np

from campaign.execution.simulated_run import write_solution
from daq.adc import physical_to_counts
from daq.channels import CHANNEL_BY_NAME
from daq.sim.rig import RIG_RTOL
from daq.sim.variants import draw_mechanisms, draw_variant
from model import Experiment, Hold, Sine, load_parameters, simulate

NOISE_COUNTS = 2.0
SCATTER = {"k_v": 0.05, "k_t": 0.05, "r_in_ohm": 0.05, "c_v_nm_s_rad": 0.10}
"""Relative half-width of the uniform scatter around the paper's value."""
UNLISTED = ("quadratic_drag_nm_s2_rad2",)
RPM = 2.0 * math.pi / 60.0
SINE_S = 6.0
OFFLINE_S = 1.5
SINE_RUNS = [  # run id, frequency_hz, amplitude_m, load_ohm (None: open circuit)
    ("sine-05hz-11ohm", 0.5, 0.025, 11.0),
    ("sine-05hz-40ohm", 0.5, 0.025, 40.0),
    ("sine-1hz-11ohm", 1.0, 0.025, 11.0),
    ("sine-1hz-20ohm", 1.0, 0.025, 20.0),
    ("sine-1hz-40ohm", 1.0, 0.025, 40.0),
    ("open-05hz-20mm", 0.5, 0.020, None),
    ("open-1hz-20mm", 1.0, 0.020, None),
    ("open-1hz-25mm", 1.0, 0.025, None),
]
OFFLINE_RUNS = [(f"offline-{rpm}rpm-{load:g}ohm", rpm, load) for rpm in (300, 600, 900) for load in (11.0, 30.0)]
ACCUMULATOR_L = 0.16


def rig_truth(seed: int, mechanisms: tuple[str, ...] = ("shaft_misalignment", "rectifier_drop")) -> dict[str, float]:
    """The sealed truth of one rig: parameter overrides on the paper's set."""
    truth = {k: v for k, v in draw_variant(seed, mechanisms=False).items() if k not in UNLISTED}
    rng = np.random.default_rng([seed, 1066])
    base = load_parameters()
    truth.update({name: base[name] * (1.0 + rng.uniform(-s, s)) for name, s in SCATTER.items()})
    truth.update(draw_mechanisms(seed, mechanisms))
    return truth


def build(folder: Path, seed: int, truth: dict[str, float], unrecorded_s: float = 0.0) -> Path:
    """The archive a rig with these hidden parameters records (built once per folder);
    unrecorded_s: the first seconds of each hydraulic run left out, so that no run is
    recorded from rest and the tank pressure is not determined (model_form.py)."""
    archive = folder / "archive"
    if (folder / "complete").exists():
        return archive
    archive.mkdir(parents=True, exist_ok=True)
    params = load_parameters().with_values(truth, origin="sealed truth")
    rng = np.random.default_rng([seed, 7])
    experiments = {run_id: Experiment("sine" if load else "open_circuit", Sine(f, s), load, ACCUMULATOR_L, SINE_S)
                   for run_id, f, s, load in SINE_RUNS}
    for run_id, rpm, load in OFFLINE_RUNS:
        experiments[run_id] = Experiment("offline_generator", Hold(), load, ACCUMULATOR_L, OFFLINE_S,
                                         drive_speed_rad_s=rpm * RPM)
    for run_id, experiment in experiments.items():
        solution = simulate(params, experiment, rtol=RIG_RTOL)
        first = 0 if experiment.kind == "offline_generator" else round(unrecorded_s * solution.sample_rate_hz)
        channels = {name: _measured(values, name, rng)[first:] for name, values in solution.channels.items()
                    if name in CHANNEL_BY_NAME and np.all(np.isfinite(values))}
        solution = dataclasses.replace(solution, time_s=solution.time_s[first:])
        path = write_solution(archive / f"{run_id}.h5", solution, params, run_id, channels=channels)
        with h5py.File(path, "r+") as h5:
            del h5["snapshots/parameters_toml"]
    (folder / "complete").write_text("")
    return archive


def _measured(values: np.ndarray, name: str, rng: np.random.Generator) -> np.ndarray:
    """Noise of NOISE_COUNTS, then the 14-bit ADC (a rail reads as the rail's value)."""
    channel = CHANNEL_BY_NAME[name]
    step = (channel.high - channel.low) / (2**14 - 1)
    noisy = values + rng.normal(0.0, NOISE_COUNTS * step, values.shape)
    counts = physical_to_counts(noisy[:, None], [channel])[:, 0]
    return channel.low + counts * step

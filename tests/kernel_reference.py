"""The kernel's outputs at fixed random states, for the nominal-reproduces-main test
(tests/test_model_structure.py): evaluate's rates, Jacobian, df/dt and parameter slopes,
and every derived channel, in each configuration the model runs in.

    .venv/bin/python -m tests.kernel_reference   # rewrite tests/data/kernel_reference.npz

Written from main's code (dace2aa) before the structural variants of issue 21 (this file
run with main's model/ on the path); rewrite it only when a change is meant to move the
nominal model.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from model import load_parameters
from model.derived_kernel import N_CHANNELS, derive
from model.system import N_SENSITIVE, N_STATES, build_constants, evaluate

PATH = Path(__file__).parent / "data" / "kernel_reference.npz"
N_SAMPLES = 12

MECHANISMS_ON = {"coulomb_torque_nm": 0.1, "rectifier_drop_v": 1.0, "air_ratio": 0.004, "back_pressure_pa": 1e5,
                 "back_pressure_pa_s_m3": 3e9, "leak_speed_m3_s_pa_rad": 1e-14, "quadratic_drag_nm_s2_rad2": 1e-5,
                 "p_precharge_gauge_pa": 30e5}
READINGS = {"p_cv_refill_pa": 0.0, "precharge_band_below": 0.5, "node_includes_accumulator_liquid": 1.0,
            "hose_loss_on_delivery": 1.0, "return_gauge_pa": 0.0}
CONFIGURATIONS: dict[str, tuple[dict[str, float], float, float | None, float | None]] = {
    "nominal": ({}, 0.32, 20.0, None),
    "small_accumulator": ({}, 0.16, 11.0, None),
    "open_circuit": ({}, 0.5, None, None),
    "offline": ({}, 0.32, 20.0, 60.0),
    "readings": (READINGS, 0.16, 40.0, None),
    "mechanisms": (MECHANISMS_ON, 0.32, 20.0, None),
    "mechanisms_readings": ({**MECHANISMS_ON, **READINGS}, 0.5, 11.0, None),
}
"""Name -> (parameter overrides, accumulator_l, load_ohm, drive speed rad/s)."""


def inputs(seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """N_SAMPLES states (row-major) and excitations: chambers from 0.2 to 60 bar absolute
    (a refilling chamber far below the tank), the accumulator around its pre-charges; in a
    third of them the cap-end valve within 2 kPa of its 0.7 bar cracking (its smooth
    opening) and the rod-end one within 0.5 bar of it."""
    rng = np.random.default_rng(seed)
    p = np.column_stack([rng.uniform(0.2e5, 60e5, N_SAMPLES), rng.uniform(0.2e5, 60e5, N_SAMPLES),
                         rng.uniform(0.5e5, 60e5, N_SAMPLES), rng.uniform(15e5, 45e5, N_SAMPLES)])
    opening = slice(0, N_SAMPLES // 3)
    p[opening, 0] = p[opening, 2] + 0.7e5 + rng.uniform(0.0, 2e3, N_SAMPLES // 3)
    p[opening, 1] = p[opening, 2] + 0.7e5 + rng.uniform(0.0, 0.5e5, N_SAMPLES // 3)
    ys = np.column_stack([np.log(p), rng.uniform(-20.0, 200.0, N_SAMPLES), rng.uniform(-1.0, 8.0, N_SAMPLES)])
    return ys, rng.uniform(-0.03, 0.03, N_SAMPLES), rng.uniform(-0.2, 0.2, N_SAMPLES), rng.uniform(-5, 5, N_SAMPLES)


def kernel_outputs(name: str, extra: dict[str, float] | None = None) -> dict[str, np.ndarray]:
    """One configuration's outputs at its states: f, jac, ft, fc per sample, the channels."""
    overrides, accumulator_l, load_ohm, drive = CONFIGURATIONS[name]
    c = build_constants(load_parameters().with_values({**overrides, **(extra or {})}), accumulator_l, load_ohm, drive)
    ys, xs, vs, acc = inputs(sorted(CONFIGURATIONS).index(name))
    out = {k: np.empty((N_SAMPLES, *shape)) for k, shape in
           (("f", (N_STATES,)), ("jac", (N_STATES, N_STATES)), ("ft", (N_STATES,)), ("fc", (N_SENSITIVE, N_STATES)))}
    for k in range(N_SAMPLES):
        evaluate(ys[k], xs[k], vs[k], acc[k], c, out["f"][k], out["jac"][k], out["ft"][k], out["fc"][k])
    channels = np.empty((N_CHANNELS, N_SAMPLES))
    derive(ys, xs, vs, c, channels)
    out["channels"] = channels
    return out


def write() -> None:
    arrays = {f"{name}/{key}": value for name in CONFIGURATIONS for key, value in kernel_outputs(name).items()}
    PATH.parent.mkdir(exist_ok=True)
    np.savez(PATH, **arrays)


if __name__ == "__main__":
    write()

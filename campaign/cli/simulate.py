"""`regen simulate`: one run of the model from rest, summarised (and written as a run file)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from campaign.cli.common import (
    check_output_file,
    console,
    fail,
    json_to_stdout,
    parameters_from_cli,
    require_free_space,
    write_json,
)

if TYPE_CHECKING:
    from rich.table import Table

    from model import Experiment
    from model.parameters import ParameterSet
    from model.streaming import StreamedRun


KIND_ALIASES = {"open-circuit": "open_circuit", "offline": "offline_generator", "offline-generator": "offline_generator"}


def canonical_kind(value: str) -> str:
    """``--kind``: a run kind but displacement (that needs a measured series); the older
    spellings (open-circuit, offline) are accepted."""
    from model.vocabulary import RUN_KINDS

    kinds = [k for k in RUN_KINDS if k != "displacement"]
    kind = KIND_ALIASES.get(value, value)
    if kind not in kinds:
        raise typer.BadParameter(f"{value!r} is not a kind; give one of {', '.join(kinds)}")
    return kind


def simulate_command(
    kind: Annotated[str, typer.Option(
        callback=canonical_kind, metavar="KIND",
        help="sine | open_circuit | offline_generator (the generator alone on the drive) | road")] = "sine",
    frequency_hz: Annotated[float, typer.Option(help="sine excitation frequency")] = 1.0,
    amplitude_m: Annotated[float, typer.Option(help="sine excitation amplitude S, metres")] = 0.025,
    amplitude_mm: Annotated[float | None, typer.Option(hidden=True, help="the amplitude in mm (old spelling)")] = None,
    load_ohm: Annotated[float, typer.Option(help="load resistance R_L")] = 20.0,
    accumulator_l: Annotated[float, typer.Option(help="accumulator capacity V_c")] = 0.32,
    drive_speed_rpm: Annotated[float, typer.Option(
        "--drive-speed-rpm", "--speed-rpm", help="drive speed, offline_generator runs")] = 600.0,
    duration_s: Annotated[float, typer.Option(help="simulated time from rest")] = 20.0,
    road_class: Annotated[str, typer.Option(help="ISO 8608 road class A-F (road runs)")] = "C",
    vehicle_speed_m_s: Annotated[float, typer.Option(help="vehicle speed over the road (road runs)")] = 20.0,
    seed: Annotated[int, typer.Option(help="road profile seed (road runs)")] = 0,
    sample_rate_hz: Annotated[float, typer.Option(help="output sample rate")] = 10_000.0,
    params: Annotated[Path | None, typer.Option("--params", metavar="FILE.toml", help="parameter file")] = None,
    set_: Annotated[list[str] | None, typer.Option("--set", help="override a parameter: NAME=VALUE (repeatable)")] = None,
    out: Annotated[Path | None, typer.Option(metavar="FILE.h5", help="write the run as an HDF5 run file")] = None,
    json_out: Annotated[Path | None, typer.Option("--json", metavar="FILE", help="write the summary as JSON (- = stdout)")] = None,
) -> None:
    """Simulate one run of the rig from rest and summarise its last whole cycles."""
    check_output_file(out)
    check_output_file(json_out, "--json")
    if not (math.isfinite(sample_rate_hz) and sample_rate_hz > 0):
        fail(f"--sample-rate-hz {sample_rate_hz:g}: give a positive rate in Hz, e.g. --sample-rate-hz 10000")
    json_to_stdout(json_out)
    if amplitude_mm is not None:
        amplitude_m = amplitude_mm / 1e3
    if out is not None and out.suffix != ".h5":
        fail(f"--out {out}: a run file ends in .h5, e.g. --out run.h5")
    parameter_set = parameters_from_cli(params, set_ or [])
    try:
        experiment = experiment_from_cli(kind, frequency_hz, amplitude_m, load_ohm, accumulator_l,
                                         drive_speed_rpm, duration_s, road_class, vehicle_speed_m_s, seed)
    except ValueError as exc:
        fail(str(exc))
    if out is not None:
        from daq.atomic import run_file_bytes
        from daq.channels import CHANNEL_NAMES

        require_free_space(out.parent, run_file_bytes(duration_s * sample_rate_hz, len(CHANNEL_NAMES)))
    run = _simulate_streamed(parameter_set, experiment, sample_rate_hz, out)
    summary = run.summary
    console.print(summary_table(summary, f"{experiment.kind}: {_describe(run.conditions)}"))
    if experiment.kind != "offline_generator":
        console.print(losses_table(summary["energy_audit"]))
    if json_out is not None:
        write_json(json_out, {"conditions": run.conditions, **summary, "cycles": run.cycles, "solver": run.stats})
    if out is not None:
        console.print(f"run written to {out}", markup=False)


def experiment_from_cli(kind: str, frequency_hz: float, amplitude_m: float, load_ohm: float,
                        accumulator_l: float, drive_speed_rpm: float, duration_s: float,
                        road_class: str, vehicle_speed_m_s: float, seed: int) -> Experiment:
    from model import Experiment, Hold, RoadProfile, Sine
    from model.units import rpm_to_rad_s

    if kind == "sine":
        return Experiment("sine", Sine(frequency_hz, amplitude_m), load_ohm, accumulator_l, duration_s)
    if kind == "open_circuit":
        return Experiment("open_circuit", Sine(frequency_hz, amplitude_m), None, accumulator_l, duration_s)
    if kind == "offline_generator":
        return Experiment("offline_generator", Hold(), load_ohm, accumulator_l, duration_s,
                          drive_speed_rad_s=rpm_to_rad_s(drive_speed_rpm))
    return Experiment("road", RoadProfile(road_class, vehicle_speed_m_s, seed), load_ohm, accumulator_l, duration_s)


def _simulate_streamed(params: ParameterSet, experiment: Experiment, sample_rate_hz: float,
                       out: Path | None) -> StreamedRun:
    """The run block by block (model/streaming.py: memory bounded whatever its duration),
    each block into the run file at out as it comes, if given."""
    from model.solver import conditions_of
    from model.streaming import simulate_streamed

    if out is None:
        return simulate_streamed(params, experiment, lambda channels: None, sample_rate_hz)
    from campaign.execution.simulated_run import RunFileStream

    with RunFileStream(out, params, conditions_of(experiment), sample_rate_hz) as stream:
        return simulate_streamed(params, experiment, stream, sample_rate_hz)


def _describe(conditions: dict) -> str:
    parts = []
    for key, fmt in (("frequency_hz", "{:g} Hz"), ("amplitude_m", "{:g} m"), ("road_class", "class {}"),
                     ("load_ohm", "{:g} ohm"), ("accumulator_l", "{:g} L"), ("drive_speed_rad_s", "{:.1f} rad/s")):
        if conditions.get(key) is not None:
            parts.append(fmt.format(conditions[key]))
    return ", ".join(parts)


SUMMARY_ROWS = {
    "mean_power_w": "mean regenerated power",
    "mean_power_in_w": "mean input power",
    "efficiency": "efficiency eta_reg",
    "eta_cap": "captured-power efficiency eta_cap",
    "eta_m": "motor mechanical efficiency eta_m",
    "eta_v": "volumetric efficiency eta_v (Fig 18)",
    "mean_p_line_pa": "mean line pressure",
    "mean_p_motor_pa": "mean motor inlet pressure",
    "mean_speed_rad_s": "mean shaft speed",
    "peak_speed_rad_s": "peak shaft speed",
    "mean_voltage_v": "mean load voltage",
    "peak_current_a": "peak current",
    "peak_force_compression_n": "peak force, compression",
    "peak_force_extension_n": "peak force, extension",
    "mean_torque_nm": "mean generator torque",
    "energy_balance_error": "energy balance error",
}
"""The summary's quantities simulate prints, each in the unit its name ends in."""


RATIOS = ("efficiency", "eta_cap", "eta_m", "eta_v", "energy_balance_error")
"""The summary's ratios, shown in percent."""


def summary_table(summary: dict, title: str) -> Table:
    import numpy as np
    from rich.table import Table

    from model.vocabulary import PERCENT, unit_of

    table = Table(title=title)
    table.add_column("quantity")
    table.add_column("value", justify="right")
    table.add_column("unit")
    for key, label in SUMMARY_ROWS.items():
        value = summary.get(key)
        if value is not None and np.isfinite(value):
            unit = PERCENT if key in RATIOS else unit_of(key)
            table.add_row(label, f"{value * unit.per_si:,.4g}", unit.unit)
    return table


def losses_table(audit: dict) -> Table:
    from rich.table import Table

    table = Table(title="energy audit over the summary window")
    table.add_column("term")
    table.add_column("energy (J)", justify="right")
    table.add_column("share of input", justify="right")
    w_in = audit["input_j"]
    rows = [("input work", w_in), ("regenerated", audit["regenerated_j"])]
    rows += [(k.removesuffix("_j").replace("_", " "), v) for k, v in audit["losses"].items() if abs(v) > 1e-9]
    rows += [("stored: " + k.removesuffix("_j"), v) for k, v in audit["stored"].items()]
    rows.append(("residual", audit["residual_j"]))
    for label, value in rows:
        table.add_row(label, f"{value:,.3f}", f"{100 * value / w_in:.3f} %" if w_in else "")
    return table


def register(app: typer.Typer) -> None:
    app.command("simulate")(simulate_command)

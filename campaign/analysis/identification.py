"""The archive side of identification (model/identification) and of Fig 18 (model/etav.py).

An archive is read one run at a time: each run's channels are read, reduced to a
RunRecord (filtered, at 200 Hz: about 50 times smaller than the run) and released, so
the memory held is that of one run plus the reduced records. Only complete runs of the
kinds the paper's Sections 4-5 use are read; every other run is listed as skipped, with
the reason. A run with gaps (missing samples) or sensor dropouts (NaN) contributes its
longest stretch of consecutive, finite samples.
"""

from __future__ import annotations

import math
import os
from collections.abc import Collection, Sequence
from dataclasses import dataclass, replace

import numpy as np

from campaign.analysis.usable import Unusable, damaged
from daq.archive import Archive, DamagedRun
from daq.runfile import RunFile, RunFileError
from model.comparison.measured_run import longest_clean_stretch
from model.etav import (
    by_accumulator,
    flow_runs,
    measured_volumetric_efficiency,
    predicted_volumetric_efficiency,
)
from model.identification import Identification, IdentificationError, RunRecord, identify, reduce_run
from model.identification.records import EDGE_S, known
from model.identification.return_pressure import rest_reading
from model.parameters import ParameterSet
from model.progress import Progress, Stages, counted, stage
from model.units import rpm_to_rad_s
from model.vocabulary import CAMPAIGN_RUN_KINDS, SINE_KINDS

IDENTIFICATION_CHANNELS = ("displacement_m", "force_n", "p_cap_pa", "p_rod_pa", "p_acc_pa", "p_motor_pa", "speed_rad_s",
                           "voltage_v", "current_a", "torque_nm")
ETAV_CHANNELS = ("displacement_m", "speed_rad_s")
MIN_DURATION_S = 1.0 + 2 * EDGE_S
READING, IDENTIFYING = "reading runs", "identifying (Section 4)"
"""The stages of identify_archive, as a progress display names them."""


@dataclass(frozen=True)
class ArchiveIdentification:
    archive: str
    identification: Identification
    records: list[RunRecord]
    skipped: list[Unusable]


def read_records(root: str | os.PathLike, channels: Sequence[str] = IDENTIFICATION_CHANNELS,
                 kinds: Sequence[str] = CAMPAIGN_RUN_KINDS, progress: Progress | None = None,
                 ) -> tuple[list[RunRecord], list[Unusable]]:
    """Every usable run of the archive reduced, and the runs left out with the reason
    (offline runs, which have no shock absorber, are left out silently where not asked for);
    progress counts the run files."""
    records, skipped = [], []
    archive = Archive(root)
    for run in counted(archive.scan(), len(archive.paths()), progress):
        if isinstance(run, DamagedRun):
            skipped.append(damaged(run))
            continue
        reason = _unusable(run, kinds)
        if reason and not (run.kind == "offline_generator" and run.kind not in kinds):
            skipped.append(Unusable(run.run_id, str(run.path), reason))
        if reason:
            continue
        try:
            record = _reduced(run, [name for name in channels if name in run.channel_info])
        except RunFileError as exc:
            record = f"damaged: {exc}"
        if isinstance(record, str):
            skipped.append(Unusable(run.run_id, str(run.path), record))
        else:
            records.append(record)
    return records, skipped


def read_rest_readings(root: str | os.PathLike, run_ids: Collection[str] | None = None) -> dict[str, dict[str, float]]:
    """Each complete hydraulic run's rest window (recorded at rest before its motion, the
    run file's /rest) as its reading (each channel's mean), by run id; only `run_ids`, if
    given. A run whose record window identification cannot use still gives its reading."""
    readings = {}
    for run in Archive(root).scan():
        if isinstance(run, DamagedRun) or run.kind not in SINE_KINDS or run.state != "complete":
            continue  # a damaged file: read_records lists it
        if run_ids is not None and run.run_id not in run_ids:
            continue
        try:
            rest = run.rest()
        except RunFileError:
            continue
        if rest is not None:
            readings[run.run_id] = rest_reading(rest.channels)
    return readings


def identify_archive(root: str | os.PathLike, params: ParameterSet, stages: Stages | None = None,
                     model_form: bool = False) -> ArchiveIdentification:
    """The paper's Section 4 over an archive (with its runs' rest windows); params gives
    the fixed parameters; stages shows the runs read, then the identification's steps;
    model_form: the model-form intervals too (regen identify; model_form.py)."""
    records, skipped = read_records(root, progress=stage(stages, READING))
    try:
        identification = identify(records, params, read_rest_readings(root), stage(stages, IDENTIFYING), model_form)
    except IdentificationError as exc:
        left_out = "".join(f"\n  skipped {s.run_id}: {s.reason}" for s in skipped)
        raise IdentificationError(f"{exc}{left_out}") from None
    return ArchiveIdentification(str(root), identification, records, skipped)


def identified_parameters(base: ParameterSet, result: ArchiveIdentification) -> ParameterSet:
    """base with the identified values (online, the return pressure where the runs
    determine it, and C_gen from the offline runs), each with its source and interval;
    an estimate on its parameter's bound says so in its source. Always a valid set: every
    estimate lies within its parameter's range."""
    ident = result.identification
    chosen = {**ident.online, "c_gen_nm_s_rad": ident.offline["c_gen_nm_s_rad"]}
    methods = {name: ident.method_of(name).method for name in ident.online}
    methods["c_gen_nm_s_rad"] = ident.offline.method
    params = base
    for name, estimate in chosen.items():
        lo, hi = estimate.ci95
        origin = f"identified from {result.archive} by regen identify ({methods[name]}), 95 % CI [{lo:.6g}, {hi:.6g}]"
        if name in ident.model_form and ident.model_form[name] != estimate.ci95:
            origin += ", model-form 95 % CI [{:.6g}, {:.6g}]".format(*ident.model_form[name])
        if estimate.at_bound:
            origin += f"; on its {estimate.at_bound} bound"
        params = params.with_values({name: estimate.value}, origin=origin)
    updated = {name: replace(params.parameters[name], status="identified") for name in chosen}
    return ParameterSet("identified", {**params.parameters, **updated})


def identification_json(result: ArchiveIdentification) -> dict:
    ident = result.identification
    friction = ident.fits["fit_viscous_friction_open_circuit"].figure

    def described(name: str, e) -> dict:
        fit = ident.method_of(name)
        return {**e.as_dict(), "ci95_model_form": list(ident.model_form.get(name, e.ci95)), "method": fit.method,
                "runs_used": list(fit.runs_used)}

    return {
        "archive": result.archive,
        **{name: described(name, e) for name, e in ident.online.items()},
        "runs_used": ident.runs_used,
        "c_v_speed_range_rpm": list(friction["speed_range_rpm"]),
        "evidence": {name: described(name, e) for name, e in ident.evidence.items()},
        "open": {name: v.as_dict() for name, v in ident.open.items()},
        "model_form_readings": list(ident.readings),
        "offline": {**{name: e.as_dict() for name, e in ident.offline.estimates.items()},
                    "evidence": {name: e.as_dict() for name, e in ident.offline.evidence.items()},
                    "runs_used": list(ident.offline.runs_used)},
        "runs": [e.as_dict() for e in ident.runs],
        "skipped": [vars(s) for s in result.skipped],
    }


def etav_archive(root: str | os.PathLike, params: ParameterSet) -> tuple[list[dict], list[dict], list[Unusable]]:
    """Fig 18 per run (measured beside predicted by params), Fig 19 by accumulator, and
    the runs left out."""
    records, skipped = read_records(root, ETAV_CHANNELS, SINE_KINDS)
    runs = flow_runs(records)
    skipped += [Unusable(r.run_id, "", "no displacement_m channel: Fig 18 needs it") for r in records
                if "displacement_m" not in r.channels]
    geometry = {"a_cap_m2": params["a_cap_m2"], "a_rod_m2": params["a_rod_m2"], "d_m_m3_rev": params["d_m_m3_rev"]}
    predictions: dict[tuple, float] = {}
    rows = []
    for r in runs:
        measured = measured_volumetric_efficiency(r, **geometry)
        key = (r.frequency_hz, r.amplitude_m, r.load_ohm, r.accumulator_l)
        if key not in predictions:
            predictions[key] = predicted_volumetric_efficiency(
                params, frequency_hz=known(r.frequency_hz, "frequency_hz", r),
                amplitude_m=known(r.amplitude_m, "amplitude_m", r), load_ohm=r.load_ohm,
                accumulator_l=known(r.accumulator_l, "accumulator_l", r))
        rows.append({
            "run_id": r.run_id, "kind": r.kind, "frequency_hz": r.frequency_hz, "amplitude_m": r.amplitude_m,
            "load_ohm": r.load_ohm, "accumulator_l": r.accumulator_l, "eta_v_measured": measured.eta_v,
            "eta_v_predicted": predictions[key], "window_s": list(measured.window_s),
            "eta_v_per_cycle": measured.per_cycle.tolist(),
        })
    return rows, by_accumulator(rows), skipped


def _unusable(run: RunFile, kinds: Sequence[str]) -> str:
    if run.kind not in kinds:
        return f"kind {run.kind} is not used here (only {', '.join(kinds)})"
    if run.state != "complete":
        return f"run is {run.state}, not complete"
    if "speed_rad_s" not in run.channel_info:
        return "no speed_rad_s channel"
    if run.kind != "offline_generator" and not (run.conditions.get("frequency_hz") and run.conditions.get("amplitude_m")):
        return "no frequency_hz or amplitude_m in its conditions"
    return ""


def _reduced(run: RunFile, names: list[str]) -> RunRecord | str:
    """The run's longest clean stretch, reduced; or why it cannot be."""
    seq = run.seq()
    data = {name: run.channel(name) for name in names}
    lo, hi = longest_clean_stretch(seq, data)
    if (hi - lo) / run.sample_rate_hz < MIN_DURATION_S:
        return f"shorter than {MIN_DURATION_S:g} s of consecutive, finite samples"
    c = run.condition
    rpm = c("drive_speed_rpm")
    try:
        return reduce_run(
            run.run_id, run.kind, run.sample_rate_hz, {name: values[lo:hi] for name, values in data.items()},
            on_rail=_on_rail(run, data)[lo:hi],
            t0_s=run.t0_s + float(seq[lo]) / run.sample_rate_hz, load_ohm=c("load_ohm"),
            frequency_hz=c("frequency_hz"), amplitude_m=c("amplitude_m"),
            accumulator_l=c("accumulator_l"), drive_speed_rad_s=None if rpm is None else rpm_to_rad_s(rpm),
        )
    except ValueError as exc:  # too short for a whole cycle, or sampled too slowly for the filter
        return str(exc)


def _on_rail(run: RunFile, data: dict[str, np.ndarray]) -> np.ndarray:
    """The samples where any channel reads at or beyond its transducer's range (a rail:
    the value is only known to lie there or beyond; daq/adc.py)."""
    mask = np.zeros(len(next(iter(data.values()))), bool) if data else np.zeros(0, bool)
    for name, values in data.items():
        info = run.channel_info[name]
        gain, offset = (1.0, 0.0) if math.isnan(info.gain) else (info.gain, info.offset)
        low, high = sorted((offset + gain * info.range_low, offset + gain * info.range_high))
        mask |= (values <= low) | (values >= high)
    return mask

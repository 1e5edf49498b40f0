"""`regen diagnose`: where the simulation departs from the rig, the cause, the extended
model and its gain on held-out runs (issue 6; model/diagnosis/).

`--propose NEXT.toml [--budget-min 30]` also writes the next campaign, the runs that best
separate the rival explanations the diagnosis leaves (issue 22; model/design/); with a saved
diagnosis JSON in place of the archive folder, it proposes from that without diagnosing.

Exit codes: 0 written; 2 bad input (not a folder, no usable run, a bad hold-out or
parameter file, no Dask scheduler at the address, a diagnosis JSON without rivals or an
archive without its campaign file to propose from), nothing written.
"""

from __future__ import annotations

import math
import time
from dataclasses import replace
from pathlib import Path
from typing import Annotated

import typer

from campaign.cli.common import check_output_file, check_output_folder, console, fail, json_to_stdout, write_json

EXTENDED_NAME = "extended_parameters.toml"


def register(app: typer.Typer) -> None:
    app.command("diagnose")(diagnose_command)


def diagnose_command(
    archive: Annotated[Path, typer.Argument(help="Archive folder of run files (or, with --propose, a saved diagnosis JSON).")],
    json_out: Annotated[Path | None, typer.Option(
        "--json", metavar="FILE", help="Write the diagnosis here (issue 6's JSON; - = stdout). Required with an archive.")] = None,
    report: Annotated[Path | None, typer.Option(
        "--report", metavar="FOLDER", help="Folder for diagnosis.html and the figures (PNG).")] = None,
    scheduler: Annotated[str | None, typer.Option(
        "--scheduler", help="Dask scheduler address (tcp://HOST:PORT); default: local processes.")] = None,
    workers: Annotated[int | None, typer.Option(
        "--workers", min=1, help="Local worker processes (default: one per core; 1: this process).")] = None,
    train_fraction: Annotated[float, typer.Option(
        "--train-fraction", help="Share of runs that calibrate and fit; whole conditions are held out.")] = 0.7,
    hold_out: Annotated[str | None, typer.Option(
        "--hold-out", help="Hold out one condition's levels, e.g. load_ohm=30 or accumulator_l=0.5,0.75 "
                           "(load_ohm=open: the open-circuit runs).")] = None,
    params: Annotated[Path | None, typer.Option(
        "--params", metavar="FILE.toml", help="Parameter set to start from (default: the paper's).")] = None,
    identify: Annotated[bool, typer.Option(
        "--identify/--no-identify", help="Re-identify the nominal parameters on the training runs (where they allow).")] = True,
    out_params: Annotated[Path | None, typer.Option(
        "--out-params", metavar="FILE.toml", help=f"Where to write the extended parameter set (default: REPORT/{EXTENDED_NAME}, "
                             "or beside the JSON).")] = None,
    max_causes: Annotated[int, typer.Option("--max-causes", min=1, help="Causes forward selection may combine.")] = 2,
    propose: Annotated[Path | None, typer.Option(
        "--propose", metavar="NEXT.toml", help="Write the next campaign: the runs that separate the rivals left.")] = None,
    budget_min: Annotated[float, typer.Option(
        "--budget-min", min=0.1, help="Time budget of the proposed campaign (runs and manual steps), minutes.")] = 30.0,
) -> None:
    """Diagnose the model against an archive: name the cause, extend the model, measure the gain."""
    check_output_file(propose, "--propose")
    if archive.suffix == ".json":
        if not archive.is_file():
            fail(f"{archive}: no such diagnosis JSON; give the file regen diagnose --json wrote, or an archive folder")
        if propose is None:
            fail(f"{archive} is a diagnosis JSON: give --propose NEXT.toml to design the next campaign from it")
        _propose_from_json(archive, propose, budget_min, params)
        return
    if json_out is None:
        fail("give --json FILE (- = stdout) for the diagnosis")
    check_output_file(json_out, "--json")
    check_output_file(out_params, "--out-params")
    if report is not None:
        check_output_folder(report, "--report")
    json_to_stdout(json_out)
    if str(json_out) == "-" and report is None and out_params is None:
        fail("--json - leaves no folder for the extended parameter set: give --report FOLDER or --out-params FILE.toml")
    if not archive.is_dir():
        fail(f"archive {archive} is not a folder: give the folder that holds the run files")
    from campaign.analysis.calibration import calibrate_nominal  # the model and numba: after the cheap checks
    from campaign.analysis.diagnosis import read_archive
    from campaign.cli.progress import progress_bars
    from model import load_parameters
    from model.diagnosis import Settings, SplitError, diagnose
    from model.diagnosis.split import split_runs
    from model.executor import executor_for
    from model.parameters import ParameterError

    clock = time.perf_counter()
    with progress_bars() as stages:
        runs, aside = read_archive(archive, stages("reading runs"))
        if not runs:
            reasons = "; ".join(f"{a.run_id}: {a.reason}" for a in aside) or "no run files"
            fail(f"archive {archive} has no run the diagnosis can use ({reasons})")
        try:
            base = load_parameters(params)
            settings = Settings(train_fraction=train_fraction, hold_out=_hold_out(hold_out), max_causes=max_causes)
            split = split_runs(runs, settings.train_fraction, settings.hold_out)
        except (ParameterError, SplitError) as exc:
            fail(str(exc) + "".join(f"\n  set aside {a.run_id}: {a.reason}" for a in aside))
        for a in aside:
            console.print(f"set aside {a.run_id}: {a.reason}", highlight=False)
        wall_s = {"reading": time.perf_counter() - clock}
        nominal = calibrate_nominal(archive, split.train, base, identify, stages)
        wall_s["identification"] = time.perf_counter() - clock - sum(wall_s.values())
        settings = replace(settings, identified=nominal.identified)
        try:
            with executor_for(scheduler, workers) as executor:
                fits = stages(f"fitting candidate models on {executor.description}")
                diagnosis = diagnose(runs, nominal.params, executor, settings, split, fits)
                where = executor.description
        except ConnectionError as exc:
            fail(str(exc))
    extended_path = out_params or (report / EXTENDED_NAME if report else json_out.with_suffix(".extended.toml"))
    wall_s.update(diagnosis.phases_s)
    payload = {**diagnosis.to_json(), "wall_time_s": wall_s, "nominal": {"source": nominal.source},
               "archive": str(archive.resolve()),
               "extended_parameters": str(extended_path), "executor": where,
               "set_aside": [{"run_id": a.run_id, "reason": a.reason} for a in aside]}
    _write_extended(extended_path, diagnosis, archive)
    if report:
        from campaign.report.diagnosis import write_report

        with progress_bars() as stages:
            started = time.perf_counter()
            html = write_report(report, diagnosis, runs, payload, nominal.source, stages("drawing the report"))
            wall_s["report"] = time.perf_counter() - started
        console.print(f"wrote {html}", highlight=False)
    write_json(json_out, payload)
    _print_summary(payload)
    console.print(f"wrote {extended_path}", highlight=False, markup=False)
    if propose is not None:
        _write_proposal(payload, archive, propose, budget_min, params)


def _propose_from_json(path: Path, propose: Path, budget_min: float, params: Path | None) -> None:
    import json

    try:
        payload = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        fail(f"{path}: not a readable diagnosis JSON ({exc}); give the file regen diagnose --json wrote")
    if "archive" not in payload:
        fail(f"{path} does not say which archive it diagnosed (written before issue 22): run regen diagnose again")
    _write_proposal(payload, Path(payload["archive"]), propose, budget_min, params)


def _write_proposal(payload: dict, archive: Path, propose: Path, budget_min: float, params: Path | None) -> None:
    from campaign.analysis.proposal import ProposalError, next_campaign
    from campaign.planning.fields import CampaignError
    from campaign.planning.proposal_file import write_campaign
    from model import load_parameters
    from model.parameters import ParameterError

    try:
        nxt = next_campaign(payload, archive, load_parameters(params), load_parameters(), budget_min)
    except (ProposalError, CampaignError, ParameterError) as exc:
        fail(str(exc))
    _print_proposal(nxt)
    if not nxt.proposal.runs:
        console.print(f"no run is proposed: nothing written to {propose}", highlight=False, markup=False)
        return
    write_campaign(propose, nxt.campaign, f"Proposed by regen diagnose --propose from {archive}\n"
                                          f"rivals: {', '.join(nxt.rivals)}; budget {budget_min:g} min, "
                                          f"cost {nxt.proposal.cost_s / 60:.1f} min")
    console.print(f"wrote {propose}", highlight=False, markup=False)


def _print_proposal(nxt) -> None:
    from rich.table import Table

    from campaign.planning.proposal_file import why

    p = nxt.proposal
    console.print(f"next campaign: {len(p.runs)} run(s) of {p.candidates} feasible candidates, "
                  f"{p.cost_s / 60:.1f} of {p.budget.budget_s / 60:g} min", highlight=False, markup=False)
    table = Table(title="proposed runs")
    for col in ("run", "why"):
        table.add_column(col)
    for r in p.runs:
        table.add_row(r.run.label(), why(r))
    console.print(table)
    if p.unpropagated:
        console.print("uncertainty not propagated (no analytic slope): " + ", ".join(p.unpropagated),
                      highlight=False, markup=False)
    for v in p.pairs:
        a, b = v.pair
        if v.separated:
            line = f"{a} vs {b}: separated, {v.design:.1f} noise units"
        elif v.separable:
            line = (f"{a} vs {b}: not separated within the budget ({v.design:.1f} noise units; the feasible grid "
                    f"reaches {v.feasible:.1f}): raise --budget-min")
        else:
            line = f"{a} vs {b}: no separating design with the rig's sensors and limits ({v.feasible:.1f} noise units at most)"
            if v.sensor is not None:
                verdict = "would separate them" if v.sensor.separates else "would come nearest"
                line += (f"; {v.sensor.sensor.description} {verdict} ({v.sensor.separation:.1f} noise units on "
                         f"{v.sensor.run.label()})")
        console.print(line, highlight=False, markup=False)


def _hold_out(text: str | None) -> dict[str, list[float | None]] | None:
    """'load_ohm=30,40' -> {'load_ohm': [30.0, 40.0]}; 'open' is the open circuit."""
    from model.diagnosis import SplitError

    if not text:
        return None
    name, sep, values = text.partition("=")
    if not sep or not values.strip():
        raise SplitError(f"--hold-out {text!r}: expected NAME=VALUE[,VALUE...], e.g. --hold-out load_ohm=30")
    levels: list[float | None] = []
    for v in values.split(","):
        v = v.strip()
        if v == "open":
            levels.append(None)
            continue
        try:
            levels.append(float(v))
        except ValueError:
            raise SplitError(f"--hold-out {text!r}: {v!r} is not a number; e.g. --hold-out load_ohm=30") from None
    return {name.strip(): levels}


def _write_extended(path: Path, diagnosis, archive: Path) -> None:
    from daq.atomic import write_atomic

    causes = ", ".join(diagnosis.extension.mechanisms) or "none (no finding: the nominal set)"
    skews = diagnosis.extension.skews_s()
    title = (f"Parameter set extended by regen diagnose from {archive}\nextensions: {causes}"
             + (f"\nmeasurement skews (not model parameters; applied when comparing): {skews}" if skews else ""))
    path.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(path, diagnosis.extended.to_toml(title))


def _print_summary(payload: dict) -> None:
    from rich.table import Table

    console.print(payload["summary"], highlight=False)
    errors = Table(title="held-out error (RMS over the held-out runs)")
    for col in ("channel", "nominal, x noise", "nominal", "final, x noise", "final"):
        errors.add_column(col)
    nominal, final = payload["model_error"]["nominal"]["channels"], payload["model_error"]["final"]["channels"]
    for c, e in nominal.items():
        errors.add_row(c, f"{e['noise_multiple']:.1f}", e["rms_error"], f"{final[c]['noise_multiple']:.1f}",
                       final[c]["rms_error"])
    console.print(errors)
    table = Table(title="findings (held-out NRMSE of the most affected channel)")
    for col in ("cause", "balance", "term", "parameters", "channel", "before", "after"):
        table.add_column(col)
    for f in payload["findings"]:
        gain = f["gain"]
        channel = max(gain, key=lambda c: gain[c]["nrmse_before"]) if gain else ""
        before = f"{gain[channel]['nrmse_before']:.4f}" if gain else "-"
        after = f"{gain[channel]['nrmse_after']:.4f}" if gain else "-"
        values = ", ".join(f"{k}={v:.4g}" for k, v in f["parameters"].items() if math.isfinite(v))
        table.add_row(f["cause"], f["balance"], f["term"], values, channel, before, after)
    console.print(table)




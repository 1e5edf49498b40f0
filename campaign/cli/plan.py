"""`regen plan`: a campaign's plan before it runs, with the model's predicted peaks.

Exit codes: 0 fine; 2 a bad campaign file or parameter file (the message names
the field and the fix); 3 the plan is refused because runs are predicted to exceed a rig
limit (each listed with the predicted value and the limit).
"""

from __future__ import annotations

from datetime import datetime, timedelta
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from campaign.cli.common import ExitCode, check_output_file, console, fail, json_to_stdout, write_json

if TYPE_CHECKING:
    from rich.table import Table
    from rich.text import Text

    from campaign.planning.plan import Plan, Run


def plan_command(
    file: Annotated[Path, typer.Argument(help="Campaign TOML file, e.g. campaigns/quick.toml.")],
    json_path: Annotated[
        Path | None, typer.Option("--json", metavar="FILE",
                                  help="Write the plan as JSON (runs with run_id, kind, conditions; - = stdout).")
    ] = None,
    params: Annotated[
        Path | None, typer.Option("--params", metavar="FILE.toml",
                                  help="Parameter set for the predictions (default: the paper's).")
    ] = None,
) -> None:
    """Show the expanded, ordered run list with the model's predicted peaks; refuse unsafe runs."""
    check_output_file(json_path, "--json")
    from campaign.planning.plan import PlanError

    json_to_stdout(json_path)
    plan = make_plan(file, params)
    console.print(plan_table(plan))
    for number, step in enumerate(plan.manual_steps, start=1):
        console.print(f"manual step {number} ({step.step_id}): {step.instruction}", markup=False, highlight=False)
    console.print(plan_totals(plan), highlight=False)
    if plan.violations:
        fail(f"{PlanError(plan.violations)}\n  nothing was written", ExitCode.REFUSED)
    if json_path is not None:
        write_json(json_path, plan.as_json())


def make_plan(file: Path, params_path: Path | None) -> Plan:
    from campaign.planning.spec import CampaignError, load_campaign

    try:
        campaign = load_campaign(file)
    except CampaignError as exc:
        fail(str(exc))
    # The model (numba-compiled) is imported only once the campaign file is known to be good.
    from campaign.planning.plan import build_plan
    from campaign.planning.predict import Predictor
    from model.parameters import ParameterError, load_parameters

    try:
        params = load_parameters(params_path)
    except ParameterError as exc:
        fail(str(exc))
    with console.status("predicting each condition with the model..."):
        return build_plan(campaign, Predictor(params))


def conditions_text(run: Run) -> str:
    c = run.conditions
    parts = [
        f"{c.frequency_hz:g} Hz" if c.frequency_hz is not None else "",
        f"{c.amplitude_m * 1e3:g} mm" if c.amplitude_m is not None else "",
        f"{c.drive_speed_rpm:g} rpm" if c.drive_speed_rpm is not None else "",
        f"{c.load_ohm:g} Ω" if c.load_ohm is not None else "open",
        f"{c.accumulator_l:g} L" if c.accumulator_l is not None else "",
    ]
    return "  ".join(filter(None, parts))


def plan_table(plan: Plan) -> Table:
    from rich.table import Table
    from rich.text import Text

    from campaign.planning.plan import RUN_ID_PREFIX, ManualStep

    table = Table(title=Text(f"{plan.campaign.name}: {plan.campaign.description}"), title_justify="left")
    for header in ("#", "run id", "kind", "conditions"):
        table.add_column(header, no_wrap=True)
    for header in ("p [bar]", "ω [rad/s]", "I [A]", "F [kN]", "t [s]"):
        table.add_column(Text(header), justify="right", no_wrap=True)
    number = 0
    for entry in plan.entries:
        if isinstance(entry, ManualStep):
            table.add_row(
                "",
                Text(entry.step_id, style="bold yellow"),
                Text("manual", style="bold yellow"),
                Text(entry.label, style="yellow"),
            )
            continue
        number += 1
        table.add_row(
            str(number),
            entry.run_id,
            RUN_ID_PREFIX[entry.kind],
            conditions_text(entry),
            *prediction_cells(plan, entry),
            f"{entry.duration_s:g}",
        )
    return table


def prediction_cells(plan: Plan, run: Run) -> list[Text]:
    from rich.text import Text

    from model.vocabulary import unit_of

    p = plan.predictions.get(run.run_id)
    if p is None:  # refused on its excitation before the model was asked
        return [Text("–", style="bold red") for _ in range(4)]
    over = {v.limit_field for v in plan.violations if v.run_id == run.run_id}
    cells: tuple[tuple[str, set[str]], ...] = (
        ("peak_pressure_pa", {"limits.pressure_max_pa"}),
        ("peak_speed_rad_s", {"limits.motor_speed_max_rad_s", "limits.generator_speed_max_rad_s"}),
        ("peak_current_a", {"limits.current_max_a"}),
        ("peak_force_n", set()),
    )
    values = p.as_dict()
    return [
        Text("–" if (value := values[name]) is None else f"{value * unit_of(name).per_si:.3g}",
             style="bold red" if fields & over else "")
        for name, fields in cells
    ]


def duration_text(seconds: float) -> str:
    minutes = round(seconds / 60)
    return f"{minutes // 60} h {minutes % 60:02d} min" if minutes >= 60 else f"{seconds / 60:.1f} min"


def plan_totals(plan: Plan) -> str:
    finish = datetime.now() + timedelta(seconds=plan.duration_s)
    return (
        f"{len(plan.runs)} runs, {duration_text(plan.run_time_s)} of running; "
        f"{len(plan.manual_steps)} manual steps, {duration_text(plan.manual_time_s)} allowed; "
        f"total {duration_text(plan.duration_s)}, finishing about {finish:%a %H:%M} if started now"
    )


def register(app: typer.Typer) -> None:
    app.command("plan")(plan_command)

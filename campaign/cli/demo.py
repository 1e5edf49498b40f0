"""`regen demo`: the README's first command. Plans and runs campaigns/quick.toml on the
simulated rig, then identifies, reports and diagnoses the archive, and says where every
result is. Each step is the same `regen` command a user would type, run in this process."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Annotated

import typer

from campaign.cli.common import console, fail

QUICK = Path(__file__).resolve().parents[2] / "campaigns" / "quick.toml"


def register(app: typer.Typer) -> None:
    app.command("demo")(demo_command)


DEMO_HOLD_OUT = "load_ohm=30"
"""The diagnosis holds out the middle load of campaigns/quick.toml: the model is checked
between the loads it was fitted on (20 and 40 ohm), never on the only other load."""


def demo_steps(campaign: Path, out: Path) -> list[tuple[str, list[str], str]]:
    """(what, regen arguments, where the results are) for each step of the demo."""
    archive = out / "archive"
    steps = [
        ("plan the campaign", ["plan", str(campaign), "--json", str(out / "plan.json")], str(out / "plan.json")),
        ("run it on the simulated rig", ["run", str(campaign), "--backend", "sim", "--out", str(archive), "--yes"],
         str(archive)),
        ("status of the archive", ["status", str(archive), "--json", str(out / "status.json")], str(out / "status.json")),
        ("identify the rig's parameters", ["identify", str(archive), "--out", str(out / "identified.toml"),
                                            "--json", str(out / "identified.json")], str(out / "identified.toml")),
        ("volumetric efficiency (Fig 18)", ["etav", str(archive), "--json", str(out / "etav.json")], str(out / "etav.json")),
        ("validation report", ["report", str(archive), "--out", str(out / "report")], str(out / "report" / "report.html")),
        ("diagnose the model", ["diagnose", str(archive), "--json", str(out / "diagnosis.json"),
                                "--report", str(out / "diagnosis"), "--hold-out", DEMO_HOLD_OUT],
         f"{out / 'diagnosis.json'}\n{out / 'diagnosis' / 'diagnosis.html'}"),
    ]
    return steps


def demo_command(
    out: Annotated[Path | None, typer.Option(
        metavar="FOLDER", help="folder for everything the demo writes (default: demo-output/<time>)")] = None,
    campaign: Annotated[Path, typer.Option(metavar="FILE.toml", help="campaign file")] = QUICK,
) -> None:
    """Run the quick campaign end to end on the simulated rig and analyse it."""
    from rich.table import Table

    from campaign.cli import app

    if not campaign.is_file():
        fail(f"campaign file {campaign} does not exist; give one such as campaigns/quick.toml")
    out = out or Path("demo-output") / time.strftime("%Y%m%d-%H%M%S")
    if out.exists() and any(out.iterdir()):
        fail(f"{out} is not empty; give a new --out folder")
    out.mkdir(parents=True, exist_ok=True)
    results = Table(title="regen demo: where the results are", title_justify="left")
    results.add_column("step", no_wrap=True)
    results.add_column("result", overflow="fold")  # a path is folded onto the next line, never cut
    for what, args, where in demo_steps(campaign, out):
        console.rule(f"[bold]{what}[/bold]: regen {' '.join(args)}")
        code = app(args=args, prog_name="regen", standalone_mode=False)
        if code:
            console.print(f"[red]regen {args[0]} failed (exit {code}); the demo stops here[/red]")
            console.print(results)
            raise typer.Exit(code)
        results.add_row(f"{what} (regen {args[0]})", where)
    console.print(results)

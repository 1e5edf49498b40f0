"""`regen paper-check`: the paper's conditions run, the model beside the reported values."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from campaign.cli.common import check_output_file, console, json_to_stdout, parameters_from_cli, write_json


def paper_check_command(
    params: Annotated[Path | None, typer.Option("--params", metavar="FILE.toml", help="parameter file")] = None,
    set_: Annotated[list[str] | None, typer.Option("--set", help="override a parameter: NAME=VALUE (repeatable)")] = None,
    markdown: Annotated[Path | None, typer.Option(metavar="FILE.md", help="also write the table as Markdown")] = None,
    json_out: Annotated[Path | None, typer.Option("--json", metavar="FILE", help="write the rows as JSON (- = stdout)")] = None,
) -> None:
    """Run the paper's conditions and print the model beside the paper's reported values."""
    from rich.table import Table

    from model.paper import TOLERANCE, run_checks

    check_output_file(markdown, "--markdown")
    check_output_file(json_out, "--json")
    json_to_stdout(json_out)

    rows = run_checks(parameters_from_cli(params, set_ or []))
    table = Table(title=f"model vs paper (Wang et al. 2016); tolerance {TOLERANCE:.0%}")
    for col in ("check", "conditions", "paper", "model", "deviation", "source"):
        table.add_column(col, justify="right" if col in ("paper", "model", "deviation") else "left")
    for r in rows:
        colour = "green" if r["within_tolerance"] else "red"
        table.add_row(r["check"], r["conditions"], f"{r['paper']:,.4g} {r['unit']}", f"{r['model']:,.4g} {r['unit']}",
                      f"[{colour}]{100 * r['deviation']:+.1f} %[/{colour}]", r["source"])
    console.print(table)
    if markdown is not None:
        from daq.atomic import write_atomic

        markdown.parent.mkdir(parents=True, exist_ok=True)
        write_atomic(markdown, _markdown(rows))
    if json_out is not None:
        write_json(json_out, {"rows": rows, "tolerance": TOLERANCE})


def _markdown(rows: list[dict]) -> str:
    lines = ["| check | conditions | paper | model | deviation | source |", "|---|---|---:|---:|---:|---|"]
    for r in rows:
        lines.append(f"| {r['check']} | {r['conditions']} | {r['paper']:,.4g} {r['unit']} | "
                     f"{r['model']:,.4g} {r['unit']} | {100 * r['deviation']:+.1f} % | {r['source']} |")
    return "\n".join(lines) + "\n"


def register(app: typer.Typer) -> None:
    app.command("paper-check")(paper_check_command)

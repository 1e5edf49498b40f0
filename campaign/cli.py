"""The `regen` command line: one typer app; each area registers its own commands."""

from __future__ import annotations

import typer

app = typer.Typer(
    name="regen",
    help="Run, record, identify and diagnose a regenerative hydraulic shock absorber rig.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


def _register() -> None:
    import importlib

    for module in (
        "campaign.cli_model",
        "campaign.cli_daq",
        "campaign.cli_campaign",
        "campaign.cli_run",
        "campaign.cli_demo",
        "campaign.cli_analysis",
        "campaign.cli_report",
        "campaign.cli_diagnose",
    ):
        importlib.import_module(module).register(app)


_register()

if __name__ == "__main__":
    app()

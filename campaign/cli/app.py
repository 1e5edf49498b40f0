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
        "campaign.cli.model",
        "campaign.cli.daq",
        "campaign.cli.campaign",
        "campaign.cli.run",
        "campaign.cli.demo",
        "campaign.cli.analysis",
        "campaign.cli.report",
        "campaign.cli.diagnose",
        "campaign.cli.trace",
    ):
        importlib.import_module(module).register(app)


_register()


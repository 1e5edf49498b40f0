"""The `regen` command line: one typer app; each area registers its own commands."""

from __future__ import annotations

import sys
from typing import Annotated, Any

import typer

from campaign.cli import common


class RegenApp(typer.Typer):
    """The typer app with the one error path: an exception no command caught becomes one
    ``error:`` line and an exit code (common.unexpected_error), unless --debug."""

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        try:
            return super().__call__(*args, **kwargs)
        except Exception as exc:
            if common.debug.enabled:
                raise
            sys.exit(int(common.unexpected_error(exc)))


app = RegenApp(
    name="regen",
    help="Run, record, identify and diagnose a regenerative hydraulic shock absorber rig.\n\n"
    "Exit codes: 0 done; 1 unexpected error (a bug; --debug shows its traceback); 2 bad input; "
    "3 refused (a rig limit); 4 rig fault; 5 no space left on the disk; 130 interrupted "
    "(docs/errors.md).",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


@app.callback()
def _options(
    debug: Annotated[bool, typer.Option("--debug", help="Show the traceback of an unexpected error.")] = False,
) -> None:
    """Options every command shares."""
    common.debug.enabled = debug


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
    ):
        importlib.import_module(module).register(app)


_register()


"""The `regen` command line: one typer app; each command's module (named after it) registers it.

Command modules import numpy, scipy, h5py, matplotlib and the model inside their commands,
never at the top, so `regen --help`, `--version` and bad-input errors answer at once
(tests/test_cli_conventions.py checks that importing this module loads none of them).
"""

from __future__ import annotations

import sys
from typing import Annotated, Any

import typer

from campaign.cli import common
from campaign.cli.common import EXIT_CODES_HELP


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
    help="Run, record, identify and diagnose a regenerative hydraulic shock absorber rig.",
    epilog=EXIT_CODES_HELP,
    no_args_is_help=True,
    add_completion=True,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
)


def _version(value: bool) -> None:
    if value:
        from importlib import metadata

        typer.echo(f"regen {metadata.version('regen')}")
        raise typer.Exit()


@app.callback()
def _options(
    version: Annotated[bool, typer.Option("--version", callback=_version, is_eager=True,
                                          help="Print regen's version and exit.")] = False,
    debug: Annotated[bool, typer.Option("--debug", help="Show the traceback of an unexpected error.")] = False,
) -> None:
    """Run, record, identify and diagnose a regenerative hydraulic shock absorber rig."""
    common.debug.enabled = debug


def _register() -> None:
    import importlib

    for module in (
        "campaign.cli.simulate",
        "campaign.cli.channels",
        "campaign.cli.paper_check",
        "campaign.cli.import_",
        "campaign.cli.export",
        "campaign.cli.plan",
        "campaign.cli.status",
        "campaign.cli.run",
        "campaign.cli.demo",
        "campaign.cli.identify",
        "campaign.cli.etav",
        "campaign.cli.report",
        "campaign.cli.diagnose",
        "campaign.cli.watch",
        "campaign.cli.trace",
    ):
        importlib.import_module(module).register(app)


_register()

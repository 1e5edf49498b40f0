"""What every `regen` command shares: the console, the exit codes, the one error path, JSON out.

Errors go to stderr as ``error: ...`` lines, and the command exits with one of `ExitCode`.
Results and progress go to stdout. ``--json -`` writes the JSON document to stdout.
"""

from __future__ import annotations

import enum
import sys
from pathlib import Path
from typing import Any, NoReturn

import typer
from rich.console import Console

console = Console(width=None if sys.stdout.isatty() else 160, highlight=False)
"""Results and progress; full-width lines when the output goes to a file or a pipe."""
error_console = Console(stderr=True, width=None if sys.stderr.isatty() else 160, highlight=False)


class ExitCode(enum.IntEnum):
    """The exit codes of every `regen` command (listed in `regen --help` and the README)."""

    OK = 0
    BAD_INPUT = 2
    """A bad file, flag, field or archive: the message names it and the fix; nothing written."""
    REFUSED = 3
    """A plan predicted to exceed a rig limit: each run listed with its value and the limit."""
    RIG = 4
    """The rig faulted or tripped an interlock mid-run; the rig was made safe."""
    INTERRUPTED = 130
    """Ctrl-C or SIGTERM: stopped at the next safe point; `--resume` goes on."""


def fail(message: str, code: ExitCode = ExitCode.BAD_INPUT) -> NoReturn:
    """Print ``error: message`` on stderr and exit with `code`."""
    typer.echo(f"error: {message}", err=True)
    raise typer.Exit(int(code))


def write_json(path: Path, document: Any) -> None:
    """`document` to `path` atomically, or to stdout when `path` is ``-``."""
    from daq.atomic import jsonable, write_json_atomic

    if str(path) == "-":
        import json

        sys.stdout.write(json.dumps(jsonable(document), indent=2) + "\n")
        return
    write_json_atomic(path, document)
    console.print(f"wrote {path}", markup=False)

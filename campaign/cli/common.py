"""What every `regen` command shares: the console, the exit codes, the one error path, JSON out.

Errors go to stderr as ``error: ...`` lines, and the command exits with one of `ExitCode`.
Results and progress go to stdout. ``--json -`` writes the JSON document to stdout, and
then everything else the command prints goes to stderr (`json_to_stdout`). Nothing here
imports numpy, scipy, h5py or the model: `regen --help` and errors answer at once.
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


EXIT_CODES_HELP = (
    "Exit codes: 0 done; 2 bad input (a file, flag, field or archive: the message names it and the fix; "
    "nothing written); 3 refused (a run predicted to exceed a rig limit); 4 the rig faulted or tripped an "
    "interlock (the rig was made safe); 130 interrupted (Ctrl-C, SIGTERM: regen run --resume goes on). "
    "Errors go to stderr, results to stdout; --json FILE writes the result as JSON (--json - to stdout)."
)


def json_to_stdout(path: Path | None) -> None:
    """With ``--json -`` stdout carries the JSON document alone: the console moves to stderr."""
    if path is not None and str(path) == "-":
        console.file = sys.stderr


def fail(message: str, code: ExitCode = ExitCode.BAD_INPUT) -> NoReturn:
    """Print ``error: message`` on stderr and exit with `code`."""
    typer.echo(f"error: {message}", err=True)
    raise typer.Exit(int(code))


def write_json(path: Path, document: Any) -> None:
    """`document` to `path` atomically; to stdout when `path` is ``-``; written through (never
    replaced) when `path` is a link or not a regular file, such as /dev/stdout or a pipe."""
    import json

    from daq.atomic import jsonable, write_json_atomic

    text = json.dumps(jsonable(document), indent=2) + "\n"
    if str(path) == "-":
        sys.stdout.write(text)
        sys.stdout.flush()
        return
    if path.is_symlink() or (path.exists() and not path.is_file()):
        with open(path, "w", encoding="utf-8") as file:
            file.write(text)
    else:
        write_json_atomic(path, document)
    console.print(f"wrote {path}", markup=False)

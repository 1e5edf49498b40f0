"""What every `regen` command shares: the console, the exit codes, the one error path, JSON out.

Errors go to stderr as ``error: ...`` lines, and the command exits with one of `ExitCode`.
Results and progress go to stdout. ``--json -`` writes the JSON document to stdout, and
then everything else the command prints goes to stderr (`json_to_stdout`). Nothing here
imports numpy, scipy, h5py or the model at the top (`parameters_from_cli` loads the model
when a command calls it): `regen --help` and errors answer at once.
An exception no command caught still ends as one ``error:`` line (`unexpected_error`);
``regen --debug`` shows its traceback instead. docs/errors.md lists the codes and cases.
"""

from __future__ import annotations

import enum
import errno
import os
import sys
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING, Any, NoReturn

import typer
from rich.console import Console

if TYPE_CHECKING:
    from model.parameters import ParameterSet

console = Console(width=None if sys.stdout.isatty() else 160, highlight=False)
"""Results and progress; full-width lines when the output goes to a file or a pipe."""
error_console = Console(stderr=True, width=None if sys.stderr.isatty() else 160, highlight=False)


class ExitCode(enum.IntEnum):
    """The exit codes of every `regen` command (listed in docs/errors.md)."""

    OK = 0
    INTERNAL = 1
    """An error regen did not foresee (a bug): one line says what; --debug shows the traceback."""
    BAD_INPUT = 2
    """A bad file, flag, field or archive: the message names it and the fix; nothing written."""
    REFUSED = 3
    """A plan predicted to exceed a rig limit: each run listed with its value and the limit."""
    RIG = 4
    """The rig faulted or tripped an interlock mid-run; the rig was made safe."""
    NO_SPACE = 5
    """No space left on the disk written to: free some and run again (recorded runs are kept)."""
    INTERRUPTED = 130
    """Ctrl-C or SIGTERM: stopped at the next safe point; `--resume` goes on."""


EXIT_CODES_HELP = (
    "Exit codes: 0 done; 1 unexpected error (a bug; --debug shows its traceback); 2 bad input (a file, flag, "
    "field or archive: the message names it and the fix; nothing written); 3 refused (a run predicted to exceed "
    "a rig limit); 4 the rig faulted or tripped an interlock (the rig was made safe); 5 no space left on the "
    "disk; 130 interrupted (Ctrl-C, SIGTERM: regen run --resume goes on); docs/errors.md. "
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

    from daq.atomic import jsonable, write_atomic

    text = json.dumps(jsonable(document), indent=2) + "\n"
    if str(path) == "-":
        sys.stdout.write(text)
        sys.stdout.flush()
        return
    if path.is_symlink() or (path.exists() and not path.is_file()):
        with open(path, "w", encoding="utf-8") as file:
            file.write(text)
    else:
        path.parent.mkdir(parents=True, exist_ok=True)
        write_atomic(path, text)
    console.print(f"wrote {path}", markup=False)


class _Debug:
    enabled = False
    """Set by ``regen --debug``: unexpected errors show their traceback."""


debug = _Debug()

NO_SPACE_ERRNOS = (errno.ENOSPC, errno.EDQUOT)


def is_no_space(exc: BaseException) -> bool:
    """An OSError of a full disk, also when HDF5 only says so in its message."""
    return isinstance(exc, OSError) and (exc.errno in NO_SPACE_ERRNOS or "No space left" in str(exc))


def no_space_message(exc: OSError) -> str:
    from daq.atomic import NoSpaceLeft

    if isinstance(exc, NoSpaceLeft):
        return str(exc.strerror)
    where = exc.filename or "while writing"
    return (f"no space left on the archive's disk ({where}); free some space and run the command again. "
            "Files already recorded are kept unchanged")


def unexpected_error(exc: Exception) -> ExitCode:
    """Print one ``error:`` line for an exception no command caught; the exit code to use."""
    if isinstance(exc, OSError) and is_no_space(exc):
        typer.echo(f"error: {no_space_message(exc)}", err=True)
        return ExitCode.NO_SPACE
    if isinstance(exc, OSError):
        where = f"{exc.filename}: " if getattr(exc, "filename", None) else ""
        typer.echo(f"error: {where}{exc.strerror or exc}; check the path and its permissions", err=True)
        return ExitCode.BAD_INPUT
    typer.echo(f"error: unexpected {type(exc).__name__}: {exc}. This is a bug in regen; "
               "run again with regen --debug ... for the traceback and report it", err=True)
    return ExitCode.INTERNAL


def check_output_file(path: Path | None, option: str = "--out") -> None:
    """Fail now, before any work, if `path` cannot be written as a file (``-`` is stdout).
    Missing folders on the way are fine: the file's folder is created when it is written."""
    if path is None or str(path) == "-" or path.is_symlink() or (path.exists() and not path.is_file()
                                                                   and not path.is_dir()):
        return  # stdout, a link or a device (/dev/stdout, a pipe): written through
    if path.is_dir():
        fail(f"{option} {path} is a folder; give a file name, e.g. {path / 'out'}")
    _check_writable_folder(_nearest_existing(path.parent), option, path)


def check_output_folder(path: Path, option: str = "--out") -> None:
    """Fail now if `path` cannot be a folder written into (it is created if missing)."""
    if path.exists() and not path.is_dir():
        fail(f"{option} {path} is a file, not a folder; give a folder (it is created if missing)")
    _check_writable_folder(_nearest_existing(path), option, path)


def _nearest_existing(path: Path) -> Path:
    path = Path(os.path.abspath(path))
    while not path.exists():
        path = path.parent
    return path


def require_free_space(folder: Path, needed_bytes: float) -> None:
    """Fail (exit 5) before any work if the disk of `folder` lacks `needed_bytes`."""
    from daq.atomic import NoSpaceLeft, require_free_space

    try:
        require_free_space(folder, needed_bytes)
    except NoSpaceLeft as exc:
        fail(str(exc.strerror), ExitCode.NO_SPACE)


def _check_writable_folder(folder: Path, option: str, path: Path) -> None:
    if not folder.is_dir():
        fail(f"{option} {path}: {folder} is a file, not a folder; give a path in a folder")
    try:
        fd, probe = tempfile.mkstemp(dir=folder, prefix=".regen-probe-")
    except OSError as exc:
        fail(f"{option} {path}: cannot write in {folder} ({exc.strerror}); give a folder you can write to")
    os.close(fd)
    os.unlink(probe)


def fail_all(problems: list[str], what: str, code: ExitCode = ExitCode.BAD_INPUT) -> NoReturn:
    """Every problem, one a line, and what was therefore not done (``nothing imported``)."""
    fail("\n".join(problems) + f"\nnothing {what}", code)


def fail_os_error(exc: OSError, what: str) -> NoReturn:
    """A file error of a whole-or-nothing command: a full disk exits 5, any other 2."""
    if is_no_space(exc):
        fail_all([no_space_message(exc)], what, ExitCode.NO_SPACE)
    fail_all([str(exc)], what)


def parameters_from_cli(params_file: Path | None, assignments: list[str]) -> ParameterSet:
    """The parameter set named on the command line, with --set overrides applied."""
    from model import ParameterError, load_parameters
    from model.parameters import parse_assignment

    try:
        overrides = dict(parse_assignment(a) for a in assignments)
        return load_parameters(params_file, overrides)
    except ParameterError as exc:
        fail(str(exc))

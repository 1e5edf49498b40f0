"""`regen run` (a campaign through the HAL, resumable) and `regen demo`.

Exit codes: 0 every run complete; 2 bad input (campaign, parameters, archive); 3 the plan
is refused (a run predicted to exceed a rig limit); 4 a live interlock tripped or the rig
failed; 130 interrupted (Ctrl-C, SIGTERM). In every failure case the rig is left safe
(actuator held, load open, drive released) and what was recorded is kept.
"""

from __future__ import annotations

import logging
import sys
from collections.abc import Iterable, Mapping
from enum import StrEnum
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from campaign.cli.common import (
    ExitCode,
    check_output_folder,
    console,
    fail,
    is_no_space,
    json_to_stdout,
    no_space_message,
    write_json,
)
from campaign.execution.backends import BACKENDS

if TYPE_CHECKING:
    from rich.console import RenderableType

    from campaign.execution.execute import CampaignProgress
    from campaign.execution.watching import LiveWatch

Backend = StrEnum("Backend", {name: name for name in BACKENDS})  # type: ignore[misc]  # members from the registry
"""The --backend choices: the registry's names."""


class LogLevel(StrEnum):
    warning = "warning"
    info = "info"
    debug = "debug"


def configure_logging(level: LogLevel) -> None:
    """The `regen` loggers (regen.can: the CAN link) to stderr at `level`."""
    if level is LogLevel.warning:
        return
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("%(asctime)s %(name)s %(levelname)s %(message)s"))
    logger = logging.getLogger("regen")
    logger.setLevel(level.value.upper())
    logger.addHandler(handler)


def register(app: typer.Typer) -> None:
    app.command("run")(run_command)


LIVE_CHANNELS = {"p_acc_pa": "p_line", "speed_rad_s": "ω", "voltage_v": "U", "current_a": "I", "force_n": "F"}
"""The channels of the live line, by the symbol it shows them under."""


def live_line(values: Mapping[str, float]) -> str:
    """The channels an engineer watches, in their usual units."""
    from model.vocabulary import unit_of

    parts = []
    for name, symbol in LIVE_CHANNELS.items():
        if name in values and values[name] == values[name]:
            unit = unit_of(name)
            parts.append(f"{symbol} {values[name] * unit.per_si:6.1f} {unit.unit}")
    return "  ".join(parts)


class TerminalProgress:
    """Campaign and run progress bars with a live line of key channels; below them, with
    `live` on a terminal, the live view of the run's watch (campaign/report/live_view.py)."""

    def __init__(self, total_s: float, live: bool = True) -> None:
        from rich.progress import BarColumn, TextColumn, TimeElapsedColumn, TimeRemainingColumn
        from rich.progress import Progress as RichProgress

        from campaign.report.live_view import REFRESH_HZ, watch_view

        self._live = live and console.is_terminal
        self._watch: LiveWatch | None = None
        self._draw = watch_view
        view = self.view

        class BarsAndView(RichProgress):
            def get_renderables(self) -> Iterable[RenderableType]:
                yield from super().get_renderables()
                if (drawn := view()) is not None:
                    yield drawn

        self.bars = BarsAndView(TextColumn("{task.description}"), BarColumn(), TimeElapsedColumn(),
                                TimeRemainingColumn(), TextColumn("{task.fields[live]}"), console=console,
                                refresh_per_second=REFRESH_HZ)
        self.campaign = self.bars.add_task("campaign", total=total_s, live="")
        self.run = self.bars.add_task("run", total=1.0, live="", visible=False)
        self._done_s = 0.0

    def callbacks(self) -> CampaignProgress:
        from campaign.execution.execute import CampaignProgress

        return CampaignProgress(run_started=self.started, block=self.block, run_finished=self.finished,
                                message=lambda text: self.bars.console.print(text), watching=self.watching)

    def view(self) -> RenderableType | None:
        """The live view of the current run's watch, when there is one to draw."""
        if not self._live or self._watch is None:
            return None
        return self._draw(self._watch.snapshot)

    def watching(self, run, watch: LiveWatch) -> None:
        self._watch = watch

    def started(self, run, attempt: int) -> None:
        self._watch = None
        label = run.run_id + (f" (attempt {attempt})" if attempt > 1 else "")
        self.bars.reset(self.run, total=run.duration_s, description=label, visible=True, live="")

    def block(self, run, t_s: float, values: Mapping[str, float]) -> None:
        self.bars.update(self.run, completed=t_s, live=live_line(values))
        self.bars.update(self.campaign, completed=self._done_s + t_s)

    def finished(self, run, state: str, reason: str) -> None:
        self._done_s += run.duration_s
        self.bars.update(self.campaign, completed=self._done_s)
        colour = {"complete": "green", "incomplete": "yellow"}.get(state, "red")
        self.bars.console.print(f"[{colour}]{state}[/{colour}] {run.run_id}" + (f": {reason}" if reason else ""))


def confirmation(yes: bool):
    def confirm(text: str) -> bool:
        console.print(f"[bold yellow]{text}[/bold yellow]")
        return True if yes else typer.confirm("done?", default=True)
    return confirm


def run_command(
    file: Annotated[Path, typer.Argument(help="campaign TOML file, e.g. campaigns/quick.toml")],
    out: Annotated[Path, typer.Option(metavar="ARCHIVE", help="archive folder (one per campaign)")],
    backend: Annotated[Backend, typer.Option(help="sim: the simulated rig on a virtual CAN bus; can: the real rig")] = Backend("sim"),
    resume: Annotated[bool, typer.Option("--resume", help="continue an interrupted archive: skip complete runs, redo the interrupted one")] = False,
    yes: Annotated[bool, typer.Option("--yes", help="answer the manual-step prompts (sim backend only)")] = False,
    params: Annotated[Path | None, typer.Option(metavar="FILE.toml", help="parameter set for the predictions (default: the paper's)")] = None,
    realtime: Annotated[bool, typer.Option("--realtime", help="pace the simulated rig to the wall clock")] = False,
    json_out: Annotated[Path | None, typer.Option(
        "--json", metavar="FILE", help="write the archive's runs with run_id, state and reason as JSON (- = stdout)")] = None,
    can_trace: Annotated[list[Path] | None, typer.Option(
        "--can-trace", metavar="FILE", help="also write every frame on the bus to this trace (.blf, .asc, .log, .mf4, "
        ".csv); {run_id} in the name: one file per run; repeatable")] = None,
    log_level: Annotated[LogLevel, typer.Option(help="log the CAN link to stderr (debug: every frame)")] = LogLevel.warning,
    watch: Annotated[bool, typer.Option(
        "--watch", help="watch each sine run against the model while it records (the campaign's [watch] settings; "
                        "docs/watch.md): warnings into the run file, a stop ends the run as an interlock would")] = False,
    live: Annotated[bool, typer.Option(
        "--live/--no-live", help="with --watch on a terminal, draw the live view below the bars: the last cycle "
                                 "measured against predicted, the z-scores, the statistics against their lines, "
                                 "the events (docs/watch.md)")] = True,
) -> None:
    """Execute a campaign through the HAL into an archive; resumable after any interruption."""
    from campaign.execution.backends import load_backend

    json_to_stdout(json_out)
    if yes and not load_backend(backend.value).simulated:
        fail("--yes answers manual steps for the simulated rig only; at the real rig the operator confirms each", ExitCode.BAD_INPUT)
    check_output_folder(out)
    configure_logging(log_level)
    resume = resume and not _nothing_to_resume(out)
    folder = execute(file, out, backend.value, resume, yes, params, realtime, can_trace or [], watch, live)
    console.print(f"archive complete: {folder.root}  (regen status {folder.root})", markup=False)
    if json_out is not None:
        from campaign.cli.status import archive_records, status_json

        write_json(json_out, status_json(folder.root, archive_records(folder.root)))


def execute(file: Path, out: Path, backend: str, resume: bool, yes: bool, params: Path | None, realtime: bool,
            can_traces: list[Path], watch: bool = False, live: bool = True):
    """run_campaign with terminal progress, mapping every failure to its exit code."""
    from campaign.execution.execute import Interrupted, run_campaign
    from campaign.execution.folder import ArchiveError
    from campaign.execution.journal import JournalError
    from campaign.execution.sim_options import SimOptions, realism_of
    from campaign.planning.plan import PlanError
    from campaign.planning.spec import CampaignError, load_campaign
    from daq.can_trace import TraceError
    from daq.hal import RigError
    from model import ParameterError

    progress = None
    try:
        campaign = load_campaign(file)
        total = sum(run.duration_s for run in _plan_runs(campaign))
        progress = TerminalProgress(total, live)
        sim_options = SimOptions(realism=realism_of(campaign), realtime=realtime)
        with progress.bars:
            return run_campaign(file, out, backend=backend, resume=resume, params_file=params,
                                sim_options=sim_options, confirm=confirmation(yes), progress=progress.callbacks(),
                                can_traces=can_traces, watch=watch)
    except (CampaignError, ParameterError, ArchiveError, JournalError, TraceError) as exc:
        fail(str(exc), ExitCode.BAD_INPUT)
    except PlanError as exc:
        fail(f"{exc}\n  nothing moved, nothing was written", ExitCode.REFUSED)
    except KeyboardInterrupt:
        fail(f"interrupted before any run started; nothing was recorded. Start again with: regen run {file} --out {out}"
             + (" --resume" if resume else ""), ExitCode.INTERRUPTED)
    except Interrupted as exc:
        fail(f"{exc}; the rig is safe and what was recorded is kept. Continue with: regen run {file} --out {out} --resume",
             ExitCode.INTERRUPTED)
    except RigError as exc:
        fail(f"{exc}; the rig is safe. See regen status {out}", ExitCode.RIG)
    except OSError as exc:
        if not is_no_space(exc):
            raise
        started = (out / "journal.jsonl").exists()
        again = f"Continue with: regen run {file} --out {out} --resume" if started else "Nothing was recorded"
        fail(f"{no_space_message(exc)}. {again}", ExitCode.NO_SPACE)


def _nothing_to_resume(out: Path) -> bool:
    """A --resume into a folder where nothing was recorded starts the campaign, and says so."""
    from campaign.execution.folder import nothing_recorded

    if not nothing_recorded(out):
        return False
    console.print(f"nothing was recorded in {out}: starting the campaign there (--resume has nothing to continue)",
                  markup=False)
    return True


def _plan_runs(campaign):
    from campaign.planning.plan import expand

    return expand(campaign).runs




"""Executing a plan through the HAL, with the journal: `regen run`.

One code path for the real and the simulated rig, typed against the HAL (`daq.hal.Rig`):
the backend (campaign/execution/backends/, chosen by name) connects a `CanRig` on a
python-can bus; with the sim backend the bus is python-can's virtual one and a
`SimulatedRig` (the full model, daq/sim/) answers on it.

Each run: set the load (or open it), set the drive (offline runs); on a hydraulic run
with `rest_s`, record the rig at rest in a stream of its own (the rest window, the run
file's /rest: docs/runfile.md; held in memory until the file opens); start the sine,
then start the sensor stream (the simulated rig begins its recording there, from rest:
daq/sim/rig.py, so a run's samples do not depend on the host's timing), let it settle
(interlocks checked on every block), record the record window into
`<run_id>.h5.partial`, stop the actuator and the stream, and close the file, which
renames it to `<run_id>.h5`. The journal (campaign/execution/journal.py) records
every start and end, so `--resume` after Ctrl-C, a crash, SIGKILL or power loss skips
the complete runs and redoes the interrupted one (its partial file is set aside in
`superseded/`, never deleted).

With `can_traces`, every frame on the bus goes to raw CAN traces too (daq/can_trace.py);
each run file names the traces holding its frames and counts the frames of the run.
"""

from __future__ import annotations

import json
import os
import signal
import threading
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, replace
from datetime import UTC, datetime, timedelta
from pathlib import Path

import numpy as np

from campaign.execution.backends import Hands, load_backend
from campaign.execution.folder import CampaignFolder
from campaign.execution.journal import FinishState, Journal
from campaign.execution.sim_options import SimOptions
from campaign.execution.watching import LiveWatch
from campaign.planning.plan import ManualStep, Plan, Run
from campaign.planning.runs import known
from campaign.planning.spec import Campaign
from daq.atomic import NoSpaceLeft, require_free_space, run_file_bytes
from daq.can_trace import CanTrace, TraceError, check_trace_name, open_traces, stop_traces
from daq.channels import CHANNELS
from daq.hal import ActuatorState, LimitViolation, Rig, RigError, SensorBlock
from daq.runfile import ChannelInfo, RestWindow, RunWriter
from model import load_parameters
from model.units import rpm_to_rad_s
from model.vocabulary import RUN_KIND_OF_BLOCK
from model.watch import Event, Settings

INTERRUPTED = "interrupted by the operator (Ctrl-C)"
REST_PART = "rest"
"""The rest window's part of a run: its recording key on the simulated rig is `<run_id>:rest`."""
SETTLE_POLL_S = 0.05
AT_REST_TIMEOUT_S = 30.0


class InterlockTripped(RigError):
    """A live limit was exceeded: the rig was made safe and the campaign stops."""


class WatchStopped(InterlockTripped):
    """The watch (campaign/execution/watching.py) saw the rig depart from the model past its
    stop threshold: the run ends as an interlock ends it, the rig made safe."""


class Interrupted(Exception):
    """Ctrl-C or SIGTERM: the rig was made safe and what was recorded is kept, marked."""


@dataclass
class CampaignProgress:
    """A campaign's events for the terminal (or a test): runs started and finished, live blocks,
    messages; every callback optional. (model.progress.Progress is the (done, total) kind.)"""

    run_started: Callable[[Run, int], None] = lambda run, attempt: None
    block: Callable[[Run, float, Mapping[str, float]], None] = lambda run, t, live: None
    run_finished: Callable[[Run, str, str], None] = lambda run, state, reason: None
    message: Callable[[str], None] = lambda text: None
    watching: Callable[[Run, LiveWatch], None] = lambda run, watch: None
    """A run's watch has started (the live view draws its snapshots)."""


class Operator:
    """Manual steps: the person at the rig confirms each; the backend's hands then do their
    part (the simulated rig fits the accumulator itself)."""

    def __init__(self, confirm: Callable[[str], bool], hands: Hands) -> None:
        self.confirm = confirm
        self.hands = hands

    def recording(self, run: Run, part: str = "") -> None:
        """A run is about to start its stream, or its rest window's (`part`): the simulated
        rig seeds its noise by the recording's key, the run id (`<run_id>:<part>`)."""
        self.hands.recording(f"{run.run_id}:{part}" if part else run.run_id)

    def perform(self, step: ManualStep, rig: Rig) -> None:
        wait_at_rest(rig)
        if not self.confirm(f"manual step {step.step_id}: {step.instruction}"):
            raise Interrupted(f"operator declined manual step {step.step_id}")
        self.hands.manual_step(step)


@contextmanager
def open_rig(campaign: Campaign, backend: str, sim_options: SimOptions | None,
             confirm: Callable[[str], bool], traces: Sequence[CanTrace] = ()) -> Iterator[tuple[Rig, Operator]]:
    """The rig the campaign runs on (`backend`: a name in BACKENDS), connected, with its
    operator; `traces` get every frame on its bus."""
    with load_backend(backend).connect(campaign, sim_options, traces) as (rig, hands):
        yield rig, Operator(confirm, hands)


def wait_at_rest(rig: Rig) -> None:
    """Stop the actuator and wait until it is idle at mid-stroke (manual steps need it)."""
    rig.actuator.stop()
    deadline = time.monotonic() + AT_REST_TIMEOUT_S
    while rig.actuator.status().state not in (ActuatorState.IDLE, ActuatorState.HOLDING):
        if time.monotonic() > deadline:
            raise RigError("the actuator did not come to rest")
        rig.wait_s(SETTLE_POLL_S)


def execute_plan(plan: Plan, folder: CampaignFolder, rig: Rig, operator: Operator,
                 progress: CampaignProgress, traces: Sequence[CanTrace] = ()) -> None:
    """Every pending entry of the plan, in order, journalled. On Ctrl-C (Interrupted), a
    tripped interlock or a rig error the rig is made safe, the run's file is kept marked
    incomplete, the journal says why, and the exception propagates."""
    stop = StopRequest()
    with Journal.open_writer(folder.journal_path) as journal, stop.installed():
        try:
            for entry in plan.remaining(_verified_complete(journal, folder, progress)):
                stop.check()
                if isinstance(entry, ManualStep):
                    operator.perform(entry, rig)
                else:
                    _journalled_run(entry, plan, folder, rig, operator, journal, progress, stop, traces)
        except KeyboardInterrupt:
            rig.make_safe()
            raise Interrupted(INTERRUPTED) from None
        except Interrupted:
            rig.make_safe()
            raise
    rig.make_safe()


def _verified_complete(journal: Journal, folder: CampaignFolder, progress: CampaignProgress) -> set[str]:
    """The runs the journal calls complete whose files check out; the others are said and
    recorded again (their files set aside, never deleted)."""
    complete = set()
    for run_id in sorted(journal.complete_run_ids()):
        if problem := folder.run_file_problem(run_id):
            progress.message(f"{run_id} is damaged ({problem}); recording it again, the file kept in superseded/")
        else:
            complete.add(run_id)
    return complete


def _journalled_run(run: Run, plan: Plan, folder: CampaignFolder, rig: Rig, operator: Operator,
                    journal: Journal, progress: CampaignProgress, stop: StopRequest, traces: Sequence[CanTrace]) -> None:
    require_free_space(folder.root, run_file_bytes(run.record_s * plan.campaign.sample_rate_hz, len(CHANNELS)))
    attempt = journal.start(run.run_id)
    folder.set_aside(run.run_id, attempt - 1)  # whatever an earlier attempt, or an emptied journal, left
    progress.run_started(run, attempt)
    try:
        _execute_run(run, plan, folder, rig, operator, progress, stop, traces)
    except (KeyboardInterrupt, Interrupted):
        _finish(journal, progress, run, "incomplete", INTERRUPTED)
        raise
    except WatchStopped as exc:
        _finish(journal, progress, run, "failed", f"watch: {exc}")
        raise
    except InterlockTripped as exc:
        _finish(journal, progress, run, "failed", f"interlock: {exc}")
        raise
    except RigError as exc:
        _finish(journal, progress, run, "failed", f"rig error: {exc}")
        raise
    except NoSpaceLeft as exc:
        _finish(journal, progress, run, "incomplete", f"stopped: {exc.strerror}")
        raise
    _finish(journal, progress, run, "complete", "")


def _finish(journal: Journal, progress: CampaignProgress, run: Run, state: FinishState, reason: str) -> None:
    journal.finish(run.run_id, state, reason)
    progress.run_finished(run, state, reason)


def _execute_run(run: Run, plan: Plan, folder: CampaignFolder, rig: Rig, operator: Operator,
                 progress: CampaignProgress, stop: StopRequest, traces: Sequence[CanTrace]) -> None:
    """One run, recorded. On any failure the rig is made safe and the samples recorded so
    far are kept in a file marked incomplete, then the failure propagates."""
    rate = plan.campaign.sample_rate_hz
    settle_samples, record_samples = round(run.settle_s * rate), round(run.record_s * rate)
    writer, clock = None, None
    window = _BusWindow.begin(rig, traces, run.run_id)
    watch = _live_watch(run, plan, folder)
    if watch is not None:
        progress.watching(run, watch)
    try:
        _set_up(run, rig)
        rest = _record_rest(run, rig, operator, progress, stop, rate)
        _start_motion(run, rig)  # from rest: the stream misses at most a few ms of a slow positioning move
        operator.recording(run)
        clock = _StreamClock(rig.time_s)
        rig.sensors.start(rate)
        for block in rig.sensors.blocks():
            _check_limits(rig, block)
            progress.block(run, run.rest_s + block.start_time_s, _live_values(block))
            stop.check()
            if block.end_sample <= settle_samples:
                continue
            writer = writer or _open_writer(run, plan, folder, block, settle_samples, operator, window, rest)
            _record(writer, block, settle_samples, settle_samples + record_samples)
            _log_events(writer, rig, clock)
            if watch is not None:
                _watch(watch, writer, block, settle_samples, settle_samples + record_samples)
                _watch_events(watch, writer, settle_samples / rate, progress.message)
            if block.end_sample >= settle_samples + record_samples:
                break
        rig.sensors.stop()
        rig.actuator.stop()
        rig.drive.release()
        _log_events(writer, rig, clock)
        if writer is None:
            raise RigError(f"{run.run_id}: the stream ended before the record window began")
        if watch is not None:
            watch.close()  # the cycles still queued are judged: a stop among them marks the run too
            _watch_events(watch, writer, settle_samples / rate, progress.message)
        window.end(rig, traces, writer)
        writer.close(complete=True)
    except BaseException as exc:
        _abandon(writer, rig, _reason(exc), clock, window, traces)
        raise
    finally:
        if watch is not None:
            watch.close()


RANKED_IN_RUN_FILE = 2
"""Causes an event names in the run file: its message holds 512 bytes (docs/runfile.md)."""


def _live_watch(run: Run, plan: Plan, folder: CampaignFolder) -> LiveWatch | None:
    """The run's watch, when the campaign asks for one and the run is a sine (whole cycles)."""
    config = plan.campaign.watch
    c = run.conditions
    if not config.enabled or run.kind != "sweep" or c.frequency_hz is None or c.amplitude_m is None:
        return None
    settings = Settings(good_cycles=config.good_cycles, warn_hours=config.warn_hours, stop_hours=config.stop_hours)
    return LiveWatch(load_parameters(folder.parameters_path), run.run_id, c.frequency_hz, c.amplitude_m, c.load_ohm,
                     known(c.accumulator_l, "accumulator_l"), plan.campaign.sample_rate_hz, settings)


def _watch(watch: LiveWatch, writer: RunWriter, block: SensorBlock, first: int, end: int) -> None:
    """The block's record-window samples to the watch."""
    lo = max(first, block.first_sample) - block.first_sample
    hi = min(end, block.end_sample) - block.first_sample
    if hi > lo:
        watch.add(block.first_sample + lo - first, {name: values[lo:hi] for name, values in block.channels.items()})


def _watch_events(watch: LiveWatch, writer: RunWriter, t0_s: float,
                  say: Callable[[str], None] = lambda text: None) -> None:
    """The watch's events so far into the run file as `watch_warn` and `watch_stop`
    (docs/runfile.md), at the end of their cycle on the run's time axis (t0_s: the record
    window's start); a warning also said in one line, a stop raised as WatchStopped (the
    run's failure says it)."""
    for timed in watch.events():
        e = timed.event
        writer.event(f"watch_{e.action}", json.dumps(e.to_json(ranked=RANKED_IN_RUN_FILE)), t0_s + timed.t_s, "watch")
        if e.action == "stop":
            raise WatchStopped(_described(e, "stop"))
        say(f"watch warning {watch.run_id}: {_described(e, 'warning')}")


def _described(e: Event, threshold: str) -> str:
    return (f"cycle {e.cycle} (onset {e.onset_cycle}): {e.statistic} {e.value:.4g} over its {threshold} threshold "
            f"{e.threshold:.4g}; likely {e.mechanism} ({e.channel})")


@dataclass(frozen=True)
class _BusWindow:
    """A run's stretch of the bus: the trace files its frames go to, and the frame
    counters at its start (the run file gets the difference at its end)."""

    trace_paths: tuple[Path, ...]
    received: int
    sent: int

    @classmethod
    def begin(cls, rig: Rig, traces: Sequence[CanTrace], run_id: str) -> _BusWindow:
        paths, received, sent = rig.between_frames(lambda: tuple(trace.begin_run(run_id) for trace in traces))
        return cls(paths, received, sent)

    def end(self, rig: Rig, traces: Sequence[CanTrace], writer: RunWriter | None) -> None:
        _, received, sent = rig.between_frames(lambda: _end_runs(traces))
        if writer is not None:
            writer.count_can_frames(received - self.received, sent - self.sent)


@dataclass(frozen=True)
class _StreamClock:
    """Rig time at the stream's start: run-file times count from there (sample 0)."""

    rig_time_at_start_s: float

    def run_time_s(self, rig_time_s: float) -> float:
        return rig_time_s - self.rig_time_at_start_s


def _record_rest(run: Run, rig: Rig, operator: Operator, progress: CampaignProgress, stop: StopRequest,
                 rate: float) -> RestWindow | None:
    """The rest window: rest_s of the rig at rest, in a stream of its own before the motion
    is commanded (interlocks checked), on the run's time axis just before its sample 0
    (the few ms the stream takes to restart are left out). None when the run has none."""
    n = round(run.rest_s * rate)
    if n == 0:
        return None
    operator.recording(run, REST_PART)
    rig.sensors.start(rate)
    blocks = []
    for block in rig.sensors.blocks():
        _check_limits(rig, block)
        progress.block(run, block.start_time_s, _live_values(block))
        stop.check()
        blocks.append(block)
        if block.end_sample >= n:
            break
    rig.sensors.stop()
    seq = np.concatenate([block.first_sample + np.arange(block.n_samples) for block in blocks])
    kept = seq < n
    channels = {name: np.concatenate([block.channels[name] for block in blocks])[kept] for name in blocks[0].channels}
    return RestWindow(seq[kept], channels, -n / rate, blocks[0].sample_rate_hz)


def _reason(exc: BaseException) -> str:
    if isinstance(exc, (KeyboardInterrupt, Interrupted)):
        return INTERRUPTED
    return f"{type(exc).__name__}: {exc}"


def _set_up(run: Run, rig: Rig) -> None:
    wait_at_rest(rig)
    rig.clear_faults()
    load = run.conditions.load_ohm
    if load is None:
        rig.load_bank.open_circuit()
    else:
        rig.load_bank.set_resistance_ohm(load)
    if run.is_offline:
        rig.drive.set_speed_rad_s(rpm_to_rad_s(known(run.conditions.drive_speed_rpm, "drive_speed_rpm")))
    else:
        rig.drive.release()


def _start_motion(run: Run, rig: Rig) -> None:
    if not run.is_offline:
        rig.actuator.sine(known(run.conditions.frequency_hz, "frequency_hz"),
                          known(run.conditions.amplitude_m, "amplitude_m"))


def _check_limits(rig: Rig, block: SensorBlock) -> None:
    violations: list[LimitViolation] = rig.limits.violations(block.channels)
    if violations:
        raise InterlockTripped("; ".join(str(v) for v in violations))


def _end_runs(traces: Sequence[CanTrace]) -> None:
    for trace in traces:
        trace.end_run()


def _open_writer(run: Run, plan: Plan, folder: CampaignFolder, block: SensorBlock, first_sample: int,
                 operator: Operator, window: _BusWindow, rest: RestWindow | None) -> RunWriter:
    """The run's file, opened when the first block of the record window arrives. Sample 0 of
    the file is stream sample `first_sample`, at run time t0_s = first_sample / rate (run
    time counts from the stream's start, when the motion starts); its wall-clock time is
    now less the time the block's samples after it span (the block arrives once complete).
    `rest`: the run's rest window, written with it as /rest."""
    after_s = (block.end_sample - first_sample) / block.sample_rate_hz
    started_utc = datetime.now(UTC) - timedelta(seconds=after_s)
    conditions = {"load_ohm": None, **run.conditions.as_dict(), "rest_s": run.rest_s, "settle_s": run.settle_s,
                  "record_s": run.record_s}
    infos = [ChannelInfo.nominal(name, block.calibration[name].gain, block.calibration[name].offset)
             for name in block.channels]
    path = folder.run_path(run.run_id)
    return RunWriter(
        path, run_id=run.run_id, campaign_id=plan.campaign.name,
        over_can=True, can_traces=[os.path.relpath(trace, path.parent) for trace in window.trace_paths],
        kind=RUN_KIND_OF_BLOCK[run.kind], conditions=conditions, sample_rate_hz=block.sample_rate_hz,
        started_utc=started_utc, channels=infos, t0_s=first_sample / block.sample_rate_hz,
        parameters_toml=folder.parameters_path.read_text(), campaign_toml=folder.campaign_path.read_text(),
        notes=f"recorded by regen run from campaign {plan.campaign.name}; blocks {', '.join(run.blocks)}",
        rig=operator.hands.rig_record,
        metadata=plan.campaign.metadata, rest=rest,
    )


def _record(writer: RunWriter, block: SensorBlock, first: int, end: int) -> None:
    """The part of the block inside the record window [first, end) of stream samples;
    the run file numbers its samples from the window's start (lost samples: gaps)."""
    lo = max(first, block.first_sample) - block.first_sample
    hi = min(end, block.end_sample) - block.first_sample
    writer.append({name: values[lo:hi] for name, values in block.channels.items()}, block.first_sample + lo - first)


def _log_events(writer: RunWriter | None, rig: Rig, clock: _StreamClock) -> None:
    """The rig's events since the last call into the run file, on the run's time axis
    (events of the settling period come first, at times before t0_s)."""
    if writer is None:
        return
    for event in rig.events():
        writer.event(event.kind, event.message, clock.run_time_s(event.rig_time_s), event.source)


def _abandon(writer: RunWriter | None, rig: Rig, reason: str, clock: _StreamClock | None,
             window: _BusWindow, traces: Sequence[CanTrace]) -> None:
    """Make the rig safe and keep what was recorded, marked incomplete with the reason."""
    try:
        rig.make_safe()
    finally:
        if writer is not None and clock is not None:
            _log_events(writer, rig, clock)
        window.end(rig, traces, writer)
        if writer is not None:
            writer.close(complete=False, reason=reason)


def _live_values(block: SensorBlock) -> dict[str, float]:
    return {name: float(values[-1]) for name, values in block.channels.items() if len(values)}


class StopRequest:
    """Ctrl-C and SIGTERM ask the executor to stop at its next safe point (after a sensor
    block, between entries) rather than raising wherever the interpreter happens to be: a
    KeyboardInterrupt raised inside a garbage-collector callback is silently lost. A
    second Ctrl-C raises at once."""

    def __init__(self) -> None:
        self._requested = threading.Event()

    def check(self) -> None:
        if self._requested.is_set():
            raise Interrupted(INTERRUPTED)

    def _on_signal(self, signum, frame) -> None:
        if self._requested.is_set() and signum == signal.SIGINT:
            raise KeyboardInterrupt
        self._requested.set()

    @contextmanager
    def installed(self) -> Iterator[None]:
        if threading.current_thread() is not threading.main_thread():
            yield
            return
        previous = {sig: signal.signal(sig, self._on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
        try:
            yield
        finally:
            for sig, handler in previous.items():
                signal.signal(sig, handler)


def run_campaign(campaign_file: Path, out: Path, *, backend: str = "sim", resume: bool = False,
                 params_file: Path | None = None, sim_options: SimOptions | None = None,
                 confirm: Callable[[str], bool] = lambda text: True,
                 progress: CampaignProgress | None = None, can_traces: Sequence[str | Path] = (),
                 watch: bool = False) -> CampaignFolder:
    """Plan, refuse what exceeds a limit, then execute into the archive folder `out`,
    every frame on the bus also into each of `can_traces` (daq/can_trace.py); with watch,
    every sine run watched against the model whatever the campaign's [watch] says.

    A resumed archive keeps the parameter set it was planned with. Raises CampaignError,
    ParameterError, PlanError, ArchiveError, TraceError and NoSpaceLeft (the whole plan's run files
    would not fit on the disk) before anything moves or is written; NoSpaceLeft also
    between runs, before a run that would not fit.
    """
    from campaign.execution.folder import check_empty, resume_folder, start_folder
    from campaign.planning.plan import build_plan, check_plan
    from campaign.planning.predict import Predictor
    from campaign.planning.spec import load_campaign

    for template in can_traces:
        check_trace_name(template)
    campaign = load_campaign(campaign_file)
    if watch:
        campaign = replace(campaign, watch=replace(campaign.watch, enabled=True))
    folder = resume_folder(out, campaign_file) if resume else None
    if folder is None:
        check_empty(out)
    params = load_parameters(folder.parameters_path if folder else params_file)
    plan = check_plan(build_plan(campaign, Predictor(params)))
    require_free_space(out, sum(run_file_bytes(run.record_s * campaign.sample_rate_hz, len(CHANNELS))
                                for run in plan.runs))
    with CampaignFolder(Path(out)).locked():  # before anything is written: one writer per folder
        folder = folder or start_folder(out, campaign_file, plan.as_json(), params.to_toml())
        traces = open_traces(can_traces)
        try:
            with open_rig(campaign, backend, sim_options, confirm, traces) as (rig, operator):
                execute_plan(plan, folder, rig, operator, progress or CampaignProgress(), traces)
        finally:
            problems = stop_traces(traces)
    if problems:
        raise TraceError("; ".join(problems) + "; the run files are complete")
    return folder

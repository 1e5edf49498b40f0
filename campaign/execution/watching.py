"""The watch while a run records (`[watch]` in a campaign file, `regen run --watch`;
model/watch/, docs/watch.md): the record window's samples handed over block by block,
each whole excitation cycle predicted from its measured start as soon as its margin has
arrived, and the watch's events handed back to the executor, which writes them into the
run file and, on a stop, ends the run the safe way an interlock does (execute.py). After
each cycle the thread also leaves a ``WatchSnapshot`` of what it computed (the cycle's
measured and predicted curves, thinned; the recent whitened features; the statistics and
the events): the live view (campaign/report/live_view.py) draws it, predicting nothing.

The model's work (about 35 ms a cycle, a few seconds once to learn the reference) runs in
a thread of its own, so the acquisition loop only copies samples: the compiled
integrator releases the interpreter's lock, and the stream is never kept waiting.
"""

from __future__ import annotations

import queue
import threading
import time
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from model.comparison.measured_run import MeasuredRun
from model.parameters import ParameterSet
from model.watch import Event, Settings, Watcher
from model.watch.cycles import MARGIN_S, Cycle, compare_cycle
from model.watch.detector import Step

DRAIN_TIMEOUT_S = 30.0
"""How long closing waits for the cycles still queued."""
CURVE_POINTS = 96
"""Samples of each channel's last cycle kept for the live view (its curves are 56 dots wide)."""
RECENT_CYCLES = 30
"""Cycles of whitened features kept for the live view's strip."""


@dataclass(frozen=True)
class Timed:
    """An event and the end of its cycle on the run's time axis (s from the record's start)."""

    event: Event
    t_s: float


@dataclass(frozen=True, eq=False)
class WatchSnapshot:
    """The watch after its latest cycle, as the live view draws it; replaced whole (never
    changed) by the watch's thread, so a reader on another thread sees one cycle's state.
    Compared and hashed by identity: the live view caches its drawing per snapshot."""

    run_id: str
    good_cycles: int
    """Good cycles the reference is learnt from (Settings.good_cycles)."""
    learnt: int
    """Good cycles taken so far (good_cycles once the reference is learnt)."""
    cycle: int | None = None
    """The latest cycle judged (None: none yet)."""
    channels: tuple[str, ...] = ()
    measured: dict[str, np.ndarray] = field(default_factory=dict, repr=False)
    """The latest judged cycle's measured values, CURVE_POINTS a channel, in SI."""
    predicted: dict[str, np.ndarray] = field(default_factory=dict, repr=False)
    z: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 0)), repr=False)
    """(cycles, channels, features per channel): the recent cycles' whitened features."""
    step: Step | None = None
    """The latest statistics and their thresholds (None until the reference is learnt)."""
    events: tuple[Event, ...] = ()
    """Every event so far."""
    skipped: int = 0
    noisy: int = 0


class LiveWatch:
    """One run's watch, fed the record window's samples as they arrive."""

    def __init__(self, params: ParameterSet, run_id: str, frequency_hz: float, amplitude_m: float,
                 load_ohm: float | None, accumulator_l: float, sample_rate_hz: float, settings: Settings) -> None:
        self._template = dict(run_id=run_id, kind="sine", sample_rate_hz=sample_rate_hz, load_ohm=load_ohm,
                              accumulator_l=accumulator_l, frequency_hz=frequency_hz, amplitude_m=amplitude_m)
        self.run_id = run_id
        self._params, self._rate, self._period_s = params, sample_rate_hz, 1.0 / frequency_hz
        self._watcher = Watcher(params, frequency_hz, settings)
        self._inbox: queue.Queue[tuple[int, dict[str, np.ndarray]] | None] = queue.Queue()
        self._outbox: queue.Queue[Timed] = queue.Queue()
        self._failure: BaseException | None = None
        self._recent: deque[np.ndarray] = deque(maxlen=RECENT_CYCLES)
        self.snapshot = WatchSnapshot(run_id, settings.good_cycles, 0)
        """The watch after its latest cycle (read from any thread)."""
        self.cpu_s = 0.0
        """CPU time the watch's thread used, once it has ended (close)."""
        self._thread = threading.Thread(target=self._work, name=f"watch {run_id}", daemon=True)
        self._thread.start()

    def add(self, first_sample: int, channels: Mapping[str, np.ndarray]) -> None:
        """Samples first_sample.. of the record window (its numbering: the run file's)."""
        self._inbox.put((first_sample, {c: np.array(v, dtype=float) for c, v in channels.items()}))

    def events(self) -> list[Timed]:
        """The events raised since the last call. Raises what the watch's thread died of."""
        if self._failure is not None:
            raise RuntimeError(f"the watch failed: {self._failure}") from self._failure
        out = []
        while True:
            try:
                out.append(self._outbox.get_nowait())
            except queue.Empty:
                return out

    def close(self) -> None:
        """Stop the thread once the cycles already handed over are judged (or after
        DRAIN_TIMEOUT_S); closing again does nothing."""
        if self._thread.is_alive():
            self._inbox.put(None)
            self._thread.join(DRAIN_TIMEOUT_S)

    def _work(self) -> None:
        seq: list[np.ndarray] = []
        data: dict[str, list[np.ndarray]] = {}
        margin, cycle = int(round(MARGIN_S * self._rate)), int(round(self._period_s * self._rate))
        k = 0
        try:
            while (item := self._inbox.get()) is not None:
                first, channels = item
                n = len(next(iter(channels.values())))
                seq.append(np.arange(first, first + n))
                for c, v in channels.items():
                    data.setdefault(c, []).append(v)
                s = np.concatenate(seq)
                values = {c: np.concatenate(v) for c, v in data.items()}
                while not self._watcher.stopped and s[-1] >= margin + (k + 1) * cycle + margin:
                    self._judge(k, s, values, margin, cycle)
                    k += 1
                keep = s >= margin + k * cycle - margin
                seq, data = [s[keep]], {c: [v[keep]] for c, v in values.items()}
        except BaseException as exc:  # handed to the executor by events()
            self._failure = exc
        finally:
            self.cpu_s = time.thread_time()

    def _judge(self, k: int, s: np.ndarray, values: dict[str, np.ndarray], margin: int, cycle: int) -> None:
        start = margin + k * cycle
        inside = (s >= start - margin) & (s <= start + cycle + margin)
        judged = None
        if np.count_nonzero(inside) >= 64:
            piece = MeasuredRun(**self._template, time_s=s[inside] / self._rate,  # type: ignore[arg-type]
                                channels={c: v[inside] for c, v in values.items()})
            judged = compare_cycle(self._params, piece, k, start / self._rate)
        step = self._watcher.feed(k, judged)
        for event in step.events if step is not None else ():
            self._outbox.put(Timed(event, (start + cycle) / self._rate))
        self.snapshot = self._next_snapshot(k, judged, step)

    def _next_snapshot(self, k: int, judged: Cycle | None, step: Step | None) -> WatchSnapshot:
        """The snapshot after cycle k: its curves thinned, its whitened features added to the strip."""
        last, watcher = self.snapshot, self._watcher
        learnt = watcher.settings.good_cycles if watcher.detector is not None else len(watcher.good)
        channels, measured, predicted = last.channels, last.measured, last.predicted
        if judged is not None:
            channels = judged.prepared.channels
            pick = np.linspace(0, judged.prepared.index.size - 1, CURVE_POINTS).round().astype(int)
            measured = {c: judged.prepared.measured[c][pick] for c in channels}
            predicted = {c: judged.predicted[c][pick] for c in channels}
        if step is not None:
            self._recent.append(step.z.reshape(len(channels), -1))
        return WatchSnapshot(
            last.run_id, last.good_cycles, learnt, k, channels, measured, predicted,
            z=np.array(self._recent) if self._recent else last.z, step=step if step is not None else last.step,
            events=last.events + (step.events if step is not None else ()),
            skipped=len(watcher.skipped), noisy=len(watcher.noisy))

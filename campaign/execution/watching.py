"""The watch while a run records (`[watch]` in a campaign file, `regen run --watch`;
model/watch/, docs/watch.md): the record window's samples handed over block by block,
each whole excitation cycle predicted from its measured start as soon as its margin has
arrived, and the watch's events handed back to the executor, which writes them into the
run file and, on a stop, ends the run the safe way an interlock does (execute.py).

The model's work (about 35 ms a cycle, a few seconds once to learn the reference) runs in
a thread of its own, so the acquisition loop only copies samples: the compiled
integrator releases the interpreter's lock, and the stream is never kept waiting.
"""

from __future__ import annotations

import queue
import threading
import time
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from model.comparison.measured_run import MeasuredRun
from model.parameters import ParameterSet
from model.watch import Event, Settings, Watcher
from model.watch.cycles import MARGIN_S, compare_cycle

DRAIN_TIMEOUT_S = 30.0
"""How long closing waits for the cycles still queued."""


@dataclass(frozen=True)
class Timed:
    """An event and the end of its cycle on the run's time axis (s from the record's start)."""

    event: Event
    t_s: float


class LiveWatch:
    """One run's watch, fed the record window's samples as they arrive."""

    def __init__(self, params: ParameterSet, run_id: str, frequency_hz: float, amplitude_m: float,
                 load_ohm: float | None, accumulator_l: float, sample_rate_hz: float, settings: Settings) -> None:
        self._template = dict(run_id=run_id, kind="sine", sample_rate_hz=sample_rate_hz, load_ohm=load_ohm,
                              accumulator_l=accumulator_l, frequency_hz=frequency_hz, amplitude_m=amplitude_m)
        self._params, self._rate, self._period_s = params, sample_rate_hz, 1.0 / frequency_hz
        self._watcher = Watcher(params, frequency_hz, settings)
        self._inbox: queue.Queue[tuple[int, dict[str, np.ndarray]] | None] = queue.Queue()
        self._outbox: queue.Queue[Timed] = queue.Queue()
        self._failure: BaseException | None = None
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

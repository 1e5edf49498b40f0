"""Benchmark: the sensor stream from the simulated rig, over python-can's virtual bus,
through the host's HAL into the HDF5 recorder.

Streams 10 minutes of rig time (10 kHz, every channel; 1 Hz / 25 mm sine, 20 ohm,
0.32 L) twice in one process, without and then with a raw CAN trace of every frame
(daq/can_trace.py; `--trace FORMAT`, .blf by default), and prints for each
- samples/s and frames/s through the host (per wall second), and frames per rig second;
- lost samples (must be 0);
- the share of one core used by the host side (its receive and heartbeat threads, the
  consumer and the recorder's flush thread; the simulated rig's thread is shown apart),
  and what that is per rig second: the share of a core a real-time rig would take;
- wall time per simulated second;
- the bus load these frames would put on a real 1/5 Mbit/s CAN FD bus, with the
  stuffing of the sensor frames counted exactly (docs/can-protocol.md, "Bus load");

then the trace's cost: host CPU per rig second with the trace against without (a ratio
in the same process, so other load on the machine cancels out as far as it can), and the
frames the trace holds against the frames the host counted.

With `--watch`, the second stream is watched against the model in place of the trace (the
live watch of `regen run --watch`, campaign/execution/watching.py, its thread's CPU counted
as the host's), and the ratio printed is the watch's cost; a third stream is watched with
the live view drawn as `regen run --watch` draws it on a terminal (rich's Live at
REFRESH_HZ, 80 x 24, written to /dev/null; its drawing thread's CPU counted as the host's).
The view's cost goes with the wall clock (a few redraws a second) and with the cycles (one
layout each), so only a stream at the rig's own pace measures it as the real rig would
see it: `--realtime` paces the simulated rig to the wall clock (each stream then takes its
rig time). Unpaced, its share of a core in real time (its CPU per wall second, added to
the rest's per rig second) overstates it by the cycles laid out faster than real time.

Run: .venv/bin/python bench/stream.py [--duration-s 600] [--trace .blf|.asc|.log|.mf4|.csv] [--watch [--realtime]]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import threading
import time
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

import can
import numpy as np
from rich.console import Console
from rich.live import Live

from campaign.execution.watching import LiveWatch
from campaign.report.live_view import REFRESH_HZ, watch_view
from daq import busload
from daq.adc import physical_to_counts
from daq.bus import BusConfig
from daq.can_rig import CanRig
from daq.can_trace import TRACE_FORMATS, CanTrace
from daq.channels import CHANNEL_NAMES, CHANNELS
from daq.codec import Codec
from daq.runfile import ChannelInfo, RunFile, RunWriter
from daq.sim import SimulatedRig
from model import load_parameters
from model.watch import Settings

RATE_HZ = 10_000
HOST_THREADS = ("MainThread", "regen-host-rx", "regen-host-heartbeat", "RunWriter flush", "regen-can-trace")
STUFFING_SAMPLE_FRAMES = 3_000
WARM_UP_S = 2.0
PENDING_FRAMES_LEFT = 10
"""Frames the trace may still hold when the clock stops (heartbeats keep coming)."""


def thread_cpu_s() -> dict[str, float]:
    """CPU time of every live thread, by name."""
    return {t.name: time.clock_gettime(time.pthread_getcpuclockid(t.ident)) for t in threading.enumerate()}


def is_host(thread_name: str) -> bool:
    return thread_name.startswith(HOST_THREADS)


def thread_cpu(thread: threading.Thread) -> float:
    assert thread.ident is not None
    return time.clock_gettime(time.pthread_getcpuclockid(thread.ident))


class View:
    """The live view of a watch, drawn as `regen run --watch` draws it on an 80 x 24
    terminal, into /dev/null; `stop` gives the CPU its drawing thread used."""

    def __init__(self, watch: LiveWatch) -> None:
        self._sink = open(os.devnull, "w")
        console = Console(file=self._sink, force_terminal=True, width=80, height=24, color_system="truecolor")
        self._live = Live(get_renderable=lambda: watch_view(watch.snapshot), console=console,
                          refresh_per_second=REFRESH_HZ)
        before = set(threading.enumerate())
        self._live.start()
        self._thread = (set(threading.enumerate()) - before).pop()

    def stop(self) -> float:
        cpu_s = thread_cpu(self._thread)
        self._live.stop()
        self._sink.close()
        return cpu_s


def record(rig: CanRig, writer: RunWriter, n_samples: int, watch: LiveWatch | None = None) -> tuple[int, int]:
    """Blocks into the recorder (and the watch) until n_samples are covered: (received, lost in between)."""
    received = lost = 0
    for block in rig.sensors.blocks():
        writer.append(block.channels, first_seq=block.first_sample)
        if watch is not None:
            watch.add(block.first_sample, block.channels)
            watch.events()
        received += block.n_samples
        lost += block.missing_before
        if block.end_sample >= n_samples:
            return received, lost
    raise RuntimeError("the stream ended early")


def sensor_frame_load(path: Path, bitrate: float, data_bitrate: float) -> tuple[float, int]:
    """Bus share of the sensor stream, stuffing counted on frames rebuilt from the file."""
    codec = Codec()
    run = RunFile(path)
    n = 3 * STUFFING_SAMPLE_FRAMES
    start = (run.n_samples - n) // 2
    values = np.column_stack([run.channel(name)[start:start + n] for name in CHANNEL_NAMES])
    counts = physical_to_counts(values, CHANNELS).reshape(STUFFING_SAMPLE_FRAMES, 3, len(CHANNELS))
    rows = codec.sensor.pack(start + 3 * np.arange(STUFFING_SAMPLE_FRAMES), np.full(STUFFING_SAMPLE_FRAMES, 3), counts)
    bits = [busload.frame_bits(codec.sensor.frame_id, row.tobytes()) for row in rows]
    mean_s = float(np.mean([b.duration_s(bitrate, data_bitrate) for b in bits]))
    return mean_s * RATE_HZ / 3, STUFFING_SAMPLE_FRAMES


def other_frames_load(bitrate: float, data_bitrate: float) -> float:
    """Status, heartbeats, host heartbeats at their documented rates, worst-case stuffing."""
    traffic = {busload.worst_case_bits(12): 200, busload.worst_case_bits(8): 200 + 200 + 100}
    return busload.load(traffic, bitrate, data_bitrate)


@dataclass(frozen=True)
class Stream:
    rig_s: float
    wall_s: float
    received: int
    lost: int
    gap_events: int
    frames: int
    host_cpu_s: float
    sim_cpu_s: float
    sensor_load: float
    measured_frames: int
    traced_frames: int | None
    watch_cpu_s: float = 0.0
    """CPU of the watch's thread (counted in host_cpu_s too)."""
    view_cpu_s: float = 0.0
    """CPU of the live view's drawing (counted in host_cpu_s too)."""

    @property
    def real_time_share(self) -> float:
        """Share of a core the host would take streaming in real time: the stream and the
        watch per rig second, the view per wall second."""
        return (self.host_cpu_s - self.view_cpu_s) / self.rig_s + self.view_cpu_s / self.wall_s


def stream(duration_s: float, folder: Path, name: str, trace_suffix: str | None, watched: bool = False,
           viewed: bool = False, realtime: bool = False) -> Stream:
    """One acquisition of duration_s rig time into a run file, traced or not, watched or not
    (viewed: watched, with the live view drawn); realtime: the rig paced to the wall clock."""
    n_samples = int(duration_s * RATE_HZ)
    config = BusConfig(channel=f"bench-stream-{name}")
    trace = CanTrace(folder / f"{name}{trace_suffix}") if trace_suffix else None
    with SimulatedRig(config, accumulator_l=0.32, realtime=realtime), CanRig.open(config, listeners=[trace] if trace else []) as rig:
        rig.load_bank.set_resistance_ohm(20.0)
        rig.sensors.start(RATE_HZ)
        rig.actuator.sine(1.0, 0.025)
        path = folder / f"{name}.h5"
        writer = RunWriter(path, run_id=name, campaign_id="bench", kind="sine",
                           conditions={"frequency_hz": 1.0, "amplitude_m": 0.025, "load_ohm": 20.0, "accumulator_l": 0.32},
                           sample_rate_hz=RATE_HZ, started_utc=datetime.now(UTC),
                           channels=[ChannelInfo.nominal(name) for name in CHANNEL_NAMES])
        watch = (LiveWatch(load_parameters(), name, 1.0, 0.025, 20.0, 0.32, RATE_HZ, Settings())
                 if watched or viewed else None)
        view = View(watch) if viewed and watch is not None else None
        cpu_before, frames_before, wall_before = thread_cpu_s(), rig.frames_received, time.perf_counter()
        received, lost = record(rig, writer, n_samples, watch)
        frames_after = rig.frames_received
        rig.sensors.stop()
        if watch is not None:
            watch.close()  # the cycles it is behind on (the rig streams faster than real time) counted in full
        view_cpu_s = view.stop() if view is not None else 0.0
        while trace is not None and trace.pending > PENDING_FRAMES_LEFT:  # the trace's work counted in full
            time.sleep(0.001)
        cpu_after, wall_after = thread_cpu_s(), time.perf_counter()
        gap_events = [e for e in rig.events() if e.kind in ("gap", "host_overrun")]
        writer.close(complete=True)
    total_frames = rig.frames_received + rig.frames_sent  # the link has stopped: final
    traced = None
    if trace is not None:
        trace.stop()
        traced = sum(1 for _ in can.LogReader(trace.path)) - total_frames  # type: ignore[arg-type]
    sensor_load, measured_frames = sensor_frame_load(path, 1e6, 5e6)
    used = {name: cpu_after[name] - cpu_before.get(name, 0.0) for name in cpu_after}
    return Stream(rig_s=received / RATE_HZ, wall_s=wall_after - wall_before, received=received, lost=lost,
                  gap_events=len(gap_events), frames=frames_after - frames_before,
                  host_cpu_s=sum(seconds for name, seconds in used.items() if is_host(name))
                  + (watch.cpu_s if watch is not None else 0.0) + view_cpu_s,
                  watch_cpu_s=watch.cpu_s if watch is not None else 0.0,
                  sim_cpu_s=used.get("regen-sim", 0.0), sensor_load=sensor_load, measured_frames=measured_frames,
                  traced_frames=traced, view_cpu_s=view_cpu_s)


def report(label: str, s: Stream) -> None:
    print(f"-- {label}")
    print(f"rig time streamed     {s.rig_s:.1f} s of {len(CHANNEL_NAMES)} channels at {RATE_HZ} Hz, in {s.wall_s:.1f} s wall")
    print(f"samples/s             {s.received / s.wall_s:,.0f}")
    print(f"frames/s              {s.frames / s.wall_s:,.0f} through the host ({s.frames / s.rig_s:,.0f} per rig second)")
    print(f"lost samples          {s.lost} (gap events after the window: {s.gap_events})")
    print(f"host side             {s.host_cpu_s / s.wall_s:.1%} of one core  (simulated rig: {s.sim_cpu_s / s.wall_s:.1%}); "
          f"{s.host_cpu_s / s.rig_s * 1e3:.0f} ms CPU per rig second, {s.host_cpu_s / s.rig_s:.1%} of a core in real time")
    print(f"time per rig second   {s.wall_s / s.rig_s * 1e3:.1f} ms")
    print(f"bus load at 1/5 Mbit/s {s.sensor_load + other_frames_load(1e6, 5e6):.1%} "
          f"(sensor stream {s.sensor_load:.1%}, stuffing counted on {s.measured_frames} frames)")


def main_watched(duration_s: float, realtime: bool) -> None:
    """The stream plain, watched, and watched with the live view; the watch's and the view's cost."""
    with tempfile.TemporaryDirectory() as folder:
        stream(WARM_UP_S, Path(folder), "warm-up", None)
        plain = stream(duration_s, Path(folder), "plain", None, realtime=realtime)
        watched = stream(duration_s, Path(folder), "watched", None, watched=True, realtime=realtime)
        viewed = stream(duration_s, Path(folder), "viewed", None, viewed=True, realtime=realtime)
    report("without the watch", plain)
    report("watched against the model (regen run --watch --no-live)", watched)
    report("watched, the live view drawn (regen run --watch on a terminal)", viewed)
    print("-- the watch's and the view's cost")
    print(f"host CPU per rig second, watched / plain  {(watched.host_cpu_s / watched.rig_s) / (plain.host_cpu_s / plain.rig_s):.2f}")
    print(f"the watch alone: {(watched.host_cpu_s - plain.host_cpu_s * watched.rig_s / plain.rig_s) / watched.rig_s:.1%} "
          f"of a core in real time at 1 Hz (its thread's own CPU: {watched.watch_cpu_s / watched.rig_s:.1%})")
    print(f"the view's drawing: {viewed.view_cpu_s / viewed.wall_s:.1%} of a core ({viewed.view_cpu_s * 1e3 / (viewed.wall_s * REFRESH_HZ):.1f} ms "
          f"a frame at {REFRESH_HZ:g} Hz, each cycle's layout included)")
    print("share of a core in real time at 1 Hz (host side; the view per wall second):")
    for label, s in (("plain", plain), ("watched", watched), ("watched + live view", viewed)):
        print(f"  {label:<20} {s.real_time_share:.1%}   lost samples {s.lost}")
    if any(s.lost or s.gap_events for s in (plain, watched, viewed)):
        raise SystemExit("samples were lost")


def main(duration_s: float, trace_suffix: str) -> None:
    with tempfile.TemporaryDirectory() as folder:
        stream(WARM_UP_S, Path(folder), "warm-up", trace_suffix)  # compiles and caches what both need
        plain = stream(duration_s, Path(folder), "plain", None)
        traced = stream(duration_s, Path(folder), "traced", trace_suffix)
    report("without a trace", plain)
    report(f"with a {trace_suffix} trace of every frame", traced)
    cost = (traced.host_cpu_s / traced.rig_s) / (plain.host_cpu_s / plain.rig_s)
    print("-- the trace's cost")
    print(f"host CPU per rig second, traced / plain   {cost:.2f}")
    print(f"wall time per rig second, traced / plain  {(traced.wall_s / traced.rig_s) / (plain.wall_s / plain.rig_s):.2f}")
    print(f"frames in the trace beyond the host's count: {traced.traced_frames} (must be 0)")
    if plain.lost or plain.gap_events or traced.lost or traced.gap_events:
        raise SystemExit("samples were lost")
    if traced.traced_frames:
        raise SystemExit("the trace does not hold exactly the frames the host counted")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration-s", type=float, default=600.0, help="rig time to stream, each time (default 600 s)")
    parser.add_argument("--trace", choices=sorted(TRACE_FORMATS), default=".blf", help="trace format (default .blf)")
    parser.add_argument("--watch", action="store_true", help="the second stream watched against the model, not traced; "
                        "a third watched with the live view drawn")
    parser.add_argument("--realtime", action="store_true", help="with --watch: the rig paced to the wall clock, as at "
                        "the real rig (each stream then takes its duration)")
    arguments = parser.parse_args()
    if arguments.watch:
        main_watched(arguments.duration_s, arguments.realtime)
    else:
        main(arguments.duration_s, arguments.trace)

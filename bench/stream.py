"""Benchmark: the sensor stream from the simulated rig, over python-can's virtual bus,
through the host's HAL into the HDF5 recorder.

Streams 10 minutes of rig time (10 kHz, every channel; 1 Hz / 25 mm sine, 20 ohm,
0.32 L) and prints
- samples/s and frames/s through the host (per wall second), and frames per rig second;
- lost samples (must be 0);
- the share of one core used by the host side (its receive and heartbeat threads, the
  consumer and the recorder's flush thread; the simulated rig's thread is shown apart),
  and what that is per rig second: the share of a core a real-time rig would take;
- wall time per simulated second;
- the bus load these frames would put on a real 1/5 Mbit/s CAN FD bus, with the
  stuffing of the sensor frames counted exactly (docs/can-protocol.md, "Bus load").

Run: .venv/bin/python bench/stream.py [--duration-s 600]
"""

from __future__ import annotations

import argparse
import tempfile
import threading
import time
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from daq import busload
from daq.adc import physical_to_counts
from daq.bus import BusConfig
from daq.can_rig import CanRig
from daq.channels import CHANNEL_NAMES, CHANNELS
from daq.codec import Codec
from daq.runfile import ChannelInfo, RunFile, RunWriter
from daq.sim import SimulatedRig

RATE_HZ = 10_000
HOST_THREADS = ("MainThread", "regen-host-rx", "regen-host-heartbeat", "RunWriter flush")
STUFFING_SAMPLE_FRAMES = 3_000


def thread_cpu_s() -> dict[str, float]:
    """CPU time of every live thread, by name."""
    return {t.name: time.clock_gettime(time.pthread_getcpuclockid(t.ident)) for t in threading.enumerate()}


def is_host(thread_name: str) -> bool:
    return thread_name.startswith(HOST_THREADS)


def record(rig: CanRig, writer: RunWriter, n_samples: int) -> tuple[int, int]:
    """Blocks into the recorder until n_samples are covered: (received, lost in between)."""
    received = lost = 0
    for block in rig.sensors.blocks():
        writer.append(block.channels, first_seq=block.first_sample)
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


def main(duration_s: float) -> None:
    n_samples = int(duration_s * RATE_HZ)
    config = BusConfig(channel="bench-stream")
    with tempfile.TemporaryDirectory() as folder, SimulatedRig(config, accumulator_l=0.32), \
            CanRig.open(config) as rig:
        rig.load_bank.set_resistance_ohm(20.0)
        rig.sensors.start(RATE_HZ)
        rig.actuator.sine(1.0, 0.025)
        path = Path(folder) / "bench.h5"
        writer = RunWriter(path, run_id="bench", campaign_id="bench", kind="sine",
                           conditions={"frequency_hz": 1.0, "amplitude_m": 0.025, "load_ohm": 20.0, "accumulator_l": 0.32},
                           sample_rate_hz=RATE_HZ, started_utc=datetime.now(UTC),
                           channels=[ChannelInfo.nominal(name) for name in CHANNEL_NAMES])
        cpu_before, frames_before, wall_before = thread_cpu_s(), rig.frames_received, time.perf_counter()
        received, lost = record(rig, writer, n_samples)
        cpu_after, frames_after, wall_after = thread_cpu_s(), rig.frames_received, time.perf_counter()
        rig.sensors.stop()
        gap_events = [e for e in rig.events() if e.kind in ("gap", "host_overrun")]
        writer.close(complete=True)
        sensor_load, measured_frames = sensor_frame_load(path, 1e6, 5e6)
    wall_s = wall_after - wall_before
    rig_s = received / RATE_HZ
    used = {name: cpu_after[name] - cpu_before.get(name, 0.0) for name in cpu_after}
    host_s = sum(seconds for name, seconds in used.items() if is_host(name))
    frames = frames_after - frames_before
    print(f"rig time streamed     {rig_s:.1f} s of {len(CHANNEL_NAMES)} channels at {RATE_HZ} Hz, in {wall_s:.1f} s wall")
    print(f"samples/s             {received / wall_s:,.0f}")
    print(f"frames/s              {frames / wall_s:,.0f} through the host ({frames / rig_s:,.0f} per rig second)")
    print(f"lost samples          {lost} (gap events after the window: {len(gap_events)})")
    print(f"host side             {host_s / wall_s:.1%} of one core  (simulated rig: {used.get('regen-sim', 0.0) / wall_s:.1%}); "
          f"{host_s / rig_s * 1e3:.0f} ms CPU per rig second, {host_s / rig_s:.1%} of a core in real time")
    print(f"time per rig second   {wall_s / rig_s * 1e3:.1f} ms")
    print(f"bus load at 1/5 Mbit/s {sensor_load + other_frames_load(1e6, 5e6):.1%} "
          f"(sensor stream {sensor_load:.1%}, stuffing counted on {measured_frames} frames)")
    if lost or gap_events:
        raise SystemExit("samples were lost")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration-s", type=float, default=600.0, help="rig time to stream (default 600 s)")
    main(parser.parse_args().duration_s)

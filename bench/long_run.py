"""Benchmark: long runs as whole `regen simulate` processes (issue 25).

1. A 600 s class C road run written to a run file, `regen simulate --kind road
   --road-class C --duration-s 600 --out f.h5`, by the code before issue 25 (BASELINE,
   unpacked by `git archive` into a temporary folder and run on this venv: every channel
   held in memory, the road a cosine and a sine per harmonic and sample) and by this
   checkout (streamed block by block, the road by rotated phasors): each one's peak RSS and
   wall time (the peak from /proc/self/status at the process's exit, PEAK_AT_EXIT). Each side runs a 0.1 s simulation first, so
   that numba's on-disk cache is filled and the timed run pays loading it, not compiling.
   With --hour, also this checkout's 3600 s run (about 4 GB of run file).
2. Throughput as users get it: 60 s more of a 1 Hz sine at 10 kHz as a whole process,
   the median of five `regen simulate --duration-s 70` less the median of five
   `--duration-s 10` (start-up and the first 10 s cancel), against the compiled
   Rosenbrock peer of bench/simulate.py timed the same way, in the same rounds: its whole
   job (the excitation, the states, the channels after, the summary after) as a process
   of its own (`bench/long_run.py --peer-s 70`, less `--peer-s 10`), and its integration
   alone in this process (issue 25's measure: 0.67 s, 89x real time, against 0.41 s for
   ours). Ratios peer / ours (target >= 2). The code before the streamed run's parts took
   simulate()'s steps and reused their buffers (BEFORE, unpacked as BASELINE is) is timed
   the same way in the same rounds, its ratio printed beside. Each time is the process's
   wall time and its CPU seconds (user + system, from wait4), both medians.

The machine's other load falls on both sides of a ratio alike (taken in turns); wall
times alone are this machine's at this moment. Run: .venv/bin/python bench/long_run.py
[--hour] [--baseline REV] [--before REV] [--rounds N] [--throughput-only]
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from io import BytesIO
from pathlib import Path

import numpy as np

from model import Experiment, Sine, load_parameters
from model.rosenbrock import N_STATS
from model.simulator import DEFAULT_MAX_STEP_S, DEFAULT_RTOL
from model.solution import Solution
from model.system import N_STATES, STATE_NOMINALS, build_constants, initial_state

sys.path.insert(0, str(Path(__file__).resolve().parent))
from simulate import peer_integrate  # noqa: E402  (bench/simulate.py's peer)

ROOT = Path(__file__).resolve().parents[1]
BASELINE = "db846c6"
"""main before issue 25: simulate() in one block, RoadProfile.sample a cos and sin per harmonic."""
BEFORE = "dace2aa"
"""main before the streamed run's parts took simulate()'s steps in reused buffers."""
ROAD = ("simulate", "--kind", "road", "--road-class", "C")
FS_HZ = 10_000.0
ROUNDS = 5


PEAK_AT_EXIT = """
import atexit, runpy, sys
report = sys.argv.pop(1)
atexit.register(lambda: open(report, "w").write(open("/proc/self/status").read()))
sys.argv[0] = "regen"
runpy.run_module(sys.argv.pop(1), run_name="__main__")
"""
"""Runs a module as `python -m` does and writes /proc/self/status at exit: its VmHWM is
the process's own peak RSS. (wait4's ru_maxrss is not: Linux keeps across exec the peak
of the forked copy of this process, whose channels and compiled code run to 600 MB.)"""


def process(checkout: Path, module: str, *args: str) -> tuple[float, float, float]:
    """`python -m module ARGS` from checkout, a process of its own: wall time (s), peak RSS
    (MB), CPU time (s, user + system)."""
    with tempfile.NamedTemporaryFile(suffix=".status") as status:
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        proc = subprocess.run([sys.executable, "-c", PEAK_AT_EXIT, status.name, module, *args], cwd=checkout,
                              stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                              env={**os.environ, "PYTHONPATH": str(checkout)})
        wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime
        if proc.returncode != 0:
            raise RuntimeError(f"{module} {' '.join(args)} in {checkout} exited {proc.returncode}: {proc.stderr}")
        hwm_kb = next(int(line.split()[1]) for line in Path(status.name).read_text().splitlines()
                      if line.startswith("VmHWM:"))
    return wall, hwm_kb / 1024.0, cpu


def regen(checkout: Path, *args: str) -> tuple[float, float, float]:
    """`regen ARGS` from checkout: wall time (s), peak RSS (MB), CPU time (s)."""
    return process(checkout, "campaign.cli", *args)


def unpack(rev: str, into: Path) -> Path:
    """The repository at rev, as files under into (no .git)."""
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev], check=True, capture_output=True).stdout
    with tarfile.open(fileobj=BytesIO(archive)) as tar:
        tar.extractall(into, filter="data")
    return into


def road_run(checkout: Path, folder: Path, duration_s: float) -> tuple[float, float, float]:
    regen(checkout, "simulate", "--duration-s", "0.1")  # numba's cache for this checkout, filled
    out = folder / f"road-{checkout.name}-{duration_s:g}s.h5"
    try:
        return regen(checkout, *ROAD, "--duration-s", f"{duration_s:g}", "--out", str(out))
    finally:
        out.unlink(missing_ok=True)


def peer_runs(duration_s: float):
    """The peer over duration_s of the bench's sine: integration alone, and its whole job."""
    params = load_parameters()
    c = build_constants(params, 0.32, 20.0)
    excitation = Sine(1.0, 0.025)
    t = np.arange(int(round(duration_s * FS_HZ)) + 1) / FS_HZ
    x, v, a = excitation.sample(t)

    def integrate(xs, vs, accs):
        states = np.empty((t.size, N_STATES))
        states[0] = initial_state(c)
        peer_integrate(initial_state(c), 1.0 / FS_HZ, xs, vs, accs, c, DEFAULT_RTOL, 1e-6, DEFAULT_MAX_STEP_S,
                       STATE_NOMINALS, states[1:], np.zeros(N_STATS, dtype=np.int64))
        return states

    def whole_job():
        from model.derived import DERIVED_NAMES
        from model.derived_kernel import N_CHANNELS, derive_block

        xs, vs, accs = excitation.sample(t)
        states = integrate(xs, vs, accs)
        derived = np.empty((N_CHANNELS, t.size))
        derive_block(np.ascontiguousarray(states.T), xs, vs, c, derived)
        sol = Solution(time_s=t, channels={**dict(zip(DERIVED_NAMES, derived)), "displacement_m": xs,
                                           "velocity_m_s": vs},
                       conditions={}, constants=c, j_t=params["j_t_kg_m2"], l_in=params["l_in_h"],
                       period_s=Experiment("sine", excitation, 20.0, 0.32, duration_s).period_s)
        return sol.summary()

    return (lambda: integrate(x, v, a)), whole_job


def timed(run) -> float:
    t0 = time.perf_counter()
    run()
    return time.perf_counter() - t0


def throughput(before: Path, rounds: int) -> None:
    peer_alone, _ = peer_runs(60.0)
    peer_alone()  # compiled
    sides = {"ours": ROOT, "before": before}
    for checkout in sides.values():
        regen(checkout, "simulate", "--duration-s", "0.1")  # numba's cache for this checkout, filled
    wall: dict[str, list[float]] = {}
    cpu: dict[str, list[float]] = {}
    for _ in range(rounds):
        for seconds in ("70", "10"):
            for side, checkout in sides.items():
                _add(wall, cpu, f"{side}_{seconds}", regen(checkout, "simulate", "--duration-s", seconds))
            _add(wall, cpu, f"peer_{seconds}", process(ROOT, "bench.long_run", "--peer-s", seconds))
        t0 = time.process_time()
        wall.setdefault("peer_alone", []).append(timed(peer_alone))
        cpu.setdefault("peer_alone", []).append(time.process_time() - t0)
    med = {name: statistics.median(values) for name, values in wall.items()}
    med_cpu = {name: statistics.median(values) for name, values in cpu.items()}
    more = {side: med[f"{side}_70"] - med[f"{side}_10"] for side in ("ours", "before", "peer")}
    more_cpu = {side: med_cpu[f"{side}_70"] - med_cpu[f"{side}_10"] for side in ("ours", "before", "peer")}
    print(f"60 s more of 1 Hz / 25 mm / 20 ohm / 0.32 L at 10 kHz, medians of {rounds}, in turns"
          f" (load average {' '.join(f'{x:.2f}' for x in os.getloadavg())} at the end):")
    for side, label in (("ours", "ours (this checkout)"), ("before", f"before ({before.name})"),
                        ("peer", "peer (bench/simulate.py's, its whole job as a process: excitation, states,"
                                 " channels, summary)")):
        print(f"  {label}: --duration-s 70 {med[f'{side}_70']:.3f} s ({med_cpu[f'{side}_70']:.3f} s CPU), 10:"
              f" {med[f'{side}_10']:.3f} s ({med_cpu[f'{side}_10']:.3f} s CPU); the difference {more[side]:.3f} s"
              f" ({more_cpu[side]:.3f} s CPU), {60.0 / more[side]:.0f} x real time")
    print(f"  peer, integration alone in this process (issue 25's measure, 0.67 s there): {med['peer_alone']:.3f} s"
          f" ({med_cpu['peer_alone']:.3f} s CPU), {60.0 / med['peer_alone']:.0f} x real time")
    for side in ("ours", "before"):
        print(f"ratio peer / {side:6}, whole processes:   wall {more['peer'] / more[side]:5.2f}, CPU"
              f" {more_cpu['peer'] / more_cpu[side]:5.2f}   (target >= 2)")
        print(f"ratio peer integration alone / {side:6}: wall {med['peer_alone'] / more[side]:5.2f}, CPU"
              f" {med_cpu['peer_alone'] / more_cpu[side]:5.2f}   (issue 25: 1.6)")


def _add(wall: dict[str, list[float]], cpu: dict[str, list[float]], name: str, result: tuple[float, ...]) -> None:
    wall.setdefault(name, []).append(result[0])
    cpu.setdefault(name, []).append(result[2])


def peer_process(duration_s: float) -> None:
    """The peer's whole job over duration_s, as a process of its own would run it."""
    _, whole_job = peer_runs(duration_s)
    whole_job()


def long_runs(folder: Path, baseline: str, hour: bool) -> None:
    old = unpack(baseline, folder / "baseline")
    new_wall, new_rss, _ = road_run(ROOT, folder, 600.0)
    old_wall, old_rss, _ = road_run(old, folder, 600.0)
    print(f"regen simulate {' '.join(ROAD[1:])} --duration-s 600 --out f.h5 (whole process, its peak RSS):")
    print(f"  old ({baseline}): {old_wall:6.1f} s  {old_rss:7.0f} MB")
    print(f"  new (this checkout): {new_wall:6.1f} s  {new_rss:7.0f} MB   (targets: < 30 s, < 600 MB)")
    print(f"ratio old / new: wall {old_wall / new_wall:5.1f}, peak RSS {old_rss / new_rss:5.1f}")
    if hour:
        wall, rss, _ = road_run(ROOT, folder, 3600.0)
        print(f"  new, --duration-s 3600: {wall:6.1f} s  {rss:7.0f} MB   (target: < 600 MB)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", default=BASELINE, help="the revision to compare with (git)")
    parser.add_argument("--before", default=BEFORE, help="the revision whose throughput is printed beside (git)")
    parser.add_argument("--hour", action="store_true", help="also this checkout's 3600 s road run")
    parser.add_argument("--rounds", type=int, default=ROUNDS, help="rounds of the throughput's processes")
    parser.add_argument("--throughput-only", action="store_true", help="the throughput alone, not the long road runs")
    parser.add_argument("--peer-s", type=float, help=argparse.SUPPRESS)  # one peer process (throughput())
    args = parser.parse_args()
    if args.peer_s is not None:
        peer_process(args.peer_s)
        return
    with tempfile.TemporaryDirectory(prefix="regen-long-run-") as tmp:
        folder = Path(tmp)
        throughput(unpack(args.before, folder / "before"), args.rounds)
        if not args.throughput_only:
            long_runs(folder, args.baseline, args.hour)


if __name__ == "__main__":
    main()

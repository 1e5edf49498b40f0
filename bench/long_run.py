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
   ours). Ratios peer / ours (target >= 2).

The machine's other load falls on both sides of a ratio alike (taken in turns); wall
times alone are this machine's at this moment. Run: .venv/bin/python bench/long_run.py
[--hour] [--baseline REV]
"""

from __future__ import annotations

import argparse
import os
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


def process(checkout: Path, module: str, *args: str) -> tuple[float, float]:
    """`python -m module ARGS` from checkout, a process of its own: wall time (s), peak RSS (MB)."""
    with tempfile.NamedTemporaryFile(suffix=".status") as status:
        t0 = time.perf_counter()
        proc = subprocess.run([sys.executable, "-c", PEAK_AT_EXIT, status.name, module, *args], cwd=checkout,
                              stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                              env={**os.environ, "PYTHONPATH": str(checkout)})
        wall = time.perf_counter() - t0
        if proc.returncode != 0:
            raise RuntimeError(f"{module} {' '.join(args)} in {checkout} exited {proc.returncode}: {proc.stderr}")
        hwm_kb = next(int(line.split()[1]) for line in Path(status.name).read_text().splitlines()
                      if line.startswith("VmHWM:"))
    return wall, hwm_kb / 1024.0


def regen(checkout: Path, *args: str) -> tuple[float, float]:
    """`regen ARGS` from checkout: wall time (s), peak RSS (MB)."""
    return process(checkout, "campaign.cli", *args)


def unpack(rev: str, into: Path) -> Path:
    """The repository at rev, as files under into (no .git)."""
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev], check=True, capture_output=True).stdout
    with tarfile.open(fileobj=BytesIO(archive)) as tar:
        tar.extractall(into, filter="data")
    return into


def road_run(checkout: Path, folder: Path, duration_s: float) -> tuple[float, float]:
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


def throughput() -> None:
    peer_alone, _ = peer_runs(60.0)
    peer_alone()  # compiled
    regen(ROOT, "simulate", "--duration-s", "0.1")
    times: dict[str, list[float]] = {"70": [], "10": [], "peer_70": [], "peer_10": [], "peer_alone": []}
    for _ in range(ROUNDS):
        for seconds in ("70", "10"):
            times[seconds].append(regen(ROOT, "simulate", "--duration-s", seconds)[0])
            times[f"peer_{seconds}"].append(process(ROOT, "bench.long_run", "--peer-s", seconds)[0])
        times["peer_alone"].append(timed(peer_alone))
    med = {name: statistics.median(values) for name, values in times.items()}
    ours, peer = med["70"] - med["10"], med["peer_70"] - med["peer_10"]
    print(f"60 s more of 1 Hz / 25 mm / 20 ohm / 0.32 L at 10 kHz, medians of {ROUNDS}, in turns:")
    print(f"  ours: regen simulate --duration-s 70: {med['70']:.3f} s, --duration-s 10: {med['10']:.3f} s (the start-up"
          f" and the first 10 s); the difference {ours:.3f} s, {60.0 / ours:.0f} x real time")
    print(f"  peer (bench/simulate.py's, its whole job as a process: excitation, states, channels, summary):"
          f" {med['peer_70']:.3f} s less {med['peer_10']:.3f} s = {peer:.3f} s, {60.0 / peer:.0f} x real time")
    print(f"  peer, integration alone in this process (issue 25's measure, 0.67 s there): {med['peer_alone']:.3f} s,"
          f" {60.0 / med['peer_alone']:.0f} x real time")
    print(f"ratio peer / ours, whole processes:              {peer / ours:5.2f}   (target >= 2)")
    print(f"ratio peer integration alone / ours (process):   {med['peer_alone'] / ours:5.2f}   (issue 25: 1.6)")


def peer_process(duration_s: float) -> None:
    """The peer's whole job over duration_s, as a process of its own would run it."""
    _, whole_job = peer_runs(duration_s)
    whole_job()


def long_runs(baseline: str, hour: bool) -> None:
    with tempfile.TemporaryDirectory(prefix="regen-long-run-") as tmp:
        folder = Path(tmp)
        old = unpack(baseline, folder / "baseline")
        new_wall, new_rss = road_run(ROOT, folder, 600.0)
        old_wall, old_rss = road_run(old, folder, 600.0)
        print(f"regen simulate {' '.join(ROAD[1:])} --duration-s 600 --out f.h5 (whole process, its peak RSS):")
        print(f"  old ({baseline}): {old_wall:6.1f} s  {old_rss:7.0f} MB")
        print(f"  new (this checkout): {new_wall:6.1f} s  {new_rss:7.0f} MB   (targets: < 30 s, < 600 MB)")
        print(f"ratio old / new: wall {old_wall / new_wall:5.1f}, peak RSS {old_rss / new_rss:5.1f}")
        if hour:
            wall, rss = road_run(ROOT, folder, 3600.0)
            print(f"  new, --duration-s 3600: {wall:6.1f} s  {rss:7.0f} MB   (target: < 600 MB)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", default=BASELINE, help="the revision to compare with (git)")
    parser.add_argument("--hour", action="store_true", help="also this checkout's 3600 s road run")
    parser.add_argument("--peer-s", type=float, help=argparse.SUPPRESS)  # one peer process (throughput())
    args = parser.parse_args()
    if args.peer_s is not None:
        peer_process(args.peer_s)
        return
    throughput()
    long_runs(args.baseline, args.hour)


if __name__ == "__main__":
    main()

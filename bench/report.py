"""Benchmark (issue 5, speed): identification and the validation report for the paper
campaign's archive, against reading the archive alone, in one process.

Stages, each run twice: once for its wall time, once under tracemalloc for its peak
memory (numpy's buffers are traced too); numba's cache is loaded before the first:
- read: every channel of every run, one run held at a time (the floor of any run-by-run
  analysis);
- identify: campaign.analysis.identification.identify_archive (regen identify without the files);
- report: campaign.report.write_report (regen report: identification again, every run
  predicted from its measured displacement, the figures, the HTML).
Printed: wall time and peak memory per stage, and their ratio to the read stage; the
process's peak resident set at the end.

Run: .venv/bin/python bench/report.py ARCHIVE [--out DIR]
ARCHIVE is the paper campaign's archive; if the folder does not exist it is recorded
first on the simulated rig (regen run campaigns/paper-2016.toml, several minutes).
"""

from __future__ import annotations

import argparse
import resource
import subprocess
import sys
import tempfile
import time
import tracemalloc
from collections.abc import Callable
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
PAPER_CAMPAIGN = REPO / "campaigns" / "paper-2016.toml"


def read_archive(archive: Path) -> int:
    """Every channel of every run, one run held at a time; the number of bytes read."""
    from daq.archive import Archive

    total = 0
    for run in Archive(archive).runs():
        channels = {name: run.channel(name) for name in run.channel_names}
        total += sum(values.nbytes for values in channels.values())
    return total


def measure(stage: Callable[[], object]) -> tuple[float, float, object]:
    """Wall time (s) of one untraced call, and peak traced memory (bytes) of a second."""
    t0 = time.perf_counter()
    result = stage()
    wall = time.perf_counter() - t0
    tracemalloc.start()
    stage()
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return wall, peak, result


def warm_up() -> None:
    """Load numba's compiled model and matplotlib before the clock starts."""
    from campaign.report import plotting  # noqa: F401  (matplotlib)
    from model import Experiment, Sine, load_parameters, simulate

    _ = simulate(load_parameters(), Experiment("sine", Sine(1.0, 0.025), 20.0, 0.32, 0.2), 1000.0).channels


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("archive", type=Path, help="the paper campaign's archive (recorded first if missing)")
    parser.add_argument("--out", type=Path, default=None, help="report folder (default: a temporary one)")
    args = parser.parse_args()
    if not args.archive.exists():
        print(f"recording {PAPER_CAMPAIGN.name} into {args.archive} on the simulated rig (several minutes)...")
        subprocess.run([sys.executable, "-m", "campaign.cli", "run", str(PAPER_CAMPAIGN), "--out", str(args.archive),
                        "--yes"], check=True, stdout=subprocess.DEVNULL)
    out = args.out or Path(tempfile.mkdtemp(prefix="regen-bench-report-"))

    from campaign.analysis.identification import identify_archive
    from campaign.report import write_report
    from model import load_parameters

    warm_up()
    stages = {
        "read": lambda: read_archive(args.archive),
        "identify": lambda: identify_archive(args.archive, load_parameters()),
        "report": lambda: write_report(args.archive, out),
    }
    results = {name: measure(stage) for name, stage in stages.items()}
    samples_mb = results["read"][2] / 1e6
    written = results["report"][2]
    print(f"archive {args.archive}: {samples_mb:.0f} MB of samples; report: {written.runs_compared} runs compared, "
          f"{len(written.figures)} figures, {written.html.stat().st_size / 1e6:.1f} MB HTML in {out}")
    base_wall, base_peak, _ = results["read"]
    print(f"{'stage':<10}{'wall (s)':>10}{'x read':>9}{'peak (MB)':>12}{'x read':>9}")
    for name, (wall, peak, _) in results.items():
        print(f"{name:<10}{wall:>10.2f}{wall / base_wall:>9.1f}{peak / 1e6:>12.1f}{peak / base_peak:>9.1f}")
    rss_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e3
    print(f"process peak resident set: {rss_mb:.0f} MB (every stage, both passes, and the libraries)")


if __name__ == "__main__":
    main()

"""Benchmark: the whole-library default diagnosis of a 22-run archive, old and new Jacobians.

The archive (issue 20): 18 loaded sine runs (0.5, 0.75 and 1 Hz at 25 mm; 11, 20 and
40 ohm; 0.16 and 0.5 L) and 4 open-circuit runs (15-30 mm at 1 Hz), 4 s each at 10 kHz,
recorded from run files (tests/diagnose_rig.py's record_direct: white noise, 14-bit
counts) on a random rig variant (``rig_truth``: every open choice drawn, the paper's
values scattered) with one hidden cause. The diagnosis sees the run files only.

Timed in this one process, the same archive each time (the numba cache warmed first):
the fits' Jacobian by finite differences (``Jacobian.DIFFERENCES``, the method before the
sensitivities), then by the forward sensitivities, both on the local worker processes
(--workers, default 2: the machine's 2 cores), then the sensitivities on a
dask.distributed LocalCluster of --workers process workers. Prints each wall time, the
ratio old / new, the phases' wall times and what each found, so the findings can be
checked to agree, with the CPU time each took (of this process and its workers: the
work's cost whatever else loads the machine).

Run: .venv/bin/python bench/diagnose.py [--seed N] [--case MECHANISM] [--workers N] [--no-old] [--no-dask]
"""

from __future__ import annotations

import argparse
import resource
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests/diagnose_rig.py records the campaign

from campaign.analysis.diagnosis import read_archive  # noqa: E402
from model import load_parameters  # noqa: E402
from model.diagnosis import Settings, diagnose  # noqa: E402
from model.diagnosis.fitting import Jacobian  # noqa: E402
from model.executor import executor_for  # noqa: E402
from tests.diagnose_rig import record_direct, rig_truth  # noqa: E402

LOADS_OHM = (11.0, 20.0, 40.0)
ACCUMULATORS_L = (0.16, 0.5)
FREQUENCIES_HZ = (0.5, 0.75, 1.0)
OPEN_CIRCUIT_AMPLITUDES_M = (0.015, 0.02, 0.025, 0.03)
DURATION_S = 4.0
SAMPLE_RATE_HZ = 10_000.0


def record(root: Path, seed: int, case: str) -> tuple[list, dict[str, float]]:
    truth, hidden = rig_truth(seed, case)
    archive = record_direct(root, truth, seed=seed, duration_s=DURATION_S, loads_ohm=LOADS_OHM,
                            accumulators_l=ACCUMULATORS_L, frequencies_hz=FREQUENCIES_HZ,
                            open_circuit_amplitudes_m=OPEN_CIRCUIT_AMPLITUDES_M, sample_rate_hz=SAMPLE_RATE_HZ)
    runs, aside = read_archive(archive)
    assert len(runs) == 22 and not aside, (len(runs), aside)
    return runs, hidden


def cpu_s() -> float:
    """CPU time (user + system) of this process and its finished children (s): what the
    work costs whatever else loads the machine (wall time is what the user waits)."""
    own, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def timed(runs: list, jacobian: Jacobian, scheduler: str | None, workers: int | None) -> dict:
    start, cpu = time.perf_counter(), cpu_s()
    with executor_for(scheduler, workers) as executor:
        where = executor.description
        d = diagnose(runs, load_parameters(), executor, Settings(jacobian=jacobian))
    wall, cpu = time.perf_counter() - start, cpu_s() - cpu
    js = d.to_json()
    found = ", ".join(f"{f['cause']} ({', '.join(f'{k}={v:.4g}' for k, v in f['parameters'].items())})"
                      for f in js["findings"]) or "nothing"
    return {"wall_s": wall, "cpu_s": cpu, "where": where, "jacobian": jacobian.value, "found": found,
            "noise_multiple": js["model_error"]["final"]["noise_multiple"], "phases_s": js["wall_time_s"]}


def warm_up(runs: list) -> None:
    """Load (or compile) every numba function both Jacobians use, outside the timings."""
    from model.comparison.grid import prepare
    from model.comparison.prediction import predict, predict_with_sensitivities

    run = prepare(runs[0])
    params = load_parameters()
    predict(params, run)
    predict_with_sensitivities(params, run, ["k_t"], [params["k_t"]])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--case", default="shaft_misalignment", help="the hidden cause (tests/diagnose_cases.py CASES)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--no-old", action="store_true", help="skip the finite-difference run (about 10x longer)")
    parser.add_argument("--no-dask", action="store_true")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        runs, hidden = record(Path(tmp) / "archive", args.seed, args.case)
        print(f"recorded {len(runs)} runs in {time.perf_counter() - start:.1f} s; rig seed {args.seed}, hidden: {hidden}")
        warm_up(runs)
        results = [] if args.no_old else [timed(runs, Jacobian.DIFFERENCES, None, args.workers)]
        results.append(timed(runs, Jacobian.SENSITIVITIES, None, args.workers))
        if not args.no_dask:
            from distributed import LocalCluster

            with LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True,
                              dashboard_address=None) as cluster:
                results.append(timed(runs, Jacobian.SENSITIVITIES, cluster.scheduler_address, None))
    for r in results:
        phases = ", ".join(f"{k} {v:.0f}" for k, v in r["phases_s"].items())
        print(f"{r['jacobian']:>13} on {r['where']:>40}: {r['wall_s']:6.1f} s wall, {r['cpu_s']:6.1f} s CPU "
              f"({phases}); "
              f"final {r['noise_multiple']:.2f}x the noise; found: {r['found']}")
    if not args.no_old:
        print(f"old / new on {results[1]['where']}: {results[0]['wall_s'] / results[1]['wall_s']:.2f}x wall, "
              f"{results[0]['cpu_s'] / results[1]['cpu_s']:.2f}x CPU")


if __name__ == "__main__":
    main()

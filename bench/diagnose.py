"""Benchmark: `regen diagnose` on a 20-run campaign, locally and on 2 Dask workers.

Records a campaign of 5 loads x 4 accumulators (1 Hz / 25 mm, 3 s at 10 kHz each) through
the real path (simulated rig -> CAN FD -> HDF5, tests/diagnose_rig.py) with a hidden
Coulomb friction torque and rectifier drop, then times the whole diagnosis (split,
candidate fits, forward selection, balances) three ways: in one process, with 2 local
worker processes, and on a dask.distributed LocalCluster of 2 process workers. Prints
the wall times and what was found, so the three can be checked to agree.

Run: .venv/bin/python bench/diagnose.py
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests/diagnose_rig.py records the campaign

from campaign.analysis.diagnosis import read_archive  # noqa: E402
from model import load_parameters  # noqa: E402
from model.diagnosis import diagnose  # noqa: E402
from model.executor import executor_for  # noqa: E402
from tests.diagnose_rig import record_through_can  # noqa: E402

HIDDEN = {"coulomb_torque_nm": 0.25, "rectifier_drop_v": 1.5}
LOADS_OHM = (11.0, 20.0, 30.0, 40.0, 50.0)
ACCUMULATORS_L = (0.16, 0.32, 0.5, 0.75)


def timed(runs, scheduler: str | None, workers: int | None) -> tuple[float, str, str]:
    start = time.perf_counter()
    with executor_for(scheduler, workers) as executor:
        where = executor.description
        js = diagnose(runs, load_parameters(), executor).to_json()
    found = ", ".join(f"{f['cause']} ({', '.join(f'{k}={v:.4g}' for k, v in f['parameters'].items())})"
                      for f in js["findings"]) or "nothing"
    return time.perf_counter() - start, where, found


def main() -> None:
    from distributed import LocalCluster

    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        archive = record_through_can(Path(tmp) / "bench", HIDDEN, seed=1, loads_ohm=LOADS_OHM,
                                     accumulators_l=ACCUMULATORS_L)
        runs, _ = read_archive(archive)
        print(f"recorded {len(runs)} runs through the CAN path in {time.perf_counter() - start:.1f} s; "
              f"hidden: {HIDDEN}")
        results = [timed(runs, None, 1), timed(runs, None, 2)]
        with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
            results.append(timed(runs, cluster.scheduler_address, None))
        for seconds, where, found in results:
            print(f"{where:>45}: {seconds:6.1f} s wall  found: {found}")


if __name__ == "__main__":
    main()

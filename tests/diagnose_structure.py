"""Null variants with the structural differences on: what the diagnosis makes of a rig
whose laws differ in form from the model's (issue 21, "Done when": within 3x the noise,
every bound hit reported, no cause claimed).

A rig as tests/diagnose_cases.py's null case draws it (tests/diagnose_rig.py's
``rig_truth(seed, "none")``: every open choice, the paper's values scattered), with
``draw_variant(seed, structure=True)``'s structural differences on top; recorded straight
from the model (``record_direct``: 3 loads x 2 accumulators, 2 s at 2 kHz, white noise,
14-bit counts) and diagnosed from the run files against the paper's set. The truth stays
here.

    .venv/bin/python tests/diagnose_structure.py SEED... [--no-structure]

prints one row per seed: the structure drawn, the outcome, the held-out error in multiples
of the noise before and after, and every final value on a bound (! where the data press on it).
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from campaign.analysis.diagnosis import read_archive  # noqa: E402
from daq.sim.variants import STRUCTURAL_RANGES, draw_variant  # noqa: E402
from model import load_parameters  # noqa: E402
from model.diagnosis import Settings, diagnose  # noqa: E402
from model.executor import executor_for  # noqa: E402
from tests.diagnose_cases import NONE, outcome  # noqa: E402
from tests.diagnose_rig import record_direct, rig_truth  # noqa: E402


def structure_of(seed: int) -> dict[str, float]:
    """The seed's structural differences (its other draws are rig_truth's)."""
    return {k: v for k, v in draw_variant(seed, structure=True).items() if k in STRUCTURAL_RANGES}


def diagnosed_null(seed: int, structure: bool) -> dict:
    truth = {**rig_truth(seed, NONE)[0], **(structure_of(seed) if structure else {})}
    with executor_for(None, 2) as ex, tempfile.TemporaryDirectory() as tmp:
        runs, aside = read_archive(record_direct(Path(tmp) / f"structure-{seed}", truth, seed=seed))
        assert not aside and len(runs) == 6
        return diagnose(runs, load_parameters(), ex, Settings()).to_json()


def line(seed: int, structure: bool) -> str:
    js = diagnosed_null(seed, structure)
    row = outcome(js, NONE, seed)
    drawn = ", ".join(f"{k} = {v:.3g}" for k, v in structure_of(seed).items()) if structure else "-"
    verdict = "nothing claimed" if row["passed"] else f"false claim: {', '.join(row['named'])}"
    unknown = ", ".join(row["unknown"]) or "-"
    return (f"| {seed} | {drawn} | {verdict} | {unknown} | {row['channel']} | "
            f"{row['noise_multiple_before']:.1f} -> {row['noise_multiple_after']:.1f} | "
            f"{', '.join(row['bounds']) or '-'} |")


if __name__ == "__main__":
    args = sys.argv[1:]
    with_structure = "--no-structure" not in args
    print("| seed | structure | outcome | unknown | worst channel | x noise before -> after | final on a bound |")
    print("|---|---|---|---|---|---|---|")
    for s in (int(a) for a in args if not a.startswith("--")):
        print(line(s, with_structure), flush=True)

"""Model-form intervals over random rigs (issue 26; model/identification/model_form.py).

Ten rigs drawn at random (tests/variant_archive.py: draw_variant, scatter on k_V, k_T,
R_in, C_v, a hidden Coulomb torque and rectifier drop; the truth sealed from the code
under test), each recorded twice through the simulated run writer: once with the first
UNRECORDED_S of every hydraulic run left out, so that no run is recorded from rest and
the tank pressure is not determined, and once from rest, where it is. Blind, the
model-form interval must cover the truth of each parameter on at least 9 of the 10
undetermined archives, and be no wider than 3x the statistical interval on the
determined ones."""

from __future__ import annotations

from collections import Counter

import pytest

from campaign.analysis.identification import identify_archive
from model import load_parameters
from tests.variant_archive import build, rig_truth

SEEDS = range(101, 111)
UNRECORDED_S = 0.1
COVERED = ("k_v", "k_t", "r_in_ohm", "c_v_nm_s_rad", "j_t_kg_m2", "eta_v_nominal", "return_gauge_pa")
MAX_WIDENING = 3.0


def _identified(folder, seed: int, unrecorded_s: float):
    return identify_archive(build(folder, seed, rig_truth(seed), unrecorded_s), load_parameters(),
                            model_form=True).identification


def _covers(interval: tuple[float, float], truth: float) -> bool:
    return interval[0] <= truth <= interval[1]


@pytest.mark.slow
def test_model_form_intervals_cover_the_truth_where_the_tank_pressure_is_open(tmp_path_factory):
    nominal = load_parameters()
    statistical: Counter[str] = Counter()
    model_form: Counter[str] = Counter()
    widest: dict[str, float] = dict.fromkeys(COVERED, 0.0)
    for seed in SEEDS:
        truth = {name: rig_truth(seed).get(name, nominal[name]) for name in COVERED}
        open_tank = _identified(tmp_path_factory.mktemp(f"open-{seed}"), seed, UNRECORDED_S)
        assert not open_tank.open["return_gauge_pa"].determined
        statistical.update(n for n in COVERED if _covers(open_tank.online[n].ci95, truth[n]))
        model_form.update(n for n in COVERED if _covers(open_tank.model_form[n], truth[n]))
        read = _identified(tmp_path_factory.mktemp(f"rest-{seed}"), seed, 0.0)
        assert read.open["return_gauge_pa"].determined
        for n in COVERED:
            lo, hi = read.model_form[n]
            widest[n] = max(widest[n], (hi - lo) / (read.online[n].ci95[1] - read.online[n].ci95[0]))
        print(seed, open_tank.readings, read.readings,
              {n: f"{'in' if _covers(open_tank.model_form[n], truth[n]) else 'OUT'}" for n in COVERED})
    print("statistical", dict(statistical), "model form", dict(model_form), "widest", widest)
    assert all(model_form[n] >= 9 for n in COVERED), dict(model_form)
    assert all(w <= MAX_WIDENING for w in widest.values()), widest

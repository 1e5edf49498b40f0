"""Greedy selection of runs by separation per minute, within a time budget.

Each candidate run k adds T_ij(k) (criterion.py) to every pair of rivals. A design's
value is the sum over pairs of min(T_ij, T_SEPARATED): a pair already separated gains
nothing from more runs. Its cost is what the rig spends (campaign/planning/plan.py): every
run's rest window, settling and record, and one manual step for each set-up it uses (an
accumulator fitted, the generator moved onto the drive motor), ``manual_step_s`` each as
the campaign file says. The run that adds the most value per second of cost is added
while one fits the budget and adds any; then runs the others make redundant are dropped
(last added first), so the design is no larger than it needs to be.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from model.design.candidates import CandidateRun
from model.design.criterion import T_SEPARATED

Pair = tuple[str, str]


@dataclass(frozen=True)
class Budget:
    budget_s: float
    manual_step_s: float

    def cost_s(self, runs: Sequence[CandidateRun]) -> float:
        """Run time plus one manual step per set-up used."""
        return sum(r.duration_s for r in runs) + self.manual_step_s * len({r.setup for r in runs})


def value(chosen: Sequence[int], t: Mapping[Pair, np.ndarray]) -> float:
    """Sum over pairs of the design's T, each capped at T_SEPARATED."""
    return float(sum(min(float(np.sum(tk[list(chosen)])), T_SEPARATED) for tk in t.values()))


def select(candidates: Sequence[CandidateRun], t: Mapping[Pair, np.ndarray], budget: Budget) -> list[int]:
    """Indices of the chosen candidates, in the order added (t: pair -> T of each candidate)."""
    chosen: list[int] = []
    while not all(float(np.sum(tk[chosen])) >= T_SEPARATED for tk in t.values()):
        best, best_rate = None, 0.0
        now, now_cost = value(chosen, t), budget.cost_s([candidates[i] for i in chosen])
        for k in range(len(candidates)):
            if k in chosen:
                continue
            cost = budget.cost_s([candidates[i] for i in [*chosen, k]])
            gain = value([*chosen, k], t) - now
            if cost <= budget.budget_s and gain > 0 and gain / (cost - now_cost) > best_rate:
                best, best_rate = k, gain / (cost - now_cost)
        if best is None:
            break
        chosen.append(best)
    return _pruned(chosen, t)


def _pruned(chosen: list[int], t: Mapping[Pair, np.ndarray]) -> list[int]:
    """Drop, last added first, every run without which the design is worth as much."""
    kept = list(chosen)
    for k in reversed(chosen):
        rest = [i for i in kept if i != k]
        if value(rest, t) >= value(kept, t) - 1e-9:
            kept = rest
    return kept

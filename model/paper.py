"""The paper's reported results and the model's values at the same conditions.

Each check names the conditions (Section 5 of the paper), the quantity, the paper's value
and how the model's value is read off a simulated run.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from model.components import bulk_modulus
from model.excitation import Sine
from model.experiment import Experiment
from model.parameters import ParameterSet
from model.solution import Solution
from model.solver import simulate

SETTLE_S = 20.0
"""Simulated time before the summary window: the 0.75 L accumulator charges slowest."""
TOLERANCE = 0.15


@dataclass(frozen=True)
class Check:
    label: str
    source: str
    load_ohm: float
    accumulator_l: float
    quantity: str
    unit: str
    paper: float
    read: Callable[[Solution, dict], float]
    note: str = ""


def _boes_range_bar(sol: Solution, summary: dict) -> tuple[float, float]:
    c = sol.constants
    lo = summary["mean_p_line_pa"] + c.p_atm
    hi = summary["peak_p_cap_pa"] + c.p_atm
    beta = lambda p: bulk_modulus.effective(p, c.beta_ref, c.p_ref, c.alpha, c.p_atm, c.n_air)[0] / 1e5  # noqa: E731
    return beta(lo), beta(hi)


CHECKS = (
    Check("mean power, 20 ohm", "Section 5.2, Fig 14", 20.0, 0.32, "mean_power_w", "W", 258.1,
          lambda s, m: m["mean_power_w"]),
    Check("efficiency, 20 ohm", "Section 5.2", 20.0, 0.32, "efficiency", "%", 39.74,
          lambda s, m: 100 * m["efficiency"]),
    Check("mean power, 40 ohm", "Section 5.2, Fig 14", 40.0, 0.32, "mean_power_w", "W", 168.3,
          lambda s, m: m["mean_power_w"]),
    Check("efficiency, 40 ohm", "Section 5.2", 40.0, 0.32, "efficiency", "%", 34.2,
          lambda s, m: 100 * m["efficiency"]),
    Check("mean line pressure, 20 ohm", "Section 5.3, Fig 16", 20.0, 0.32, "mean_p_line_pa", "bar", 41.0,
          lambda s, m: m["mean_p_line_pa"] / 1e5),
    Check("peak compression force, 0.16 L", "Section 5.3, Fig 20", 20.0, 0.16, "peak_force_compression_n", "kN", 11.46,
          lambda s, m: m["peak_force_compression_n"] / 1e3),
    Check("peak compression force, 0.75 L", "Section 5.3, Fig 20", 20.0, 0.75, "peak_force_compression_n", "kN", 9.33,
          lambda s, m: m["peak_force_compression_n"] / 1e3),
    Check("Boes bulk modulus, low end", "Section 4.2, Fig 9, Eqs 45-47", 20.0, 0.16, "beta_low", "bar", 9860.0,
          lambda s, m: _boes_range_bar(s, m)[0],
          "at the mean line pressure (paper: the low end of its operating range)"),
    Check("Boes bulk modulus, high end", "Section 4.2, Fig 9, Eqs 45-47", 20.0, 0.16, "beta_high", "bar", 12450.0,
          lambda s, m: _boes_range_bar(s, m)[1],
          "at the peak cap-end pressure; the paper's 12,450 bar is Boes' law at 119 bar"),
)


def run_checks(params: ParameterSet, settle_s: float = SETTLE_S) -> list[dict]:
    """Simulate each distinct condition once and read every check off it."""
    runs: dict[tuple[float, float], tuple[Solution, dict]] = {}
    rows = []
    for check in CHECKS:
        key = (check.load_ohm, check.accumulator_l)
        if key not in runs:
            exp = Experiment("sine", Sine(1.0, 0.025), check.load_ohm, check.accumulator_l, settle_s + 5.0)
            sol = simulate(params, exp)
            runs[key] = (sol, sol.summary())
        sol, summary = runs[key]
        model = check.read(sol, summary)
        deviation = (model - check.paper) / check.paper
        rows.append({
            "check": check.label, "source": check.source,
            "conditions": f"1 Hz, 25 mm, {check.load_ohm:g} ohm, {check.accumulator_l:g} L",
            "unit": check.unit, "paper": check.paper, "model": model, "deviation": deviation,
            "within_tolerance": abs(deviation) <= TOLERANCE, "note": check.note,
        })
    return rows

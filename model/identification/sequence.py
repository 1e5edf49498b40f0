"""The paper's identification sequence (Section 4) over a set of reduced runs.

1. k_V, R_in from the loaded runs' voltage (fit_electrical_grid, Eq 32).
2. The shaft's balance (Eq 26) has three unknowns, each fitted by its own method with the
   others given: C_v from open-circuit runs (Eqs 33-37), k_T from loaded runs (Eq 38),
   J_t from the dynamic data. Started from the paper's quasi-static J_t = 0 and
   alternated until no value changes by more than ROTOR_TOLERANCE (a block-coordinate
   solution of the balance; the three couple weakly, so a few rounds suffice).
3. The leakage, as eta_v_nominal, matching the model's Fig 18 eta_v to the measured one,
   with the values of steps 1 and 2 in the model.
4. The offline generator's k_V, R_in, k_T, C_gen (Figs 7-8), beside the online values.
5. eta_m, eta_cap, eta_v per loaded run (Eqs 39-42) with the identified R_in and C_v.

Every method that lacks its runs is reported at once, in one IdentificationError.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

from model.identification.efficiency import RunEfficiency, run_efficiencies
from model.identification.electrical import fit_electrical_grid
from model.identification.estimate import Estimate, Fit, IdentificationError
from model.identification.friction import fit_viscous_friction_open_circuit
from model.identification.inertia import fit_shaft_inertia
from model.identification.leakage import fit_leakage_etav, leakage_runs
from model.identification.offline import fit_offline_generator
from model.identification.records import RunRecord
from model.identification.torque_constant import fit_torque_constant
from model.parameters import ParameterSet

ROTOR_TOLERANCE = 1e-6
MAX_ROTOR_ROUNDS = 50
ONLINE = ("k_v", "k_t", "r_in_ohm", "c_v_nm_s_rad", "j_t_kg_m2", "eta_v_nominal")
"""The online estimates, in the order of the parameter file."""


@dataclass(frozen=True)
class Identification:
    """fits: by method name; online: the parameter estimates of the coupled rig;
    offline: fit_offline_generator's; runs: per-run efficiencies."""

    fits: dict[str, Fit]
    online: dict[str, Estimate]
    offline: Fit
    runs: list[RunEfficiency]
    rotor_rounds: int

    @property
    def runs_used(self) -> list[str]:
        return sorted({run for fit in self.fits.values() for run in fit.runs_used})


def identify(records: Sequence[RunRecord], params: ParameterSet) -> Identification:
    """Every estimate of Section 4 from the runs; params gives the fixed parameters
    (D_m, areas, L_in, the return pressure, eta_m, nominal conditions)."""
    motor = {"d_m_m3_rev": params["d_m_m3_rev"], "return_gauge_pa": params["return_gauge_pa"], "eta_m": params["eta_m"]}
    problems: list[str] = []
    electrical = _attempt(problems, lambda: fit_electrical_grid(records, l_in_h=params["l_in_h"]))
    rotor = _attempt(problems, lambda: _rotor(records, motor))
    offline = _attempt(problems, lambda: fit_offline_generator(records))
    if not leakage_runs(records):
        problems.append("fit_leakage_etav needs loaded sine runs with displacement_m and their conditions: add sine runs")
    if problems:
        raise IdentificationError("\n".join(problems))
    rotor_fits, rounds = rotor
    identified = params.with_values({n: e.value for f in (electrical, *rotor_fits) for n, e in f.estimates.items()},
                                    origin="identified")
    leakage = fit_leakage_etav(records, identified)
    fits = {f.method: f for f in (electrical, *rotor_fits, leakage, offline)}
    online = {name: fit.estimates[name] for fit in fits.values() if fit is not offline for name in fit.estimates}
    runs = run_efficiencies(records, r_in_ohm=online["r_in_ohm"].value, c_v_nm_s_rad=online["c_v_nm_s_rad"].value, **motor)
    return Identification(fits, {name: online[name] for name in ONLINE}, offline, runs, rounds)


def _attempt(problems: list[str], fit: Callable):
    try:
        return fit()
    except IdentificationError as exc:
        problems.append(str(exc))
        return None


def _rotor(records: Sequence[RunRecord], motor: dict) -> tuple[tuple[Fit, Fit, Fit], int]:
    """C_v, k_T, J_t alternated from J_t = 0 until they agree with each other."""
    j_t: Estimate | float = 0.0
    previous = None
    for rounds in range(1, MAX_ROTOR_ROUNDS + 1):
        friction = fit_viscous_friction_open_circuit(records, j_t_kg_m2=j_t, **motor)
        c_v = friction["c_v_nm_s_rad"]
        torque = fit_torque_constant(records, c_v_nm_s_rad=c_v, j_t_kg_m2=j_t, **motor)
        inertia = fit_shaft_inertia(records, k_t=torque["k_t"], c_v_nm_s_rad=c_v, **motor)
        j_t = inertia["j_t_kg_m2"]
        values = (c_v.value, torque.value("k_t"), j_t.value)
        if previous and all(abs(a - b) <= ROTOR_TOLERANCE * abs(b) for a, b in zip(values, previous)):
            break
        previous = values
    return (friction, torque, inertia), rounds

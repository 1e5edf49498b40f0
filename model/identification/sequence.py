"""The paper's identification sequence (Section 4) over a set of reduced runs.

1. k_V, R_in from the loaded runs' voltage (fit_electrical_grid, Eq 32), with the
   rectifier drop V_d beside them where the loads determine it.
2. The return pressure P_r from the chamber pressures (fit_return_pressure_refill),
   where a chamber refills without cavitating; the parameter set's value otherwise.
3. The shaft's balance (Eq 26) has three unknowns, each fitted by its own method with the
   others given: C_v from open-circuit runs (Eqs 33-37; with a Coulomb torque beside it
   where the speed range determines it), k_T from loaded runs (Eq 38), J_t from the
   dynamic data. Started from the paper's quasi-static J_t = 0 and alternated until no
   value changes by more than ROTOR_TOLERANCE (a block-coordinate solution of the
   balance; the three couple weakly, so a few rounds suffice).
4. The leakage, as eta_v_nominal, matching the model's Fig 18 eta_v to the measured one,
   with the values of steps 1-3 in the model.
5. The offline generator's k_V, R_in, k_T, C_gen (Figs 7-8), beside the online values.
6. eta_m, eta_cap, eta_v per loaded run (Eqs 39-42) with the identified values.
7. The model-form intervals: steps 1-5 again under each plausible reading of what the runs
   do not determine (model_form.py), each interval widened by the spread.

Every estimate stays within its parameter's range (the parameter set's min and max).
Terms fitted beside the paper's parameters so that a listed cause does not bias them (the
Coulomb torque, the rectifier drop, the valves' preload) are the evidence; for every
value the paper leaves open, `open` says whether these runs determine it and, if not,
which runs would. Every method that lacks its runs is reported at once, in one
IdentificationError.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

from model.identification.efficiency import RunEfficiency, run_efficiencies
from model.identification.electrical import fit_electrical_grid
from model.identification.estimate import Bounds, Estimate, Fit, IdentificationError
from model.identification.friction import fit_viscous_friction_open_circuit
from model.identification.inertia import fit_shaft_inertia
from model.identification.leakage import fit_leakage_etav, leakage_runs
from model.identification.model_form import OPEN_RANGES, Reading, model_form_intervals, plausible_readings
from model.identification.offline import fit_offline_generator
from model.identification.records import RunRecord
from model.identification.return_pressure import RestReadings, fit_return_pressure_refill
from model.identification.torque_constant import fit_torque_constant
from model.parameters import ParameterSet
from model.progress import Progress, Steps

STEPS = 5
"""The steps 1-5 above, as progress counts them (step 6 is quick; step 7, when asked
for, is one more)."""
ROTOR_TOLERANCE = 1e-6
MAX_ROTOR_ROUNDS = 50
ONLINE = ("k_v", "k_t", "r_in_ohm", "c_v_nm_s_rad", "j_t_kg_m2", "eta_v_nominal")
"""The online estimates, in the order of the parameter file (return_gauge_pa follows
where the runs determine it)."""
RETURN = "return_gauge_pa"


@dataclass(frozen=True)
class OpenValue:
    """A value the paper leaves open: whether these runs determine it, by which method,
    and in a sentence why, or which runs would."""

    name: str
    determined: bool
    method: str
    detail: str

    def as_dict(self) -> dict[str, Any]:
        return {"determined": self.determined, "method": self.method, "detail": self.detail}


@dataclass(frozen=True)
class Identification:
    """fits: by method name; online: the parameter estimates of the coupled rig;
    offline: fit_offline_generator's; runs: per-run efficiencies; evidence: terms fitted
    beside the paper's parameters (parameter-file names: coulomb_torque_nm,
    rectifier_drop_v, p_cv_pa), each an Estimate, for the diagnosis; open: per value
    the paper leaves open, whether the runs determine it."""

    fits: dict[str, Fit]
    online: dict[str, Estimate]
    offline: Fit
    runs: list[RunEfficiency]
    rotor_rounds: int
    evidence: dict[str, Estimate]
    open: dict[str, OpenValue]
    model_form: dict[str, tuple[float, float]] = field(default_factory=dict)
    """Per online estimate and evidence term, its 95 % interval widened by the spread over
    the plausible readings (model_form.py); the statistical one where none is open."""
    readings: tuple[str, ...] = ()
    """The plausible readings re-estimated under, one sentence each."""

    @property
    def runs_used(self) -> list[str]:
        return sorted({run for fit in self.fits.values() for run in fit.runs_used})

    def method_of(self, name: str) -> Fit:
        """The fit an online estimate or an evidence term came from."""
        for fit in self.fits.values():
            if fit is not self.offline and (name in fit.estimates or name in fit.evidence):
                return fit
        raise KeyError(name)


def parameter_bounds(params: ParameterSet) -> Bounds:
    """Each parameter's physical range: its min and max, (0, inf) where it has none
    (a parameter without a min must be positive)."""
    return {name: (p.min if p.min is not None else 0.0, p.max if p.max is not None else math.inf)
            for name, p in params.parameters.items()}


def identify(records: Sequence[RunRecord], params: ParameterSet, rest: RestReadings | None = None,
             progress: Progress | None = None, model_form: bool = False) -> Identification:
    """Every estimate of Section 4 from the runs, with its model-form interval if asked
    (step 7: one more pass of steps 1-6 per reading); params gives the fixed parameters
    (D_m, areas, L_in, eta_m, nominal conditions), the ranges, and the return pressure
    where the runs do not determine it; rest: the runs' readings at rest (rest windows,
    by run id; return_pressure.py). progress counts the steps 1-5 (and 7) of the module."""
    steps = Steps(STEPS + int(model_form), progress)
    ident = identify_as_read(records, params, rest, steps=steps)
    if not model_form:
        return ident
    p_r = ident.open[RETURN]
    bracket = None if p_r.determined else (
        ident.online[RETURN].ci95 if RETURN in ident.online else OPEN_RANGES[RETURN])
    readings = plausible_readings(records, bracket)
    estimates = {**ident.online, **ident.evidence}

    def re_estimate(reading: Reading) -> dict[str, Estimate]:
        again = identify_as_read(reading.records, params, rest, return_gauge_pa=reading.return_gauge_pa)
        return {**again.online, **again.evidence}

    widened = model_form_intervals(estimates, readings, re_estimate, parameter_bounds(params))
    steps.done()
    return replace(ident, model_form=widened, readings=tuple(r.name for r in readings))


def identify_as_read(records: Sequence[RunRecord], params: ParameterSet, rest: RestReadings | None = None,
                     return_gauge_pa: float | None = None, steps: Steps | None = None) -> Identification:
    """Steps 1-6 under one reading: the records as given, the tank pressure fitted from
    them or, if return_gauge_pa is given, taken as that (a model-form reading)."""
    steps = steps or Steps(STEPS, None)  # a reading's pass draws no progress
    bounds = parameter_bounds(params)
    motor = {"d_m_m3_rev": params["d_m_m3_rev"], "eta_m": params["eta_m"], "bounds": bounds}
    problems: list[str] = []
    electrical = _attempt(problems, lambda: fit_electrical_grid(
        records, l_in_h=params["l_in_h"], bounds=bounds, rectifier_current_a=params["rectifier_current_a"]))
    steps.done()
    returned: Fit | str = (_return_pressure(records, params, bounds, rest) if return_gauge_pa is None
                           else f"read as {return_gauge_pa:.6g} Pa (a model-form reading)")
    p_r = (returned[RETURN] if isinstance(returned, Fit)
           else _undetermined(params, bounds) if return_gauge_pa is None
           else Estimate(return_gauge_pa, (return_gauge_pa, return_gauge_pa), "Pa"))
    steps.done()
    rotor = _attempt(problems, lambda: _rotor(records, motor, p_r))
    steps.done()
    offline = _attempt(problems, lambda: fit_offline_generator(records, bounds))
    steps.done()
    if not leakage_runs(records):
        problems.append("fit_leakage_etav needs loaded sine runs with displacement_m and their conditions: add sine runs")
    if problems:
        raise IdentificationError("\n".join(problems))
    rotor_fits, rounds = rotor
    fitted = (electrical, *rotor_fits, *((returned,) if isinstance(returned, Fit) else ()))
    identified = params.with_values({n: e.value for f in fitted for n, e in f.estimates.items()}, origin="identified")
    leakage = fit_leakage_etav(records, identified)
    fits = {f.method: f for f in (*fitted, leakage, offline)}
    online = {name: e for fit in fits.values() if fit is not offline for name, e in fit.estimates.items()}
    evidence = {name: e for fit in fits.values() if fit is not offline for name, e in fit.evidence.items()}
    coulomb = evidence.get("coulomb_torque_nm")
    runs = run_efficiencies(records, r_in_ohm=online["r_in_ohm"].value, c_v_nm_s_rad=online["c_v_nm_s_rad"].value,
                            d_m_m3_rev=params["d_m_m3_rev"], eta_m=params["eta_m"],
                            return_gauge_pa=p_r.value,
                            coulomb_torque_nm=coulomb.value if coulomb else 0.0)
    order = (*ONLINE, *((RETURN,) if RETURN in online else ()))
    steps.done()
    return Identification(fits, {name: online[name] for name in order}, offline, runs, rounds, evidence,
                          open_values(fits, returned, offline))


def open_values(fits: Mapping[str, Fit], returned: Fit | str, offline: Fit) -> dict[str, OpenValue]:
    """What the paper leaves open, and whether these runs determine it."""
    friction = fits["fit_viscous_friction_open_circuit"].figure
    electrical = fits["fit_electrical_grid"].figure
    c_gen = offline["c_gen_nm_s_rad"]
    values = [
        OpenValue(RETURN, isinstance(returned, Fit) and bool(returned.figure["determined"]), "fit_return_pressure_refill",
                  returned.figure["detail"] if isinstance(returned, Fit)
                  else f"not determined, the parameter set's value is used: {returned}"),
        OpenValue("c_gen_nm_s_rad", True, offline.method,
                  "determined from the offline runs' torque" + (f"; {c_gen.note}" if c_gen.at_bound else "")),
        OpenValue("j_t_kg_m2", True, "fit_shaft_inertia", "determined from the speed's changes in the dynamic runs"),
        OpenValue("eta_v_nominal", True, "fit_leakage_etav", "determined from the loaded runs' Fig 18 eta_v"),
        OpenValue("coulomb_torque_nm", bool(friction["coulomb_determined"]), "fit_viscous_friction_open_circuit",
                  friction["coulomb_reason"]),
        OpenValue("rectifier_drop_v", bool(electrical["drop_determined"]), "fit_electrical_grid",
                  electrical["drop_reason"]),
    ]
    return {v.name: v for v in values}


def _attempt(problems: list[str], fit: Callable):
    try:
        return fit()
    except IdentificationError as exc:
        problems.append(str(exc))
        return None


def _return_pressure(records: Sequence[RunRecord], params: ParameterSet, bounds: Bounds,
                     rest: RestReadings | None) -> Fit | str:
    """The return-pressure fit, or why these runs cannot determine it."""
    try:
        return fit_return_pressure_refill(records, a_cap_m2=params["a_cap_m2"], a_rod_m2=params["a_rod_m2"],
                                          bounds=bounds, rest=rest)
    except IdentificationError as exc:
        return str(exc)


def _undetermined(params: ParameterSet, bounds: Bounds) -> Estimate:
    """The parameter set's return pressure where the runs cannot determine it, its
    interval its whole physical range (so that what it biases is widened honestly)."""
    lo, hi = bounds[RETURN]
    return Estimate(params[RETURN], (lo, hi), "Pa")


def _rotor(records: Sequence[RunRecord], motor: dict, p_r: Estimate | float) -> tuple[tuple[Fit, Fit, Fit], int]:
    """C_v (and T_0), k_T, J_t alternated from J_t = 0 until they agree with each other."""
    j_t: Estimate | float = 0.0
    previous = None
    rounds = 0
    while rounds < MAX_ROTOR_ROUNDS:
        rounds += 1
        friction = fit_viscous_friction_open_circuit(records, j_t_kg_m2=j_t, return_gauge_pa=p_r, **motor)
        c_v, constant = friction["c_v_nm_s_rad"], friction.figure["constant_torque"]
        torque = fit_torque_constant(records, c_v_nm_s_rad=c_v, j_t_kg_m2=j_t, constant_torque_nm=constant, **motor)
        inertia = fit_shaft_inertia(records, k_t=torque["k_t"], c_v_nm_s_rad=c_v, constant_torque_nm=constant, **motor)
        j_t = inertia["j_t_kg_m2"]
        values = (c_v.value, constant.value, torque.value("k_t"), j_t.value)
        if previous and all(abs(a - b) <= ROTOR_TOLERANCE * max(abs(b), 1e-9) for a, b in zip(values, previous)):
            break
        previous = values
    return (friction, torque, inertia), rounds

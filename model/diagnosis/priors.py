"""What identification knows, carried into the diagnosis's calibration.

Identification (model/identification, docs/identification.md) determines k_V and R_in
(Eqs 29-32), k_T (Eq 38), C_v (Eqs 33-37), J_t (Eq 26), C_gen (Figs 7-8) and, where a
rest window reads it, the tank pressure P_r, each with a 95 % interval. A trajectory fit
on a few training runs can trade such a value against the open readings (the node volume,
the hose loss) or against a cause, so each enters every fit of the diagnosis as a prior,
a penalty row (value - identified) / sigma with sigma = half the interval / 1.96
(``FitTask.priors``, model/diagnosis/fitting.py): the fit moves it only as far as its own
data outweigh identification's. sigma is at least ``MIN_PRIOR_FRACTION`` of the value: an
interval is statistical and leaves out the model's own form. Values nobody determined keep
their spans. eta_v is left out: identification takes it from the model's Fig 18 under the
nominal readings, which the diagnosis chooses again. C_gen acts on the offline set-up only,
which the diagnosis does not fit.

Identification's evidence (a rectifier drop V_d where the loads determine it, a Coulomb
torque T_c where the open-circuit runs span the speeds) starts the matching mechanism's fit.
Where its runs cannot determine such a term, the values it trades places with (the
mechanism's ``aliases``: k_V and R_in beside a drop, C_v and k_T beside a Coulomb torque)
were identified as if it were 0, with intervals that do not know it: they get no prior. On
a rig with a 1.42 V drop and two training loads, identification put k_V at 0.841 (the rig's
0.921) within 0.03 %, and a prior there held the drop out of the diagnosis.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

from model.identification import Estimate, Identification
from model.mechanisms import MECHANISMS

Z95 = 1.959964
PRIORED = ("k_v", "k_t", "r_in_ohm", "c_v_nm_s_rad", "j_t_kg_m2", "return_gauge_pa")
"""The identified values that become priors where identification determined them."""
MIN_PRIOR_FRACTION = 0.005
"""A prior's standard deviation is at least this share of its value."""
EVIDENCE = ("rectifier_drop_v", "coulomb_torque_nm")
"""Identification's evidence terms that are a mechanism's parameter (model/mechanisms.py)."""


@dataclass(frozen=True)
class Identified:
    """The values identification determined and the evidence it reported, each an Estimate
    under its parameter-file name, with the method it came from."""

    values: Mapping[str, Estimate] = field(default_factory=dict)
    evidence: Mapping[str, Estimate] = field(default_factory=dict)
    methods: Mapping[str, str] = field(default_factory=dict)

    def priors(self) -> dict[str, tuple[float, float]]:
        """name -> (mean, standard deviation), SI."""
        return {name: (e.value, max(e.half_width / Z95, MIN_PRIOR_FRACTION * abs(e.value)))
                for name, e in self.values.items()}

    def to_json(self) -> dict:
        priors = self.priors()
        return {"priors": {n: {**e.as_dict(), "method": self.methods.get(n, ""), "prior_std": priors[n][1]}
                           for n, e in self.values.items()},
                "evidence": {n: {**e.as_dict(), "method": self.methods.get(n, "")} for n, e in self.evidence.items()}}

    def saw(self, name: str) -> str:
        """How identification saw an evidence term, in a clause, or ""."""
        e = self.evidence.get(name)
        if e is None:
            return ""
        return (f"identification saw it too: {name} = {e.value:.4g} {e.unit}, 95 % CI [{e.ci95[0]:.4g}, "
                f"{e.ci95[1]:.4g}] ({self.methods.get(name, 'identification')}), where its fit started")


def identified(ident: Identification) -> Identified:
    """What an identification determined (``PRIORED``, the tank only where a rest window
    read it) and the evidence it reports where its runs determine it."""
    determined = {n for n, v in ident.open.items() if v.determined}
    unsure = {a for m in MECHANISMS for p in m.parameters if p.name in EVIDENCE and p.name not in determined
              for a in m.aliases}
    values = {n: e for n, e in ident.online.items()
              if n in PRIORED and n not in unsure and (n not in ident.open or n in determined) and e.half_width > 0}
    evidence = {n: e for n, e in ident.evidence.items() if n in EVIDENCE and n in determined}
    methods = {n: ident.method_of(n).method for n in (*values, *evidence)}
    return Identified(values, evidence, methods)

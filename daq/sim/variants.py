"""Rig variants: simulated rigs that are built to the paper but are not the nominal model.

A rig built to Wang et al. (2016) still has to make every choice the paper leaves open or
prints inconsistently (docs/model.md, "Rig variants"), and a real rig carries effects the
paper's model lacks (the diagnosis library, model/mechanisms.py, and the windage term).
``VARIANT_RANGES`` lists each of them once: the parameter-set name, the values a rig may
take and why. ``draw_variant(seed)`` draws one rig from it; the result is a dict of
parameter overrides, the simulated rig's sealed truth (``SimulatedRig(hidden_overrides=...)``,
``SimOptions(hidden_overrides=...)``, ``variant = "random"`` in a campaign's
``[simulated_rig]``). Nothing the rig records reveals it.

Hidden mechanisms go on top with ``draw_mechanisms(seed, ids)``, at a magnitude the
diagnosis should find (``MECHANISM_RANGES``), e.g.::

    truth = {**draw_variant(7, mechanisms=False), **draw_mechanisms(7, ["shaft_misalignment"])}

``draw_variant(seed, structure=True)`` (``variant = "random-structural"``) adds the small
structural differences a builder makes that the model's laws lack (``STRUCTURAL_CHOICES``:
the check valves' opening curve, the bulk modulus read on gauge pressure, a gas volume
short of the accumulator's shell, a turbulent part of the motor's leakage). Nothing
calibrates them and no library mechanism is them: they are what the model gets wrong.
They are drawn from a stream of their own, so a seed's other values are the same with
and without them.
"""

from __future__ import annotations

import zlib
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from model.added_mechanisms import added_mechanisms
from model.identification.model_form import OPEN_RANGES, RETURN
from model.mechanisms import MEASUREMENT, MECHANISM_BY_ID


@dataclass(frozen=True)
class VariantRange:
    """One open choice: a parameter-set name and the values a rig may take."""

    name: str
    low: float
    high: float
    why: str
    choices: tuple[float, ...] = ()
    """For a switch: the values it takes (drawn with equal chance); low/high then bound them."""
    mechanism: str = ""
    """The diagnosis-library mechanism this is the parameter of ('' for an open choice)."""
    present: tuple[float, float] = (0.0, 0.0)
    """For a mechanism: the span in which it is clearly present (draw_mechanisms)."""

    def draw(self, rng: np.random.Generator) -> float:
        if self.choices:
            return float(self.choices[int(rng.integers(len(self.choices)))])
        return float(rng.uniform(self.low, self.high))


def _switch(name: str, why: str) -> VariantRange:
    return VariantRange(name, 0.0, 1.0, why, choices=(0.0, 1.0))


OPEN_CHOICES: tuple[VariantRange, ...] = (
    VariantRange(RETURN, *OPEN_RANGES[RETURN],
                 "tank (return) pressure P_r: Fig 1 shows an oil tank, Eqs 19 and 24 use P_m alone (an open "
                 "tank, 0 gauge); a boosted reservoir up to 3 bar. Nominal 1 bar"),
    VariantRange("p_cv_refill_pa", 0.0, 0.7e5,
                 "preload of the refill check valves: Eq 9 prints none, Table 1 gives one 0.7 bar valve type"),
    VariantRange("valve_leak_m3_s_pa", 0.0, 5.0e-13,
                 "leakage through a closed check valve: Eqs 8-9 give none; a worn seat up to ~0.5 % of the "
                 "rated flow at 40 bar. Nominal 1e-13 (regularisation)"),
    VariantRange("precharge_band_below", 0.0, 0.5,
                 "how the accumulator switches on at the pre-charge (Eq 12's step): one-sided above P_pc (0) "
                 "or centred on it (0.5)", choices=(0.0, 0.5)),
    VariantRange("precharge_band_pa", 0.1e5, 0.5e5,
                 "width of that switch-on (the diaphragm lifting off its seat); nominal 0.2 bar"),
    _switch("node_includes_accumulator_liquid",
            "the motor node volume of Eq 16: the hose alone (0, nominal) or hose plus accumulator liquid (1)"),
    _switch("hose_loss_on_delivery",
            "what the hose loss of Eq 23 acts on: the motor flow Q_m (0, nominal) or Q_cout + Q_rout (1)"),
    VariantRange("c_gen_nm_s_rad", 0.0, 0.004,
                 "generator drag C_gen of the offline set-up (Figs 7-8 only): none up to twice the nominal 0.002"),
    VariantRange("j_t_kg_m2", 0.015, 0.03,
                 "shaft inertia J_t: the paper says 'high inertia' only; nominal 0.02"),
    VariantRange("eta_v_nominal", 0.8, 0.9,
                 "the motor's volumetric efficiency at the nominal point of Eq 19: not given; nominal 0.85"),
    VariantRange("quadratic_drag_nm_s2_rad2", 0.0, 3.0e-5,
                 "windage c_w omega|omega| (not in the paper, not in the diagnosis library): up to ~15 % of the "
                 "viscous torque at 100 rad/s"),
)
"""What a rig built to the paper decides (docs/model.md, Rig variants)."""

STRUCTURAL_CHOICES: tuple[VariantRange, ...] = (
    _switch("valve_progressive_opening",
            "the check valves' opening curve (Eqs 8-9): fully open 0.01 bar above cracking (0, the model's) or a "
            "spring-loaded poppet's progressive opening tanh(x/w) (1)"),
    VariantRange("valve_opening_width_pa", 0.05e5, 0.3e5,
                 "that progressive opening's width w: 76 % open w above cracking (a poppet's pressure override "
                 "of a few tenths of a bar)"),
    _switch("boes_on_gauge",
            "the pressure Boes' law (Eq 44) is read on: absolute (0, the model's) or gauge (1, regularised at "
            "vacuum): a fifth softer oil at 1 bar gauge"),
    VariantRange("acc_gas_dead_fraction", 0.0, 0.15,
                 "the share of the accumulator's shell the gas never has (Eqs 12-13 give it all of V_c): the "
                 "diaphragm's own volume and oil trapped on its gas side"),
    VariantRange("leak_turbulent_share", 0.0, 0.5,
                 "the turbulent share of the motor's leakage at the nominal point (Eq 19 is laminar): slip across "
                 "a gear motor's mesh and relief grooves"),
)
"""What a rig built to the paper has that the model's laws do not (issue 21; docs/model.md,
Rig variants): each 0 in the model, which then computes exactly as without it."""

MECHANISM_RANGES: tuple[VariantRange, ...] = (
    VariantRange("back_pressure_pa", 0.0, 2.0e5, "motor outlet above the tank: constant part (Section 5.3)",
                 mechanism="motor_back_pressure", present=(1.0e5, 2.0e5)),
    VariantRange("back_pressure_pa_s_m3", 0.0, 5.0e9, "motor outlet above the tank: rise with motor flow",
                 mechanism="motor_back_pressure", present=(2.5e9, 5.0e9)),
    VariantRange("coulomb_torque_nm", 0.0, 0.1, "misaligned shafts: Coulomb torque up to ~5 % of the motor's",
                 mechanism="shaft_misalignment", present=(0.05, 0.1)),
    VariantRange("rectifier_drop_v", 0.0, 1.5, "two diodes' forward drop of the built-in rectifier",
                 mechanism="rectifier_drop", present=(0.75, 1.5)),
    VariantRange("air_ratio", 0.0, 0.005, "entrained air (Eq 43) up to 0.5 % at atmospheric pressure",
                 mechanism="entrained_air", present=(0.0025, 0.005)),
    VariantRange("p_precharge_gauge_pa", 16.0e5, 24.0e5, "a pre-charge set or leaked 20 % off the 20 bar",
                 mechanism="accumulator_precharge", present=(12.0e5, 16.0e5)),
    VariantRange("leak_speed_m3_s_pa_rad", 0.0, 1.0e-14,
                 "motor leakage growing with speed: up to ~20 % of K_lk at 100 rad/s", mechanism="motor_leakage",
                 present=(0.5e-14, 1.0e-14)),
    *(VariantRange(p.name, *p.variant, f"{m.title}: {p.meaning}", mechanism=m.id, present=p.present)
      for m in added_mechanisms() for p in m.parameters),
)
"""Every model mechanism of the diagnosis library (sensor_skew is a measurement, applied
by the sensor node, not a parameter of the rig), the added ones (model/added_mechanisms/)
last, each parameter's spans from its own file."""

VARIANT_RANGES: dict[str, VariantRange] = {r.name: r for r in OPEN_CHOICES + MECHANISM_RANGES}
STRUCTURAL_RANGES: dict[str, VariantRange] = {r.name: r for r in STRUCTURAL_CHOICES}

HIDDEN_MECHANISMS = tuple(sorted({r.mechanism for r in MECHANISM_RANGES}))
"""The mechanisms draw_mechanisms can hide in a rig."""


def _rng(seed: int, purpose: str) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence([seed, zlib.crc32(purpose.encode())]))


def draw_variant(seed: int, *, mechanisms: bool = True, structure: bool = False,
                 names: Iterable[str] | None = None) -> dict[str, float]:
    """Parameter overrides of one random rig: every open choice (and, with mechanisms,
    every library mechanism and its magnitude) drawn from VARIANT_RANGES; with structure,
    every structural difference too (STRUCTURAL_CHOICES, from a random stream of its own:
    the other values are those drawn without it). Deterministic per seed; `names` limits
    the draw to those parameters (the rest stay nominal)."""
    ranges = OPEN_CHOICES + (MECHANISM_RANGES if mechanisms else ())
    known = {**VARIANT_RANGES, **(STRUCTURAL_RANGES if structure else {})}
    wanted = None if names is None else set(names)
    if wanted is not None and wanted - set(known):
        unknown = sorted(wanted - set(known))
        raise ValueError(f"no variant range for {unknown}; variant parameters: {', '.join(known)}")
    rng = _rng(seed, "variant")
    drawn = {r.name: r.draw(rng) for r in ranges}  # drawn in table order, so a subset draws the same values
    if structure:
        rng = _rng(seed, "structure")
        drawn |= {r.name: r.draw(rng) for r in STRUCTURAL_CHOICES}
    return {name: value for name, value in drawn.items() if wanted is None or name in wanted}


def draw_mechanisms(seed: int, mechanism_ids: Iterable[str]) -> dict[str, float]:
    """Overrides that hide these library mechanisms, each clearly present: its parameters
    drawn from their `present` span (a pre-charge leaked by 20-40 %, the others in the
    upper half of their range)."""
    ids = list(mechanism_ids)
    for mechanism_id in ids:
        if mechanism_id not in HIDDEN_MECHANISMS:
            measured = MECHANISM_BY_ID.get(mechanism_id)
            why = (" (a measurement effect: the sensor node's skew, not a rig parameter)"
                   if measured is not None and measured.balance == MEASUREMENT else "")
            raise ValueError(f"cannot hide mechanism {mechanism_id!r}{why}; hideable: {', '.join(HIDDEN_MECHANISMS)}")
    rng = _rng(seed, "mechanisms")
    out = {}
    for r in MECHANISM_RANGES:
        value = float(rng.uniform(*r.present))  # drawn for every row, so the values do not depend on `ids`
        if r.mechanism in ids:
            out[r.name] = value
    return out

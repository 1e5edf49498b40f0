"""A mechanism written in one file: the contract of model/added_mechanisms/.

The library's mechanisms in model/mechanisms.py are terms the paper's component laws
already carry with a neutral value (Section 5.3's back pressure and misalignment, Eq 43's
air, ...), each written beside its law. A mechanism the paper does not have is added as one
file, model/added_mechanisms/<id>.py, holding one ``AddedMechanism`` as ``MECHANISM``: its parameters (parameter-set
names with units, 0 in the paper's set (the term off), bounds, the span a rig variant
draws), where it comes from, and its term as one compiled scalar law. Everything else is
taken from that object:

- the parameter set's schema (model/parameters.py: its parameters join the packaged set,
  at 0, so no parameter file needs them);
- the right-hand side, its Jacobian and its parameter slopes (model/system.py, through the
  generated model/added_kernel.py), the channel table (model/derived.py: a loss
  channel ``loss_<id>_w``, the term's power), and so the energy audit (model/energy.py)
  and the run files;
- the diagnosis's library (model/mechanisms.py) and its balances' candidate terms
  (model/diagnosis/balances.py: the term's slope in its first parameter, evaluated on the
  measured signals);
- the rig variants (daq/sim/variants.py: each parameter's variant span and the span where
  it is clearly present).

`regen channels` regenerates model/added_kernel.py (and the channel kernel) from the
files found; tests/test_model_channels.py fails when either is stale. The one slot an
added mechanism fills so far is the shaft's (Eq 26): a resisting torque T_x(omega; theta) added to
T_rf, whose law returns (T_x, dT_x/domega, dT_x/dtheta_1, ...). docs/DESIGN.md, "Adding a
mechanism", is the recipe; tests/test_added_mechanism.py adds a toy one in one file.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

ROTOR = "rotor"
"""The balance an added mechanism's term acts on: the shaft (Eqs 24-26)."""

KERNEL_PATH = Path(__file__).resolve().parent / "added_kernel.py"


@dataclass(frozen=True)
class AddedParameter:
    """One parameter of an added mechanism, in SI, named with its unit as the parameter set's are."""

    name: str
    unit: str
    meaning: str
    upper: float
    """The largest value the parameter set accepts (its schema's max); the smallest is 0."""
    initial: float
    """Where a fit starts."""
    scale: float
    """Typical magnitude: the optimiser works on value / scale."""
    variant: tuple[float, float]
    """The span a random rig variant draws it from (daq/sim/variants.py)."""
    present: tuple[float, float]
    """The span in which it is clearly present (a rig that hides this mechanism). In the
    paper's set it is 0: the term off, the model unchanged bit for bit."""


@dataclass(frozen=True)
class AddedMechanism:
    """A mechanism in one file: see the module's docstring."""

    id: str
    title: str
    origin: str
    """Where it comes from, in a sentence."""
    term: str
    """The term as an engineer would write it, e.g. "-k omega^3"."""
    parameters: tuple[AddedParameter, ...]
    torque: Callable[..., tuple[float, ...]]
    """The compiled law: torque(omega, *values) -> (T_x, dT_x/domega, dT_x/dvalue_1, ...),
    T_x in N m resisting the shaft (it adds to T_rf in Eq 26), omega in rad/s."""
    aliases: tuple[str, ...] = ()
    """Calibrated values it trades places with (model/mechanisms.py's Mechanism.aliases)."""

    @property
    def balance(self) -> str:
        """The balance its term acts on: the shaft's, the one slot so far."""
        return ROTOR

    @property
    def loss_channel(self) -> str:
        """The derived channel of the term's power, T_x omega (W)."""
        return f"loss_{self.id}_w"


def kernel_source(mechanisms: tuple[AddedMechanism, ...]) -> str:
    """model/added_kernel.py for these mechanisms (each in model/added_mechanisms/<id>.py)."""
    names = [p.name for e in mechanisms for p in e.parameters]
    lines = [
        '"""The added mechanisms\' terms for the compiled model: GENERATED from model/added_mechanisms/ by',
        '`regen channels`. Do not edit; add or change a file there (model/added_mechanism.py)."""',
        "",
        "from typing import NamedTuple",
        "",
        "import numpy as np",
        "",
        "from model.compiled import jit, jit_inline",
        "from model.parameters import ParameterSet",
        *(f"from model.added_mechanisms import {e.id} as _{e.id}" for e in mechanisms),
        "",
        "",
        "class AddedValues(NamedTuple):",
        '    """The added mechanisms\' parameter values of one run (SI, the parameter set\'s names)."""',
        *([""] + [f"    {name}: float" for name in names] if names else []),
        "",
        "",
        f"PARAMETERS: tuple[str, ...] = {tuple(names)!r}",
        '"""AddedValues\' fields, in the order of their rows of the parameter slopes."""',
        "",
        "",
        "def values(params: ParameterSet) -> AddedValues:",
        '    """The run\'s AddedValues from a parameter set."""',
        "    return AddedValues(*(float(params[name]) for name in PARAMETERS))",
        "",
    ]
    for e in mechanisms:
        args = ", ".join(f"e.{p.name}" for p in e.parameters)
        lines += ["", "@jit_inline", f"def torque_{e.id}(omega, e):",
                  f'    """{e.title}: its torque on the shaft (N m)."""',
                  f"    return _{e.id}.torque(omega, {args})[0]", ""]
    lines += ["", "@jit_inline", "def rotor_torque(omega, e):",
              '    """The added mechanisms\' resisting torque on the shaft (N m, added to T_rf in Eq 26) and',
              '    its d/domega."""', "    t = 0.0", "    dt = 0.0"]
    for e in mechanisms:
        args = ", ".join(f"e.{p.name}" for p in e.parameters)
        lines += [f"    r = _{e.id}.torque(omega, {args})", "    t += r[0]", "    dt += r[1]"]
    lines += ["    return t, dt", "", "", "@jit_inline", "def rotor_torque_slopes(omega, e, out):",
              '    """out[k] = d(rotor_torque)/d(PARAMETERS[k]) (N m per unit)."""']
    row = 0
    for e in mechanisms:
        args = ", ".join(f"e.{p.name}" for p in e.parameters)
        lines.append(f"    r = _{e.id}.torque(omega, {args})")
        for k, _ in enumerate(e.parameters):
            lines.append(f"    out[{row}] = r[{2 + k}]")
            row += 1
    if row == 0:
        lines.append("    return")
    lines += ["", "", "@jit", "def rotor_columns(omega, e):",
              '    """Each added mechanism\'s term in the rotor balance at the speeds omega: its slope in',
              '    its first parameter, a row per mechanism (model/diagnosis/balances.py)."""',
              f"    out = np.empty(({len(mechanisms)}, omega.size))"]
    if mechanisms:
        lines.append("    for k in range(omega.size):")
    for i, e in enumerate(mechanisms):
        args = ", ".join(f"e.{p.name}" for p in e.parameters)
        lines.append(f"        out[{i}, k] = _{e.id}.torque(omega[k], {args})[2]")
    lines += ["    return out", ""]
    return "\n".join(lines)

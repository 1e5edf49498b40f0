"""The added mechanisms' terms for the compiled model: GENERATED from model/added_mechanisms/ by
`regen channels`. Do not edit; add or change a file there (model/added_mechanism.py)."""

from typing import NamedTuple

import numpy as np

from model.compiled import jit, jit_inline
from model.parameters import ParameterSet


class AddedValues(NamedTuple):
    """The added mechanisms' parameter values of one run (SI, the parameter set's names)."""


PARAMETERS: tuple[str, ...] = ()
"""AddedValues' fields, in the order of their rows of the parameter slopes."""


def values(params: ParameterSet) -> AddedValues:
    """The run's AddedValues from a parameter set."""
    return AddedValues(*(float(params[name]) for name in PARAMETERS))


@jit_inline
def rotor_torque(omega, e):
    """The added mechanisms' resisting torque on the shaft (N m, added to T_rf in Eq 26) and
    its d/domega."""
    t = 0.0
    dt = 0.0
    return t, dt


@jit_inline
def rotor_torque_slopes(omega, e, out):
    """out[k] = d(rotor_torque)/d(PARAMETERS[k]) (N m per unit)."""
    return


@jit
def rotor_columns(omega, e):
    """Each added mechanism's term in the rotor balance at the speeds omega: its slope in
    its first parameter, a row per mechanism (model/diagnosis/balances.py)."""
    out = np.empty((0, omega.size))
    return out

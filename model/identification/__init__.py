"""Identification of the rig's uncertain parameters from recorded runs (the paper's
Section 4), pvlib-style: pure functions fit_<what>_<method> over reduced runs
(records.reduce_run), each returning the parameter file's names with 95 % intervals,
the runs used and the data of its figure. sequence.identify runs them all in order."""

from model.identification.efficiency import RunEfficiency, run_efficiencies
from model.identification.electrical import fit_electrical_grid
from model.identification.estimate import Estimate, Fit, IdentificationError
from model.identification.friction import fit_viscous_friction_open_circuit
from model.identification.inertia import fit_shaft_inertia
from model.identification.leakage import fit_leakage_etav
from model.identification.offline import fit_offline_generator
from model.identification.records import RunRecord, reduce_run
from model.identification.sequence import Identification, OpenValue, identify
from model.identification.torque_constant import fit_torque_constant

__all__ = [
    "Estimate", "Fit", "Identification", "IdentificationError", "OpenValue", "RunEfficiency", "RunRecord",
    "fit_electrical_grid", "fit_leakage_etav", "fit_offline_generator", "fit_shaft_inertia",
    "fit_torque_constant", "fit_viscous_friction_open_circuit", "identify", "reduce_run", "run_efficiencies",
]

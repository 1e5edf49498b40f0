"""The library of candidate mechanisms: what the paper's model may be missing.

Each mechanism is a named, swappable model extension (data, not an ``if`` in the
right-hand side): the parameters it fits, each with its physical meaning, bounds and
starting value; where it comes from; the balance it acts on (``rotor``: Eqs 24-26,
``generator_circuit``: Eq 29, ``motor_node``: Eqs 10-17, or ``measurement`` for an effect
of the recording rather than the rig); and its signature, the terms it adds to the
balances' residuals (model/diagnosis/balances.py names them).

The model's equations already carry every extension term with a neutral value (0 in the
paper's set, docs/model.md section 9), so a mechanism is a set of parameter values. The
nominal model is the "no extension" case, ``NO_EXTENSION``. ``sensor_skew`` is the one
measurement mechanism: a time offset of a channel against the displacement that drives
the model, applied where prediction and measurement are compared, never in the model.

Some mechanisms cannot be told apart with the rig's sensors; they are declared in
``CONFOUNDED`` with the measurement that would separate them, and a diagnosis that names
one of them lists the others as alternatives, never picking one silently.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

from model.parameters import ParameterSet

MEASUREMENT = "measurement"
REFILL = "chamber_refill"

SKEWED_CHANNELS = (
    "force_n", "p_cap_pa", "p_rod_pa", "p_acc_pa", "p_motor_pa", "speed_rad_s", "voltage_v", "current_a",
)
"""The compared channels a sensor_skew can shift (every measured channel but the
displacement that drives the model, and the velocity derived from it)."""


@dataclass(frozen=True)
class MechanismParameter:
    """One fitted quantity: a parameter-set name (or a skew name), in SI."""

    name: str
    meaning: str
    lower: float
    upper: float
    initial: float
    scale: float
    """Typical magnitude: the optimiser works on value / scale."""
    starts: tuple[float, ...] = ()
    """Other starting values a fit tries (the best by training cost wins), for a parameter
    whose cost has more than one valley (a switch such as cavitation or the pre-charge)."""


@dataclass(frozen=True)
class Mechanism:
    id: str
    title: str
    origin: str
    """Where it comes from, in a sentence (Section 5.3 of the paper where it applies)."""
    balance: str
    term: str
    """The term it adds, as an engineer would write it."""
    signatures: Mapping[str, tuple[str, ...]]
    """Balance -> the residual terms (model/diagnosis/balances.py) it produces there."""
    parameters: tuple[MechanismParameter, ...]
    aliases: tuple[str, ...] = ()
    """The nominal parameters (``CALIBRATED``) this mechanism could alias: re-fitted with
    its own parameters, so that a cause is not credited with a nominal value's error nor
    absorbed by it."""

    @property
    def is_measurement(self) -> bool:
        return self.balance == MEASUREMENT


def signature_owners(balance: str, term: str) -> tuple[str, ...]:
    """The mechanisms whose signature in this balance includes this term."""
    return tuple(m.id for m in MECHANISMS if term in m.signatures.get(balance, ()))


def skew_name(channel: str) -> str:
    """The skew parameter of one channel: its delay behind the displacement, in s."""
    return f"skew_{channel}_s"


MECHANISMS: tuple[Mechanism, ...] = (
    Mechanism(
        id="motor_back_pressure",
        title="motor outlet pressure above the tank's",
        origin=("Section 5.3: 'the motor outlet pressure in the test system was not uniform although it "
                "had been set as a constant in the model', so the pressure drop across the motor is "
                "smaller than modelled; here p_out = P_r + p0 + r Q_m (Eqs 17-24)"),
        balance="rotor",
        term="-D_m (p0 + r Q_m) / (2 pi)",
        signatures={"rotor": ("sign(omega)", "1", "q_motor", "omega"), "motor_node": ("1", "q_motor")},
        parameters=(
            MechanismParameter("back_pressure_pa", "constant part p0 of the outlet pressure above P_r",
                               0.0, 20.0e5, 0.2e5, 1.0e5),
            MechanismParameter("back_pressure_pa_s_m3", "rise r of the outlet pressure per unit motor flow",
                               0.0, 5.0e10, 1.0e8, 1.0e9),
        ),
        aliases=("c_v_nm_s_rad", "eta_v_nominal"),
    ),
    Mechanism(
        id="shaft_misalignment",
        title="Coulomb friction from misaligned motor and generator shafts",
        origin=("Section 5.3: 'the deflection of the test rig frame leads to an inevitable small "
                "misalignment between the motor and generator shaft, which in turn reduces the effective "
                "motor torque and shaft speed'; a Coulomb torque T_c tanh(omega/omega_c) in Eq 26"),
        balance="rotor",
        term="-T_c sign(omega)",
        signatures={"rotor": ("sign(omega)", "1")},
        parameters=(
            MechanismParameter("coulomb_torque_nm", "Coulomb friction torque T_c", 0.0, 5.0, 0.02, 0.1),
        ),
        aliases=("c_v_nm_s_rad", "k_t"),
    ),
    Mechanism(
        id="rectifier_drop",
        title="forward voltage drop of the generator's built-in rectifier",
        origin=("Table 1: the generator has a built-in rectifier, which the paper models as an "
                "equivalent DC machine (Eqs 27-29) without the diodes' forward drop V_d tanh(I/I_d)"),
        balance="generator_circuit",
        term="-V_d sign(I)",
        signatures={"generator_circuit": ("sign(i)", "1")},
        parameters=(
            MechanismParameter("rectifier_drop_v", "forward voltage drop V_d of the conducting diodes",
                               0.0, 10.0, 0.1, 1.0),
        ),
        aliases=("k_v", "r_in_ohm"),
    ),
    Mechanism(
        id="entrained_air",
        title="entrained air in the oil",
        origin=("Section 4.2, Eq 43: the air-mixture bulk modulus with air ratio alpha, which the paper "
                "sets to 0 (Boes' model, Eqs 44-47) in its simulations"),
        balance="motor_node",
        term="alpha d(1/beta)/d(alpha) V dp/dt",
        signatures={"motor_node": ("air*dp/dt",)},
        parameters=(
            MechanismParameter("air_ratio", "entrained air ratio alpha at atmospheric pressure",
                               0.0, 0.1, 1.0e-3, 1.0e-2),
        ),
    ),
    Mechanism(
        id="accumulator_precharge",
        title="accumulator pre-charge not as specified",
        origin=("Table 1 and Section 3.4: the accumulator is pre-charged to 20 bar; a gas charge that "
                "has leaked or was set differently changes its compliance (Eqs 12-14)"),
        balance="motor_node",
        term="dC_acc/dP_pc dp/dt",
        signatures={"motor_node": ("precharge-*dp/dt", "precharge+*dp/dt")},
        parameters=(
            MechanismParameter("p_precharge_gauge_pa", "accumulator gas pre-charge (gauge)",
                               2.0e5, 60.0e5, 20.0e5, 5.0e5, starts=(10.0e5, 30.0e5)),
        ),
    ),
    Mechanism(
        id="motor_leakage",
        title="motor internal leakage growing with speed",
        origin=("Eqs 18-19: the paper's leakage is laminar, K_lk dp, with K_lk fixed at nominal speed and "
                "pressure; a gear motor's gap flow also grows with speed: (K_lk + k_w omega) dp"),
        balance="motor_node",
        term="-k_w omega dp",
        signatures={"motor_node": ("omega*dp",)},
        parameters=(
            MechanismParameter("leak_speed_m3_s_pa_rad", "growth k_w of the leakage coefficient with speed",
                               0.0, 1.0e-12, 1.0e-15, 1.0e-13),
        ),
        aliases=("eta_v_nominal",),
    ),
    Mechanism(
        id="return_pressure",
        title="tank (return) pressure not as assumed, with refill cavitation",
        origin=("Fig 1 draws an open tank and Eqs 19 and 24 use the motor pressure alone, while the nominal "
                "set assumes 1 bar gauge (the paper gives no P_r); the refilling chamber draws oil from the "
                "tank through its check valve (Eqs 8-9), so a lower tank pressure lets it cavitate at high "
                "refill flow, and every chamber and motor pressure difference is taken from P_r"),
        balance=REFILL,
        term="P_r in the refill valve and the motor's pressure drop",
        signatures={"rotor": ("sign(omega)", "1")},
        parameters=(
            MechanismParameter("return_gauge_pa", "tank (return) pressure P_r, gauge", 0.0, 5.0e5, 1.0e5, 0.5e5,
                               starts=(0.05e5, 0.4e5, 2.0e5)),
        ),
        aliases=("c_v_nm_s_rad", "eta_v_nominal"),
    ),
    Mechanism(
        id="sensor_skew",
        title="a time offset between channels",
        origin=("the recording, not the rig: a channel sampled or timestamped late (a filter's group "
                "delay, a sensor node's clock) reads as a phase lag against the displacement"),
        balance=MEASUREMENT,
        term="y(t - tau)",
        signatures={},
        parameters=tuple(
            MechanismParameter(skew_name(ch), f"delay of {ch} behind the displacement", -0.02, 0.02, 0.0, 1.0e-3)
            for ch in SKEWED_CHANNELS
        ),
    ),
)

MECHANISM_BY_ID = {m.id: m for m in MECHANISMS}

CALIBRATED = ("c_v_nm_s_rad", "k_t", "k_v", "r_in_ohm", "eta_v_nominal")
"""Nominal parameters the paper's methods identify (Section 4) that a mechanism can
alias: the reference model of every comparison re-fits them all on the training runs,
and each candidate re-fits those it could alias (``Mechanism.aliases``) with its own."""
CALIBRATION_SPAN = 0.3
"""A calibrated parameter is re-fitted within +-30 % of its nominal value."""


def calibration_parameters(nominal: ParameterSet, names: Sequence[str] = CALIBRATED) -> tuple[MechanismParameter, ...]:
    """The calibrated parameters as fitted quantities: within ``CALIBRATION_SPAN`` of their
    nominal value and inside the parameter set's own bounds."""
    out = []
    for name in names:
        value, schema = float(nominal[name]), nominal.parameters[name]
        lower, upper = value * (1 - CALIBRATION_SPAN), value * (1 + CALIBRATION_SPAN)
        if schema.min is not None:
            lower = max(lower, schema.min)
        if schema.max is not None:
            upper = min(upper, schema.max)
        out.append(MechanismParameter(name, f"nominal {name}, re-calibrated", lower, upper, value, abs(value) or 1.0))
    return tuple(out)


@dataclass(frozen=True)
class Confounding:
    """Mechanisms the rig's sensors cannot tell apart, and what would."""

    members: tuple[str, ...]
    reason: str
    separating_measurement: str


CONFOUNDED: tuple[Confounding, ...] = (
    Confounding(
        members=("motor_back_pressure", "shaft_misalignment"),
        reason=("a constant motor back pressure and a constant friction torque both add a constant to the "
                "rotor torque balance, and the rig has no pressure sensor at the motor outlet; they differ "
                "only through the leakage flow, i.e. through the assumed leakage law"),
        separating_measurement=("a pressure transducer at the motor outlet; or runs at one speed with "
                                "different motor pressures (loads), where back pressure changes the "
                                "leakage and a friction torque does not"),
    ),
)


def confounded_with(mechanism_id: str) -> tuple[Confounding, ...]:
    """The declared confoundings a mechanism belongs to."""
    return tuple(c for c in CONFOUNDED if mechanism_id in c.members)


@dataclass(frozen=True)
class Extension:
    """A model variant: fitted values of one or more mechanisms' parameters.

    ``values`` holds parameter-set names (applied to the model) and skew names (applied
    where prediction and measurement are compared).
    """

    mechanisms: tuple[str, ...] = ()
    values: Mapping[str, float] = field(default_factory=dict)

    def model_overrides(self) -> dict[str, float]:
        """The parameter-set values this extension sets."""
        return {k: v for k, v in self.values.items() if not k.startswith("skew_")}

    def calibrated(self) -> dict[str, float]:
        """The re-calibrated nominal values this extension carries."""
        return {k: v for k, v in self.values.items() if k in CALIBRATED}

    def own_values(self) -> dict[str, float]:
        """The mechanisms' own fitted values (no re-calibrated nominal value)."""
        return {k: v for k, v in self.values.items() if k not in CALIBRATED}

    def skews_s(self) -> dict[str, float]:
        """Channel -> delay behind the displacement (s)."""
        return {ch: self.values[skew_name(ch)] for ch in SKEWED_CHANNELS if skew_name(ch) in self.values}

    def label(self) -> str:
        return " + ".join(self.mechanisms) if self.mechanisms else "nominal"


NO_EXTENSION = Extension()
"""The nominal model: the paper's, with no extension."""

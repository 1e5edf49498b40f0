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

A mechanism the paper does not have is added in one file instead (model/added_mechanism.py,
model/added_mechanisms/; docs/DESIGN.md, "Adding a mechanism"): its library entry is made
from that file (``_from_added``).

Some mechanisms cannot be told apart with the rig's sensors; they are declared in
``CONFOUNDED`` with the measurement that would separate them, and a diagnosis that names
one of them lists the others as alternatives, never picking one silently.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from itertools import product

from model.added_mechanism import AddedMechanism
from model.added_mechanisms import added_mechanisms
from model.parameters import ParameterSet
from model.vocabulary import COMPARED_CHANNELS

MEASUREMENT = "measurement"
REFILL = "chamber_refill"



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
    carries: tuple[str, ...] = ()
    """Calibrated values a start moves by as much as it moves this parameter (same unit), so
    the start stays in the valley where they trade places: the tank pressure P_r carries the
    refill valves' preload, so the refilling chamber's level P_r - p_cv stays where the
    reference put it and only the motor's pressure drop moves."""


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
    """The calibrated values (``CALIBRATED``) this mechanism trades places with, reported
    beside a finding. Every calibrated value is re-fitted with every candidate
    (model/diagnosis/selection.py), so that a cause is neither credited with a nominal
    value's error nor absorbed by it."""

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
                               0.0, 20.0e5, 0.2e5, 1.0e5, starts=(1.0e5, 2.5e5)),
            MechanismParameter("back_pressure_pa_s_m3", "rise r of the outlet pressure per unit motor flow",
                               0.0, 5.0e10, 1.0e8, 1.0e9),
        ),
        aliases=("c_v_nm_s_rad", "k_t", "j_t_kg_m2", "eta_v_nominal"),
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
            MechanismParameter("coulomb_torque_nm", "Coulomb friction torque T_c", 0.0, 5.0, 0.02, 0.1,
                               starts=(0.08, 0.2)),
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
                               0.0, 10.0, 0.1, 1.0, starts=(0.7, 1.5, 3.0)),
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
                               0.0, 0.1, 1.0e-3, 1.0e-2, starts=(0.003, 0.01)),
        ),
        aliases=("p_cv_refill_pa", "valve_leak_m3_s_pa", "precharge_band_pa"),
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
                               2.0e5, 60.0e5, 20.0e5, 5.0e5, starts=(10.0e5, 15.0e5, 25.0e5, 30.0e5)),
        ),
        aliases=("precharge_band_pa", "precharge_band_below", "valve_leak_m3_s_pa"),
    ),
    Mechanism(
        id="accumulator_gas_share",
        title="accumulator gas volume short of its shell",
        origin=("Eqs 12-13 give the gas the accumulator's whole shell volume V_c at the pre-charge; in a "
                "diaphragm accumulator the diaphragm's own volume and oil trapped on its gas side take a share "
                "of it, and the gas law acts on V_c (1 - share): a stiffer accumulator (a nameplate volume is "
                "the shell's)"),
        balance="motor_node",
        term="-C_gas dp/dt per unit share",
        signatures={"motor_node": ("gas*dp/dt",)},
        parameters=(
            MechanismParameter("acc_gas_dead_fraction", "share of the accumulator's shell the gas never has",
                               0.0, 0.5, 0.02, 0.05),
        ),
        aliases=("precharge_band_pa", "precharge_band_below"),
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
        aliases=("eta_v_nominal", "valve_leak_m3_s_pa"),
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
                               starts=(0.05e5, 0.4e5, 2.0e5), carries=("p_cv_refill_pa",)),
        ),
        aliases=("c_v_nm_s_rad", "eta_v_nominal", "p_cv_refill_pa"),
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
            for ch in COMPARED_CHANNELS
        ),
    ),
)


def _from_added(e: AddedMechanism) -> Mechanism:
    """A mechanism added in its own file (model/added_mechanism.py) as the library's entry: its
    term in the rotor balance is its own candidate term there (model/diagnosis/balances.py)."""
    return Mechanism(
        id=e.id, title=e.title, origin=e.origin, balance=e.balance, term=e.term,
        signatures={e.balance: (e.id,)},
        parameters=tuple(MechanismParameter(p.name, p.meaning, 0.0, p.upper, p.initial, p.scale) for p in e.parameters),
        aliases=e.aliases,
    )


MECHANISMS += tuple(_from_added(e) for e in added_mechanisms())


MECHANISM_BY_ID = {m.id: m for m in MECHANISMS}

CALIBRATION_SPANS: dict[str, float] = {
    "c_v_nm_s_rad": 0.3, "k_t": 0.05, "k_v": 0.05, "r_in_ohm": 0.1, "eta_v_nominal": 0.1,
}
"""Nominal parameters the paper's methods identify (Section 4) that a mechanism can alias,
and the relative span each is re-fitted within around its nominal value: the paper's
methods determine k_T, k_V and R_in to about 2 % (docs/identification.md), C_v lumps the
least certain losses. A wider span lets the reference's calibration absorb a cause the
candidate then cannot take back (a 1.1 bar back pressure went into k_T, +14 %)."""
PAPER_CALIBRATED = tuple(CALIBRATION_SPANS)
OPEN_VALUES: dict[str, tuple[float, float]] = {
    "j_t_kg_m2": (0.01, 0.04),
    "p_cv_refill_pa": (0.0, 1.5e5),
    "valve_leak_m3_s_pa": (0.0, 1.0e-12),
    "precharge_band_pa": (0.05e5, 1.0e5),
    "precharge_band_below": (0.0, 0.5),
}
"""Values the paper leaves open (docs/model.md, Rig variants) that the hydraulic runs
determine and no mechanism names, re-fitted by the diagnosis within these bounds (SI), on
the training runs, in the reference and in every candidate alike: shaft inertia,
refill-valve preload, closed-valve leakage, the accumulator's switch-on width and position
(the share of the band below the pre-charge). The share of the accumulator's shell its gas
never has (``acc_gas_dead_fraction``, a structural variant) is not among them: fitted so, it
took the motor's speed-growing leakage (a 1 % stiffer accumulator predicted the held-out
runs as well), and the 20-seed table found 1 of 20 hidden leakages against 13
(docs/diagnosis.md, "On rigs with the structural variants"). The tank pressure is an open
value too, but it is a mechanism of its own (``return_pressure``); C_gen acts on the offline set-up only
and is not fitted here."""
BUILD_READINGS: tuple[str, ...] = ("hose_loss_on_delivery", "node_includes_accumulator_liquid", "boes_on_gauge")
"""The three readings of the printed equations a rig is built to, each 0 or 1 in a rig:
``hose_loss_on_delivery`` (Eq 23's hose loss R_p driven by the chambers' delivery
Q_cout + Q_rout, 1 as printed, or by the motor's flow Q_m, 0, the nominal reading),
``node_includes_accumulator_liquid`` (the accumulator's liquid V_f counted in the motor
node's volume V_T of Eq 16, 1 as printed, or the hose alone, 0) and ``boes_on_gauge``
(Eq 44's P read as absolute pressure, 0, the nominal reading, or as the gauge reading a
transducer gives, 1: Eq 44 does not say which). The last was a structural variant the
model lacked (issue 21): on null rigs with it, entrained air was claimed for the softer oil
at low pressure. The parameter set takes
a share in [0, 1] (model/system.py is linear in both), but the diagnosis chooses between the
readings rather than fitting a share: fitted as a share, the node volume took 0.65 and the
hose loss 0.81 on a rig with an unlisted windage (readings 0 and 1), a continuous knob that
goes wherever the model is short, to no value a rig can have. The reference chooses them (model/diagnosis/selection.py's ``calibrated_reference``, from the
corners of ``OPEN_READINGS``); every later fit holds the reference's."""
REFITTED = PAPER_CALIBRATED + tuple(OPEN_VALUES)
"""What every fit of the diagnosis re-fits on the training runs: the reference model of
every comparison, and every candidate again with its own parameters."""
CALIBRATED = REFITTED + BUILD_READINGS
"""What the diagnosis's calibration sets: the re-fitted values and the build readings the
reference chose."""
OPEN_READINGS: dict[str, tuple[float, ...]] = {
    "hose_loss_on_delivery": (0.0, 1.0),
    "node_includes_accumulator_liquid": (0.0, 1.0),
    "boes_on_gauge": (0.0, 1.0),
    "precharge_band_below": (0.0, 0.5),
    "precharge_band_pa": (0.2e5, 0.5e5),
}
"""The readings a rig builder chooses between (docs/model.md, Rig variants: hose loss on
Q_m or on the delivery, node volume with or without the accumulator's liquid, Boes' law
on absolute or gauge pressure, switch-on one-sided or centred, narrow or wide). Each combination is a valley of the training cost
that a fit started in another does not leave (on a null rig with the hose loss on delivery
and a centred 0.46 bar switch-on, a fit from the nominal readings stopped at 3.2x the
truth's cost, 1.9x the noise; from the rig's readings, at the truth's). The reference
starts from the corners that cost least (model/diagnosis/selection.py); the build readings
stay where the corner puts them, the switch-on is fitted from there."""


def reading_corners() -> tuple[dict[str, float], ...]:
    """Every combination of ``OPEN_READINGS``."""
    return tuple(dict(zip(OPEN_READINGS, values)) for values in product(*OPEN_READINGS.values()))


def calibration_parameters(nominal: ParameterSet, names: Sequence[str] = REFITTED) -> tuple[MechanismParameter, ...]:
    """The calibrated parameters as fitted quantities: a paper parameter within its
    ``CALIBRATION_SPANS`` of its nominal value, an open value within ``OPEN_VALUES``' bounds,
    both inside the parameter set's own bounds."""
    out = []
    for name in names:
        value, schema = float(nominal[name]), nominal.parameters[name]
        span = CALIBRATION_SPANS.get(name, 0.0)
        lower, upper = OPEN_VALUES.get(name, (value * (1 - span), value * (1 + span)))
        if schema.min is not None:
            lower = max(lower, schema.min)
        if schema.max is not None:
            upper = min(upper, schema.max)
        scale = abs(value) or 0.5 * (upper - lower)
        out.append(MechanismParameter(name, f"nominal {name}, re-calibrated", lower, upper, value, scale))
    return tuple(out)


@dataclass(frozen=True)
class Confounding:
    """Mechanisms the rig's sensors cannot tell apart, and what would."""

    members: tuple[str, ...]
    reason: str
    separating_measurement: str


CONFOUNDED: tuple[Confounding, ...] = (
    Confounding(
        members=("motor_leakage", "accumulator_gas_share"),
        reason=("a leakage growing with the motor's speed and an accumulator stiffer than its shell's gas "
                "would make it both change how the motor node's pressure follows the chambers' delivery: "
                "on runs at one frequency and amplitude, 1 % of the shell lost to the gas predicted the "
                "held-out loads as well as a speed-growing leakage of the variants' size"),
        separating_measurement=("runs at other frequencies or amplitudes at the same load (other speeds), "
                                "where the leakage grows with speed and the accumulator's stiffness does "
                                "not; or the accumulator's gas volume measured on the bench"),
    ),
    Confounding(
        members=("motor_back_pressure", "shaft_misalignment"),
        reason=("a constant motor back pressure and a constant friction torque both add a constant to the "
                "rotor torque balance, and the rig has no pressure sensor at the motor outlet; they differ "
                "only through the leakage flow, i.e. through the assumed leakage law"),
        separating_measurement=("a pressure transducer at the motor outlet; or runs at one speed with "
                                "different motor pressures (loads), where back pressure changes the "
                                "leakage and a friction torque does not"),
    ),
    Confounding(
        members=("return_pressure", "motor_back_pressure"),
        reason=("a tank pressure and a constant motor back pressure of the same size give the motor the same "
                "outlet pressure (p_out = P_r + p0), so the same pressure drop and torque; the tank pressure "
                "also sets the refilling chamber's level, P_r less the refill valves' preload, but the preload "
                "is an open value the calibration fits, so a higher tank with a higher preload and a back "
                "pressure with the nominal tank predict nearly the same runs"),
        separating_measurement=("a pressure transducer on the tank or the return line (or at the motor "
                                "outlet); or the refill valves' cracking pressure measured on the bench, "
                                "which fixes the preload so the refilling chamber's level gives the tank "
                                "pressure"),
    ),
)


def confounded_with(mechanism_id: str) -> tuple[Confounding, ...]:
    """The declared confoundings a mechanism is linked to, directly or through a shared
    member: confounding is transitive. Each declared pair differs only in what the rig's
    sensors cannot see (the back pressure and the Coulomb torque in the leakage law, the
    back pressure and the tank pressure in the refill valves' open preload); so does a chain
    of them. The Coulomb torque and the tank pressure both put a constant into the rotor
    balance (Eq 26's friction; Eq 24's T_m, which the model takes across P_m - P_r - p0,
    with the motor turning one way under the rectifier) and differ through the leakage
    (Eqs 17-19) and the refilling chamber's level (Eqs 8-9), neither of which the sensors
    fix while the preload is open."""
    linked, found = {mechanism_id}, True
    while found:
        grown = {m for c in CONFOUNDED if linked & set(c.members) for m in c.members}
        found, linked = grown != linked, grown
    return tuple(c for c in CONFOUNDED if linked & set(c.members))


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
        return {ch: self.values[skew_name(ch)] for ch in COMPARED_CHANNELS if skew_name(ch) in self.values}

    def label(self) -> str:
        return " + ".join(self.mechanisms) if self.mechanisms else "nominal"


NO_EXTENSION = Extension()
"""The nominal model: the paper's, with no extension."""

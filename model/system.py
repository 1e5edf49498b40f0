"""The assembled rig: states, right-hand side and analytic Jacobian.

States (see docs/model.md):

    y = [ln P_cap, ln P_rod, ln P_line, ln P_acc, omega, I]

with absolute pressures in Pa. P_line is the motor node (hose) pressure, measured at the
accumulator port; P_acc the accumulator's liquid-side (= gas) pressure behind its port
orifice. The excitation (x, v, a) enters as a known input. Everything here is compiled
with numba; the component laws live in model/components/, one file each. The channels
derived from the states are one table, model/derived.py.

Four structural rig variants (issue 21; daq/sim/variants.py STRUCTURAL_CHOICES) are
constants here, each 0 in the model: the check valves' progressive opening
(valve_progressive, components/check_valve.py, Eqs 8-9), Boes' law read on gauge pressure
(boes_gauge, components/bulk_modulus.py, Eq 44), the accumulator's gas volume short of its
shell (v_c, components/accumulator.py, Eqs 12-13) and the motor's turbulent leakage
(leak_turbulent, components/motor.py, Eqs 18-19). Each law's derivatives carry them, so
the Jacobian and fc hold with them on; at 0 each law computes exactly what it did before
(tests/test_model_structure.py). They are what a simulated rig has and the nominal model
does not. The diagnosis chooses Boes' reading (a build reading) and fits the gas share as a
library mechanism (model/mechanisms.py, with the rates' slope in v_c); the progressive
opening and the turbulent leakage nothing calibrates.

The kernel's contract (what model/rosenbrock.py relies on): evaluate(y, x, v, a, c, f,
jac, ft) writes f = dy/dt, jac = df/dy and ft = df/dt at time-fixed inputs, into
preallocated arrays (jac and ft None: f alone), allocating nothing; it is pure (the same
arguments, the same outputs).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from model import added_kernel
from model.compiled import jit, jit_inline
from model.components import (
    accumulator,
    bulk_modulus,
    chamber,
    check_valve,
    cylinder,
    generator,
    motor,
    orifice,
    rotor,
)
from model.parameters import ParameterSet

N_STATES = 6
Y_CAP, Y_ROD, Y_LINE, Y_ACC, Y_OMEGA, Y_CURRENT = range(N_STATES)
N_PRESSURES = 4
"""The first four states are log-pressures."""
STATE_NAMES = ("ln_p_cap", "ln_p_rod", "ln_p_line", "ln_p_acc", "speed_rad_s", "current_a")
STATE_NOMINALS = np.array([1.0, 1.0, 1.0, 1.0, 100.0, 5.0])
"""Error-control scale per state: 1 in log-pressure, 100 rad/s, 5 A."""

MODE_COUPLED = 0
"""The shock absorber drives the motor and generator (sine, road, open circuit)."""
MODE_OFFLINE = 1
"""The generator alone at an imposed speed (the paper's Fig 7 set-up); hydraulics idle."""


SENSITIVE = ("k_t", "k_v", "r_in", "k_lk", "k_w", "c_v", "t_c", "c_w", "j_t", "p_cv_in", "g_leak", "band",
             "band_below", "p_b0", "r_b", "v_d", "alpha", "p_pc", "p_return", "v_c",
             *(f"added.{name}" for name in added_kernel.PARAMETERS))
"""The constants whose rates' partial derivatives evaluate() writes into fc (the rows of
fc, in this order): every one a calibrated or mechanism parameter moves (model/mechanisms.py;
model/sensitivity.py maps parameters onto them), the added mechanisms' (model/added_mechanism.py) last,
as ``added.<name>`` (``constant``)."""
N_SENSITIVE = len(SENSITIVE)
S_ADDED = N_SENSITIVE - len(added_kernel.PARAMETERS)
"""The first of the added mechanisms' rows of fc, one per added_kernel.PARAMETERS."""
(S_KT, S_KV, S_RIN, S_KLK, S_KW, S_CV, S_TC, S_CW, S_JT, S_PCV_IN, S_GLEAK, S_BAND, S_BAND_BELOW, S_PB0, S_RB,
 S_VD, S_ALPHA, S_PPC, S_PRETURN, S_VC) = range(S_ADDED)


class Constants(NamedTuple):
    """Every number the compiled right-hand side needs, derived once per run by
    build_constants. Each field's docstring is its unit, then what it is; docs/model.md's
    table of the constants (model/constants_table.py, written by `regen channels`) gives
    beside it the parameter-set names or the formula build_constants takes it from."""

    a_cap: float
    """m2: cap-end piston area A_cap (Eqs 4-7)."""
    a_rod: float
    """m2: rod-end annulus area A_rod (Eqs 4-7)."""
    s0: float
    """m: mid-stroke position S0 (Eqs 4-5)."""
    v_ic: float
    """m3: cap-end dead volume V_ic (Eq 4)."""
    v_ir: float
    """m3: rod-end dead volume V_ir (Eq 5)."""
    v_cyd: float
    """m3: V_cyd, added to each chamber's dead volume (Table 2; Eqs 4-5)."""
    valve_gain: float
    """m3/(s*Pa^0.5): a check valve's orifice gain C_d A_cv sqrt(2/rho) (Eqs 8-9)."""
    p_cv: float
    """Pa: the outlet check valves' cracking pressure (Eq 8)."""
    p_cv_in: float
    """Pa: the refill check valves' cracking pressure (Eq 9)."""
    p_t: float
    """Pa: the orifice law's laminar-turbulent transition pressure (Eqs 8, 9, 15)."""
    g_leak: float
    """m3/(s*Pa): a shut check valve's laminar leak conductance (Eqs 8-9)."""
    valve_progressive: float
    """1: the share of the check valves' progressive opening (structural variant, Eqs 8-9)."""
    valve_width: float
    """Pa: the progressive opening's width (Eqs 8-9)."""
    acc_gain: float
    """m3/(s*Pa^0.5): the accumulator port's orifice gain C_q A_acc sqrt(2/rho) (Eq 15)."""
    v_c: float
    """m3: the accumulator's gas volume at pre-charge: its shell volume V_c less the share
    acc_gas_dead_fraction the gas never has (0 nominal; components/accumulator.py, Eqs 12-13)."""
    v_dead: float
    """m3: the accumulator port's liquid dead volume V_agd (Eqs 12-14)."""
    p_pc: float
    """Pa: the accumulator's pre-charge pressure P_pc, absolute (Eqs 12-13)."""
    k_gas: float
    """1: the gas charge's adiabatic index k (Eqs 12-13)."""
    band: float
    """Pa: the band over which the gas compliance switches on at P_pc (Eq 12's step)."""
    band_below: float
    """1: the share of that band below P_pc (Eq 12's step)."""
    v_line: float
    """m3: the hose's volume A_p L, the motor node's (Eq 16)."""
    node_acc: float
    """1: the share of the accumulator's liquid V_f in the motor node's volume (Eq 16)."""
    beta_ref: float
    """Pa: Boes' reference bulk modulus (Eq 44)."""
    p_ref: float
    """Pa: Boes' reference pressure (Eq 44)."""
    alpha: float
    """1: the entrained air ratio at atmospheric pressure (Eq 43)."""
    n_air: float
    """1: the entrained air's polytropic index (Eq 43)."""
    boes_gauge: float
    """1: the share of Boes' law read on gauge pressure (structural variant, Eq 44)."""
    p_atm: float
    """Pa: the atmosphere, absolute."""
    p_return: float
    """Pa: the return reservoir's pressure P_r, absolute (Eqs 9, 17)."""
    d_m: float
    """m3/rev: the motor's displacement D_m (Eqs 17, 24)."""
    eta_m: float
    """1: the motor's mechanical efficiency (Eq 24)."""
    k_lk: float
    """m3/(s*Pa): the motor's laminar leakage coefficient K_lk, from its nominal
    volumetric efficiency (Eqs 18-19)."""
    k_w: float
    """m3/(s*Pa*rad/s): the motor's leakage growing with speed (extension, Eqs 18-19)."""
    leak_turbulent: float
    """1: the share of the motor's leakage at the nominal point that is turbulent
    (structural variant, Eqs 18-19)."""
    dp_nom: float
    """Pa: the motor's nominal pressure drop (Eqs 18-19)."""
    r_p: float
    """Pa*s/m3: the hose's Hagen-Poiseuille resistance R_p (Eq 23)."""
    hose_delivery: float
    """1: the share of the hose loss driven by the chambers' delivery, not Q_m (Eq 23)."""
    p_b0: float
    """Pa: the motor outlet's pressure above P_r (extension, Section 5.3)."""
    r_b: float
    """Pa*s/m3: the motor outlet's pressure rise per unit motor flow (extension, Section 5.3)."""
    j_t: float
    """kg*m2: the shaft's inertia J_t (Eq 26)."""
    c_v: float
    """N*m*s/rad: the shaft's equivalent viscous friction C_v (Eqs 25-26)."""
    t_c: float
    """N*m: the shaft's Coulomb friction torque (extension, Eqs 25-26)."""
    omega_c: float
    """rad/s: the Coulomb torque's regularisation speed (Eqs 25-26)."""
    c_w: float
    """N*m*s2/rad2: the shaft's quadratic (windage) drag (Eqs 25-26)."""
    k_v: float
    """V*s/rad: the generator's voltage constant k_V (Eq 28)."""
    k_t: float
    """N*m/A: the generator's torque constant k_T (Eq 27)."""
    r_in: float
    """ohm: the generator's internal resistance R_in (Eq 29)."""
    r_load: float
    """ohm: the load resistance R_L, inf on open circuit (Eqs 29-31)."""
    load_connected: float
    """1: 1 with a load, 0 on open circuit (Eqs 29-31)."""
    l_in: float
    """H: the generator's inductance L_in (Eq 29)."""
    v_d: float
    """V: the rectifier's forward drop (extension, Eq 29)."""
    i_d: float
    """A: the rectifier drop's regularisation current (Eq 29)."""
    c_gen: float
    """N*m*s/rad: the generator's own viscous drag (the offline set-up, Eq 27)."""
    mode: float
    """1: MODE_COUPLED or MODE_OFFLINE (the generator alone at an imposed speed)."""
    drive_speed: float
    """rad/s: the imposed shaft speed in the offline set-up, 0 coupled."""
    added: added_kernel.AddedValues
    """SI: the added mechanisms' parameters (model/added_mechanism.py), each under its
    parameter-set name and in its unit."""


def build_constants(
    p: ParameterSet,
    accumulator_l: float,
    load_ohm: float | None,
    drive_speed_rad_s: float | None = None,
) -> Constants:
    """Constants for one run: the parameter set plus the run's conditions."""
    v_c = accumulator_l * 1e-3
    v_gas = v_c * (1.0 - p["acc_gas_dead_fraction"])
    sqrt_2_rho = math.sqrt(2.0 / p["rho_kg_m3"])
    return Constants(
        a_cap=p["a_cap_m2"], a_rod=p["a_rod_m2"], s0=p["s0_m"],
        v_ic=p["v_ic_m3"], v_ir=p["v_ir_m3"], v_cyd=p["v_cyd_m3"],
        valve_gain=p["cd"] * p["a_cv_m2"] * sqrt_2_rho, p_cv=p["p_cv_pa"], p_cv_in=p["p_cv_refill_pa"],
        p_t=p["p_transition_pa"], g_leak=p["valve_leak_m3_s_pa"],
        valve_progressive=p["valve_progressive_opening"], valve_width=p["valve_opening_width_pa"],
        acc_gain=p["c_q"] * p["a_acc_m2"] * sqrt_2_rho, v_c=v_gas,
        v_dead=p["v_agd_fraction"] * v_c, p_pc=p["p_precharge_gauge_pa"] + p["p_atm_pa"],
        k_gas=p["k_gas"], band=p["precharge_band_pa"], band_below=p["precharge_band_below"],
        v_line=p["a_p_m2"] * p["l_hose_m"], node_acc=p["node_includes_accumulator_liquid"],
        beta_ref=p["beta_ref_pa"], p_ref=p["p_ref_pa"], alpha=p["air_ratio"], n_air=p["n_air"],
        boes_gauge=p["boes_on_gauge"], p_atm=p["p_atm_pa"], p_return=p["return_gauge_pa"] + p["p_atm_pa"],
        d_m=p["d_m_m3_rev"], eta_m=p["eta_m"],
        k_lk=motor.leakage_coefficient(p["d_m_m3_rev"], p["speed_nominal_rad_s"], p["eta_v_nominal"], p["dp_nominal_pa"]),
        k_w=p["leak_speed_m3_s_pa_rad"], leak_turbulent=p["leak_turbulent_share"], dp_nom=p["dp_nominal_pa"],
        r_p=motor.hose_resistance(p["sigma_m2_s"], p["rho_kg_m3"], p["l_hose_m"], p["a_p_m2"]),
        hose_delivery=p["hose_loss_on_delivery"],
        p_b0=p["back_pressure_pa"], r_b=p["back_pressure_pa_s_m3"],
        j_t=p["j_t_kg_m2"], c_v=p["c_v_nm_s_rad"], t_c=p["coulomb_torque_nm"],
        omega_c=p["coulomb_speed_rad_s"], c_w=p["quadratic_drag_nm_s2_rad2"],
        k_v=p["k_v"], k_t=p["k_t"], r_in=p["r_in_ohm"],
        r_load=math.inf if load_ohm is None else float(load_ohm),
        load_connected=0.0 if load_ohm is None else 1.0,
        l_in=p["l_in_h"], v_d=p["rectifier_drop_v"], i_d=p["rectifier_current_a"],
        c_gen=p["c_gen_nm_s_rad"],
        mode=float(MODE_OFFLINE if drive_speed_rad_s is not None else MODE_COUPLED),
        drive_speed=0.0 if drive_speed_rad_s is None else float(drive_speed_rad_s),
        added=added_kernel.values(p),
    )


def constant(c: Constants, name: str) -> float:
    """A constant of SENSITIVE by its name there (``added.<name>``: an added mechanism's)."""
    group, _, field = name.rpartition(".")
    return float(getattr(c.added if group else c, field))


def with_constant(c: Constants, name: str, value: float) -> Constants:
    """c with one constant of SENSITIVE replaced."""
    group, _, field = name.rpartition(".")
    if group:
        return c._replace(added=c.added._replace(**{field: value}))
    return c._replace(**{field: value})  # type: ignore[arg-type]  # one float field, by name


def initial_state(c: Constants) -> np.ndarray:
    """The rig at rest: every volume at the return pressure, shaft still, no current."""
    y = np.zeros(N_STATES)
    y[:Y_OMEGA] = math.log(c.p_return)
    y[Y_OMEGA] = c.drive_speed if c.mode == MODE_OFFLINE else 0.0
    return y


@jit
def _beta(p: float, c) -> tuple[float, float]:
    return bulk_modulus.effective_read(p, c.beta_ref, c.p_ref, c.alpha, c.p_atm, c.n_air, c.boes_gauge)


@jit
def _valve(dp: float, c) -> tuple[float, float]:
    return check_valve.check_valve_flow(dp, c.valve_gain, c.p_cv, c.p_t, c.g_leak, c.valve_progressive,
                                        c.valve_width)


@jit
def _refill_valve(dp: float, c) -> tuple[float, float]:
    return check_valve.check_valve_flow(dp, c.valve_gain, c.p_cv_in, c.p_t, c.g_leak, c.valve_progressive,
                                        c.valve_width)


@jit
def _motor(p_line: float, omega: float, c):
    """Eqs 17-24 with the hose loss on the motor's own flow; the delivery-flow reading of
    Eq 23 enters as a pressure drop already taken off p_line (see _hose_drop_on_delivery)."""
    r_hose = c.r_p * (1.0 - c.hose_delivery)
    return motor.motor_flow_turbulent(p_line, omega, c.p_return, c.d_m, c.k_lk, c.k_w, r_hose, c.p_b0, c.r_b,
                                      c.leak_turbulent, c.dp_nom)


@jit
def _hose_drop_on_delivery(q_co: float, q_ro: float, c) -> float:
    """Eq 23 as printed: the hose loss driven by the chambers' delivery Q_cout + Q_rout (Pa);
    0 in the nominal reading (the loss on Q_m, inside _motor)."""
    return c.hose_delivery * c.r_p * (q_co + q_ro)


@jit
def _node_volume(p_acc: float, c) -> tuple[float, float]:
    """The motor node's volume V_T (m3, Eq 16) and dV_T/dP_acc: the hose, plus the
    accumulator's liquid V_f when node_includes_accumulator_liquid = 1 (the printed Eq 16)."""
    if c.node_acc == 0.0:
        return c.v_line, 0.0
    v_f, dv_f = accumulator.liquid_volume_and_slope(p_acc, c.v_c, c.p_pc, c.k_gas)
    return c.v_line + c.node_acc * v_f, c.node_acc * dv_f


@jit
def resisting_torque(omega: float, c) -> tuple[float, float]:
    """The torque resisting the shaft (N m) and its d/domega: T_rf (Eqs 25-26) and the
    added mechanisms' torques (model/added_mechanism.py). The right-hand side's, and the
    diagnosis's rotor balance's (model/diagnosis/balances.py)."""
    t_f, dt_f = rotor.friction_torque(omega, c.c_v, c.t_c, c.omega_c, c.c_w)
    t_x, dt_x = added_kernel.rotor_torque(omega, c.added)
    return t_f + t_x, dt_f + dt_x


@jit
def _air_slope(p: float, c) -> float:
    return bulk_modulus.air_ratio_slope(p, c.beta_ref, c.p_ref, c.alpha, c.p_atm, c.n_air, c.boes_gauge)


@jit
def _chamber_slopes(fc, row: int, r: float, dr_dq: float, beta: float, p: float, dp_out: float, dp_in: float,
                    dq_in: float, c) -> None:
    """fc's entries of a cylinder chamber (Eqs 8-11): its delivery valve's leak (across
    dp_out), its refill valve's leak, preload and tank pressure (across dp_in, slope dq_in),
    and the air ratio through beta."""
    fc[S_GLEAK, row] = dr_dq * (dp_in - dp_out)
    fc[S_PCV_IN, row] = dr_dq * check_valve.preload_slope(dq_in, c.g_leak)
    fc[S_PRETURN, row] = dr_dq * dq_in
    fc[S_ALPHA, row] = r / beta * _air_slope(p, c)


@jit
def _line_and_rotor_slopes(fc, r: float, dr_dq: float, beta: float, p_line: float, p_acc: float, v_node: float,
                           dp_co: float, dp_ro: float, omega: float, q_m: float, dqm_dp: float,
                           dp_m: float, ddp_dp: float, c) -> None:
    """fc's entries of the motor node (Eq 16) and of the motor's torque on the rotor (Eq
    24, the rest of the rotor's in evaluate): the valves' leak into the node (and, where
    Eq 23's hose loss is on the delivery, through the motor's inlet pressure), the motor's
    leakage and outlet laws (Eqs 17-19), the air ratio and the pre-charge through the node
    volume."""
    r_hose = c.r_p * (1.0 - c.hose_delivery)
    dq_dk, ddp_dk, dq_dr, ddp_dr = motor.motor_flow_slopes(omega, c.k_lk, c.k_w, r_hose, c.r_b, q_m, dp_m,
                                                           c.leak_turbulent, c.dp_nom)
    k_tm = motor.torque_per_pressure(c.d_m, c.eta_m) / c.j_t
    leak = dp_co + dp_ro  # d(Q_cout + Q_rout)/d(g_leak)
    inlet = -c.hose_delivery * c.r_p * leak  # d(p_in)/d(g_leak)
    fc[S_GLEAK, Y_LINE] = dr_dq * (leak - dqm_dp * inlet)
    fc[S_GLEAK, Y_OMEGA] = k_tm * ddp_dp * inlet
    for row, dq, ddp in ((S_KLK, dq_dk, ddp_dk), (S_KW, omega * dq_dk, omega * ddp_dk), (S_RB, dq_dr, ddp_dr),
                         (S_PB0, -dqm_dp, -ddp_dp), (S_PRETURN, -dqm_dp, -ddp_dp)):
        fc[row, Y_LINE] += -dr_dq * dq
        fc[row, Y_OMEGA] += k_tm * ddp
    fc[S_ALPHA, Y_LINE] = r / beta * _air_slope(p_line, c)
    if c.node_acc != 0.0:
        dv = c.node_acc * accumulator.liquid_volume_precharge_slope(p_acc, c.v_c, c.p_pc, c.k_gas)
        fc[S_PPC, Y_LINE] = -r / v_node * dv
        fc[S_VC, Y_LINE] = -r / v_node * (v_node - c.v_line) / c.v_c  # node_acc V_f, linear in V_c


@jit_inline
def _chamber(row: int, p: float, p_line: float, q_net: float, dq_out: float, dq_in: float, volume: float,
             area: float, a: float, v: float, c, f, jac, ft, fc) -> None:
    """A cylinder chamber (Eqs 10-11) into row `row` of f, jac, ft and fc: its balance solved
    for d(ln P)/dt at the net inflow q_net (m3/s: the piston's, less the outlet valve's, plus
    the refill valve's, whose slopes in P are dq_out and dq_in), its Jacobian, its time
    derivative at fixed states (area: the piston's area on its side, signed with the flow
    it displaces, +A_cap and -A_rod; a, v the piston's acceleration and velocity) and its
    parameter slopes."""
    beta, dbeta = _beta(p, c)
    r, dr_dy, dr_dq = chamber.log_pressure_rate(p, beta, dbeta, q_net, volume)
    f[row] = r
    if jac is not None:
        jac[row, row] = dr_dy + dr_dq * (-dq_out - dq_in) * p
        jac[row, Y_LINE] = dr_dq * dq_out * p_line
    if ft is not None:
        ft[row] = dr_dq * area * a + r * area * v / volume
    if fc is not None:
        _chamber_slopes(fc, row, r, dr_dq, beta, p, p - p_line, c.p_return - p, dq_in, c)


@jit
def evaluate(y, x, v, a, c, f, jac, ft, fc=None) -> None:
    """Right-hand side f = dy/dt, Jacobian df/dy and df/dt at fixed y (Eqs 8-31). With jac
    and ft None, the rates alone: numba compiles that case with the derivatives' code
    removed (about 0.65 of the time; a Rosenbrock stage needs only the rates). With fc
    (N_SENSITIVE, N_STATES), also fc[j, i] = df_i / dc_j for the constants c_j of
    SENSITIVE, at fixed y: each law's parameter slopes beside its state slopes, for the
    forward sensitivities (model/sensitivity.py)."""
    f[:] = 0.0
    if jac is not None:
        jac[:, :] = 0.0
    if ft is not None:
        ft[:] = 0.0
    if fc is not None:
        fc[:, :] = 0.0
    omega = y[Y_OMEGA]
    current = y[Y_CURRENT]
    if c.load_connected > 0.0:
        r_total = c.r_in + c.r_load
        di, di_dw, di_di = generator.current_rate(omega, current, c.k_v, r_total, c.l_in, c.v_d, c.i_d)
        f[Y_CURRENT] = di
        if jac is not None:
            jac[Y_CURRENT, Y_OMEGA] = di_dw
            jac[Y_CURRENT, Y_CURRENT] = di_di
        if fc is not None:
            d_kv, d_r, d_vd = generator.current_rate_slopes(omega, current, c.l_in, c.i_d)
            fc[S_KV, Y_CURRENT] = d_kv
            fc[S_RIN, Y_CURRENT] = d_r
            fc[S_VD, Y_CURRENT] = d_vd
    if c.mode == MODE_OFFLINE:
        return
    p_cap = math.exp(y[Y_CAP])
    p_rod = math.exp(y[Y_ROD])
    p_line = math.exp(y[Y_LINE])
    p_acc = math.exp(y[Y_ACC])
    v_cap, v_rod = cylinder.chamber_volumes(x, c.a_cap, c.a_rod, c.s0, c.v_ic, c.v_ir, c.v_cyd)
    q_cap_piston, q_rod_piston = cylinder.displaced_flows(v, c.a_cap, c.a_rod)

    q_co, dq_co = _valve(p_cap - p_line, c)
    q_ro, dq_ro = _valve(p_rod - p_line, c)
    q_ci, dq_ci = _refill_valve(c.p_return - p_cap, c)
    q_ri, dq_ri = _refill_valve(c.p_return - p_rod, c)
    q_a, dq_a = orifice.orifice_flow(p_line - p_acc, c.acc_gain, c.p_t)
    drop = _hose_drop_on_delivery(q_co, q_ro, c)
    q_m, dqm_dp, dqm_dw, dp_m, ddp_dp, ddp_dw = _motor(p_line - drop, omega, c)
    # d(p_line - drop)/dP of the cap, rod and line pressures (1, 0, 0 in the nominal reading)
    de_cap = -c.hose_delivery * c.r_p * dq_co
    de_rod = -c.hose_delivery * c.r_p * dq_ro
    de_line = 1.0 + c.hose_delivery * c.r_p * (dq_co + dq_ro)

    # the chambers (Eqs 10-11): the piston's signed area on each side, + at the cap end
    _chamber(Y_CAP, p_cap, p_line, q_cap_piston - q_co + q_ci, dq_co, dq_ci, v_cap, c.a_cap, a, v, c, f, jac, ft, fc)
    _chamber(Y_ROD, p_rod, p_line, q_rod_piston - q_ro + q_ri, dq_ro, dq_ri, v_rod, -c.a_rod, a, v, c, f, jac, ft, fc)

    # motor node / hose (Eq 16)
    beta, dbeta = _beta(p_line, c)
    v_node, dv_node = _node_volume(p_acc, c)
    r, dr_dy, dr_dq = chamber.log_pressure_rate(p_line, beta, dbeta, q_co + q_ro - q_m - q_a, v_node)
    f[Y_LINE] = r
    if jac is not None:
        jac[Y_LINE, Y_LINE] = dr_dy + dr_dq * (-dq_co - dq_ro - dqm_dp * de_line - dq_a) * p_line
        jac[Y_LINE, Y_CAP] = dr_dq * (dq_co - dqm_dp * de_cap) * p_cap
        jac[Y_LINE, Y_ROD] = dr_dq * (dq_ro - dqm_dp * de_rod) * p_rod
        jac[Y_LINE, Y_ACC] = dr_dq * dq_a * p_acc - r / v_node * dv_node * p_acc
        jac[Y_LINE, Y_OMEGA] = -dr_dq * dqm_dw
    if fc is not None:
        _line_and_rotor_slopes(fc, r, dr_dq, beta, p_line, p_acc, v_node, p_cap - p_line, p_rod - p_line,
                               omega, q_m, dqm_dp, dp_m, ddp_dp, c)

    # accumulator (Eqs 12-15)
    beta, dbeta = _beta(p_acc, c)
    cmp, dcmp = accumulator.compliance(p_acc, beta, dbeta, c.v_c, c.v_dead, c.p_pc, c.k_gas, c.band, c.band_below)
    r, dr_dy, dr_dq = accumulator.log_pressure_rate(p_acc, cmp, dcmp, q_a)
    f[Y_ACC] = r
    if jac is not None:
        jac[Y_ACC, Y_ACC] = dr_dy - dr_dq * dq_a * p_acc
        jac[Y_ACC, Y_LINE] = dr_dq * dq_a * p_line
    if fc is not None:
        d_ppc, d_band, d_below, d_vc = accumulator.compliance_slopes(p_acc, c.v_c, c.p_pc, c.k_gas, c.band,
                                                                      c.band_below)
        scale = -r / cmp
        fc[S_PPC, Y_ACC] = scale * d_ppc
        fc[S_VC, Y_ACC] = scale * d_vc
        fc[S_BAND, Y_ACC] = scale * d_band
        fc[S_BAND_BELOW, Y_ACC] = scale * d_below
        fc[S_ALPHA, Y_ACC] = scale * (-c.v_dead / (beta * beta)) * _air_slope(p_acc, c)

    # rotor (Eqs 24-26)
    t_f, dt_f = resisting_torque(omega, c)
    k_tm = motor.torque_per_pressure(c.d_m, c.eta_m)
    f[Y_OMEGA] = rotor.angular_acceleration(motor.motor_torque(dp_m, c.d_m, c.eta_m),
                                            generator.load_torque(current, c.k_t), t_f, c.j_t)
    if fc is not None:
        d_cv, d_tc, d_cw = rotor.friction_slopes(omega, c.omega_c)
        fc[S_CV, Y_OMEGA] = -d_cv / c.j_t
        fc[S_TC, Y_OMEGA] = -d_tc / c.j_t
        fc[S_CW, Y_OMEGA] = -d_cw / c.j_t
        fc[S_KT, Y_OMEGA] = -current / c.j_t
        fc[S_JT, Y_OMEGA] = -f[Y_OMEGA] / c.j_t
        if N_SENSITIVE > S_ADDED:
            added_kernel.rotor_torque_slopes(omega, c.added, fc[S_ADDED:, Y_OMEGA])
            fc[S_ADDED:, Y_OMEGA] *= -1.0 / c.j_t
    if jac is not None:
        jac[Y_OMEGA, Y_LINE] = k_tm * ddp_dp * de_line * p_line / c.j_t
        jac[Y_OMEGA, Y_CAP] = k_tm * ddp_dp * de_cap * p_cap / c.j_t
        jac[Y_OMEGA, Y_ROD] = k_tm * ddp_dp * de_rod * p_rod / c.j_t
        jac[Y_OMEGA, Y_OMEGA] = (k_tm * ddp_dw - dt_f) / c.j_t
        jac[Y_OMEGA, Y_CURRENT] = -c.k_t / c.j_t

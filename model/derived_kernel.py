"""Derived channels at every output sample: GENERATED from model/derived.py by
`regen channels`. Do not edit; change the table.

derive() runs over a whole block of samples the integrator (model/rosenbrock.py) has
stored, in one compiled loop: no call and no copy of the constants per sample.
"""

import math

from model.compiled import jit
from model.components import accumulator, cylinder, generator, motor, orifice, rotor
from model.system import (
    MODE_OFFLINE,
    Y_ACC,
    Y_CAP,
    Y_CURRENT,
    Y_LINE,
    Y_OMEGA,
    Y_ROD,
    _beta,
    _hose_drop_on_delivery,
    _motor,
    _refill_valve,
    _valve,
)

N_CHANNELS = 39


@jit
def derive(ys, xs, vs, c, out) -> None:
    """Every derived channel at sample k (state ys[k], displacement xs[k], velocity
    vs[k]) into out[:, k], for every k."""
    for k in range(ys.shape[0]):
        x = xs[k]
        v = vs[k]
        omega = ys[k, Y_OMEGA]  # rad/s
        current = ys[k, Y_CURRENT]  # A
        speed_rad_s = omega  # rad/s, Eq 26
        out[0, k] = speed_rad_s
        current_a = current  # A, Eq 29
        out[1, k] = current_a
        emf_v = generator.emf(omega, c.k_v)  # V, Eq 28
        out[2, k] = emf_v
        voltage_v = current * c.r_load if c.load_connected > 0.0 else emf_v  # V, Eq 30
        out[3, k] = voltage_v
        torque_nm = generator.load_torque(current, c.k_t) + c.c_gen * omega  # N*m, Eq 27
        out[4, k] = torque_nm
        power_reg_w = current * current * c.r_load if c.load_connected > 0.0 else 0.0  # W, Eq 31
        out[5, k] = power_reg_w
        power_captured_w = current * current * (c.r_in + c.r_load) if c.load_connected > 0.0 else 0.0  # W, Eqs 29-31
        out[6, k] = power_captured_w
        loss_copper_w = current * current * c.r_in if c.load_connected > 0.0 else 0.0  # W, Eq 29
        out[7, k] = loss_copper_w
        loss_rectifier_w = generator.rectifier_drop(current, c.v_d, c.i_d) * current if c.load_connected > 0.0 else 0.0  # W, Eq 29
        out[8, k] = loss_rectifier_w
        loss_conversion_w = (c.k_t - c.k_v) * current * omega  # W, Eqs 27-28
        out[9, k] = loss_conversion_w
        if c.mode == MODE_OFFLINE:  # the hydraulics are disconnected
            out[10, k] = math.nan
            out[11, k] = math.nan
            out[12, k] = math.nan
            out[13, k] = math.nan
            out[14, k] = math.nan
            out[15, k] = math.nan
            out[16, k] = math.nan
            out[17, k] = math.nan
            out[18, k] = math.nan
            out[19, k] = math.nan
            out[20, k] = math.nan
            out[21, k] = math.nan
            out[22, k] = math.nan
            out[23, k] = math.nan
            out[24, k] = math.nan
            out[25, k] = math.nan
            out[26, k] = math.nan
            out[27, k] = math.nan
            out[28, k] = math.nan
            out[29, k] = math.nan
            out[30, k] = 0.0
            out[31, k] = 0.0
            out[32, k] = 0.0
            out[33, k] = 0.0
            out[34, k] = 0.0
            out[35, k] = 0.0
            out[36, k] = 0.0
            out[37, k] = 0.0
            out[38, k] = 0.0
            continue
        p_cap = math.exp(ys[k, Y_CAP])  # Pa, Eq 10
        p_rod = math.exp(ys[k, Y_ROD])  # Pa, Eq 11
        p_line = math.exp(ys[k, Y_LINE])  # Pa, Eq 16
        p_acc = math.exp(ys[k, Y_ACC])  # Pa, Eqs 12-14
        q_cap_out_m3_s = _valve(p_cap - p_line, c)[0]  # m3/s, Eq 8
        out[10, k] = q_cap_out_m3_s
        q_rod_out_m3_s = _valve(p_rod - p_line, c)[0]  # m3/s, Eq 8
        out[11, k] = q_rod_out_m3_s
        q_cap_in_m3_s = _refill_valve(c.p_return - p_cap, c)[0]  # m3/s, Eq 9
        out[12, k] = q_cap_in_m3_s
        q_rod_in_m3_s = _refill_valve(c.p_return - p_rod, c)[0]  # m3/s, Eq 9
        out[13, k] = q_rod_in_m3_s
        delivery_drop = _hose_drop_on_delivery(q_cap_out_m3_s, q_rod_out_m3_s, c)  # Pa, Eq 23
        motor_state = _motor(p_line - delivery_drop, omega, c)  # Eqs 17-23
        q_m = motor_state[0]  # m3/s, Eqs 17-23
        dp_m = motor_state[3]  # Pa, Eqs 20-23
        hose_drop = delivery_drop + c.r_p * (1.0 - c.hose_delivery) * q_m  # Pa, Eqs 20-23
        p_cap_pa = p_cap - c.p_atm  # Pa, Eq 10
        out[14, k] = p_cap_pa
        p_rod_pa = p_rod - c.p_atm  # Pa, Eq 11
        out[15, k] = p_rod_pa
        p_acc_pa = p_line - c.p_atm  # Pa, Eq 16
        out[16, k] = p_acc_pa
        p_motor_pa = p_line - hose_drop - c.p_atm  # Pa, Eqs 20-23
        out[17, k] = p_motor_pa
        p_gas_pa = p_acc - c.p_atm  # Pa, Eqs 12-14
        out[18, k] = p_gas_pa
        p_motor_out_pa = c.p_return + c.p_b0 + c.r_b * q_m - c.p_atm  # Pa, Section 5.3
        out[19, k] = p_motor_out_pa
        force_n = cylinder.force(p_cap_pa, p_rod_pa, c.a_cap, c.a_rod)  # N, Eq 6
        out[20, k] = force_n
        torque_motor_nm = motor.motor_torque(dp_m, c.d_m, c.eta_m)  # N*m, Eq 24
        out[21, k] = torque_motor_nm
        q_acc_m3_s = orifice.orifice_flow(p_line - p_acc, c.acc_gain, c.p_t)[0]  # m3/s, Eq 15
        out[22, k] = q_acc_m3_s
        q_motor_m3_s = q_m  # m3/s, Eqs 17-23
        out[23, k] = q_motor_m3_s
        q_motor_geometric_m3_s = motor.geometric_flow(omega, c.d_m)  # m3/s, Eq 17
        out[24, k] = q_motor_geometric_m3_s
        q_leak_m3_s = q_m - q_motor_geometric_m3_s  # m3/s, Eqs 18-19
        out[25, k] = q_leak_m3_s
        acc_liquid_m3 = accumulator.liquid_volume(p_acc, c.v_c, c.p_pc, c.k_gas)  # m3, Eqs 12-13
        out[26, k] = acc_liquid_m3
        v_cap_m3 = cylinder.chamber_volumes(x, c.a_cap, c.a_rod, c.s0, c.v_ic, c.v_ir, c.v_cyd)[0]  # m3, Eq 4
        out[27, k] = v_cap_m3
        v_rod_m3 = cylinder.chamber_volumes(x, c.a_cap, c.a_rod, c.s0, c.v_ic, c.v_ir, c.v_cyd)[1]  # m3, Eq 5
        out[28, k] = v_rod_m3
        beta_line_pa = _beta(p_line, c)[0]  # Pa, Eqs 43-44
        out[29, k] = beta_line_pa
        power_in_w = force_n * v  # W, Eq 7
        out[30, k] = power_in_w
        loss_valves_w = ((p_cap - p_line) * q_cap_out_m3_s + (p_rod - p_line) * q_rod_out_m3_s + (c.p_return - p_cap) * q_cap_in_m3_s + (c.p_return - p_rod) * q_rod_in_m3_s)  # W, Eqs 8-9
        out[31, k] = loss_valves_w
        loss_acc_port_w = (p_line - p_acc) * q_acc_m3_s  # W, Eq 15
        out[32, k] = loss_acc_port_w
        loss_hose_w = hose_drop * q_m  # W, Eqs 20-23
        out[33, k] = loss_hose_w
        loss_leakage_w = dp_m * q_leak_m3_s  # W, Eqs 18-19
        out[34, k] = loss_leakage_w
        loss_motor_mech_w = (1.0 - c.eta_m) * dp_m * q_motor_geometric_m3_s  # W, Eq 24
        out[35, k] = loss_motor_mech_w
        loss_back_pressure_w = (c.p_b0 + c.r_b * q_m) * q_m  # W, Section 5.3
        out[36, k] = loss_back_pressure_w
        power_return_w = (c.p_return - c.p_atm) * (q_m - q_cap_in_m3_s - q_rod_in_m3_s)  # W, Eqs 9, 17
        out[37, k] = power_return_w
        loss_friction_w = rotor.friction_torque(omega, c.c_v, c.t_c, c.omega_c, c.c_w)[0] * omega  # W, Eqs 25-26
        out[38, k] = loss_friction_w

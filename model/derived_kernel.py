"""Derived channels at every output sample: GENERATED from model/derived.py by
`regen channels`. Do not edit; change the table.

derive_block() computes a block's channels column by column: after one vectorised exp of
the block's pressures, it takes the samples a chunk at a time (CHUNK, so that the chunk's
rows stay in the cache), and each quantity in one loop of its own over the chunk, which
the compiler vectorises (SIMD: several samples per instruction, the branches as selects);
a quantity's inputs are the rows above it in the chunk. derive_sample() computes one
sample's channels in the table's order; derive() runs it over row-major states, the
straightforward pass the block's channels are tested against. Given a WindowSums,
derive_block adds each chunk's samples to the summary's sums right after computing the
chunk, while its rows are in the cache (model/window_sums.py).
"""

import math

import numpy as np

from model import window_sums
from model.compiled import jit, jit_inline
from model.components import accumulator, bulk_modulus, check_valve, cylinder, generator, motor, orifice, rotor
from model.system import (
    MODE_OFFLINE,
    N_PRESSURES,
    N_STATES,
    Y_ACC,
    Y_CAP,
    Y_CURRENT,
    Y_LINE,
    Y_OMEGA,
    Y_ROD,
    Constants,
    _beta,
    _hose_drop_on_delivery,
    _motor,
    _refill_valve,
    _valve,
)

N_CHANNELS = 39
CHUNK = 1024
"""Samples per chunk of derive_block: its rows, 39 x 8 kB, stay in the L2 cache."""


def derive_block(states: np.ndarray, xs: np.ndarray, vs: np.ndarray, c: Constants, out: np.ndarray,
                 sums: window_sums.WindowSums | None = None) -> None:
    """Every derived channel at sample k (state states[:, k], displacement xs[k],
    velocity vs[k]) into out[:, k], for every k; states channel-major, (N_STATES, n), and
    used up: its log-pressure rows become the pressures, by numpy's vectorised exp in
    place (no new buffer, whose fresh pages would cost more than the exp). With sums
    (sample k at sums.time_s[k]), the summary's sums over its window in the same pass."""
    log_pressures = window_sums.chamber_log_pressures(states, sums)
    np.exp(states[:N_PRESSURES], out=states[:N_PRESSURES])
    _derive_block(states, xs, vs, c, out, *window_sums.kernel_arguments(sums, log_pressures, states, c))


@jit
def derive(ys, xs, vs, c, out) -> None:
    """The same from row-major states ys[k], sample by sample, each pressure by its own
    exp: the straightforward pass, which derive_block is tested against."""
    y = np.empty(N_STATES)
    p = np.empty(N_PRESSURES)
    for k in range(ys.shape[0]):
        for i in range(N_STATES):
            y[i] = ys[k, i]
        for i in range(N_PRESSURES):
            p[i] = math.exp(y[i])
        derive_sample(y, p, xs[k], vs[k], c, out, k)


@jit_inline
def derive_sample(y, p, x, v, c, out, col) -> None:
    """Every derived channel at state y (absolute pressures p = exp(y[:4])), displacement
    x and velocity v into out[:, col]."""
    omega = y[Y_OMEGA]  # rad/s
    current = y[Y_CURRENT]  # A
    speed_rad_s = omega  # rad/s, Eq 26
    out[0, col] = speed_rad_s
    current_a = current  # A, Eq 29
    out[1, col] = current_a
    emf_v = generator.emf(omega, c.k_v)  # V, Eq 28
    out[2, col] = emf_v
    voltage_v = current * c.r_load if c.load_connected > 0.0 else emf_v  # V, Eq 30
    out[3, col] = voltage_v
    torque_nm = generator.load_torque(current, c.k_t) + c.c_gen * omega  # N*m, Eq 27
    out[4, col] = torque_nm
    power_reg_w = current * current * c.r_load if c.load_connected > 0.0 else 0.0  # W, Eq 31
    out[5, col] = power_reg_w
    power_captured_w = current * current * (c.r_in + c.r_load) if c.load_connected > 0.0 else 0.0  # W, Eqs 29-31
    out[6, col] = power_captured_w
    loss_copper_w = current * current * c.r_in if c.load_connected > 0.0 else 0.0  # W, Eq 29
    out[7, col] = loss_copper_w
    loss_rectifier_w = generator.rectifier_drop(current, c.v_d, c.i_d) * current if c.load_connected > 0.0 else 0.0  # W, Eq 29
    out[8, col] = loss_rectifier_w
    loss_conversion_w = (c.k_t - c.k_v) * current * omega  # W, Eqs 27-28
    out[9, col] = loss_conversion_w
    if c.mode == MODE_OFFLINE:  # the hydraulics are disconnected
        out[10, col] = math.nan
        out[11, col] = math.nan
        out[12, col] = math.nan
        out[13, col] = math.nan
        out[14, col] = math.nan
        out[15, col] = math.nan
        out[16, col] = math.nan
        out[17, col] = math.nan
        out[18, col] = math.nan
        out[19, col] = math.nan
        out[20, col] = math.nan
        out[21, col] = math.nan
        out[22, col] = math.nan
        out[23, col] = math.nan
        out[24, col] = math.nan
        out[25, col] = math.nan
        out[26, col] = math.nan
        out[27, col] = math.nan
        out[28, col] = math.nan
        out[29, col] = math.nan
        out[30, col] = 0.0
        out[31, col] = 0.0
        out[32, col] = 0.0
        out[33, col] = 0.0
        out[34, col] = 0.0
        out[35, col] = 0.0
        out[36, col] = 0.0
        out[37, col] = 0.0
        out[38, col] = 0.0
        return
    p_cap = p[Y_CAP]  # Pa, Eq 10
    p_rod = p[Y_ROD]  # Pa, Eq 11
    p_line = p[Y_LINE]  # Pa, Eq 16
    p_acc = p[Y_ACC]  # Pa, Eqs 12-14
    q_cap_out_m3_s = _valve(p_cap - p_line, c)[0]  # m3/s, Eq 8
    out[10, col] = q_cap_out_m3_s
    q_rod_out_m3_s = _valve(p_rod - p_line, c)[0]  # m3/s, Eq 8
    out[11, col] = q_rod_out_m3_s
    q_cap_in_m3_s = _refill_valve(c.p_return - p_cap, c)[0]  # m3/s, Eq 9
    out[12, col] = q_cap_in_m3_s
    q_rod_in_m3_s = _refill_valve(c.p_return - p_rod, c)[0]  # m3/s, Eq 9
    out[13, col] = q_rod_in_m3_s
    delivery_drop = _hose_drop_on_delivery(q_cap_out_m3_s, q_rod_out_m3_s, c)  # Pa, Eq 23
    motor_state = _motor(p_line - delivery_drop, omega, c)  # Eqs 17-23
    q_m = motor_state[0]  # m3/s, Eqs 17-23
    dp_m = motor_state[3]  # Pa, Eqs 20-23
    hose_drop = delivery_drop + c.r_p * (1.0 - c.hose_delivery) * q_m  # Pa, Eqs 20-23
    p_cap_pa = p_cap - c.p_atm  # Pa, Eq 10
    out[14, col] = p_cap_pa
    p_rod_pa = p_rod - c.p_atm  # Pa, Eq 11
    out[15, col] = p_rod_pa
    p_acc_pa = p_line - c.p_atm  # Pa, Eq 16
    out[16, col] = p_acc_pa
    p_motor_pa = p_line - hose_drop - c.p_atm  # Pa, Eqs 20-23
    out[17, col] = p_motor_pa
    p_gas_pa = p_acc - c.p_atm  # Pa, Eqs 12-14
    out[18, col] = p_gas_pa
    p_motor_out_pa = c.p_return + c.p_b0 + c.r_b * q_m - c.p_atm  # Pa, Section 5.3
    out[19, col] = p_motor_out_pa
    force_n = cylinder.force(p_cap_pa, p_rod_pa, c.a_cap, c.a_rod)  # N, Eq 6
    out[20, col] = force_n
    torque_motor_nm = motor.motor_torque(dp_m, c.d_m, c.eta_m)  # N*m, Eq 24
    out[21, col] = torque_motor_nm
    q_acc_m3_s = orifice.orifice_flow(p_line - p_acc, c.acc_gain, c.p_t)[0]  # m3/s, Eq 15
    out[22, col] = q_acc_m3_s
    q_motor_m3_s = q_m  # m3/s, Eqs 17-23
    out[23, col] = q_motor_m3_s
    q_motor_geometric_m3_s = motor.geometric_flow(omega, c.d_m)  # m3/s, Eq 17
    out[24, col] = q_motor_geometric_m3_s
    q_leak_m3_s = q_m - q_motor_geometric_m3_s  # m3/s, Eqs 18-19
    out[25, col] = q_leak_m3_s
    acc_liquid_m3 = accumulator.liquid_volume(p_acc, c.v_c, c.p_pc, c.k_gas)  # m3, Eqs 12-13
    out[26, col] = acc_liquid_m3
    v_cap_m3 = cylinder.chamber_volumes(x, c.a_cap, c.a_rod, c.s0, c.v_ic, c.v_ir, c.v_cyd)[0]  # m3, Eq 4
    out[27, col] = v_cap_m3
    v_rod_m3 = cylinder.chamber_volumes(x, c.a_cap, c.a_rod, c.s0, c.v_ic, c.v_ir, c.v_cyd)[1]  # m3, Eq 5
    out[28, col] = v_rod_m3
    beta_line_pa = _beta(p_line, c)[0]  # Pa, Eqs 43-44
    out[29, col] = beta_line_pa
    power_in_w = force_n * v  # W, Eq 7
    out[30, col] = power_in_w
    loss_valves_w = ((p_cap - p_line) * q_cap_out_m3_s + (p_rod - p_line) * q_rod_out_m3_s + (c.p_return - p_cap) * q_cap_in_m3_s + (c.p_return - p_rod) * q_rod_in_m3_s)  # W, Eqs 8-9
    out[31, col] = loss_valves_w
    loss_acc_port_w = (p_line - p_acc) * q_acc_m3_s  # W, Eq 15
    out[32, col] = loss_acc_port_w
    loss_hose_w = hose_drop * q_m  # W, Eqs 20-23
    out[33, col] = loss_hose_w
    loss_leakage_w = dp_m * q_leak_m3_s  # W, Eqs 18-19
    out[34, col] = loss_leakage_w
    loss_motor_mech_w = (1.0 - c.eta_m) * dp_m * q_motor_geometric_m3_s  # W, Eq 24
    out[35, col] = loss_motor_mech_w
    loss_back_pressure_w = (c.p_b0 + c.r_b * q_m) * q_m  # W, Section 5.3
    out[36, col] = loss_back_pressure_w
    power_return_w = (c.p_return - c.p_atm) * (q_m - q_cap_in_m3_s - q_rod_in_m3_s)  # W, Eqs 9, 17
    out[37, col] = power_return_w
    loss_friction_w = rotor.friction_torque(omega, c.c_v, c.t_c, c.omega_c, c.c_w)[0] * omega  # W, Eqs 25-26
    out[38, col] = loss_friction_w


@jit
def _derive_block(states, xs, vs, c, out, window_start, time_s, log_p, beta, sums) -> None:
    """derive_block's loops, the pressures already in states; each chunk added to the
    sums over the samples from window_start on (window_sums.accumulate) once computed."""
    delivery_drop = np.empty(CHUNK)
    q_m = np.empty(CHUNK)
    dp_m = np.empty(CHUNK)
    hose_drop = np.empty(CHUNK)
    for start in range(0, states.shape[1], CHUNK):
        k0 = np.uint64(start)
        k1 = np.uint64(min(start + CHUNK, states.shape[1]))
        for k in range(k0, k1):  # speed_rad_s, rad/s, Eq 26
            out[0, k] = states[Y_OMEGA, k]
        for k in range(k0, k1):  # current_a, A, Eq 29
            out[1, k] = states[Y_CURRENT, k]
        for k in range(k0, k1):  # emf_v, V, Eq 28
            out[2, k] = generator.emf(states[Y_OMEGA, k], c.k_v)
        if c.load_connected > 0.0:
            for k in range(k0, k1):  # voltage_v, V, Eq 30
                out[3, k] = states[Y_CURRENT, k] * c.r_load
        else:
            for k in range(k0, k1):  # voltage_v, V, Eq 30
                out[3, k] = out[2, k]
        for k in range(k0, k1):  # torque_nm, N*m, Eq 27
            out[4, k] = generator.load_torque(states[Y_CURRENT, k], c.k_t) + c.c_gen * states[Y_OMEGA, k]
        if c.load_connected > 0.0:
            for k in range(k0, k1):  # power_reg_w, W, Eq 31
                out[5, k] = states[Y_CURRENT, k] * states[Y_CURRENT, k] * c.r_load
        else:
            for k in range(k0, k1):  # power_reg_w, W, Eq 31
                out[5, k] = 0.0
        if c.load_connected > 0.0:
            for k in range(k0, k1):  # power_captured_w, W, Eqs 29-31
                out[6, k] = states[Y_CURRENT, k] * states[Y_CURRENT, k] * (c.r_in + c.r_load)
        else:
            for k in range(k0, k1):  # power_captured_w, W, Eqs 29-31
                out[6, k] = 0.0
        if c.load_connected > 0.0:
            for k in range(k0, k1):  # loss_copper_w, W, Eq 29
                out[7, k] = states[Y_CURRENT, k] * states[Y_CURRENT, k] * c.r_in
        else:
            for k in range(k0, k1):  # loss_copper_w, W, Eq 29
                out[7, k] = 0.0
        if c.load_connected > 0.0:
            if c.v_d != 0.0:
                for k in range(k0, k1):  # loss_rectifier_w, W, Eq 29
                    out[8, k] = generator.rectifier_drop(states[Y_CURRENT, k], c.v_d, c.i_d) * states[Y_CURRENT, k]
            else:
                for k in range(k0, k1):  # loss_rectifier_w, W, Eq 29
                    out[8, k] = generator.rectifier_drop(states[Y_CURRENT, k], 0.0, c.i_d) * states[Y_CURRENT, k]
        else:
            for k in range(k0, k1):  # loss_rectifier_w, W, Eq 29
                out[8, k] = 0.0
        for k in range(k0, k1):  # loss_conversion_w, W, Eqs 27-28
            out[9, k] = (c.k_t - c.k_v) * states[Y_CURRENT, k] * states[Y_OMEGA, k]
        if c.mode == MODE_OFFLINE:  # the hydraulics are disconnected
            for k in range(k0, k1):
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
            window_sums.accumulate(out, states, vs, c, k0, k1, window_start, time_s, log_p, beta, sums)
            continue
        n_open = 0
        for k in range(k0, k1):  # q_cap_out_m3_s: samples open
            n_open += check_valve.is_open(states[Y_CAP, k] - states[Y_LINE, k], c.p_cv)
        if n_open == 0:
            for k in range(k0, k1):  # q_cap_out_m3_s, shut, m3/s, Eq 8
                out[10, k] = check_valve.shut_flow(states[Y_CAP, k] - states[Y_LINE, k], c.g_leak)
        else:
            if c.valve_progressive != 0.0:
                for k in range(k0, k1):  # q_cap_out_m3_s, m3/s, Eq 8
                    out[10, k] = check_valve.check_valve_flow(states[Y_CAP, k] - states[Y_LINE, k], c.valve_gain, c.p_cv, c.p_t, c.g_leak, c.valve_progressive, c.valve_width)[0]
            else:
                for k in range(k0, k1):  # q_cap_out_m3_s, m3/s, Eq 8
                    out[10, k] = check_valve.check_valve_flow(states[Y_CAP, k] - states[Y_LINE, k], c.valve_gain, c.p_cv, c.p_t, c.g_leak, 0.0, c.valve_width)[0]
        n_open = 0
        for k in range(k0, k1):  # q_rod_out_m3_s: samples open
            n_open += check_valve.is_open(states[Y_ROD, k] - states[Y_LINE, k], c.p_cv)
        if n_open == 0:
            for k in range(k0, k1):  # q_rod_out_m3_s, shut, m3/s, Eq 8
                out[11, k] = check_valve.shut_flow(states[Y_ROD, k] - states[Y_LINE, k], c.g_leak)
        else:
            if c.valve_progressive != 0.0:
                for k in range(k0, k1):  # q_rod_out_m3_s, m3/s, Eq 8
                    out[11, k] = check_valve.check_valve_flow(states[Y_ROD, k] - states[Y_LINE, k], c.valve_gain, c.p_cv, c.p_t, c.g_leak, c.valve_progressive, c.valve_width)[0]
            else:
                for k in range(k0, k1):  # q_rod_out_m3_s, m3/s, Eq 8
                    out[11, k] = check_valve.check_valve_flow(states[Y_ROD, k] - states[Y_LINE, k], c.valve_gain, c.p_cv, c.p_t, c.g_leak, 0.0, c.valve_width)[0]
        n_open = 0
        for k in range(k0, k1):  # q_cap_in_m3_s: samples open
            n_open += check_valve.is_open(c.p_return - states[Y_CAP, k], c.p_cv_in)
        if n_open == 0:
            for k in range(k0, k1):  # q_cap_in_m3_s, shut, m3/s, Eq 9
                out[12, k] = check_valve.shut_flow(c.p_return - states[Y_CAP, k], c.g_leak)
        else:
            if c.valve_progressive != 0.0:
                for k in range(k0, k1):  # q_cap_in_m3_s, m3/s, Eq 9
                    out[12, k] = check_valve.check_valve_flow(c.p_return - states[Y_CAP, k], c.valve_gain, c.p_cv_in, c.p_t, c.g_leak, c.valve_progressive, c.valve_width)[0]
            else:
                for k in range(k0, k1):  # q_cap_in_m3_s, m3/s, Eq 9
                    out[12, k] = check_valve.check_valve_flow(c.p_return - states[Y_CAP, k], c.valve_gain, c.p_cv_in, c.p_t, c.g_leak, 0.0, c.valve_width)[0]
        n_open = 0
        for k in range(k0, k1):  # q_rod_in_m3_s: samples open
            n_open += check_valve.is_open(c.p_return - states[Y_ROD, k], c.p_cv_in)
        if n_open == 0:
            for k in range(k0, k1):  # q_rod_in_m3_s, shut, m3/s, Eq 9
                out[13, k] = check_valve.shut_flow(c.p_return - states[Y_ROD, k], c.g_leak)
        else:
            if c.valve_progressive != 0.0:
                for k in range(k0, k1):  # q_rod_in_m3_s, m3/s, Eq 9
                    out[13, k] = check_valve.check_valve_flow(c.p_return - states[Y_ROD, k], c.valve_gain, c.p_cv_in, c.p_t, c.g_leak, c.valve_progressive, c.valve_width)[0]
            else:
                for k in range(k0, k1):  # q_rod_in_m3_s, m3/s, Eq 9
                    out[13, k] = check_valve.check_valve_flow(c.p_return - states[Y_ROD, k], c.valve_gain, c.p_cv_in, c.p_t, c.g_leak, 0.0, c.valve_width)[0]
        for k in range(k0, k1):  # delivery_drop, Pa, Eq 23
            delivery_drop[k - k0] = _hose_drop_on_delivery(out[10, k], out[11, k], c)
        for k in range(k0, k1):  # motor_state, Eqs 17-23
            motor_state = _motor(states[Y_LINE, k] - delivery_drop[k - k0], states[Y_OMEGA, k], c)
            q_m[k - k0] = motor_state[0]
            dp_m[k - k0] = motor_state[3]
        for k in range(k0, k1):  # hose_drop, Pa, Eqs 20-23
            hose_drop[k - k0] = delivery_drop[k - k0] + c.r_p * (1.0 - c.hose_delivery) * q_m[k - k0]
        for k in range(k0, k1):  # p_cap_pa, Pa, Eq 10
            out[14, k] = states[Y_CAP, k] - c.p_atm
        for k in range(k0, k1):  # p_rod_pa, Pa, Eq 11
            out[15, k] = states[Y_ROD, k] - c.p_atm
        for k in range(k0, k1):  # p_acc_pa, Pa, Eq 16
            out[16, k] = states[Y_LINE, k] - c.p_atm
        for k in range(k0, k1):  # p_motor_pa, Pa, Eqs 20-23
            out[17, k] = states[Y_LINE, k] - hose_drop[k - k0] - c.p_atm
        for k in range(k0, k1):  # p_gas_pa, Pa, Eqs 12-14
            out[18, k] = states[Y_ACC, k] - c.p_atm
        for k in range(k0, k1):  # p_motor_out_pa, Pa, Section 5.3
            out[19, k] = c.p_return + c.p_b0 + c.r_b * q_m[k - k0] - c.p_atm
        for k in range(k0, k1):  # force_n, N, Eq 6
            out[20, k] = cylinder.force(out[14, k], out[15, k], c.a_cap, c.a_rod)
        for k in range(k0, k1):  # torque_motor_nm, N*m, Eq 24
            out[21, k] = motor.motor_torque(dp_m[k - k0], c.d_m, c.eta_m)
        for k in range(k0, k1):  # q_acc_m3_s, m3/s, Eq 15
            out[22, k] = orifice.orifice_flow(states[Y_LINE, k] - states[Y_ACC, k], c.acc_gain, c.p_t)[0]
        for k in range(k0, k1):  # q_motor_m3_s, m3/s, Eqs 17-23
            out[23, k] = q_m[k - k0]
        for k in range(k0, k1):  # q_motor_geometric_m3_s, m3/s, Eq 17
            out[24, k] = motor.geometric_flow(states[Y_OMEGA, k], c.d_m)
        for k in range(k0, k1):  # q_leak_m3_s, m3/s, Eqs 18-19
            out[25, k] = q_m[k - k0] - out[24, k]
        for k in range(k0, k1):  # acc_liquid_m3, m3, Eqs 12-13
            out[26, k] = accumulator.liquid_volume(states[Y_ACC, k], c.v_c, c.p_pc, c.k_gas)
        for k in range(k0, k1):  # v_cap_m3, m3, Eq 4
            out[27, k] = cylinder.chamber_volumes(xs[k], c.a_cap, c.a_rod, c.s0, c.v_ic, c.v_ir, c.v_cyd)[0]
        for k in range(k0, k1):  # v_rod_m3, m3, Eq 5
            out[28, k] = cylinder.chamber_volumes(xs[k], c.a_cap, c.a_rod, c.s0, c.v_ic, c.v_ir, c.v_cyd)[1]
        if c.alpha != 0.0:
            for k in range(k0, k1):  # beta_line_pa, Pa, Eqs 43-44
                out[29, k] = bulk_modulus.effective_read(states[Y_LINE, k], c.beta_ref, c.p_ref, c.alpha, c.p_atm, c.n_air, c.boes_gauge)[0]
        else:
            if c.boes_gauge != 0.0:
                for k in range(k0, k1):  # beta_line_pa, Pa, Eqs 43-44
                    out[29, k] = bulk_modulus.effective_read(states[Y_LINE, k], c.beta_ref, c.p_ref, 0.0, c.p_atm, c.n_air, c.boes_gauge)[0]
            else:
                for k in range(k0, k1):  # beta_line_pa, Pa, Eqs 43-44
                    out[29, k] = bulk_modulus.effective_read(states[Y_LINE, k], c.beta_ref, c.p_ref, 0.0, c.p_atm, c.n_air, 0.0)[0]
        for k in range(k0, k1):  # power_in_w, W, Eq 7
            out[30, k] = out[20, k] * vs[k]
        for k in range(k0, k1):  # loss_valves_w, W, Eqs 8-9
            out[31, k] = (states[Y_CAP, k] - states[Y_LINE, k]) * out[10, k] + (states[Y_ROD, k] - states[Y_LINE, k]) * out[11, k] + (c.p_return - states[Y_CAP, k]) * out[12, k] + (c.p_return - states[Y_ROD, k]) * out[13, k]
        for k in range(k0, k1):  # loss_acc_port_w, W, Eq 15
            out[32, k] = (states[Y_LINE, k] - states[Y_ACC, k]) * out[22, k]
        for k in range(k0, k1):  # loss_hose_w, W, Eqs 20-23
            out[33, k] = hose_drop[k - k0] * q_m[k - k0]
        for k in range(k0, k1):  # loss_leakage_w, W, Eqs 18-19
            out[34, k] = dp_m[k - k0] * out[25, k]
        for k in range(k0, k1):  # loss_motor_mech_w, W, Eq 24
            out[35, k] = (1.0 - c.eta_m) * dp_m[k - k0] * out[24, k]
        for k in range(k0, k1):  # loss_back_pressure_w, W, Section 5.3
            out[36, k] = (c.p_b0 + c.r_b * q_m[k - k0]) * q_m[k - k0]
        for k in range(k0, k1):  # power_return_w, W, Eqs 9, 17
            out[37, k] = (c.p_return - c.p_atm) * (q_m[k - k0] - out[12, k] - out[13, k])
        if c.t_c != 0.0:
            for k in range(k0, k1):  # loss_friction_w, W, Eqs 25-26
                out[38, k] = rotor.friction_torque(states[Y_OMEGA, k], c.c_v, c.t_c, c.omega_c, c.c_w)[0] * states[Y_OMEGA, k]
        else:
            for k in range(k0, k1):  # loss_friction_w, W, Eqs 25-26
                out[38, k] = rotor.friction_torque(states[Y_OMEGA, k], c.c_v, 0.0, c.omega_c, c.c_w)[0] * states[Y_OMEGA, k]
        window_sums.accumulate(out, states, vs, c, k0, k1, window_start, time_s, log_p, beta, sums)

"""The identification figures (the paper's Section 4): Fig 5a error surface, Fig 5b torque
constant, Fig 6 viscous friction, the shaft inertia (which the paper does not give), and
Figs 8a/8b offline generator; each drawn from its fit's figure data
(model/identification, Fit.figure)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from campaign.report.plotting import (
    COLOURS,
    ReportFigure,
    estimate_text,
    new_figure,
    rendered,
)
from model.identification import Estimate, Fit, Identification
from model.units import RAD_S_PER_RPM


def identification_figures(ident: Identification) -> list[ReportFigure]:
    fits = ident.fits
    return [
        error_surface(fits["fit_electrical_grid"]),
        torque_constant(fits["fit_torque_constant"]),
        viscous_friction(fits["fit_viscous_friction_open_circuit"]),
        shaft_inertia(fits["fit_shaft_inertia"]),
        offline_voltage(ident.offline),
        offline_torque(ident.offline),
    ]


def estimate_sentence(symbol: str, e: Estimate) -> str:
    return f"{symbol} = {estimate_text(e.value, e.ci95, e.unit)}"


def error_surface(fit: Fit) -> ReportFigure:
    f = fit.figure
    r_in, k_v = f["r_in_grid_ohm"], f["k_v_grid"]
    fig, axes = new_figure(1, 1, width_in=6.5, row_height_in=4.2)
    ax = axes[0, 0]
    surface = np.log10(np.maximum(f["surface_v2"], np.finfo(float).tiny))
    shade = ax.contourf(r_in, k_v, surface, levels=24, cmap="Greys_r")
    fig.colorbar(shade, ax=ax, label="log10 of the sum of squared voltage errors (V²)")
    for colour, (load, valley) in zip(COLOURS[1:], sorted(f["valleys"].items())):
        ax.plot(r_in, valley, color=colour, linewidth=1.6, label=f"best k_V at each R_in, {load:g} Ω runs")
    k_opt, r_opt = f["optimum"]
    ax.plot(r_opt, k_opt, marker="*", markersize=13, color="#ffd21f", markeredgecolor="black", linestyle="none",
            label=f"optimum k_V = {k_opt:.4g}, R_in = {r_opt:.3g} Ω")
    ax.set(xlabel="internal resistance R_in (Ω)", ylabel="voltage constant k_V (V·s/rad)",
           ylim=(k_v[0], k_v[-1]), xlim=(r_in[0], r_in[-1]))
    ax.legend(loc="upper right", framealpha=0.9)
    caption = (
        "Error surface of Eq 32 over the k_V × R_in grid: for each pair, Eq 29 driven by the measured shaft "
        "speed predicts the load voltage of every loaded run; the shade is the sum of squared errors against "
        f"the measured voltage. The lines are each load's valley; they cross at the optimum, refined off the "
        f"grid: {estimate_sentence('k_V', fit['k_v'])}, {estimate_sentence('R_in', fit['r_in_ohm'])}. "
        f"Runs: {len(fit.runs_used)}. Paper: k_V = 0.9256 V·s/rad, R_in = 5.6 Ω."
    )
    return rendered(fig, "fig05a-error-surface", "Online voltage constant against internal resistance", "Fig 5a",
                    caption)


def torque_constant(fit: Fit) -> ReportFigure:
    f = fit.figure
    fig, axes = new_figure(1, 1, width_in=6.0, row_height_in=3.6)
    ax = axes[0, 0]
    ax.plot(f["current_a"], f["effective_torque_nm"], ".", markersize=4, color=COLOURS[0], alpha=0.5,
            label="effective motor torque, measured")
    current = np.linspace(0.0, float(np.max(f["current_a"])), 50)
    ax.plot(current, f["slope_nm_a"] * current, color=COLOURS[1], label=f"fit, k_T = {f['slope_nm_a']:.4g} N·m/A")
    ax.set(xlabel="current I (A)", ylabel="effective motor torque (N·m)")
    ax.legend()
    caption = (
        "Effective motor torque (Eq 24 from the measured motor pressure, less the friction C_v ω and the inertial "
        "torque J_t dω/dt) against the measured current, over the loaded runs; the slope is the torque constant "
        f"(Eq 38): {estimate_sentence('k_T', fit['k_t'])}. Runs: {len(fit.runs_used)}. Paper: k_T = 0.9246 N·m/A."
    )
    return rendered(fig, "fig05b-torque-constant", "Online torque constant", "Fig 5b", caption)


def viscous_friction(fit: Fit) -> ReportFigure:
    """Fig 6: the fitted line is T_0 + C_v ω where the runs determined the intercept T_0
    (the return pressure's torque and a Coulomb torque), else the paper's C_v ω."""
    f = fit.figure
    fig, axes = new_figure(1, 1, width_in=6.0, row_height_in=3.6)
    ax = axes[0, 0]
    with_intercept = bool(f["coulomb_determined"])
    ax.plot(f["speed_rad_s"], f["friction_torque_nm"], ".", markersize=4, color=COLOURS[0], alpha=0.5,
            label="motor torque less inertial torque, measured" if with_intercept
            else "motor torque less inertial and return-pressure torque, measured")
    lo, hi = f["speed_range_rad_s"]
    speed = np.linspace(0.0, hi, 50)
    label = f"fit, C_v = {f['slope_nm_s_rad']:.4g} N·m·s/rad"
    if with_intercept:
        label = f"fit, T_0 + C_v ω: T_0 = {f['intercept_nm']:.4g} N·m, C_v = {f['slope_nm_s_rad']:.4g} N·m·s/rad"
    ax.plot(speed, friction_line_nm(f, speed), color=COLOURS[1], label=label)
    ax.set(xlabel="shaft speed ω (rad/s)", ylabel="friction torque T_rf (N·m)")
    top = ax.secondary_xaxis("top", functions=(lambda w: w / RAD_S_PER_RPM, lambda n: n * RAD_S_PER_RPM))
    top.set_xlabel("shaft speed (rpm)")
    ax.legend(loc="upper left")
    rpm = f["speed_range_rpm"]
    caption = (
        "Open-circuit runs (I = 0): the motor torque from the measured pressure (Eq 24) less the inertial torque "
        "J_t dω/dt balances the friction C_v ω (Eqs 33-37). "
        f"{estimate_sentence('C_v', fit['c_v_nm_s_rad'])} over {rpm[0]:.0f}-{rpm[1]:.0f} rpm. "
        + _intercept_sentence(fit) +
        f" Runs: {len(fit.runs_used)}. Paper: C_v = 0.018 N·m·s/rad over 447-1698 rpm, a line through the origin."
    )
    return rendered(fig, "fig06-viscous-friction", "Viscous friction from open-circuit runs", "Fig 6", caption)


def friction_line_nm(figure: Mapping[str, Any], speed_rad_s: np.ndarray) -> np.ndarray:
    """Fig 6's fitted line at these speeds: T_0 + C_v ω with the fitted intercept where
    the fit determined one (the points then keep the return pressure's torque), else C_v ω."""
    intercept = figure["intercept_nm"] if figure["coulomb_determined"] else 0.0
    return intercept + figure["slope_nm_s_rad"] * np.asarray(speed_rad_s)


def _intercept_sentence(fit: Fit) -> str:
    f = fit.figure
    if not f["coulomb_determined"]:
        return ("The line goes through the origin, as the paper's: the return pressure's torque D_m P_r/(2π) is "
                f"taken off the points, and a Coulomb torque is {f['coulomb_reason']}.")
    coulomb = fit.evidence["coulomb_torque_nm"]
    return (f"The speed range determines an intercept, {estimate_sentence('T_0', f['constant_torque'])}: the "
            "return pressure's torque D_m P_r/(2π) and a Coulomb torque, "
            f"{estimate_sentence('T_c', coulomb)} (evidence for the diagnosis; C_v is the slope alone).")


def shaft_inertia(fit: Fit) -> ReportFigure:
    f = fit.figure
    fig, axes = new_figure(1, 1, width_in=6.0, row_height_in=3.6)
    ax = axes[0, 0]
    ax.plot(f["speed_rate_rad_s2"], f["inertial_torque_nm"], ".", markersize=4, color=COLOURS[0], alpha=0.5,
            label="T_m − k_T I − C_v ω, measured")
    rate = np.array([np.min(f["speed_rate_rad_s2"]), np.max(f["speed_rate_rad_s2"])])
    ax.plot(rate, f["slope_kg_m2"] * rate, color=COLOURS[1], label=f"fit, J_t = {f['slope_kg_m2']:.4g} kg·m²")
    ax.set(xlabel="shaft acceleration dω/dt (rad/s²)", ylabel="inertial torque (N·m)")
    ax.legend()
    caption = (
        "The shaft balance (Eq 26) with k_T and C_v known: the motor torque (Eq 24) less the generator torque "
        "k_T I and the friction C_v ω, against the shaft's acceleration (both filtered), over every loaded and "
        "open-circuit run; the slope is the inertia. "
        f"{estimate_sentence('J_t', fit['j_t_kg_m2'])}. Runs: {len(fit.runs_used)}. The paper gives no value "
        "(\"high inertia PM generator\")."
    )
    return rendered(fig, "shaft-inertia", "Shaft inertia from the dynamic data", "not in the paper", caption)


def offline_voltage(fit: Fit) -> ReportFigure:
    f = fit.figure
    k_v, r_in = fit.value("k_v"), fit.value("r_in_ohm")
    fig, ax = _per_load(f, "speed_rad_s", "voltage_v",
                        lambda load, w: k_v * load / (load + r_in) * w)
    ax.set(xlabel="drive speed ω (rad/s)", ylabel="mean load voltage U (V)")
    caption = (
        "Offline set-up (Fig 7): the generator alone on an electric drive, mean voltage against speed at each "
        "load (points); lines: the fitted generator, U = k_V ω R_L / (R_L + R_in). "
        f"{estimate_sentence('k_V', fit['k_v'])}, {estimate_sentence('R_in', fit['r_in_ohm'])}. "
        f"Runs: {len(fit.runs_used)}. Paper: k_V = 0.9303 V·s/rad offline."
    )
    return rendered(fig, "fig08a-offline-voltage", "Offline voltage constant", "Fig 8a", caption)


def offline_torque(fit: Fit) -> ReportFigure:
    f = fit.figure
    k_v, r_in, k_t, c_gen = (fit.value(n) for n in ("k_v", "r_in_ohm", "k_t", "c_gen_nm_s_rad"))
    fig, ax = _per_load(f, "current_a", "torque_nm",
                        lambda load, i: (k_t + c_gen * (load + r_in) / k_v) * i)
    ax.set(xlabel="mean current I (A)", ylabel="mean drive torque T (N·m)")
    caption = (
        "Offline set-up: mean drive torque against mean current at each load (points); lines: T = k_T I + C_gen ω "
        "along each load, where ω = I (R_L + R_in) / k_V. "
        f"{estimate_sentence('k_T', fit['k_t'])}, {estimate_sentence('C_gen', fit['c_gen_nm_s_rad'])}. "
        f"Runs: {len(fit.runs_used)}. Paper: k_T = 0.9274 N·m/A offline."
    )
    return rendered(fig, "fig08b-offline-torque", "Offline torque constant", "Fig 8b", caption)


def _per_load(f: Mapping[str, Any], x: str, y: str, line):
    fig, axes = new_figure(1, 1, width_in=6.0, row_height_in=3.6)
    ax = axes[0, 0]
    for colour, load in zip(COLOURS, sorted(set(f["load_ohm"]))):
        at = f["load_ohm"] == load
        xs = np.linspace(0.0, float(f[x][at].max()) * 1.05, 20)
        ax.plot(f[x][at], f[y][at], "o", color=colour, markersize=5, label=f"{load:g} Ω measured")
        ax.plot(xs, line(load, xs), "-", color=colour, linewidth=1.1)
    ax.legend(ncols=2)
    return fig, ax

"""Per-run efficiencies of the motor and the capture (Section 4.2, Eqs 39-42).

Over the settled whole cycles of a loaded run:

    eta_m   = (T_m - T_rf) / T_m                                    (Eq 39)
    eta_cap = P_cap / P_in,   P_cap = I^2 (R_in + R_L)               (Eqs 40-41)
    eta_v   = eta_cap / eta_m                                        (Eq 42)

with T_m the mean motor torque (Eq 24, measured pressure), T_rf the friction torque as
the shaft feels it on average, T_c + C_v mean(omega^2) / mean(omega) (friction power over
mean speed; T_c the Coulomb torque where identified, else 0), and P_in the mean of the measured force times the piston velocity (Eq 7 as
F v; the velocity from the filtered displacement). R_in and C_v are the identified
values. Eq 42's eta_v is a power ratio, not the flow ratio of Fig 18 (model/etav.py):
it also carries the valves', hose's and accumulator's losses.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass

from model.identification.records import RunRecord, known
from model.identification.rotor import motor_torque_nm

CHANNELS = ("displacement_m", "force_n", "p_motor_pa", "speed_rad_s", "current_a")


@dataclass(frozen=True)
class RunEfficiency:
    run_id: str
    eta_m: float
    eta_cap: float
    eta_v: float
    mean_power_in_w: float
    mean_power_captured_w: float
    window_s: tuple[float, float]

    def as_dict(self) -> dict:
        return asdict(self)


def efficiency_runs(records: Sequence[RunRecord]) -> list[RunRecord]:
    return [r for r in records if r.kind == "sine" and r.load_ohm and r.has(*CHANNELS)]


def run_efficiencies(
    records: Sequence[RunRecord], *, r_in_ohm: float, c_v_nm_s_rad: float, d_m_m3_rev: float,
    return_gauge_pa: float, eta_m: float = 1.0, coulomb_torque_nm: float = 0.0,
) -> list[RunEfficiency]:
    """eta_m, eta_cap and eta_v of every loaded sine run that recorded the channels needed."""
    return [_one(r, r_in_ohm, c_v_nm_s_rad, coulomb_torque_nm, d_m_m3_rev, return_gauge_pa, eta_m)
            for r in efficiency_runs(records)]


def _one(r: RunRecord, r_in: float, c_v: float, t_c: float, d_m: float, p_return: float, eta_m: float) -> RunEfficiency:
    ch = r.channels
    torque = r.mean(motor_torque_nm(ch["p_motor_pa"], p_return, d_m, eta_m))
    friction = t_c + c_v * r.mean(ch["speed_rad_s"] ** 2) / r.mean(ch["speed_rad_s"])
    power_in = r.mean(ch["force_n"] * ch["velocity_m_s"])
    captured = r.mean(ch["current_a"] ** 2) * (r_in + known(r.load_ohm, "load_ohm", r))
    mechanical = (torque - friction) / torque
    capture = captured / power_in
    return RunEfficiency(r.run_id, mechanical, capture, capture / mechanical, power_in, captured, r.window_s)

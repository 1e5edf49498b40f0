"""A simulated run: time, every channel, and the summaries a rig engineer reads."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from model import energy
from model.system import Constants

SUMMARY_CYCLES = 5
_MEANS = ("power_in_w", "power_reg_w", "power_captured_w", "torque_motor_nm", "loss_friction_w", "speed_rad_s",
          "q_motor_geometric_m3_s", "p_motor_pa", "p_acc_pa", "voltage_v", "current_a", "torque_nm")
"""The channels whose means over a window the summaries report, integrated in one call."""


@dataclass
class Solution:
    """time_s and channels (measured names, internals, powers) of one run."""

    time_s: np.ndarray
    channels: dict[str, np.ndarray] = field(repr=False)
    """Every channel (model/derived.py), displacement_m and velocity_m_s, at time_s."""
    conditions: dict
    constants: Constants = field(repr=False)
    j_t: float = field(repr=False)
    l_in: float = field(repr=False)
    period_s: float | None = None
    stats: dict = field(default_factory=dict)

    @property
    def sample_rate_hz(self) -> float:
        return (self.time_s.size - 1) / (self.time_s[-1] - self.time_s[0])

    def window(self, cycles: int = SUMMARY_CYCLES) -> slice:
        """The last whole cycles (all cycles after the first half of the run if fewer);
        for a non-periodic run, its second half."""
        n = self.time_s.size
        if not self.period_s:
            return slice(n // 2, n)
        per = self.period_s * self.sample_rate_hz
        whole = int(math.floor((n - 1) / per + 1e-9))
        use = max(1, min(cycles, whole // 2 if whole >= 2 else whole))
        return slice(n - 1 - int(round(use * per)), n)

    def cycles(self) -> list[dict]:
        """Per-cycle summaries of every whole cycle (periodic runs)."""
        if not self.period_s:
            return []
        per = self.period_s * self.sample_rate_hz
        whole = int(math.floor((self.time_s.size - 1) / per + 1e-9))
        return [dict(cycle=k + 1, **self._metrics(slice(int(round(k * per)), int(round((k + 1) * per)) + 1)))
                for k in range(whole)]

    def summary(self, cycles: int = SUMMARY_CYCLES) -> dict:
        """Means and peaks over the last whole cycles, with the energy audit."""
        sl = self.window(cycles)
        out = self._metrics(sl)
        ch = {k: v[sl] for k, v in self.channels.items()}
        out["energy_audit"] = energy.audit(self.time_s[sl], ch, self.constants, self.j_t, self.l_in)
        out["energy_balance_error"] = out["energy_audit"]["energy_balance_error"]
        out["window_s"] = [float(self.time_s[sl][0]), float(self.time_s[sl][-1])]
        return out

    def _metrics(self, sl: slice) -> dict:
        ch = {k: v[sl] for k, v in self.channels.items()}
        t = self.time_s[sl]
        v = ch["velocity_m_s"]
        swept = np.where(v > 0, self.constants.a_cap * v, -self.constants.a_rod * v)
        works = energy.integrals({**{name: ch[name] for name in _MEANS}, "swept": swept}, t)
        means = {name: float(w / (t[-1] - t[0])) for name, w in works.items()}
        mean = means.__getitem__
        p_in, p_reg, p_capt = mean("power_in_w"), mean("power_reg_w"), mean("power_captured_w")
        q_t_mean = mean("swept")
        dp_shaft = mean("torque_motor_nm")
        t_rf = mean("loss_friction_w") / max(mean("speed_rad_s"), 1e-9)
        eta_m = (dp_shaft - t_rf) / dp_shaft if dp_shaft > 0 else math.nan
        eta_cap = p_capt / p_in if p_in > 0 else math.nan
        return {
            "mean_power_w": p_reg,
            "mean_power_in_w": p_in,
            "mean_power_captured_w": p_capt,
            "efficiency": p_reg / p_in if p_in > 0 else math.nan,
            "eta_cap": eta_cap,
            "eta_m": eta_m,
            "eta_v": mean("q_motor_geometric_m3_s") / q_t_mean if q_t_mean > 0 else math.nan,
            "eta_v_power": eta_cap / eta_m if eta_m and eta_m > 0 else math.nan,
            "mean_p_motor_pa": mean("p_motor_pa"),
            "mean_p_line_pa": mean("p_acc_pa"),
            "peak_p_line_pa": float(ch["p_acc_pa"].max()),
            "peak_p_cap_pa": float(ch["p_cap_pa"].max()),
            "mean_speed_rad_s": mean("speed_rad_s"),
            "peak_speed_rad_s": float(ch["speed_rad_s"].max()),
            "mean_voltage_v": mean("voltage_v"),
            "mean_current_a": mean("current_a"),
            "peak_current_a": float(ch["current_a"].max()),
            "peak_force_compression_n": float(max(ch["force_n"].max(), 0.0)),
            "peak_force_extension_n": float(max(-ch["force_n"].min(), 0.0)),
            "mean_torque_nm": mean("torque_nm"),
        }

"""A simulated run: time, every channel, and the summaries a rig engineer reads."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from model import energy
from model.components import cylinder
from model.system import Constants
from model.window_sums import MAXIMA, MEANS, MINIMA, SWEPT, WindowSums

SUMMARY_CYCLES = 5


def summary_window(time_s: np.ndarray, period_s: float | None, cycles: int = SUMMARY_CYCLES) -> slice:
    """The samples of time_s a summary covers: its last whole cycles (all cycles after
    the first half of the run if fewer, the whole run if shorter than a cycle); for a
    non-periodic run, its second half."""
    return window_of(time_s.size, _sample_rate_hz(time_s), period_s, cycles)


def window_of(n: int, sample_rate_hz: float, period_s: float | None, cycles: int = SUMMARY_CYCLES) -> slice:
    """summary_window() of a run of n samples at sample_rate_hz (a run streamed block by
    block has no time axis to give: model/streaming.py)."""
    if not period_s:
        return slice(n // 2, n)
    per = period_s * sample_rate_hz
    whole = int(math.floor((n - 1) / per + 1e-9))
    use = max(1, min(cycles, whole // 2 if whole >= 2 else whole))
    return slice(max(0, n - 1 - int(round(use * per))), n)


def cycle_slices(n: int, sample_rate_hz: float, period_s: float | None) -> list[slice]:
    """The samples of each whole cycle of a run of n samples, its first and last
    samples those of the cycle's ends (none for a non-periodic run)."""
    if not period_s:
        return []
    per = period_s * sample_rate_hz
    whole = int(math.floor((n - 1) / per + 1e-9))
    return [slice(int(round(k * per)), int(round((k + 1) * per)) + 1) for k in range(whole)]


def axis_rate_hz(n: int, sample_rate_hz: float) -> float:
    """The sample rate Solution.sample_rate_hz reads off simulate()'s time axis of n
    samples, (n - 1) / t[-1] with t[-1] = (n - 1) / sample_rate_hz: sample_rate_hz to
    within its round-off, the same bits as the in-memory run's."""
    return (n - 1) / ((n - 1) / sample_rate_hz)


def _sample_rate_hz(time_s: np.ndarray) -> float:
    return (time_s.size - 1) / (time_s[-1] - time_s[0])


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
    window_sums: WindowSums | None = field(default=None, repr=False)
    """The summary's sums over summary_window(), taken with the channels (simulate():
    they hold for the channels as computed, not for channels altered since); None:
    summary() computes them from the channels."""

    @property
    def sample_rate_hz(self) -> float:
        return _sample_rate_hz(self.time_s)

    def window(self, cycles: int = SUMMARY_CYCLES) -> slice:
        """summary_window() of this run."""
        return summary_window(self.time_s, self.period_s, cycles)

    def cycles(self) -> list[dict]:
        """Per-cycle summaries of every whole cycle (periodic runs)."""
        return [dict(cycle=k + 1, **self._cycle_metrics(sl))
                for k, sl in enumerate(cycle_slices(self.time_s.size, self.sample_rate_hz, self.period_s))]

    def summary(self, cycles: int = SUMMARY_CYCLES) -> dict:
        """Means and peaks over the last whole cycles, with the energy audit: from the
        window sums taken with the channels if they cover this window, else from the
        channels."""
        sl = self.window(cycles)
        sums = self.window_sums
        if sums is not None and sums.start == sl.start and sums.time_s.size == self.time_s.size:
            out = self._metrics_from_sums(sums)
        else:
            out = self._window_metrics(sl)
        out["energy_balance_error"] = out["energy_audit"]["energy_balance_error"]
        out["window_s"] = [float(self.time_s[sl][0]), float(self.time_s[sl][-1])]
        return out

    def _window_metrics(self, sl: slice) -> dict:
        """The summary of the samples sl from the channels, the energy audit included."""
        ch = {k: v[sl] for k, v in self.channels.items()}
        t = self.time_s[sl]
        out = self._cycle_metrics(sl)
        out["energy_audit"] = energy.audit(t, ch, self.constants, self.j_t, self.l_in)
        return out

    def _metrics_from_sums(self, sums: WindowSums) -> dict:
        """The summary of sums' window from its sums (the stored energies' end samples
        from the channels)."""
        sl = slice(sums.start, self.time_s.size)
        ch = {k: v[sl] for k, v in self.channels.items()}
        return metrics_from_sums(sums, ch, self.constants, self.j_t, self.l_in, self.time_s[-1] - self.time_s[sl.start])

    def _cycle_metrics(self, sl: slice) -> dict:
        """Means and peaks over the samples sl, from the channels."""
        ch = {k: v[sl] for k, v in self.channels.items()}
        t = self.time_s[sl]
        swept = cylinder.swept_flow_array(ch["velocity_m_s"], self.constants.a_cap, self.constants.a_rod)
        works = energy.integrals({**{name: ch[name] for name in MEANS}, SWEPT: swept}, t)
        maxima = {name: float(ch[name].max()) for name in MAXIMA}
        minima = {name: float(ch[name].min()) for name in MINIMA}
        return from_integrals(works, maxima, minima, t[-1] - t[0])


def metrics_from_sums(sums: WindowSums, ends: dict[str, np.ndarray], c: Constants, j_t: float, l_in: float,
                      duration_s: float) -> dict:
    """The summary of sums' window, of duration_s, from its sums, the energy audit
    closed with the stored energies' change between the first and last samples of ends
    (channels speed_rad_s, current_a, p_gas_pa and p_acc_pa, at least)."""
    works = sums.integrals()
    out = from_integrals(works, sums.maxima(), sums.minima(), duration_s)
    stored = energy.stored_energy_change(ends, c, j_t, l_in, sums.chambers_j())
    out["energy_audit"] = energy.balance(works, stored)
    return out


def from_integrals(works: dict[str, float], maxima: dict[str, float], minima: dict[str, float], duration_s: float) -> dict:
    """The summary's means and peaks from the integrals of the MEANS channels and SWEPT
    over a window of duration_s (numpy's: a window of one sample gives NaN means, not an
    error) and the MAXIMA's maxima and the MINIMA's minima there."""
    means = {name: float(works[name] / duration_s) for name in (*MEANS, SWEPT)}
    mean = means.__getitem__
    p_in, p_reg, p_capt = mean("power_in_w"), mean("power_reg_w"), mean("power_captured_w")
    q_t_mean = mean(SWEPT)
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
        "peak_p_line_pa": maxima["p_acc_pa"],
        "peak_p_cap_pa": maxima["p_cap_pa"],
        "mean_speed_rad_s": mean("speed_rad_s"),
        "peak_speed_rad_s": maxima["speed_rad_s"],
        "mean_voltage_v": mean("voltage_v"),
        "mean_current_a": mean("current_a"),
        "peak_current_a": maxima["current_a"],
        "peak_force_compression_n": float(max(maxima["force_n"], 0.0)),
        "peak_force_extension_n": float(max(-minima["force_n"], 0.0)),
        "mean_torque_nm": mean("torque_nm"),
    }

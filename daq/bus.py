"""The CAN bus from configuration: any python-can interface, no code changes.

A campaign file's `[bus]` table (campaign/planning/spec.py) gives the python-can interface and channel,
the bit rates (docs/can-protocol.md: 1 Mbit/s arbitration, 5 Mbit/s data) and CAN FD.
Interfaces that set bit timing from registers (PCAN, Kvaser, Vector with FD) get a
`can.BitTimingFd` when `f_clock_hz` is given; SocketCAN takes its bit rates from
`ip link` and ignores them here. `options` passes anything else to the interface as is.
python-can's own configuration files are ignored, so a run is defined by its campaign.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import can


@dataclass(frozen=True)
class BusConfig:
    interface: str = "virtual"
    channel: str | int = "regen"
    fd: bool = True
    bitrate: int = 1_000_000
    """Arbitration (nominal) bit rate, bit/s."""
    data_bitrate: int = 5_000_000
    """Data-phase bit rate, bit/s."""
    f_clock_hz: int | None = None
    """CAN controller clock; when given, the bit timing is computed for it."""
    sample_point_pct: float = 80.0
    data_sample_point_pct: float = 75.0
    options: Mapping[str, Any] = field(default_factory=dict)

    def describe(self) -> str:
        rates = f"{self.bitrate / 1e6:g}/{self.data_bitrate / 1e6:g} Mbit/s" if self.fd else f"{self.bitrate / 1e6:g} Mbit/s"
        return f"{self.interface}:{self.channel} ({'CAN FD' if self.fd else 'CAN'} {rates})"


def bit_timing(config: BusConfig) -> can.BitTiming | can.BitTimingFd | None:
    """The controller's bit timing for `f_clock_hz` (None without it); ValueError if none fits."""
    import can  # here, not at the top: python-can takes a second to import (regen simulate does not)

    if config.f_clock_hz is None:
        return None
    if config.fd:
        return can.BitTimingFd.from_sample_point(
            f_clock=config.f_clock_hz,
            nom_bitrate=config.bitrate,
            nom_sample_point=config.sample_point_pct,
            data_bitrate=config.data_bitrate,
            data_sample_point=config.data_sample_point_pct,
        )
    return can.BitTiming.from_sample_point(config.f_clock_hz, config.bitrate, config.sample_point_pct)


def open_bus(config: BusConfig) -> can.BusABC:
    """An open python-can bus for the configuration (the caller shuts it down)."""
    import can

    kwargs: dict[str, Any] = {"fd": config.fd, **config.options}
    timing = bit_timing(config)
    if timing is not None:
        kwargs["timing"] = timing
    else:
        kwargs["bitrate"] = config.bitrate
        if config.fd:
            kwargs["data_bitrate"] = config.data_bitrate
    return can.Bus(interface=config.interface, channel=config.channel, ignore_config=True, **kwargs)

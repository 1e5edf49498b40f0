"""SENSOR_DATA frames -> calibrated sensor blocks, with gaps and bad data reported
(docs/can-protocol.md, "Sensor stream").

Frames are decoded many at a time. A frame of the wrong length, with no samples, or
whose sample_index goes back is malformed: reported and dropped (its samples count as
lost). A jump in sample_index is a gap: the block ends and the next one starts with
`missing_before` set. Counts on an ADC rail become NaN and are reported as out of range.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from daq.adc import IDENTITY, ChannelCalibration, counts_to_values
from daq.channels import CHANNEL_NAMES, CHANNELS, Channel
from daq.codec import SensorFrameLayout
from daq.hal import SensorBlock


@dataclass(frozen=True)
class Report:
    kind: str
    """gap, malformed or out_of_range."""
    message: str
    data: Mapping[str, float | int | str] = field(default_factory=dict)


class StreamDecoder:
    """Decodes one acquisition, from sample 0 on."""

    def __init__(self, layout: SensorFrameLayout, sample_rate_hz: float,
                 calibration: Mapping[str, ChannelCalibration] | None = None):
        self.layout = layout
        self.sample_rate_hz = sample_rate_hz
        self.calibration = {name: (calibration or {}).get(name, IDENTITY) for name in CHANNEL_NAMES}
        self.next_sample = 0
        """The sample expected next: everything before it was delivered or reported lost."""

    def decode(self, payloads: list[bytes]) -> tuple[list[SensorBlock], list[Report]]:
        reports = [Report("malformed", f"SENSOR_DATA with {len(p)} data bytes, expected {self.layout.length}")
                   for p in payloads if len(p) != self.layout.length]
        good = [p for p in payloads if len(p) == self.layout.length]
        if not good:
            return [], reports
        rows = np.frombuffer(b"".join(good), dtype=np.uint8).reshape(len(good), self.layout.length)
        first, sizes, counts = self.layout.unpack(rows)
        keep = self._in_sequence(first, sizes, reports)
        blocks = self._blocks(first[keep], sizes[keep], counts[keep], reports)
        return blocks, reports

    def lost_at_end(self, samples_streamed: int) -> Report | None:
        """A gap for samples the node sent after the last one that arrived."""
        missing = samples_streamed - self.next_sample
        if missing <= 0:
            return None
        report = _gap(self.next_sample, missing)
        self.next_sample = samples_streamed
        return report

    def _in_sequence(self, first: np.ndarray, sizes: np.ndarray, reports: list[Report]) -> np.ndarray:
        """Frames to keep: with samples, and each starting at or after the one before ended."""
        keep = (sizes >= 1) & (sizes <= self.layout.samples_per_frame)
        previous_ends = np.concatenate(([self.next_sample], (first + sizes)[:-1]))
        if keep.all() and np.all(first >= previous_ends):
            return keep
        expected = self.next_sample
        for i in range(len(first)):
            if keep[i] and first[i] < expected:
                keep[i] = False
            elif keep[i]:
                expected = first[i] + sizes[i]
            if not keep[i]:
                reports.append(Report("malformed", f"SENSOR_DATA sample_index {first[i]}, n_samples {sizes[i]} "
                                      f"out of sequence or empty (expected index >= {expected})",
                                      {"sample_index": int(first[i]), "n_samples": int(sizes[i])}))
        return keep

    def _blocks(self, first: np.ndarray, sizes: np.ndarray, counts: np.ndarray, reports: list[Report]) -> list[SensorBlock]:
        if not len(first):
            return []
        ends = first + sizes
        starts_block = np.flatnonzero(first != np.concatenate(([self.next_sample], ends[:-1])))
        bounds = np.concatenate(([0], starts_block[starts_block > 0], [len(first)]))
        blocks = []
        for lo, hi in zip(bounds[:-1], bounds[1:]):
            missing = int(first[lo] - self.next_sample)
            if missing:
                reports.append(_gap(self.next_sample, missing))
            blocks.append(self._block(first[lo], sizes[lo:hi], counts[lo:hi], missing, reports))
            self.next_sample = int(ends[hi - 1])
        return blocks

    def _block(self, first: int, sizes: np.ndarray, counts: np.ndarray, missing: int,
               reports: list[Report]) -> SensorBlock:
        valid = np.arange(self.layout.samples_per_frame)[None, :] < sizes[:, None]
        samples = counts[valid]
        values = counts_to_values(samples, CHANNELS, [self.calibration[name] for name in CHANNEL_NAMES]).T.copy()
        for c in np.flatnonzero(np.isnan(values).any(axis=1)):
            reports.append(_out_of_range(CHANNELS[c], first, np.isnan(values[c])))
        channels = dict(zip(CHANNEL_NAMES, values))
        return SensorBlock(int(first), self.sample_rate_hz, channels, self.calibration, missing)


def _out_of_range(channel: Channel, first: int, rails: np.ndarray) -> Report:
    at = first + int(np.argmax(rails))
    return Report("out_of_range", f"{channel.name}: {int(rails.sum())} samples beyond the sensor range "
                  f"[{channel.low:g}, {channel.high:g}] {channel.unit}, from sample {at}",
                  {"channel": channel.name, "first_sample": at, "samples": int(rails.sum())})


def _gap(first_missing: int, count: int) -> Report:
    return Report("gap", f"{count} samples lost from sample {first_missing}",
                  {"first_missing_sample": first_missing, "samples": count})

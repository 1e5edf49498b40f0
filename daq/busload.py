"""Bits on the wire for CAN FD frames (ISO 11898-1:2015), for docs/can-protocol.md, "Bus load".

A base-format (11-bit id) CAN FD frame with bit-rate switch spends part of its bits at
the arbitration (nominal) rate and part at the data rate:

- nominal: SOF, id (11), RRS, IDE, FDF, res, BRS = 17 bits, then CRC delimiter, ACK slot,
  ACK delimiter, EOF (7) and the interframe space (3) = 13 bits;
- data: ESI, DLC (4), the data field, the stuff count (4) and the CRC (17 bits up to
  16 data bytes, 21 above) with its fixed stuff bits (one before the stuff count, then
  one after every 4 bits).

Dynamic stuff bits (one after 5 equal bits, counting stuff bits) are added from SOF to
the end of the data field; they depend on the content: `stuff_bits` counts them exactly,
`worst_case_bits` assumes the most (one per 4 bits after the first).
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

_ARBITRATION_BITS = 17
_TAIL_BITS = 13
_FD_LENGTHS = (0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64)


@dataclass(frozen=True)
class FrameBits:
    nominal: int
    """Bits at the arbitration bit rate."""
    data: int
    """Bits at the data bit rate."""

    def duration_s(self, bitrate: float, data_bitrate: float) -> float:
        return self.nominal / bitrate + self.data / data_bitrate


def dlc_code(n_bytes: int) -> int:
    return _FD_LENGTHS.index(n_bytes)


def _crc_field_bits(n_bytes: int) -> int:
    """Stuff count and CRC, with their fixed stuff bits."""
    crc = 17 if n_bytes <= 16 else 21
    return 4 + crc + 1 + (4 + crc) // 4


def unstuffed_bits(n_bytes: int) -> FrameBits:
    return FrameBits(_ARBITRATION_BITS + _TAIL_BITS, 1 + 4 + 8 * n_bytes + _crc_field_bits(n_bytes))


def worst_case_bits(n_bytes: int) -> FrameBits:
    """At most one dynamic stuff bit per 4 bits after the first, in each phase."""
    plain = unstuffed_bits(n_bytes)
    return FrameBits(plain.nominal + (_ARBITRATION_BITS - 1) // 4, plain.data + (5 + 8 * n_bytes) // 4)


def frame_bits(arbitration_id: int, data: bytes) -> FrameBits:
    """Exact bits of one frame (error-active transmitter), dynamic stuffing counted."""
    head = [0] + [(arbitration_id >> (10 - i)) & 1 for i in range(11)] + [0, 0, 1, 0, 1]
    tail = [0] + [(dlc_code(len(data)) >> (3 - i)) & 1 for i in range(4)]
    payload = np.unpackbits(np.frombuffer(bytes(data), dtype=np.uint8)) if data else np.zeros(0, np.uint8)
    stream = np.concatenate([np.array(head + tail, dtype=np.uint8), payload])
    stuffed_in_head = stuff_bits(stream[:len(head)])
    plain = unstuffed_bits(len(data))
    return FrameBits(plain.nominal + stuffed_in_head, plain.data + stuff_bits(stream) - stuffed_in_head)


@numba.njit(cache=True)
def stuff_bits(bits: np.ndarray) -> int:
    """Stuff bits a transmitter inserts into `bits` (after 5 equal bits, stuff bits count)."""
    inserted = 0
    run = 0
    last = -1
    for bit in bits:
        if bit == last:
            run += 1
        else:
            last = bit
            run = 1
        if run == 5:
            inserted += 1
            last = 1 - last
            run = 1
    return inserted


def load(frames_per_s: dict[FrameBits, float], bitrate: float, data_bitrate: float) -> float:
    """Share of the bus's time the frames occupy (1.0 = saturated)."""
    return sum(rate * bits.duration_s(bitrate, data_bitrate) for bits, rate in frames_per_s.items())

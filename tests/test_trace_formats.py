"""Every CAN trace format regen writes reads back (python-can's contract tests in the
small, test/logformats_test.py): frames written through CanTrace, the rig's own writer
path, come back from `regen trace decode`'s reader with the same ids, payloads, times,
and the direction and CAN FD flags wherever the format keeps them. The registry is
checked against the subclasses, so a new format cannot ship unread."""

from __future__ import annotations

import can
import numpy as np

from daq.can_trace import TRACE_FORMATS, CanTrace
from daq.trace_decode import read_frames

T0_S = 1_766_390_400.0
"""An epoch time, as the link stamps frames."""


def bus_frames(seed: int = 5) -> list[can.Message]:
    """A stretch of the rig bus, drawn at random: FD sensor frames in (64 bytes, bit-rate
    switched) and classic command and heartbeat frames both ways, a few ms apart."""
    rng = np.random.default_rng(seed)
    frames = []
    t_s = T0_S
    for _ in range(200):
        t_s += float(rng.integers(1, 5000)) * 1e-6
        fd = bool(rng.random() < 0.5)
        size = 64 if fd else int(rng.integers(0, 9))
        frames.append(can.Message(
            timestamp=t_s, arbitration_id=int(rng.integers(0, 0x800)), is_extended_id=False,
            data=rng.integers(0, 256, size).astype(np.uint8).tobytes(), is_fd=fd, bitrate_switch=fd,
            is_rx=bool(rng.random() < 0.7)))
    return frames


class TraceContract:
    """Write frames through CanTrace, read them back through read_frames, compare."""

    suffix: str
    keeps_direction = True
    keeps_fd = True
    time_resolution_s = 1e-6

    def test_frames_read_back_as_written(self, tmp_path):
        sent = bus_frames()
        trace = CanTrace(tmp_path / f"bus{self.suffix}")
        for frame in sent:
            trace.on_message_received(frame)
        trace.stop()
        back = list(read_frames(tmp_path / f"bus{self.suffix}"))
        assert len(back) == len(sent)
        assert [(f.arbitration_id, bytes(f.data)) for f in back] == [(f.arbitration_id, bytes(f.data)) for f in sent]
        np.testing.assert_allclose([f.timestamp - back[0].timestamp for f in back],
                                   [f.timestamp - sent[0].timestamp for f in sent], rtol=0, atol=self.time_resolution_s)
        if self.keeps_direction:
            assert [f.is_rx for f in back] == [f.is_rx for f in sent]
        if self.keeps_fd:
            assert [(f.is_fd, f.bitrate_switch) for f in back] == [(f.is_fd, f.bitrate_switch) for f in sent]


class TestBlf(TraceContract):
    suffix = ".blf"


class TestAsc(TraceContract):
    suffix = ".asc"


class TestCandumpLog(TraceContract):
    suffix = ".log"


class TestMf4(TraceContract):
    suffix = ".mf4"


class TestCsv(TraceContract):
    suffix = ".csv"
    keeps_direction = keeps_fd = False  # python-can's CSV has no columns for them (TRACE_FORMATS)


def test_every_trace_format_has_a_read_back_contract():
    assert {c.suffix for c in TraceContract.__subclasses__()} == set(TRACE_FORMATS)


"""Lost SENSOR_DATA frames become gaps with exactly the samples lost, never interpolated
(docs/can-protocol.md, "Sensor stream")."""

from __future__ import annotations

from daq.sim import Realism
from tests.sim_rig import simulated_rig, take


def _merged(lost: list[tuple[int, int]]) -> list[tuple[int, int]]:
    """Adjacent lost frames as one gap: (first missing sample, samples)."""
    gaps: list[tuple[int, int]] = []
    for first, n in lost:
        if gaps and gaps[-1][0] + gaps[-1][1] == first:
            gaps[-1] = (gaps[-1][0], gaps[-1][1] + n)
        else:
            gaps.append((first, n))
    return gaps


def test_injected_frame_loss_shows_up_as_gaps_with_exact_counts():
    with simulated_rig(realism=Realism(frame_loss=0.03, seed=7)) as (sim, rig, _):
        rig.sensors.start(10_000)
        rig.actuator.sine(1.0, 0.01)
        blocks = take(rig, 20_000)
        rig.sensors.stop()
        events = rig.events()
        lost, streamed = list(sim.sensor.lost), sim.sensor.samples_streamed
    expected = _merged(lost)
    reported = [(e.data["first_missing_sample"], e.data["samples"]) for e in events if e.kind == "gap"]
    assert len(expected) > 10
    assert reported == expected
    position = 0
    for block in blocks:
        assert block.first_sample == position + block.missing_before
        position = block.end_sample
    received = sum(b.n_samples for b in blocks)
    in_window = sum(n for first, n in expected if first < position)
    assert received + in_window == position <= streamed

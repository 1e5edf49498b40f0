"""The rig's measured channels: one name, unit and sensor range each.

These names are the contract between the simulated rig, the real rig, the recorder,
the importer and the analysis. They carry their unit in the name (SI inside regen).
Pressures are gauge (relative to atmosphere), as the rig's transducers read them.
Displacement is measured from mid-stroke, positive in compression (cap-end volume
shrinks); force is the absorber's reaction on the actuator, positive in compression.

The range is the transducer's full scale, mapped onto the 14-bit ADC of the paper's DAQ.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Channel:
    name: str
    unit: str
    description: str
    low: float
    """Physical value at ADC count 0."""
    high: float
    """Physical value at ADC count 2**14 - 1."""


ADC_BITS = 14
ADC_MAX_COUNT = 2**ADC_BITS - 1

CHANNELS: tuple[Channel, ...] = (
    Channel("displacement_m", "m", "piston displacement from mid-stroke, + = compression", -0.1, 0.1),
    Channel("velocity_m_s", "m/s", "piston velocity, + = compression", -2.0, 2.0),
    Channel("force_n", "N", "absorber force on the actuator, + = compression", -20e3, 20e3),
    Channel("p_cap_pa", "Pa", "cap-end chamber pressure (gauge)", -1e5, 250e5),
    Channel("p_rod_pa", "Pa", "rod-end chamber pressure (gauge)", -1e5, 250e5),
    Channel("p_acc_pa", "Pa", "line pressure at the accumulator port (gauge)", -1e5, 250e5),
    Channel("p_motor_pa", "Pa", "motor inlet pressure (gauge)", -1e5, 250e5),
    Channel("speed_rad_s", "rad/s", "motor/generator shaft speed", -10.0, 300.0),
    Channel("voltage_v", "V", "load voltage", -5.0, 300.0),
    Channel("current_a", "A", "load current", -1.0, 12.0),
    Channel("torque_nm", "N*m", "shaft torque at the drive (offline generator set-up)", -20.0, 20.0),
)

CHANNEL_BY_NAME = {c.name: c for c in CHANNELS}
CHANNEL_NAMES = tuple(c.name for c in CHANNELS)

"""Unit conversions at the boundaries (SI inside). The one place the rpm constant lives."""

import math

RAD_S_PER_RPM = 2.0 * math.pi / 60.0
"""Shaft speed: rad/s in one revolution per minute."""


def rpm_to_rad_s(rpm: float) -> float:
    """Revolutions per minute to rad/s."""
    return rpm * RAD_S_PER_RPM


def rad_s_to_rpm(speed_rad_s: float) -> float:
    """rad/s to revolutions per minute."""
    return speed_rad_s / RAD_S_PER_RPM

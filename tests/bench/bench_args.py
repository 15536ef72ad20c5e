"""Argument types of the survey benchmarks: a bad value is argparse's one line and exit 2,
naming the option and what it allows, never a traceback from deep in a run.  The numbers'
types are the command line's own (``humps_sim.cli.common``)."""

from __future__ import annotations

import argparse

from humps_sim.cli.common import positive_number
from humps_sim.core.iso8608 import CLASS_GD_N0_M3

IMU_RATES_HZ = (10.0, 500.0)
"""The drive simulator's IMU rates (``imu.rate_hz`` of a route)."""


def road_class(text: str) -> str:
    if text.upper() not in CLASS_GD_N0_M3:
        raise argparse.ArgumentTypeError(f"{text!r}: allowed an ISO 8608 class, A to H")
    return text.upper()


def seed_list(text: str) -> list[int]:
    """'3-5,9' -> [3, 4, 5, 9]."""
    out = []
    for part in text.split(","):
        low, _, high = part.partition("-")
        try:
            first, last = int(low), int(high or low)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"{text!r}: allowed seeds and ranges such as 3-5,9") from None
        if first < 0 or last < first:
            raise argparse.ArgumentTypeError(f"{part!r}: allowed N or N-M with 0 <= N <= M")
        out += list(range(first, last + 1))
    return out


def rate_list(text: str) -> list[float]:
    """'100,50,10' -> [100.0, 50.0, 10.0], each a rate the drive simulator takes."""
    rates = []
    for part in text.split(","):
        rate = positive_number(part)
        if not IMU_RATES_HZ[0] <= rate <= IMU_RATES_HZ[1]:
            raise argparse.ArgumentTypeError(f"{part!r}: allowed IMU rates of "
                                             f"{IMU_RATES_HZ[0]:g} to {IMU_RATES_HZ[1]:g} Hz")
        rates.append(rate)
    return rates

"""Argument types of the survey benchmarks: a bad value is argparse's one line and exit 2,
naming the option and what it allows, never a traceback from deep in a run."""

from __future__ import annotations

import argparse

ROAD_CLASSES = "ABCDEFGH"


def positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not value > 0.0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"{text!r}: allowed a finite number above 0")
    return value


def positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: allowed 1 or more")
    return value


def road_class(text: str) -> str:
    if len(text) != 1 or text.upper() not in ROAD_CLASSES:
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
        rate = positive_float(part)
        if not 10.0 <= rate <= 500.0:
            raise argparse.ArgumentTypeError(f"{part!r}: allowed IMU rates of 10 to 500 Hz")
        rates.append(rate)
    return rates

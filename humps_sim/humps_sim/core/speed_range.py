"""Passing-speed ranges: where a hump stays comfortable, where it stops being so.

Given a comfort metric against speed and a threshold, list every speed at
which the metric crosses the threshold (linear interpolation between the
evaluated speeds; the response need not be monotonic in speed), the speed
ranges in which it stays at or below the threshold, the speed from which it
is above the threshold for good, and the ratio of discomfort above a speed
limit to that below it.  Pure functions; the speeds come back in the unit they
were given in (the study and the report work in km/h), which is why the fields
carry no unit suffix.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SpeedRanges:
    """Speeds in the unit of the ``speeds`` given to :func:`speed_ranges`."""

    crossings: tuple              # every threshold crossing, in increasing speed
    comfortable: tuple            # ((v_from, v_to), ...) where metric <= threshold
    uncomfortable_from: float | None       # above the threshold from here to the last speed
    ratio_above_below: float | None        # mean metric above the limit / mean below


def speed_ranges(speeds, values, threshold: float,
                 speed_limit: float | None = None) -> SpeedRanges:
    """Comfortable ranges and crossings of ``values`` (one per speed) at ``threshold``."""
    v = np.asarray(speeds, dtype=float)
    y = np.asarray(values, dtype=float)
    if v.ndim != 1 or v.shape != y.shape or v.size < 2:
        raise ValueError("speed_ranges needs matching 1-D speeds and values, at least two")
    order = np.argsort(v)
    v, y = v[order], y[order]
    excess = y - threshold
    crossings = []
    for i in range(v.size - 1):
        a, b = excess[i], excess[i + 1]
        if (a <= 0.0 < b) or (a > 0.0 >= b):
            # Linear interpolation of the crossing between the two speeds.
            crossings.append(float(v[i] + (v[i + 1] - v[i]) * (-a) / (b - a)))
    edges = [float(v[0])] + crossings + [float(v[-1])]
    comfortable = []
    inside = excess[0] <= 0.0
    for start, stop in zip(edges[:-1], edges[1:]):
        if inside:
            comfortable.append((start, stop))
        inside = not inside
    uncomfortable_from = None
    if excess[-1] > 0.0:
        uncomfortable_from = crossings[-1] if crossings else float(v[0])
    ratio = None
    if speed_limit is not None:
        below, above = y[v <= speed_limit], y[v > speed_limit]
        if below.size and above.size and np.mean(below) > 0:
            ratio = float(np.mean(above) / np.mean(below))
    return SpeedRanges(tuple(crossings), tuple(comfortable), uncomfortable_from, ratio)


# A speed counts as "at or below the limit" (or "from limit + band") within this
# tolerance, so that 30 km/h given as 8.333... m/s and back is still the limit.
SPEED_TOLERANCE_KMH = 1e-6


@dataclass(frozen=True)
class LimitVerdict:
    """A design's verdict for a speed limit, judged on the curve its row shows (km/h).

    Every field comes from one evaluation: the speeds simulated and the linear
    interpolation between them that draws the curve.  ``discomfort_met`` is
    None for a vehicle that need not be slowed (a bus, an ambulance).
    """

    comfortable: tuple                  # ((from, to), ...) at or below the comfort threshold
    comfort_crossings: tuple
    uncomfortable_from: float | None    # at or above the discomfort threshold from here on
    discomfort_crossings: tuple
    worst_at_or_below_limit: float | None
    value_at_limit: float | None
    value_at_limit_plus_band: float | None
    comfort_met: bool
    discomfort_met: bool | None
    comfort_margin: float | None        # threshold - worst at or below the limit
    discomfort_margin: float | None     # mildest from limit + band - threshold
    misses: tuple                       # one sentence per goal missed

    @property
    def met(self) -> bool:
        return self.comfort_met and self.discomfort_met is not False

    @property
    def goals(self) -> int:
        return 1 if self.discomfort_met is None else 2

    @property
    def goals_met(self) -> int:
        return int(self.comfort_met) + int(bool(self.discomfort_met))


def _value_at(v: np.ndarray, y: np.ndarray, speed: float) -> float | None:
    """The curve's value at ``speed`` (linear between the speeds), None outside them."""
    if speed < v[0] - SPEED_TOLERANCE_KMH or speed > v[-1] + SPEED_TOLERANCE_KMH:
        return None
    return float(np.interp(speed, v, y))


def limit_verdict(speeds_kmh, values, limit_kmh: float, band_kmh: float, comfort: float,
                  discomfort: float, slowed: bool = True) -> LimitVerdict:
    """Comfortable at or below the limit and (``slowed``) uncomfortable from limit + band.

    Judged on the curve: the worst value at or below the limit is the largest
    of the speeds simulated there and of the curve at the limit itself, so a
    design whose curve crosses the comfort threshold before the limit is never
    "met", whichever speeds were simulated (simulate the limit and limit + band
    to judge on computed values only; the study and ``humps compare`` do).  The
    comfortable ranges and the speed from which it is uncomfortable are those of
    :func:`speed_ranges` on the same curve.
    """
    v = np.asarray(speeds_kmh, dtype=float)
    y = np.asarray(values, dtype=float)
    if v.ndim != 1 or v.shape != y.shape or v.size < 1:
        raise ValueError("limit_verdict needs matching 1-D speeds and values")
    order = np.argsort(v)
    v, y = v[order], y[order]
    harsh_from = limit_kmh + band_kmh
    if v.size >= 2:
        calm = speed_ranges(v, y, comfort, limit_kmh)
        harsh = speed_ranges(v, y, discomfort, limit_kmh)
        comfortable, comfort_crossings = calm.comfortable, calm.crossings
        uncomfortable_from, discomfort_crossings = harsh.uncomfortable_from, harsh.crossings
    else:
        comfortable = ((float(v[0]), float(v[0])),) if y[0] <= comfort else ()
        comfort_crossings = discomfort_crossings = ()
        uncomfortable_from = float(v[0]) if y[0] > discomfort else None
    at_limit = _value_at(v, y, limit_kmh)
    at_harsh = _value_at(v, y, harsh_from)
    below = [(float(s), float(a)) for s, a in zip(v, y) if s <= limit_kmh + SPEED_TOLERANCE_KMH]
    if at_limit is not None:
        below.append((limit_kmh, at_limit))
    misses = []
    worst = max(below, key=lambda sv: sv[1], default=None)
    if worst is None:
        comfort_met, comfort_margin = False, None
        misses.append(f"no speed at or below {limit_kmh:g} km/h simulated")
    else:
        comfort_margin = comfort - worst[1]
        comfort_met = worst[1] <= comfort
        if not comfort_met:
            up_to = next((b for a, b in comfortable if a <= v[0] + SPEED_TOLERANCE_KMH), None)
            misses.append(f"not comfortable at or below {limit_kmh:g} km/h ({worst[1]:.3g} > "
                          f"{comfort:g} at {worst[0]:g} km/h"
                          + (f"; comfortable only to {up_to:.1f} km/h)" if up_to is not None
                             else ")"))
    discomfort_met = discomfort_margin = None
    if slowed:
        above = [(float(s), float(a)) for s, a in zip(v, y)
                 if s >= harsh_from - SPEED_TOLERANCE_KMH]
        if at_harsh is not None:
            above.append((harsh_from, at_harsh))
        mildest = min(above, key=lambda sv: sv[1], default=None)
        if mildest is None:
            discomfort_met = False
            misses.append(f"no speed from {harsh_from:g} km/h simulated")
        else:
            discomfort_margin = mildest[1] - discomfort
            discomfort_met = mildest[1] >= discomfort
            if not discomfort_met:
                misses.append(f"not uncomfortable from {harsh_from:g} km/h ({mildest[1]:.3g} < "
                              f"{discomfort:g} at {mildest[0]:g} km/h)")
    return LimitVerdict(tuple(comfortable), tuple(comfort_crossings), uncomfortable_from,
                        tuple(discomfort_crossings), worst[1] if worst else None, at_limit,
                        at_harsh, comfort_met, discomfort_met, comfort_margin,
                        discomfort_margin, tuple(misses))


def verdict_speeds(speeds_kmh, limit_kmh: float, band_kmh: float) -> list:
    """``speeds_kmh`` with the limit and limit + band added (if missing), in increasing order:
    the speeds at which a speed-limit verdict is decided are always simulated."""
    out = sorted(float(s) for s in speeds_kmh)
    for extra in (limit_kmh, limit_kmh + band_kmh):
        if not any(abs(s - extra) <= SPEED_TOLERANCE_KMH for s in out):
            out.append(float(extra))
    return sorted(out)

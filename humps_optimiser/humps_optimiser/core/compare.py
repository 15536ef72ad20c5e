"""Designs against a street: which hump suits a speed limit and a fleet (ROS-free).

A street is a speed limit, a tolerance band and the vehicles that use it,
each with a role (objectives.FleetMember).  Every design is judged for every
vehicle on its own curve of the metric against speed
(``humps_sim.core.speed_range.limit_verdict``): comfortable at or below the
limit at the vehicle's threshold (every vehicle), and uncomfortable from
limit + band (cars and vans: the vehicles the hump must slow).  The speeds
simulated always include the limit and limit + band, so the values at both,
the comfortable range, the speed from which it is uncomfortable and the
verdicts all come from the same runs.

The recommendation is the design meeting the most goals over the street's
vehicles; ties go to the larger least margin (the smallest of its goals'
margins, in the metric's unit: how far the design is from failing any).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from humps_optimiser.core.objectives import METRICS, ObjectiveSpec
from humps_sim.core.params import mps_to_kmh
from humps_sim.core.speed_range import LimitVerdict, limit_verdict, verdict_speeds


@dataclass(frozen=True)
class Street:
    """The speed limit, band and vehicles of a street, on one metric (km/h)."""

    spec: ObjectiveSpec      # 'goal' objective: metric, thresholds, fleet with their roles

    @property
    def limit_kmh(self) -> float:
        return mps_to_kmh(self.spec.speed_limit_mps)

    @property
    def band_kmh(self) -> float:
        return mps_to_kmh(self.spec.tolerance_band_mps)

    @property
    def unit(self) -> str:
        return METRICS[self.spec.metric][1]

    def speeds_kmh(self, asked_kmh) -> list:
        """The speeds to simulate: those asked for, the limit and limit + band."""
        return verdict_speeds(asked_kmh, self.limit_kmh, self.band_kmh)


@dataclass(frozen=True)
class Row:
    """One design for one vehicle: its curve and its verdict."""

    design: str
    vehicle: str
    role: str
    comfort_threshold: float
    speeds_kmh: tuple
    values: tuple
    verdict: LimitVerdict


@dataclass(frozen=True)
class Ranking:
    design: str
    goals_met: int
    goals: int
    least_margin: float      # the smallest margin of its goals (negative: the worst miss)


@dataclass(frozen=True)
class Comparison:
    street: Street
    designs: tuple           # names, in the order given
    rows: tuple              # Rows, per vehicle then design
    ranking: tuple           # Rankings, best first

    @property
    def recommended(self) -> Ranking:
        return self.ranking[0]

    def rows_of(self, vehicle: str) -> list:
        return [r for r in self.rows if r.vehicle == vehicle]


def compare(street: Street, curves) -> Comparison:
    """Verdicts and ranking from ``curves``: {vehicle: {design: (speeds_kmh, values)}}.

    The vehicles are the street's (its fleet, in order); every design must have a
    curve for every vehicle.
    """
    spec = street.spec
    rows, designs = [], None
    for member in spec.fleet:
        per_design = curves[member.vehicle]
        designs = designs or tuple(per_design)
        for name in designs:
            speeds, values = per_design[name]
            verdict = limit_verdict(speeds, values, street.limit_kmh, street.band_kmh,
                                    member.comfort_threshold, spec.discomfort_threshold,
                                    member.slowed)
            rows.append(Row(name, member.vehicle, member.role, member.comfort_threshold,
                            tuple(speeds), tuple(values), verdict))
    ranking = []
    for name in designs:
        mine = [r.verdict for r in rows if r.design == name]
        margins = [m for v in mine for m in (v.comfort_margin, v.discomfort_margin)
                   if m is not None]
        ranking.append(Ranking(name, sum(v.goals_met for v in mine), sum(v.goals for v in mine),
                               min(margins) if margins else -math.inf))
    ranking.sort(key=lambda r: (-r.goals_met, -r.least_margin))
    return Comparison(street, tuple(designs), tuple(rows), tuple(ranking))


def recommendation_text(comparison: Comparison) -> str:
    """The recommendation line: the design, how many goals it meets and its margin."""
    best, unit = comparison.recommended, comparison.street.unit
    margin = (f"least margin {best.least_margin:.3g} {unit}" if best.least_margin >= 0
              else f"misses by up to {-best.least_margin:.3g} {unit}")
    if best.goals_met == best.goals:
        return (f"recommendation: {best.design}, every goal met ({best.goals_met} of "
                f"{best.goals}; {margin})")
    return (f"recommendation: {best.design}, the closest: {best.goals_met} of {best.goals} goals "
            f"met ({margin}); no design meets every goal of this street")

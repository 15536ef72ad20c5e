"""ISO 2631-1:1997's reference values: Annex B's VDV caution zone, Annex C's comfort reactions.

Apart from ``iso2631`` (which re-exports every name) because they need
nothing but the standard library: what lists comfort levels or objective
thresholds (``humps --help``, the report's and the optimiser's options)
does not load the weighting filters and numba with them.
"""

from __future__ import annotations

import math

INF = math.inf

VDV_HEALTH_CAUTION_MPS175 = 8.5
"""ISO 2631-1 Annex B: the lower edge of the health guidance caution zone for the VDV
[m/s^1.75]. The standard has no VDV comfort scale (Annex C is for r.m.s. values);
the project takes this as 'uncomfortable' (humps_optimiser/doc/objectives.md)."""
VDV_COMFORTABLE_MPS175 = VDV_HEALTH_CAUTION_MPS175 / 2
"""The project's 'comfortable' VDV, half the caution zone's edge: a choice, not the standard's
(humps_optimiser/doc/objectives.md). Here so that the optimiser's default thresholds and the
report's VDV figure are the same numbers."""

COMFORT_REACTIONS = (
    # ISO 2631-1:1997 Annex C.2.3 (public transport), as printed [m/s^2]: "less than
    # 0.315", "0.315 to 0.63", ..., "greater than 2".  The ranges overlap on purpose.
    (0.0, 0.315, "not uncomfortable"),
    (0.315, 0.63, "a little uncomfortable"),
    (0.5, 1.0, "fairly uncomfortable"),
    (0.8, 1.6, "uncomfortable"),
    (1.25, 2.5, "very uncomfortable"),
    (2.0, INF, "extremely uncomfortable"),
)


def comfort_reaction(total_value_mps2: float) -> str:
    """Annex C reaction(s) for a vibration total value; overlaps are joined with ' / '.

    The standard's ranges overlap on purpose (reactions depend on the
    person and the activity): 0.55 m/s^2 is "a little uncomfortable / fairly
    uncomfortable", as the table reads.
    """
    a = float(total_value_mps2)
    if not math.isfinite(a) or a < 0.0:
        return ""
    first, last = COMFORT_REACTIONS[0], COMFORT_REACTIONS[-1]
    labels = []
    for low, high, label in COMFORT_REACTIONS:
        # "less than 0.315" and "greater than 2" are open; "x to y" includes both ends.
        if (low, high) == first[:2]:
            inside = a < high
        elif (low, high) == last[:2]:
            inside = a > low
        else:
            inside = low <= a <= high
        if inside:
            labels.append(label)
    return " / ".join(labels)

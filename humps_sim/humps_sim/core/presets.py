"""Real hump designs from traffic-engineering guidance, as HumpDesigns.

Each preset states its geometry in the units of its source and where it
comes from.  The model's four shapes approximate the real profiles: a
round-top (Watts) hump is a circular arc; the US parabolic hump is closest
to the circular arc (for H << L a circle and a parabola through the same
three points differ by under 1 % of H); a speed table or flat-top hump is
the trapezoid with straight ramps.
"""

from __future__ import annotations

from dataclasses import dataclass

from .params import HumpDesign, ParameterError

FOOT_M = 0.3048
INCH_M = 0.0254


@dataclass(frozen=True)
class Preset:
    name: str
    design: HumpDesign
    geometry: str        # in the source's own terms
    source: str
    note: str = ""


def _trapezoid(ramp_m: float, plateau_m: float, height_m: float) -> HumpDesign:
    length = 2.0 * ramp_m + plateau_m
    return HumpDesign("trapezoidal", length, height_m, ramp_m / length)


PRESETS = {p.name: p for p in (
    Preset("uk_round_top", HumpDesign("circular", 3.7, 0.1),
           "round-top (Watts profile) hump, 3.7 m long, 100 mm high",
           "TRRL's original road hump (Watts profile), 3.7 m x 100 mm; the Highways (Road Humps) "
           "Regulations 1999 allow 25-100 mm",
           "the circular arc is the Watts profile's usual approximation"),
    Preset("us_12ft", HumpDesign("circular", 12 * FOOT_M, 3 * INCH_M),
           "12 ft (3.66 m) speed hump, 3 in (76 mm) high, parabolic",
           "ITE Guidelines for the Design and Application of Speed Humps (3-3.5 in); "
           "Montgomery County MD DOT: 3 in high, 12 ft long",
           "parabolic profile approximated by the circular arc"),
    Preset("us_14ft", HumpDesign("circular", 14 * FOOT_M, 3 * INCH_M),
           "14 ft (4.27 m) speed hump, 3 in (76 mm) high, parabolic",
           "ITE Guidelines (3-3.5 in); City of Eugene OR: 14-22 ft long, about 3 in high",
           "parabolic profile approximated by the circular arc"),
    Preset("us_22ft_table", _trapezoid(6 * FOOT_M, 10 * FOOT_M, 3 * INCH_M),
           "22 ft (6.71 m) speed table: 6 ft ramps, 10 ft plateau, 3 in (76 mm) high",
           "ITE Guidelines (22 ft speed table: 6 ft ramps, 10 ft flat top, 3-3.5 in); "
           "Montgomery County MD DOT: 3 in high, 22 ft long",
           "straight ramps (some agencies use parabolic ones)"),
    Preset("uk_flat_top", _trapezoid(0.075 * 13, 7.0, 0.075),
           "flat-top hump: 75 mm high, 1:13 ramps (0.975 m), 7 m plateau",
           "TRL Report 186 (75 mm humps, ramps 1:10 to 1:15); Leicestershire Highway Design "
           "Guide (flat tops >= 7 m plateau, 75 mm, ramps 1 in 13)"),
)}


def preset(name: str) -> Preset:
    """The preset called ``name``; an unknown name lists the known ones."""
    try:
        return PRESETS[name]
    except KeyError:
        raise ParameterError("preset", name, "one of " + ", ".join(sorted(PRESETS))) from None

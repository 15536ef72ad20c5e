"""How the report writes a hump's length and height: one way, in every table, legend and caption.

Issue 17: legends said "3.500 m" in one figure and "3.5 m" in another for the same hump. A
length is shown to the millimetre and a height to a tenth of a millimetre (finer than any
drawing of a hump, coarser than the GA's noise), without trailing zeros: 3.5 m, 3.872 m,
100 mm, 25.4 mm. Tables give the bare number under a header with the unit ("L [m]"); legends
and captions add the unit.
"""

from __future__ import annotations

import math

DASH = "–"

LENGTH_DECIMALS = 3    # m: to the millimetre
HEIGHT_DECIMALS = 1    # mm: to a tenth of a millimetre


def _trimmed(x: float, decimals: int) -> str:
    text = f"{x:.{decimals}f}"
    if "." in text:
        text = text.rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


def _missing(x) -> bool:
    return x is None or (isinstance(x, float) and not math.isfinite(x))


def length_value(length_m) -> str:
    """A length in m for a table cell under "[m]": '3.5', '3.872'; a dash when missing."""
    return DASH if _missing(length_m) else _trimmed(float(length_m), LENGTH_DECIMALS)


def height_value(height_m) -> str:
    """A height given in m, for a table cell under "[mm]": '100', '25.4'; a dash when missing."""
    return DASH if _missing(height_m) else _trimmed(float(height_m) * 1000.0, HEIGHT_DECIMALS)


def length_text(length_m) -> str:
    """A length for a legend or caption: '3.5 m'."""
    return f"{length_value(length_m)} m"


def height_text(height_m) -> str:
    """A height (given in m) for a legend or caption: '100 mm'."""
    return f"{height_value(height_m)} mm"


def size_text(length_m, height_m) -> str:
    """A design's size for a legend: '3.7 m x 100 mm'."""
    return f"{length_text(length_m)} x {height_text(height_m)}"


def design_text(design) -> str:
    """A HumpDesign for the page's text: 'half_sine L = 3.5 m, H = 100 mm'.

    Not ``HumpDesign.describe()``: that is the CLI's terse form ('L=3.87234 m H=0.1 m'), which
    put the same length in the page in a second way.
    """
    text = f"{design.shape} L = {length_text(design.length_m)}, H = {height_text(design.height_m)}"
    if design.shape == "trapezoidal":
        text += f", ramp ratio {design.ramp_ratio:g}"
    return text

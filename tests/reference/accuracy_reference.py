"""The accurate reference's numbers for the accuracy cases, stored as data.

``accuracy_reference.json`` holds, for each case (shape, length, speed), the head RMS
accelerations of ``reference.reference_run`` (DOP853 at rtol 1e-10, car and
driver as one ODE), together with everything they were computed with: the
integrator's settings, the vehicle, the driver and the run options.  The
reference takes seconds per case; the core's check against the stored
numbers takes milliseconds (tests/core/test_accuracy.py).  A slow test
recomputes a few cases and fails, saying to run this script, when the
stored numbers no longer match the model.

    python tests/reference/accuracy_reference.py   # rewrites the JSON (about 3 min)
"""

from __future__ import annotations

import json
import platform
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
DATA = HERE / "accuracy_reference.json"
REGENERATE = "python tests/reference/accuracy_reference.py"

CASES = [(shape, length, kmh)
         for shape in ("circular", "sinusoidal", "half_sine", "trapezoidal")
         for length in (3.5, 4.5)
         for kmh in (10, 22, 60)]
RTOL, ATOL, METHOD = 1e-10, 1e-12, "DOP853"


def model_settings() -> dict:
    """What the stored numbers depend on besides the model's equations."""
    from humps_sim.core.params import DriverParams, RunOptions, VehicleParams, as_dict

    return {"method": METHOD, "rtol": RTOL, "atol": ATOL,
            "vehicle": as_dict(VehicleParams()), "driver": as_dict(DriverParams()),
            "options": as_dict(RunOptions())}


def compute(shape: str, length_m: float, kmh: float) -> dict:
    """One case's reference figures, as stored."""
    sys.path.insert(0, str(HERE))
    from reference import reference_run

    from humps_sim.core.params import HumpDesign

    ref = reference_run(HumpDesign(shape, length_m), kmh / 3.6, rtol=RTOL, atol=ATOL)
    return {"shape": shape, "length_m": length_m, "speed_kmh": kmh,
            "rms_az_head": ref["rms_az_head"], "rms_ax_head": ref["rms_ax_head"]}


def load() -> dict:
    return json.loads(DATA.read_text())


def main() -> int:
    import numpy
    import scipy

    started = time.monotonic()
    cases = []
    for case in CASES:
        cases.append(compute(*case))
        print(f"{case}: {time.monotonic() - started:.0f} s", file=sys.stderr)
    document = {
        "what": "head RMS accelerations of tests/reference/reference.py (the accurate "
                "reference integration) for the accuracy cases; regenerate with "
                f"`{REGENERATE}`",
        "units": {"rms_az_head": "m/s^2", "rms_ax_head": "m/s^2", "length_m": "m",
                  "speed_kmh": "km/h"},
        "settings": model_settings(),
        "computed_with": {"python": platform.python_version(), "numpy": numpy.__version__,
                          "scipy": scipy.__version__},
        "cases": cases,
    }
    DATA.write_text(json.dumps(document, indent=1) + "\n")
    print(f"wrote {DATA} ({len(cases)} cases)")
    return 0


if __name__ == "__main__":
    sys.exit(main())

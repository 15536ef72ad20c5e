"""humps calibrate --estimate-speed on a car outside the library, started from the paper's
car and from cars whose masses and geometry are not the truth's: the speed from the wheels'
impacts bounds the search, and a fit that does not explain the data says so instead of
printing rates."""

import json
from dataclasses import replace

import pytest
from cli_runner import run_humps
from synthetic_imu import imu_log, simulate_truth, write_csv

from humps_sim.core.params import HumpDesign
from humps_sim.core.vehicles import get_vehicle

ROUND_TOP = HumpDesign("circular", 3.7, 0.1)
SUSPENSION = ("front_spring_stiffness_npm", "rear_spring_stiffness_npm",
              "front_damper_extension_nspm", "rear_damper_extension_nspm")


def truth():
    """The paper's car with springs 20 % softer and dampers 3.3 times stiffer."""
    p = get_vehicle("paper").params
    return replace(p, front_spring_stiffness_npm=0.8 * p.front_spring_stiffness_npm,
                   rear_spring_stiffness_npm=0.8 * p.rear_spring_stiffness_npm,
                   front_damper_extension_nspm=3.3 * p.front_damper_extension_nspm,
                   front_damper_compression_nspm=3.3 * p.front_damper_compression_nspm,
                   rear_damper_extension_nspm=3.3 * p.rear_damper_extension_nspm,
                   rear_damper_compression_nspm=3.3 * p.rear_damper_compression_nspm)


@pytest.fixture(scope="module")
def crossings(tmp_path_factory):
    work = tmp_path_factory.mktemp("estimate_speed")
    out = {}
    for speed in (20.0, 25.0):
        folder = work / f"v{speed:g}"
        folder.mkdir()
        series = simulate_truth(folder, truth(), ROUND_TOP, speed)
        out[speed] = write_csv(folder / "crossing.csv",
                               imu_log(series, 0.3, 200.0, seed=int(speed)))
    return out


def calibrate(path, start):
    return run_humps(["calibrate", path, "--shape", "circular", "--length", 3.7, "--height",
                      0.1, "--estimate-speed", "--start-vehicle", start, "--imu-position-m",
                      0.3, "--json"])


@pytest.mark.parametrize("speed", [20.0, 25.0])
def test_speed_and_rates_from_the_paper_car(crossings, speed):
    code, out, err = calibrate(crossings[speed], "paper")
    assert code == 0, err
    result = json.loads(out)
    # Was 39.7 and 81.6 km/h with the rates on their bounds; measured now 20.00 and 25.00.
    assert abs(result["speed_kmh"] / speed - 1.0) <= 0.03
    t = truth()
    for name in SUSPENSION:
        assert abs(result["fitted"][name] / getattr(t, name) - 1.0) <= 0.05, name


@pytest.mark.parametrize("start", ["bmw_e90", "golden_car"])
def test_a_fit_that_does_not_explain_the_data_prints_no_rates(crossings, start):
    code, out, err = calibrate(crossings[20.0], start)
    assert code == 1 and out == ""
    assert len(err.strip().splitlines()) == 1
    assert "the fit does not explain the data" in err and "no rates reported" in err

"""The `humps simulate` and `humps evaluate` commands, as a user runs them."""

import csv
import json
import shutil
import subprocess

import pytest
from cli_runner import humps_in_process

from humps_sim.core import runner
from humps_sim.core.params import HumpDesign


def humps(*args):
    """`humps ARGS...` in this process: the command's own code, without the 1 s start-up
    of a new interpreter (tests/structure and the hostile tests run the console script)."""
    return humps_in_process(*args)


def test_simulate_json_and_csv(tmp_path):
    out = tmp_path / "run.csv"
    proc = humps("simulate", "--shape", "half_sine", "--length", "3.5", "--speed-kmh", "22",
                 "--out", str(out), "--json")
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    row = data["per_speed"][0]
    expected = runner.run(HumpDesign("half_sine", 3.5), 22 / 3.6).json_row()
    for key in ("rms_az_head", "rms_ax_head", "peak_az_head", "rms_az_body",
                "min_tyre_force_n", "lift_off"):
        assert row[key] == expected[key]
    assert row["speed_kmh"] == pytest.approx(22.0)
    assert data["window"] == {"start_s": 0.0, "end_s": 8.0, "samples": 16001}
    with out.open() as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 16001
    assert float(rows[-1]["time_s"]) == pytest.approx(8.0)


def test_evaluate_json_over_paper_speeds():
    proc = humps("evaluate", "--shape", "sinusoidal", "--length", "4.4", "--json")
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    assert [round(r["speed_kmh"]) for r in data["per_speed"]] == list(range(10, 61, 5))
    az = [r["rms_az_head"] for r in data["per_speed"]]
    ax = [r["rms_ax_head"] for r in data["per_speed"]]
    assert data["objective"] == pytest.approx(0.5 * sum(az) / 11 + 0.5 * sum(ax) / 11, rel=1e-12)
    # The two means the objective weighs, as the optimiser and the report give them.
    assert (data["mean_rms_az_head"], data["mean_rms_ax_head"]) == (sum(az) / 11, sum(ax) / 11)
    assert data["design"]["length_m"] == 4.4 and data["options"]["duration_s"] == 8.0


def test_evaluate_table_and_speed_range():
    proc = humps("evaluate", "--shape", "trapezoidal", "--length", "4", "--speeds-kmh", "20:30:5")
    assert proc.returncode == 0, proc.stderr
    assert "objective" in proc.stdout and "25.0" in proc.stdout


@pytest.mark.parametrize("args,needle", [
    (["simulate", "--shape", "circular", "--length", "-2", "--speed-kmh", "20"], "length_m"),
    # The speed is named as the user gave it, in km/h (it once came back in m/s,
    # under the internal name speeds_mps[0]).
    (["simulate", "--shape", "circular", "--length", "3", "--speed-kmh", "0"],
     "--speed-kmh: must be in (0, 360] km/h"),
    (["evaluate", "--shape", "circular", "--length", "3", "--speeds-kmh", "10,-5"],
     "speed -5 km/h"),
    (["evaluate", "--shape", "trapezoidal", "--length", "3", "--ramp-ratio", "0.7"],
     "ramp_ratio"),
    (["evaluate", "--shape", "circular", "--length", "3", "--speeds-kmh", "ten"], "speeds"),
    (["simulate", "--shape", "oval", "--length", "3", "--speed-kmh", "20"], "shape"),
])
def test_bad_input_is_one_clear_line(args, needle):
    proc = humps(*args)
    assert proc.returncode == 2
    assert needle in proc.stderr
    assert "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr


def test_help_explains_units():
    proc = humps("simulate", "--help")
    assert proc.returncode == 0
    for text in ("[m]", "[km/h]", "[Hz]", "[s]"):
        assert text in proc.stdout


def test_evaluate_table_shows_the_iso_value_and_comfort_reaction():
    """The figures the speed-limit thresholds use are in the text table, not only in --json."""
    from humps_sim.core.iso2631_limits import comfort_reaction

    proc = humps("evaluate", "--preset", "uk_round_top", "--vehicle", "city_bus",
                 "--speeds-kmh", "20,30")
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert "ISO a_wz" in lines[2] and "ISO 2631-1 comfort" in lines[2]
    data = json.loads(humps("evaluate", "--preset", "uk_round_top", "--vehicle", "city_bus",
                            "--speeds-kmh", "20,30", "--json").stdout)
    rows = [line for line in lines if line.strip().startswith(("20.0", "30.0"))]
    assert len(rows) == 2
    for line, r in zip(rows, data["per_speed"]):
        awz = r["iso_awz_wk_head"]
        assert f"{awz:9.4f}  {comfort_reaction(awz)}" in line
        assert comfort_reaction(awz)      # a reaction, not an empty cell


def test_json_speeds_are_the_speeds_asked_for():
    proc = humps("evaluate", "--preset", "us_14ft", "--speeds-kmh", "30,22.5,41.3", "--json")
    assert proc.returncode == 0, proc.stderr
    assert [r["speed_kmh"] for r in json.loads(proc.stdout)["per_speed"]] == [30, 22.5, 41.3]
    proc = humps("simulate", "--preset", "us_14ft", "--speed-kmh", "30", "--json")
    assert json.loads(proc.stdout)["per_speed"][0]["speed_kmh"] == 30


@pytest.mark.parametrize("option, value, guess", [
    ("--height", "100", "0.1"), ("--height", "75", "0.075"), ("--length", "3700", "3.7")])
def test_a_length_in_millimetres_gets_the_metres_hint(option, value, guess):
    proc = humps("evaluate", "--shape", "circular", "--length", "3.7", option, value,
                 "--speeds-kmh", "30")
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and f"(in metres: did you mean {guess}?)" in lines[0], proc.stderr
    # A value merely out of range gets no such guess.
    proc = humps("evaluate", "--shape", "circular", "--length", "3.7", "--height", "-1")
    assert proc.returncode == 2 and "did you mean" not in proc.stderr


def test_a_closed_stdout_ends_quietly_with_0():
    """`humps evaluate ... | head -1`: as `ls | head`, no BrokenPipeError traceback."""
    exe = shutil.which("humps")
    for words in ("evaluate --preset us_14ft --speeds-kmh 10:60:5",
                  "evaluate --preset us_14ft --speeds-kmh 10:60:5 --json", "vehicles"):
        proc = subprocess.run(["bash", "-c", f"set -o pipefail; {exe} {words} | head -1"],
                              capture_output=True, text=True, timeout=120)
        assert proc.returncode == 0, proc.stderr
        assert proc.stderr == "", proc.stderr
        assert len(proc.stdout.splitlines()) == 1

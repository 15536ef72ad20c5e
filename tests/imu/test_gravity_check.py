"""The at-rest gravity check is one policy for every command that reads an IMU CSV in the units
given: imu-import, imu-analyze, imu-play and calibrate refuse (exit 1, one line, naming the file, the
magnitude and --force) when the mean acceleration is far from 9.81 m/s^2, and with --force go
on with one warning line (`--units g` on m/s^2 data would give results 10x off).

In this process, through the console script's function. imu-play is refused before it opens a
ROS session, so no pipeline is needed; its --force case is not played here (test_node_imu.py
plays CSVs through the comfort node).
"""

import contextlib
import io

import pytest

HEADER = "time_s,ax_mps2,ay_mps2,az_mps2\n"


def run(argv):
    from humps_sim.cli.main import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main([str(a) for a in argv])
        except SystemExit as exc:
            code = exc.code
    return code, out.getvalue(), err.getvalue()


@pytest.fixture
def mps2_csv(tmp_path):
    """Two seconds at rest at 100 Hz, in m/s^2 (gravity on z)."""
    path = tmp_path / "at_rest.csv"
    path.write_text(HEADER + "".join(f"{i / 100:.2f},0.1,0.2,9.81\n" for i in range(200)))
    return path


COMMANDS = {
    "imu-import": lambda csv, tmp: ["imu-import", csv, "--out", tmp / "x.mcap"],
    "imu-analyze": lambda csv, tmp: ["imu-analyze", csv],
    "imu-play": lambda csv, tmp: ["imu-play", csv, "--wait", "0"],
    "calibrate": lambda csv, tmp: ["calibrate", csv, "--shape", "half_sine", "--length", "3.5",
                                   "--start-vehicle", "golden_car", "--imu-position-m", "0.3", "--speed-kmh", "20",
                                   "--out", tmp / "fitted.yaml"],
}


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_g_on_mps2_data_is_refused_by_every_csv_reader(command, mps2_csv, tmp_path):
    code, out, err = run(COMMANDS[command](mps2_csv, tmp_path) + ["--units", "g"])
    lines = err.strip().splitlines()
    assert code == 1 and len(lines) == 1, err
    assert lines[0].startswith(f"humps {command}: error: {mps2_csv}: the mean acceleration "
                               "is 96.2 m/s^2 in the units given (g)"), lines[0]
    assert "drop 'g' from --units" in lines[0] and "--force" in lines[0]
    assert "Traceback" not in err and "published" not in out and "ISO" not in out
    assert not (tmp_path / "x.mcap").exists() and not (tmp_path / "fitted.yaml").exists()


@pytest.mark.parametrize("command", ["imu-import", "imu-analyze"])  # imu-play would play
def test_data_with_gravity_in_the_right_units_passes(command, mps2_csv, tmp_path):
    code, _, err = run(COMMANDS[command](mps2_csv, tmp_path))
    assert code == 0, err
    assert "warning: " + str(mps2_csv) not in err


def test_force_goes_on_with_one_warning(mps2_csv):
    code, out, err = run(["imu-analyze", mps2_csv, "--units", "g", "--force"])
    assert code == 0, err
    warnings = [line for line in err.splitlines() if "mean acceleration" in line]
    assert warnings == [f"humps imu-analyze: warning: {mps2_csv}: the mean acceleration is "
                        "96.2 m/s^2 in the units given (g), not about 9.81 (gravity); the data "
                        "look like m/s^2 already: drop 'g' from --units (analyzed anyway: "
                        "--force)"]
    assert "analyzed in" in out


def test_gravity_removed_is_refused_unless_analyze_is_told_so(tmp_path):
    path = tmp_path / "linear.csv"
    path.write_text(HEADER + "".join(f"{i / 100:.2f},0.1,0.2,0.05\n" for i in range(200)))
    code, _, err = run(["imu-analyze", path])
    assert code == 1 and "gravity seems removed" in err, err
    # --gravity none says there is no gravity in the readings: nothing to check against.
    code, _, err = run(["imu-analyze", path, "--gravity", "none"])
    assert code == 0, err


def test_a_log_is_not_checked(mps2_csv, tmp_path):
    # sensor_msgs/Imu is m/s^2 by definition: a log made with --force is read as it is.
    log = tmp_path / "forced.mcap"
    code, _, err = run(["imu-import", mps2_csv, "--out", log, "--units", "g", "--force"])
    assert code == 0 and log.is_file(), err
    code, _, err = run(["imu-analyze", log])
    assert code == 0 and "mean acceleration" not in err, err


def test_calibrate_with_force_warns_once_and_goes_on(mps2_csv, tmp_path):
    # At rest there is no crossing to fit: past the warning, the fit's own one-line error.
    code, _, err = run(COMMANDS["calibrate"](mps2_csv, tmp_path) + ["--units", "g", "--force"])
    warnings = [line for line in err.splitlines() if "mean acceleration" in line]
    assert len(warnings) == 1 and warnings[0].startswith(f"humps calibrate: warning: {mps2_csv}")
    assert warnings[0].endswith("(fitted anyway: --force)")
    # --force also lets the fit's own at-rest check through: what stops it is the data.
    assert code == 1 and "no crossing found" in err.splitlines()[-1] and "Traceback" not in err

"""Every option naming a file or folder to write refuses a missing folder: one line naming the
option and the folder, exit 2, nothing created (never made silently).

Run in this process through the console script's function (``humps_sim.cli.main.main``): the
check is argparse's, before any work, so no pipeline and no ROS are needed.
"""

import contextlib
import io

import pytest

# (command with OUT where the output goes, the option the error must name)
COMMANDS = [
    (["simulate", "--speed-kmh", "20", "--out", "OUT/run.csv"], "--out"),
    (["imu-import", "DATA", "--out", "OUT/imu.mcap"], "--out"),
    (["road", "--class", "C", "--out", "OUT/road.csv"], "--out"),
    (["report", "DATA", "--out", "OUT/report"], "--out"),
    (["mcap-recover", "DATA", "OUT/fixed.mcap"], "FIXED.mcap"),
    (["calibrate", "DATA", "--shape", "circular", "--length", "3.7", "--imu-position-m", "0",
      "--out", "OUT/fitted.yaml"], "--out"),
    (["calibrate", "DATA", "--shape", "circular", "--length", "3.7", "--imu-position-m", "0",
      "--report", "OUT/figures"], "--report"),
    (["study", "--out", "OUT/results", "--check-options"], "--out"),
]


def run(argv):
    from humps_sim.cli.main import main

    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            code = main([str(a) for a in argv])
        except SystemExit as exc:
            code = exc.code
    return code, err.getvalue()


@pytest.mark.parametrize("argv, option", COMMANDS, ids=lambda c: c[0] if isinstance(c, list)
                         else None)
def test_a_missing_output_folder_is_refused_naming_option_and_folder(tmp_path, argv, option):
    data = tmp_path / "data.csv"
    data.write_text("time_s,az_mps2\n0,9.81\n0.01,9.81\n")
    missing = tmp_path / "no" / "such"
    argv = [str(a).replace("OUT", str(missing)).replace("DATA", str(data)) for a in argv]
    code, err = run(argv)
    lines = err.strip().splitlines()
    assert code == 2, err
    assert len(lines) == 1, err
    assert f"argument {option}: the directory {missing} does not exist" in lines[0]
    assert "Traceback" not in err
    assert not (tmp_path / "no").exists(), "nothing created"


def test_a_file_where_the_folder_should_be_is_refused(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    code, err = run(["road", "--class", "C", "--out", blocker / "road.csv"])
    assert code == 2 and f"{blocker} is not a directory" in err, err


def test_an_existing_folder_is_written_into(tmp_path, monkeypatch):
    out = tmp_path / "road.csv"
    code, err = run(["road", "--class", "C", "--length-m", "50", "--out", out])
    assert code == 0, err
    assert out.read_text().startswith("x_m,z_m")
    # A bare file name goes into the working directory, which exists.
    monkeypatch.chdir(tmp_path)
    code, err = run(["road", "--class", "C", "--length-m", "50", "--out", "bare.csv"])
    assert code == 0, err
    assert (tmp_path / "bare.csv").is_file()

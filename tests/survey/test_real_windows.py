"""The survey's detector and classification on real phone recordings: González et al. 2017
(500 hand-cut windows around one event each, 50 Hz, vertical axis only, gravity included,
no time column; 100 per class).  The data live beside the repository
(../shared/data/imu-gonzalez2017, see its SOURCE.md); the tests skip without them.

Two ways to read such a window: as a window (``survey.classify_window``, what ``humps survey
--windows`` does: one event per window, against the window's own quiet part), which is what
the goals are held to; and as a short drive (``survey.survey``), guarded only against
getting worse."""

import collections
from pathlib import Path

import numpy as np
import pytest

from humps_sim.core import survey as sv

DATA = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "imu-gonzalez2017"
CLASSES = ("asphalt_bumps", "metal_bumps", "potholes", "regular_road", "worn_out_road")

pytestmark = pytest.mark.skipif(
    not (DATA / "SOURCE.md").is_file(),
    reason=f"the real IMU data set is not beside the repository ({DATA} is absent)")


def recording(values: np.ndarray) -> sv.Recording:
    return sv.Recording(np.arange(values.size) / 50.0, values[:, None])


def drive_kind(values: np.ndarray) -> str:
    """What the drive survey calls a window: raised if any crossing in it is a raised
    crossing, else a pothole, else another event, else none found."""
    kinds = {c["kind"] for c in sv.survey(recording(values), None).crossings}
    for kind in ("raised_crossing", "pothole", "other"):
        if kind in kinds:
            return kind
    return "none"


@pytest.fixture(scope="module")
def windows():
    return {name: [np.loadtxt(p, skiprows=1, ndmin=1) for p in sorted((DATA / name).glob("*.csv"))]
            for name in CLASSES}


def table_of(windows, kind_of):
    return {name: collections.Counter(kind_of(v) for v in values)
            for name, values in windows.items()}


def share(table, name, kind="raised_crossing"):
    return table[name][kind] / sum(table[name].values())


@pytest.fixture(scope="module")
def confusion(windows):
    return table_of(windows, lambda v: sv.classify_window(recording(v))["kind"])


def test_the_confusion_table_as_measured(confusion):
    # Printed for the docs (humps_sim/doc/survey.md, "Real recordings").
    for name in CLASSES:
        print(name, dict(confusion[name]))
    assert [sum(confusion[c].values()) for c in CLASSES] == [100] * 5
    # Measured: asphalt bumps 96 % raised, metal bumps 60 %, potholes 13 %, regular road 3 %,
    # worn-out road 7 %; a point or two of slack, no more.
    assert share(confusion, "asphalt_bumps") >= 0.94
    assert share(confusion, "metal_bumps") >= 0.57
    assert share(confusion, "worn_out_road") <= 0.10
    # A pothole's first excursion is downward: most pothole windows are potholes or nothing.
    assert share(confusion, "potholes", "pothole") >= 0.45


def test_the_goals_met_on_real_windows(confusion):
    # At most 5 % of the regular-road windows and 20 % of the pothole windows as raised.
    assert share(confusion, "regular_road") <= 0.05
    assert share(confusion, "potholes") <= 0.20


@pytest.mark.xfail(strict=True, reason="not met: 78 % of the bump windows found (asphalt 96 %, "
                   "metal 60 %): of the metal bumps, short ridges that barely lift the body, "
                   "a fifth start downward and a fifth hold too little of their window's "
                   "energy")
def test_the_bump_goal_on_real_windows(confusion):
    bumps = (confusion["asphalt_bumps"]["raised_crossing"]
             + confusion["metal_bumps"]["raised_crossing"]) / 200
    assert bumps >= 0.90


def test_the_drive_survey_on_the_windows_does_not_get_worse(windows):
    """The drive's detector on these windows (a window is shorter than its background
    stretch): measured asphalt bumps 96 % raised, metal bumps 68 %, potholes 10 %, regular
    road 39 %, worn-out road 33 %; a guard, not a goal."""
    table = table_of(windows, drive_kind)
    assert share(table, "potholes") <= 0.20
    assert share(table, "asphalt_bumps") >= 0.93
    assert share(table, "metal_bumps") >= 0.63
    assert share(table, "regular_road") <= 0.45
    assert share(table, "worn_out_road") <= 0.40


def test_survey_windows_command(tmp_path):
    """humps survey --windows: one kind per file, the data set's layout as it is."""
    import contextlib
    import io

    from humps_sim.cli.main import main as humps

    files = [sorted((DATA / name).glob("*.csv"))[0] for name in ("asphalt_bumps",
                                                                  "regular_road")]
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = humps(["survey", "--windows", *map(str, files), "--columns", "az_mps2=acc_z",
                      "--sample-rate", "50"])
    assert code == 0, err.getvalue()
    lines = out.getvalue().splitlines()
    expected = [sv.classify_window(recording(np.loadtxt(f, skiprows=1)))["kind"] for f in files]
    assert [line.split(": ")[1].split(" ")[0] for line in lines[:2]] == expected
    assert lines[2].endswith("s") and "raised_crossing" in lines[2]

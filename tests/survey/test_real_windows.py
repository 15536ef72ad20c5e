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


def half_of(kinds, half):
    """The table of one half: 0, the files with an even index in sorted order within each
    class; 1, the odd ones."""
    return {name: collections.Counter(k[half::2]) for name, k in kinds.items()}


def share(table, name, kind="raised_crossing"):
    return table[name][kind] / sum(table[name].values())


def bump_share(table):
    """The bump goal's share: asphalt and metal bumps pooled."""
    found = sum(table[name]["raised_crossing"] for name in ("asphalt_bumps", "metal_bumps"))
    return found / sum(sum(table[name].values()) for name in ("asphalt_bumps", "metal_bumps"))


@pytest.fixture(scope="module")
def window_kinds(windows):
    """Each file's kind as a window, in sorted order within each class."""
    return {name: [sv.classify_window(recording(v))["kind"] for v in values]
            for name, values in windows.items()}


@pytest.fixture(scope="module")
def confusion(window_kinds):
    return {name: collections.Counter(k) for name, k in window_kinds.items()}


# The window settings (survey.WINDOW_*) were chosen on the tuning half (the even-indexed files
# of each class, sorted by name) and the odd-indexed half held out; the figures below are
# those of all 500, the held-out half's in its own test.

def test_the_confusion_table_as_measured(confusion):
    # Printed for the docs (humps_sim/doc/survey.md, "Real recordings").
    for name in CLASSES:
        print(name, dict(confusion[name]))
    assert [sum(confusion[c].values()) for c in CLASSES] == [100] * 5
    # Measured: asphalt bumps 98 % raised, metal bumps 95 %, potholes 16 %, regular road 3 %,
    # worn-out road 7 %; a point or two of slack, no more.
    assert share(confusion, "asphalt_bumps") >= 0.96
    assert share(confusion, "metal_bumps") >= 0.93
    assert share(confusion, "potholes") <= 0.18
    assert share(confusion, "regular_road") <= 0.04
    assert share(confusion, "worn_out_road") <= 0.09
    # A pothole's first excursion is downward: most pothole windows are potholes (49 %) or
    # nothing.
    assert share(confusion, "potholes", "pothole") >= 0.47


def test_the_goals_met_on_real_windows(confusion):
    # At least 90 % of the bump windows (asphalt and metal pooled; measured 96.5 %), at most
    # 5 % of the regular-road windows and 20 % of the pothole windows as raised crossings.
    assert bump_share(confusion) >= 0.90
    assert share(confusion, "regular_road") <= 0.05
    assert share(confusion, "potholes") <= 0.20


def test_the_goals_met_on_the_held_out_half(window_kinds):
    """The half the settings were not chosen on: measured bumps 95 % (asphalt 98 %, metal
    92 %), potholes 10 %, regular road 4 %, worn-out road 6 % (the tuning half: bumps 98 %,
    potholes 22 %, regular road 2 %, worn-out road 8 %)."""
    held_out = half_of(window_kinds, 1)
    for name in CLASSES:
        print("held out", name, dict(held_out[name]))
    assert [sum(held_out[c].values()) for c in CLASSES] == [50] * 5
    assert bump_share(held_out) >= 0.90
    assert share(held_out, "metal_bumps") >= 0.90
    assert share(held_out, "regular_road") <= 0.05
    assert share(held_out, "potholes") <= 0.20
    assert share(held_out, "worn_out_road") <= 0.10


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

"""The survey's detector and classification on real phone recordings: González et al. 2017
(500 hand-cut windows around one event each, 50 Hz, vertical axis only, gravity included,
no time column; 100 per class).  The data live beside the repository
(../shared/data/imu-gonzalez2017, see its SOURCE.md); the tests skip without them."""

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


def window_kind(values: np.ndarray) -> str:
    """What the survey calls a window: raised if any crossing in it is a raised crossing,
    else a pothole, else another event, else none found."""
    rec = sv.Recording(np.arange(values.size) / 50.0, values[:, None])
    kinds = {c["kind"] for c in sv.survey(rec, None).crossings}
    for kind in ("raised_crossing", "pothole", "other"):
        if kind in kinds:
            return kind
    return "none"


@pytest.fixture(scope="module")
def confusion():
    table = {}
    for name in CLASSES:
        counts = collections.Counter()
        for path in sorted((DATA / name).glob("*.csv")):
            counts[window_kind(np.loadtxt(path, skiprows=1, ndmin=1))] += 1
        table[name] = counts
    return table


def share(table, name, kind="raised_crossing"):
    return table[name][kind] / sum(table[name].values())


def test_the_confusion_table_as_measured(confusion):
    # Printed for the docs (humps_sim/doc/survey.md, "Real recordings").
    for name in CLASSES:
        print(name, dict(confusion[name]))
    assert [sum(confusion[c].values()) for c in CLASSES] == [100] * 5
    # Met: the pothole windows are rarely taken for raised crossings (measured 10 %).
    assert share(confusion, "potholes") <= 0.20
    # Asphalt bumps (long, body-lifting) are found as raised crossings (measured 96 %).
    assert share(confusion, "asphalt_bumps") >= 0.93
    # Where the detector stands on the rest (measured: metal bumps 68 %, regular road 39 %,
    # worn-out road 33 %): a guard against getting worse, not the goal (the test below).
    assert share(confusion, "metal_bumps") >= 0.63
    assert share(confusion, "regular_road") <= 0.45
    assert share(confusion, "worn_out_road") <= 0.40


@pytest.mark.xfail(strict=True, reason="not met: metal bumps are short ridges that barely "
                   "lift the body (68 % found), and short windows of regular road give the "
                   "background too little road to stand on (39 % taken as raised)")
def test_the_goal_on_real_windows(confusion):
    bumps = (confusion["asphalt_bumps"]["raised_crossing"]
             + confusion["metal_bumps"]["raised_crossing"]) / 200
    assert bumps >= 0.90
    assert share(confusion, "regular_road") <= 0.05
    assert share(confusion, "potholes") <= 0.20

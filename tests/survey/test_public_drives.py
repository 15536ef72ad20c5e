"""The survey on real drives with GNSS over catalogued speed bumps: Nascimento's São Paulo
runs (2018, a phone in a car, Physics Toolbox Sensor Suite's g-force log with the GPS in the
same rows) and the city's catalogue of its street bumps, from the public repository
francnascimento/potholes-mapping (MIT licence).  The data live beside the repository
(../shared/data/potholes-mapping-sp, see its SOURCE.md; or the folder named by
HUMPS_PUBLIC_DRIVES_DIR); the tests skip without them.

The labels are positions, not times: a catalogued bump is taken as crossed where the drive's
GNSS track passes within ``ON_TRACK_M`` of it, at the time of the track's closest approach;
a raised crossing matches it when it starts within ``MATCH_S`` of that time.  The catalogue
lists the bumps the city knows of, not every bump, pothole or joint on the streets driven:
the precision below is the share of raised crossings at a catalogued bump, a lower bound of
the detector's precision, not the precision itself."""

import json
import math
import os
from pathlib import Path

import numpy as np
import pytest
from cli_runner import run_humps

from humps_sim.core.drive_sim import EARTH_RADIUS_M

ROOT = Path(__file__).resolve().parents[2]
DATA = Path(os.environ.get("HUMPS_PUBLIC_DRIVES_DIR")
            or ROOT.parent / "shared" / "data" / "potholes-mapping-sp")
RUNS = DATA / "runs"
CATALOGUE = DATA / "cataloged_street_bumps" / "lombadasCatalogadasFinal.csv"

pytestmark = pytest.mark.skipif(
    not (CATALOGUE.is_file() and RUNS.is_dir()),
    reason=f"the public drives are not beside the repository ({DATA} is absent)")

ON_TRACK_M = 10.0
"""A catalogued bump this close to the GNSS track is taken as crossed: a phone's fix is good
to about 5 m in a city, and a street is about 10 m wide."""
MATCH_S = 3.0
"""A raised crossing starting this close in time to the track's closest approach to a
catalogued bump is that bump: the 10 m radius at the 15-25 km/h of a bump crossing is about
2 s, and the phone logs a fix up to 1 s after the car was there."""
SURVEY_VEHICLE = "golden_car"
"""The drives' car is not named: the IRI reference passenger car (wheelbase 2.5 m, a
compact's) stands for it where the axle delay needs a wheelbase."""


def local_metres(lat_deg, lon_deg, lat0_deg):
    lat, lon = np.radians(lat_deg), np.radians(lon_deg)
    return np.column_stack([lon * EARTH_RADIUS_M * math.cos(math.radians(lat0_deg)),
                            lat * EARTH_RADIUS_M])


def catalogue():
    rows = [line.split(";")[:2] for line in CATALOGUE.read_text().splitlines() if line.strip()]
    return np.unique(np.array(rows, dtype=float), axis=0)


def drive_data(path):
    """(ImuData, GnssTrack) of a run through the readers ``humps survey`` uses."""
    from humps_sim.cli.survey import RELATIVE_START_NS
    from humps_sim.io.gnss import read_gnss_csv
    from humps_sim.io.imu_csv import read_imu_csv

    imu = read_imu_csv(path, format="physics-toolbox")
    return imu, read_gnss_csv(path, RELATIVE_START_NS)


def passes(track, t0_ns, bumps):
    """[(time from the first IMU sample [s], bump index)] of every catalogued bump the track
    passes within ON_TRACK_M, once per pass: the segment between two fixes nearest to it,
    the time interpolated along that segment."""
    if len(track) < 2:
        return []
    lat0 = float(np.mean(track.latitude_deg))
    p = local_metres(track.latitude_deg, track.longitude_deg, lat0)
    b = local_metres(bumps[:, 0], bumps[:, 1], lat0)
    t = (track.stamps_ns - t0_ns) / 1e9
    lo, hi = p.min(axis=0) - ON_TRACK_M, p.max(axis=0) + ON_TRACK_M
    near = np.flatnonzero(np.all((b >= lo) & (b <= hi), axis=1))
    a, d = p[:-1], np.diff(p, axis=0)
    length2 = np.maximum(np.sum(d * d, axis=1), 1e-9)
    out = []
    for k in near:
        u = np.clip(np.sum((b[k] - a) * d, axis=1) / length2, 0.0, 1.0)
        dist = np.hypot(*(a + u[:, None] * d - b[k]).T)
        close = np.flatnonzero(dist <= ON_TRACK_M)
        if not close.size:
            continue
        # Segments more than 30 s apart are another pass (the drive came back this way).
        groups = np.split(close, np.flatnonzero(np.diff(t[close]) > 30.0) + 1)
        for g in groups:
            i = g[np.argmin(dist[g])]
            out.append((float(t[i] + u[i] * (t[i + 1] - t[i])), int(k)))
    return sorted(out)


def survey_json(path, *extra):
    """(drive, None) of ``humps survey --json`` (its crossings, mounting, notes), or (None,
    its one-line refusal)."""
    code, out, err = run_humps(["survey", path, "--format", "physics-toolbox", "--json",
                                *extra])
    if code == 1 and "no crossings found" in err:
        return {"crossings": [], "mounting": None, "notes": []}, None
    if code == 1 and "humps survey: error:" in err and "Traceback" not in err:
        return None, err.strip().splitlines()[-1]
    assert code == 0, err
    return json.loads(out)["drives"][0], None


@pytest.fixture(scope="module")
def drives():
    bumps = catalogue()
    out = []
    for path in sorted(RUNS.glob("*.csv")):
        imu, track = drive_data(path)
        labelled = passes(track, int(imu.stamps_ns[0]), bumps)
        out.append({"path": path, "duration_s": (imu.stamps_ns[-1] - imu.stamps_ns[0]) / 1e9,
                    "rows_per_s": (len(imu) - 1) / max((imu.stamps_ns[-1] - imu.stamps_ns[0])
                                                       / 1e9, 1e-9),
                    "fixes": len(track), "passes": labelled,
                    "retimed": imu.source.get("retimed")})
        drive, out[-1]["refused"] = survey_json(path)
        out[-1]["crossings"] = None if drive is None else drive["crossings"]
        out[-1]["survey"] = drive
    return out


def scores(drives, kinds=("raised_crossing",)):
    """{passes: catalogued bump passes on the drives surveyed, found: of them with a crossing
    of ``kinds`` starting within MATCH_S, reported: crossings of ``kinds`` on those drives,
    at_bump: of them within MATCH_S of a pass}."""
    out = dict(passes=0, found=0, reported=0, at_bump=0)
    for d in drives:
        if not d["fixes"] or d["crossings"] is None:
            continue
        starts = np.array([c["start_s"] for c in d["crossings"] if c["kind"] in kinds])
        times = np.array([t for t, _ in d["passes"]])
        out["passes"] += times.size
        out["found"] += sum(bool(starts.size and np.min(np.abs(starts - t)) <= MATCH_S)
                            for t in times)
        out["reported"] += starts.size
        out["at_bump"] += sum(bool(times.size and np.min(np.abs(times - s)) <= MATCH_S)
                              for s in starts)
    return out


def by_chance(drives, kinds) -> float:
    """The share of passes a crossing of ``kinds`` would fall within MATCH_S of if the
    crossings came at random times at the rate the survey reports them."""
    duration = sum(d["duration_s"] for d in drives if d["fixes"] and d["crossings"] is not None)
    return 1.0 - math.exp(-scores(drives, kinds)["reported"] / duration * 2.0 * MATCH_S)


def test_the_physics_toolbox_logs_are_read_with_their_fixes(drives):
    """Every run read as Physics Toolbox writes it (clock or seconds times, g, decimal
    commas), the fixes once each from the rows that repeat them."""
    assert len(drives) == 17
    with_gnss = [d for d in drives if d["fixes"]]
    assert len(with_gnss) == 16              # one run was logged with the GPS off
    for d in with_gnss:
        # About one fix a second of driving (the phone's 1 Hz GPS, fewer when stopped).
        assert 0.2 <= d["fixes"] / d["duration_s"] <= 1.05, d["path"].name
    # Fifteen logs at 5-9 rows a second (the app's ~6 Hz g-force meter); two at 63 and 65
    # rows a second, delivered in batches of about eleven rows sharing one stamp every
    # 0.18 s, a fifth of them the last sample written again: read as 48 and 52 samples a
    # second (pauses included), re-timed at the sensor's 52-53 Hz.
    retimed = sorted(d["path"].name for d in drives if d["retimed"])
    assert retimed == sorted(BATCHED)
    for d in drives:
        if d["retimed"]:
            assert "about 11 rows sharing a stamp every 0.183 s" in d["retimed"], d["retimed"]
            rate = float(d["retimed"].split("at the sensor's ")[1].split(" Hz")[0])
            assert 50.0 <= rate <= 55.0, d["retimed"]
            assert 45.0 <= d["rows_per_s"] <= rate
            assert 50.0 <= d["survey"]["sample_rate_hz"] <= 55.0
            assert any("re-timed evenly" in n for n in d["survey"]["notes"])
        else:
            assert 5 <= d["rows_per_s"] <= 9


def test_what_the_survey_makes_of_the_drives(drives):
    """Measured: all 17 drives surveyed.  Two were refused as 'the device moved' while the
    check took any turn of the gravity direction for one (10.6 and 11.1 deg over a 30 s
    block): on São Paulo's steep streets the grade turns it that far, about the car's
    lateral axis.  Their 30 s blocks' grades now reach 9.5 deg from the drive's mean (a
    17 % street), the steepest of all 17 drives 10.7 deg."""
    refused = [d for d in drives if d["refused"]]
    for d in refused:
        print(d["path"].name, d["refused"])
    assert not refused
    grades = {d["path"].name: d["survey"]["mounting"]["grade_range_deg"] for d in drives}
    for name, (low, high) in grades.items():
        print(name, f"grade {low:+.1f} to {high:+.1f} deg")
    for name in ("2018-10-0723.21.29.csv", "2018-10-2918.07.01.csv"):
        assert max(abs(v) for v in grades[name]) >= 9.0
    assert all(d["crossings"] for d in drives)   # a city drive: always something found


def test_recall_and_precision_at_catalogued_bumps(drives):
    raised = scores(drives)
    anything = scores(drives, ("raised_crossing", "pothole", "other"))
    chance = (by_chance(drives, ("raised_crossing",)),
              by_chance(drives, ("raised_crossing", "pothole", "other")))
    print("raised crossings:", raised, "any crossing:", anything,
          "found by chance: %.2f, %.2f" % chance)
    for d in drives:
        kinds = [c["kind"] for c in d["crossings"] or []]
        print(d["path"].name, f"{d['duration_s']:.0f} s", f"{d['rows_per_s']:.1f} rows/s",
              "passes", [(round(t, 1), k) for t, k in d["passes"]],
              {k: kinds.count(k) for k in ("raised_crossing", "pothole", "other")})
    # Measured: 11 passes over 4 catalogued bumps (the two drives surveyed since their
    # grades are allowed for pass none); 1 found as a raised crossing (9 %; 21 % by chance
    # at the rate they are reported), 3 with a crossing of any kind (27 %; 44 % by
    # chance); 1 of 447 raised crossings at a catalogued bump (with the heave in one band,
    # 15 m: 390 reported, the same 1, 3 and 1; before the heave along the road: 2, 6 and 2
    # of 294).  The floors hold those counts (a count of 11 has no slack to give), and the
    # raised crossings reported are held to at most 460 where GNSS exists: more, without
    # more of the catalogued bumps found, is the detector taking the streets for humps.
    assert raised["passes"] == 11
    assert raised["found"] >= 1
    assert anything["found"] >= 3
    assert raised["at_bump"] >= 1
    assert raised["reported"] <= 460


BATCHED = ("2018-11-1615.51.22.csv", "2018-11-1713.51.22.csv")
"""The two runs at about 63 rows a second: the app delivered the samples in batches of about
eleven every 0.18 s, each batch's rows stamped alike (to a few milliseconds)."""


@pytest.mark.xfail(strict=True, reason="not met: re-timed at 52 Hz, the batched runs still "
                   "give no axle delay (median error 65 % over 26 crossings above 10 km/h, "
                   "pairing scores 0.1-0.7 at random): the g-force meter's samples show no "
                   "separate front and rear wheel impacts")
def test_axle_delay_speed_against_the_gnss_on_the_batched_runs():
    """The speed from the front and rear impacts' delay (``SURVEY_VEHICLE``'s wheelbase, the
    survey given no GNSS) against the phone's GNSS speed at each crossing."""
    from humps_sim.core import survey as sv
    from humps_sim.core.vehicles import get_vehicle

    vehicle = get_vehicle(SURVEY_VEHICLE).params
    errors = []
    for name in BATCHED:
        imu, track = drive_data(RUNS / name)
        t0 = int(imu.stamps_ns[0])
        result = sv.survey(sv.Recording((imu.stamps_ns - t0) / 1e9, imu.acceleration), vehicle)
        t_fix = (track.stamps_ns - t0) / 1e9
        for c in result.crossings:
            gnss = float(np.interp(c["start_s"] + sv.PRE_S, t_fix, track.speed_mps))
            if c["speed_mps"] is not None and gnss >= 10.0 / 3.6:
                errors.append(abs(c["speed_mps"] / gnss - 1.0))
    print(f"{len(errors)} crossings, median error {np.median(errors):.0%}")
    assert len(errors) >= 25
    assert np.median(errors) <= 0.10

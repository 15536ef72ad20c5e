"""Surveying simulated drives against their truth (core.drive_sim -> core.survey, and the
commands humps simulate-drive / humps survey on each format)."""

import json
from dataclasses import replace

import numpy as np
import pytest
import yaml
from cli_runner import run_humps

from humps_sim.core import drive_sim as ds
from humps_sim.core import survey as sv
from humps_sim.core.vehicles import get_vehicle

PRESETS = ("uk_round_top", "us_12ft", "us_14ft", "us_22ft_table", "uk_flat_top")
VEHICLE = get_vehicle("bmw_e90").params


def route_dict(rate_hz=100.0, seed=3, humps=20, road_class="B", gnss=True):
    """20 humps of the five presets at 10-50 km/h, potholes, joints and hard brakings between
    them, the device rotated by a known arbitrary rotation."""
    rng = np.random.default_rng(seed)
    items, events = [], []
    x = 100.0
    for i in range(humps):
        items.append({"at_m": x, "preset": PRESETS[i % 5],
                      "speed_kmh": float(rng.uniform(10.0, 50.0))})
        if i % 3 == 0:
            events.append({"kind": "pothole", "at_m": x + 60, "length_m": 0.6, "depth_m": 0.04})
        if i % 4 == 1:
            events.append({"kind": "joint", "at_m": x + 90, "length_m": 0.15,
                           "height_m": 0.015})
        if i % 7 == 2:
            events.append({"kind": "braking", "at_m": x + 75, "decel_mps2": 6.0,
                           "to_speed_kmh": 15.0})
        x += 150.0
    return {"humps": items, "events": events, "road_class": road_class,
            "cruise_speed_kmh": 50, "device": {"rotation_rpy_deg": [12.0, -7.0, 110.0]},
            "imu": {"rate_hz": rate_hz}, "gnss": {"enabled": gnss}, "seed": seed}


def recording_of(drive):
    return sv.Recording(drive.imu_time_s, drive.acceleration, drive.angular_velocity,
                        drive.gnss_time_s, drive.latitude_deg, drive.longitude_deg,
                        drive.speed_mps)


def score(result, truth):
    """Each raised crossing matched to the truth's hump whose crossing it starts in."""
    matched, false_raised, potholes_as_humps = {}, [], 0
    for c in result.crossings:
        hump = next((h for h in truth["humps"]
                     if h["front_axle_s"] - 0.6 <= c["start_s"] <= h["end_s"] + 0.3), None)
        if c["kind"] != "raised_crossing":
            continue
        if hump is None:
            false_raised.append(c)
            pothole = any(e["kind"] == "pothole" and abs(c["start_s"] - e["time_s"]) < 1.5
                          for e in truth["events"])
            potholes_as_humps += pothole
        else:
            matched.setdefault(hump["index"], (hump, c))
    raised = len(result.by_kind("raised_crossing"))
    recall = len(matched) / len(truth["humps"])
    precision = len(matched) / raised if raised else 0.0
    return recall, precision, matched, potholes_as_humps


@pytest.fixture(scope="module")
def drives():
    out = {}
    for rate in (100.0, 50.0, 10.0):
        route = ds.route_from_dict(route_dict(rate_hz=rate))
        drive = ds.simulate_drive(route, VEHICLE, True)
        out[rate] = (drive, sv.survey(recording_of(drive), VEHICLE))
    return out


def test_100_hz_drive_finds_every_hump_and_no_pothole_as_one(drives):
    drive, result = drives[100.0]
    recall, precision, matched, potholes = score(result, drive.truth)
    # Measured: 20/20 found on each of seven seeded drives (seeds 3-9), no false raised
    # crossing.
    assert recall >= 0.95 and precision >= 0.95
    assert potholes == 0
    errors = [c["speed_mps"] / h["speed_mps"] - 1.0 for h, c in matched.values()]
    assert all(c["speed_source"] == "gnss" for _, c in matched.values())
    # GNSS speed (1 Hz, 0.05 m/s noise) fitted with the forward acceleration between the fixes:
    # measured within 1.0 % on seeds 3-9 (a line between the fixes: 4.5 %).
    assert max(abs(e) for e in errors) <= 0.03
    # The device's rotation, from gravity and the GNSS speed's derivative.
    roll, pitch, yaw = result.mounting.rotation_rpy_deg
    assert result.mounting.forward_source == "gnss"
    assert abs(roll - 12.0) < 1.5 and abs(pitch + 7.0) < 1.5 and abs(yaw - 110.0) < 3.0
    # Every crossing has its figures, the band stated, the weighted ones lower bounds here.
    for _, c in matched.values():
        assert c["vdv_z_mps175"] > 0 and c["mtvv_z_mps2"] > 0 and c["awz_wk_mps2"] > 0
        assert c["band"]["wk_covered_hz"] == [0.5, 45.0]
        assert c["comfort_class"]
        assert 0.0 < c["confidence"] <= 1.0
        assert c["latitude_deg"] is not None


def test_50_hz_drive_recall(drives):
    drive, result = drives[50.0]
    recall, precision, _, potholes = score(result, drive.truth)
    assert recall >= 0.90 and potholes == 0
    assert precision >= 0.90
    assert any("lower bounds" in n for n in result.notes)
    assert result.crossings[0]["band"]["wk_covered_hz"] == [0.5, 22.5]


def test_10_hz_gives_no_figure_the_rate_cannot_support(drives):
    drive, result = drives[10.0]
    recall, precision, _, potholes = score(result, drive.truth)
    # The goal is 90 %: measured 100 % over seeds 3-9, precision 100 %, no pothole as a hump.
    assert recall >= 0.90 and precision >= 0.90 and potholes == 0
    assert result.band["weighted_figures"] is False
    assert any("no VDV, MTVV, weighted r.m.s. or comfort class" in n for n in result.notes)
    for c in result.crossings:
        assert c["vdv_z_mps175"] is None and c["mtvv_z_mps2"] is None
        assert c["awz_wk_mps2"] is None and c["comfort_class"] is None
        assert c["axle_delay_s"] is None           # no wheel impacts at 10 Hz
        assert c["band"]["peak_band_hz"] == [0.0, 5.0]


@pytest.fixture(scope="module")
def class_c_drive():
    route = ds.route_from_dict(route_dict(rate_hz=100.0, road_class="C"))
    drive = ds.simulate_drive(route, VEHICLE, True)
    return drive, sv.survey(recording_of(drive), VEHICLE)


def test_class_c_road_no_pothole_as_a_hump(class_c_drive):
    """A class C road between the humps: the road's own velocity excursions before a hump,
    and an event that starts after the front axle's climb, no longer take its sign, nor lift
    a pothole into a raised crossing."""
    drive, result = class_c_drive
    recall, precision, _, potholes = score(result, drive.truth)
    # Measured on this drive (seed 3): recall 100 %, precision 100 %, no pothole as a hump
    # (with the first excursion's sign: 80 %, 100 %, 0).  Over seeds 3-9: recall 100 %,
    # precision 95-100 %, a pothole as a hump on one of the 7 drives (seed 8).
    assert potholes == 0 and precision >= 0.95 and recall >= 0.95


def test_class_c_road_at_50_hz():
    """The 50 Hz goal (recall 90 %) on a class C road."""
    route = ds.route_from_dict(route_dict(rate_hz=50.0, road_class="C"))
    drive = ds.simulate_drive(route, VEHICLE, True)
    recall, precision, _, potholes = score(sv.survey(recording_of(drive), VEHICLE), drive.truth)
    # Measured on this drive (seed 3): 100 %, 100 %, no pothole as a hump (with the first
    # excursion's sign: 80 %, 89 %).  Over seeds 3-9: recall 95-100 %, precision 90-100 %, a
    # pothole as a hump on one of them (seed 8).
    assert recall >= 0.95 and precision >= 0.95 and potholes == 0


@pytest.fixture(scope="module")
def class_c_drives(class_c_drive):
    out = [class_c_drive]
    for seed in (4, 5):
        route = ds.route_from_dict(route_dict(rate_hz=100.0, road_class="C", seed=seed))
        drive = ds.simulate_drive(route, VEHICLE, True)
        out.append((drive, sv.survey(recording_of(drive), VEHICLE)))
    return out


def test_class_c_gnss_speed_within_5_percent(class_c_drives):
    """The speed of every crossing found, from 1 Hz GNSS, within 5 % of the truth's (the mean
    speed between the front and the rear axle's impacts), the driver braking before each hump
    and speeding up after it."""
    errors = []
    for drive, result in class_c_drives:
        _, _, matched, _ = score(result, drive.truth)
        errors += [c["speed_mps"] / h["speed_mps"] - 1.0 for h, c in matched.values()]
    # Measured over seeds 3-5: median 0.2 %, largest 1.0 % (seeds 6-18: 4.6 %; a line between
    # the fixes: 6.3 %, every error positive, the line cutting the speed's dip at the hump).
    assert len(errors) >= 50 and max(abs(e) for e in errors) <= 0.05


def test_class_c_road_recall_goal(class_c_drives):
    """The goal on a class C road at 100 Hz: recall and precision 95 % each and no pothole as a
    hump, on each of the three drives.  The slow crossings (10-25 km/h) of the 14 ft hump and
    the table, whose body-band signal the road's hides, are found by the body's heave along
    the road (the vertical over the speed squared, integrated twice in distance)."""
    for drive, result in class_c_drives:
        recall, precision, _, potholes = score(result, drive.truth)
        # Measured on seeds 3-5: 100 %, 100 %, no pothole as a hump on each (the body band
        # alone: recall 100/90/90 %, precision 100/95/90 %, potholes 0/1/1).  Held out, seeds
        # 6-9: recall 100 % on each, precision 100/95/95/100 %, a pothole as a hump on seed 8;
        # seeds 10-18, once the heave's two bands were frozen: recall 95-100 %, precision
        # 95-100 %, no pothole (with one band: 85-100 %, a pothole on seed 12).
        assert recall >= 0.95 and precision >= 0.95 and potholes == 0


@pytest.fixture(scope="module")
def class_c_drives_10_hz():
    out = []
    for seed in (3, 4, 5):
        route = ds.route_from_dict(route_dict(rate_hz=10.0, road_class="C", seed=seed))
        drive = ds.simulate_drive(route, VEHICLE, True)
        out.append((drive, sv.survey(recording_of(drive), VEHICLE)))
    return out


def test_class_c_road_at_10_hz(class_c_drives_10_hz):
    """The 10 Hz goal (recall 90 %) on a class C road."""
    for drive, result in class_c_drives_10_hz:
        recall, precision, _, potholes = score(result, drive.truth)
        # Measured on seeds 3-5: recall 100 % each, precision 100 %, no pothole as a hump
        # (the heave in one band: 95/100/100 %; the envelope over 2-3 samples and without the
        # heave: 90/100/80 %).  Seeds 6-9: recall 100/90/100/100 %, precision 95/100/95/100 %, no
        # pothole; seeds 10-18, once the method was frozen: 90-100 %, precision 86-100 %.
        assert recall >= 0.90 and precision >= 0.90 and potholes == 0


def test_class_c_laid_humps_at_10_hz():
    """The 10 Hz goal on class C with the humps laid on the road (their design profile, the
    roughness gone from under them): a 12 or 14 ft hump at 20-30 km/h is a body-band signal no
    larger than the road's at 10 Hz, and its heave stands out in the heave's 8 m band."""
    for seed in (3, 4, 5):
        route = ds.route_from_dict(dict(route_dict(rate_hz=10.0, road_class="C", seed=seed),
                                        hump_surface="laid"))
        drive = ds.simulate_drive(route, VEHICLE, True)
        recall, precision, _, potholes = score(sv.survey(recording_of(drive), VEHICLE),
                                               drive.truth)
        # Measured on seeds 3-5: recall 100/95/100 %, precision 100 %, no pothole (the heave
        # in one band: 85/95/95 %); seeds 6-9: 100/95/100/100 %; seeds 10-18: 90-100 %,
        # precision 90-100 %.
        assert recall >= 0.90 and precision >= 0.90 and potholes == 0, (seed, recall)


def test_a_pothole_a_joint_and_a_hard_braking_are_not_humps():
    route = ds.route_from_dict({
        "humps": [{"at_m": 300, "preset": "uk_round_top", "speed_kmh": 20}],
        "events": [{"kind": "pothole", "at_m": 80, "length_m": 0.6, "depth_m": 0.05},
                   {"kind": "joint", "at_m": 150, "length_m": 0.15, "height_m": 0.02},
                   {"kind": "braking", "at_m": 200, "decel_mps2": 7.0, "to_speed_kmh": 10}],
        "road_class": "B", "length_m": 450, "cruise_speed_kmh": 50, "seed": 11,
        "device": {"rotation_rpy_deg": [0, 20, 45]}})
    drive = ds.simulate_drive(route, VEHICLE, True)
    result = sv.survey(recording_of(drive), VEHICLE)
    raised = result.by_kind("raised_crossing")
    hump = drive.truth["humps"][0]
    assert len(raised) == 1
    assert hump["front_axle_s"] - 0.6 <= raised[0]["start_s"] <= hump["end_s"]
    pothole = drive.truth["events"][0]
    assert any(abs(c["start_s"] - pothole["time_s"]) < 1.0 and c["kind"] == "pothole"
               for c in result.crossings)


@pytest.fixture(scope="module")
def no_gnss_drives():
    """The tuning drives (seeds 3-5, 60 humps, class B, 100 Hz) without GNSS."""
    out = []
    for seed in (3, 4, 5):
        route = ds.route_from_dict(route_dict(gnss=False, seed=seed))
        drive = ds.simulate_drive(route, VEHICLE, True)
        out.append((drive, sv.survey(recording_of(drive), VEHICLE)))
    return out


def axle_delay_errors(drives):
    errors = []
    for drive, result in drives:
        _, _, matched, _ = score(result, drive.truth)
        errors += [c["speed_mps"] / h["speed_mps"] - 1.0 for h, c in matched.values()]
    return np.abs(errors)


def test_no_gnss_speed_from_the_axle_delay(no_gnss_drives):
    drive, result = no_gnss_drives[1]
    assert any(n.startswith("no GNSS in the drive: speeds from the axle delay")
               for n in result.notes)
    raised = result.by_kind("raised_crossing")
    assert raised and all(c["latitude_deg"] is None for c in raised)
    with_speed = [c for c in raised if c["speed_source"] == "axle_delay"]
    assert len(with_speed) == len(raised)
    # The forward axis is the principal horizontal one without GNSS (its sign unknown): the
    # axles' order over the crossings gives the pitch's sign.  Turned half a turn about the
    # vertical, the device gives the other sign and the same speeds.
    route = ds.route_from_dict(dict(route_dict(humps=6, gnss=False, seed=4),
                                    device={"rotation_rpy_deg": [12.0, -7.0, 290.0]}))
    turned = ds.simulate_drive(route, VEHICLE, True)
    again = sv.survey(recording_of(turned), VEHICLE)
    _, _, matched, _ = score(again, turned.truth)
    assert len(matched) >= 5
    assert all(abs(c["speed_mps"] / h["speed_mps"] - 1.0) <= 0.03 for h, c in matched.values())
    # Without a vehicle there is no wheelbase: no speed at all, and the note says how to get one.
    bare = sv.survey(recording_of(drive), None)
    assert all(c["speed_mps"] is None for c in bare.crossings)
    assert any("give --vehicle for the axle delay" in n for n in bare.notes)


def test_no_gnss_speed_goal(no_gnss_drives):
    """The goal: the speed from the axle delay within 3 % on every crossing (100 Hz).  The
    gyro's pitch and the vehicle's mass and inertia split the body's motion into the front
    and the rear suspension's forces; the rear channel is the front one a wheelbase later."""
    errors = axle_delay_errors(no_gnss_drives)
    # Measured on seeds 3-5: 60 crossings, median 0.36 %, all within 3 % (largest 2.0 %).
    # Seeds 6-24: 259 of 259 (largest 2.1 %); seeds 25-30, surveyed once after the method was
    # frozen: 119 of 119, largest 1.8 %.  From the four impacts' timing alone (no gyro):
    # median 3.3 %, 48 % within 3 %, largest 36 %.
    assert errors.size >= 57
    assert np.all(errors <= 0.03) and np.median(errors) <= 0.01


def test_no_gnss_speed_at_50_hz():
    """The axle delay at 50 Hz (the goal's 3 % is set at 100 Hz)."""
    drives = []
    for seed in (3, 4, 5):
        route = ds.route_from_dict(route_dict(rate_hz=50.0, gnss=False, seed=seed))
        drive = ds.simulate_drive(route, VEHICLE, True)
        drives.append((drive, sv.survey(recording_of(drive), VEHICLE)))
    errors = axle_delay_errors(drives)
    # Measured on seeds 3-5: median 0.36 %, 60 of 60 within 3 % (largest 2.1 %); seeds 6-24:
    # 258 of 258; seeds 25-30 (blind): 120 of 120, largest 2.7 %.
    assert errors.size >= 57
    assert np.mean(errors <= 0.03) >= 0.95 and np.median(errors) <= 0.01


def test_no_gnss_and_no_gyro_speed_from_the_impacts_timing():
    """Without a gyro the axles are not told apart: the four wheel impacts' timing."""
    data = route_dict(humps=6, gnss=False, seed=4)
    data["imu"]["gyro"] = False
    drive = ds.simulate_drive(ds.route_from_dict(data), VEHICLE, True)
    result = sv.survey(recording_of(drive), VEHICLE)
    raised = result.by_kind("raised_crossing")
    assert raised and all(c["speed_source"] == "axle_delay" for c in raised)
    _, _, matched, _ = score(result, drive.truth)
    errors = np.abs([c["speed_mps"] / h["speed_mps"] - 1.0 for h, c in matched.values()])
    # Measured over seeds 3-5 (60 crossings): median 3.3 %, 48 % within 3 %, 83 % within 10 %,
    # largest 36 % (a table's four ramp edges, and the car speeding up before the rear axle
    # leaves, mislead the timing).
    assert np.median(errors) <= 0.06 and np.mean(errors <= 0.10) >= 0.6


def test_a_device_that_moved_is_refused():
    route = ds.route_from_dict(route_dict(humps=4, seed=5))
    a = ds.simulate_drive(route, VEHICLE, True)
    moved = ds.simulate_drive(replace(route, device_rotation_rpy_deg=(40.0, 0.0, 0.0)),
                              VEHICLE, True)
    half = a.imu_time_s.size // 2
    acc = np.vstack([a.acceleration[:half], moved.acceleration[half:]])
    rec = sv.Recording(a.imu_time_s, acc)
    with pytest.raises(sv.SurveyError, match="the device moved during the drive"):
        sv.survey(rec, VEHICLE)


# --------------------------------------------------------------------------- the commands

@pytest.fixture(scope="module")
def route_file(tmp_path_factory):
    work = tmp_path_factory.mktemp("survey")
    path = work / "route.yaml"
    path.write_text(yaml.safe_dump(route_dict(humps=6, seed=8)))
    return path


@pytest.mark.parametrize("name,fmt", [("drive.mcap", None), ("drive.csv", None),
                                      ("sensor_logger/TotalAcceleration.csv", "sensor-logger"),
                                      ("phyphox/Raw Data.csv", "phyphox")])
def test_simulate_drive_then_survey_each_format(route_file, name, fmt):
    out = route_file.with_name(name.split("/")[0]) / name.split("/")[1] if "/" in name \
        else route_file.with_name(name)
    out.parent.mkdir(exist_ok=True)
    fmt_args = ["--format", fmt] if fmt else []
    code, text, err = run_humps(["simulate-drive", route_file, "--vehicle", "bmw_e90",
                                 "--out", out, *fmt_args])
    assert code == 0, err
    suffix = (fmt or out.suffix).strip(".")
    truth = json.loads(out.with_name(out.stem + "_truth.json").read_text())
    assert len(truth["humps"]) == 6
    table = route_file.with_name(f"crossings{suffix}.csv")
    geo = route_file.with_name(f"crossings{suffix}.geojson")
    # The vehicle's identification does not depend on the format: one format is enough for
    # it (each crossing's fit costs about half a second).
    vehicle_args = ["--vehicle", "bmw_e90"] if name == "drive.mcap" else []
    code, text, err = run_humps(["survey", out, *vehicle_args, "--json", "--out",
                                 table, "--geojson", geo, *fmt_args])
    assert code == 0, err
    report = json.loads(text)
    crossings = report["drives"][0]["crossings"]
    raised = [c for c in crossings if c["kind"] == "raised_crossing"]
    found = {h["index"] for h in truth["humps"] for c in raised
             if h["front_axle_s"] - 0.6 <= c["start_s"] <= h["end_s"] + 0.3}
    assert len(found) >= 5 and len(raised) <= 6
    assert report["drives"][0]["gnss"]
    # The GNSS came through each format's location file or topic: speeds and positions.
    for h in truth["humps"]:
        for c in raised:
            if h["front_axle_s"] - 0.6 <= c["start_s"] <= h["end_s"] + 0.3:
                assert c["speed_source"] == "gnss"
                assert abs(c["speed_mps"] / h["speed_mps"] - 1.0) <= 0.05
                assert abs(c["latitude_deg"] - h["latitude_deg"]) < 3e-5   # ~3 m
    lines = table.read_text().splitlines()
    assert lines[0].startswith("drive,index,kind,start_s") and len(lines) == len(crossings) + 1
    if vehicle_args:
        assert "hump_length_m" in lines[0].split(",")
        assert all(c["identification"] for c in raised)
    features = json.loads(geo.read_text())["features"]
    assert len(features) == len(crossings)
    assert features[0]["geometry"]["type"] == "Point"
    assert features[0]["properties"]["kind"] in sv.KINDS


def test_bad_input_is_one_line(tmp_path):
    # A smooth road with nothing on it: no crossing, and what the data look like.
    route = tmp_path / "quiet.yaml"
    route.write_text(yaml.safe_dump({"road_class": None, "length_m": 200, "humps": []}))
    drive = tmp_path / "quiet.mcap"
    assert run_humps(["simulate-drive", route, "--vehicle", "paper", "--out", drive])[0] == 0
    code, text, err = run_humps(["survey", drive])
    assert code == 1 and len(err.strip().splitlines()) == 1
    assert "no crossings found: over" in err and "background" in err
    # A route field out of range names it and the range.
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump({"humps": [{"at_m": 10, "preset": "uk_round_top",
                                              "speed_kmh": 500}]}))
    code, text, err = run_humps(["simulate-drive", bad, "--vehicle", "paper", "--out",
                                 tmp_path / "x.mcap"])
    assert code == 2 and len(err.strip().splitlines()) == 1 and "speed_kmh" in err
    code, text, err = run_humps(["simulate-drive", route, "--out", tmp_path / "x.mcap"])
    assert code == 2 and "--vehicle" in err


def test_a_laid_hump_is_its_design_on_the_chord_and_the_road_elsewhere_unchanged():
    """hump_surface laid: over the hump the road is its design profile on the straight line
    between the road's heights at its two edges (the old road's roughness gone); elsewhere the
    road is what on_road gives.  A value outside the two is one line naming the field."""
    hump = {"at_m": 100.0, "preset": "us_22ft_table", "speed_kmh": 20}
    x = np.arange(0.0, 300.0, 0.02)
    on_road, laid = (ds.route_from_dict({"humps": [hump], "road_class": "C", "seed": 3,
                                         "hump_surface": surface})
                     for surface in ("on_road", "laid"))
    assert ds.route_from_dict({"humps": [hump]}).hump_surface == "on_road"
    z_road, _ = ds.road_profile(on_road, x)
    z_laid, s_laid = ds.road_profile(laid, x)
    length = laid.humps[0].design.length_m
    # The tyre's footprint (a running mean) blends the two within its width of each edge.
    margin = ds.TYRE_FOOTPRINT_M
    outside = (x < 100.0 - margin) | (x > 100.0 + length + margin)
    assert np.array_equal(z_laid[outside], z_road[outside])
    from humps_sim.core import road
    design, _ = road.profile(laid.humps[0].design, 1.0, x - 100.0)
    inside = (x > 100.0 + margin) & (x < 100.0 + length - margin)
    under = z_laid[inside] - design[inside]
    line = np.polyval(np.polyfit(x[inside], under, 1), x)
    assert np.max(np.abs(under - line[inside])) < 1e-6
    # ... the line through the old road's heights at the edges (the footprint's blend aside).
    edges = np.interp([100.0, 100.0 + length], x, z_road - design)
    assert np.max(np.abs(np.interp([100.0, 100.0 + length], x, line) - edges)) < 1e-3
    chord = line[inside]
    # Class C moves the road under this table by millimetres to centimetres (the fit's
    # trouble when the roughness continues under a hump).
    assert np.max(np.abs(z_road[inside] - design[inside] - chord)) > 0.003
    # The slope is the height's (the half-car reads both).
    assert np.allclose(np.gradient(z_laid, x)[inside], s_laid[inside], atol=0.02)
    with pytest.raises(ds.RouteError, match=r"^hump_surface: 'paved': allowed laid or on_road"):
        ds.route_from_dict({"humps": [hump], "hump_surface": "paved"})


# The quick suite (-m "not slow") keeps class B and class C laid; class C on the road, whose
# bounds are the loosest, runs in the whole suite.
@pytest.mark.parametrize("road_class,hump_surface", [
    ("B", "on_road"), pytest.param("C", "on_road", marks=pytest.mark.slow), ("C", "laid")])
def test_identification_with_the_vehicle_known(road_class, hump_surface):
    """Round-top humps of three sizes, a speed table and a sinusoidal hump, 100 Hz, with the
    gyro (the pitch rate is fitted with the vertical), on a class B and a class C road, the
    roughness under the humps too, and on class C with humps laid on it (their own profile)."""
    route = ds.route_from_dict({
        "humps": [{"at_m": 100, "preset": "uk_round_top", "speed_kmh": 20},
                  {"at_m": 250, "preset": "us_12ft", "speed_kmh": 28},
                  {"at_m": 400, "preset": "us_14ft", "speed_kmh": 40},
                  {"at_m": 550, "preset": "us_22ft_table", "speed_kmh": 30},
                  {"at_m": 700, "design": {"shape": "sinusoidal", "length_m": 4.0,
                                           "height_m": 0.08}, "speed_kmh": 25}],
        "road_class": road_class, "cruise_speed_kmh": 45, "seed": 7,
        "hump_surface": hump_surface, "device": {"rotation_rpy_deg": [10, -5, 100]}})
    drive = ds.simulate_drive(route, VEHICLE, True)
    result = sv.survey(recording_of(drive), VEHICLE, identify=True)
    _, _, matched, _ = score(result, drive.truth)
    assert len(matched) == 5
    errors = {}
    for hump, c in matched.values():
        ident = c["identification"]
        design = hump["design"]
        errors[hump["index"]] = (ident["length_m"] / design["length_m"] - 1.0,
                                 ident["height_m"] / design["height_m"] - 1.0, ident)
        assert ident["length_standard_error_m"] > 0 and ident["height_standard_error_m"] > 0

    def within_two_errors(dl, dh, ident):
        # ident["length_m"] = (1 + dl) x the design's: the error is dl / (1 + dl) of the fit.
        return (abs(dl) / (1 + dl) * ident["length_m"] <= 2 * ident["length_standard_error_m"]
                and abs(dh) / (1 + dh) * ident["height_m"] <= 2 * ident["height_standard_error_m"])

    families = {1: "round-top (circular)", 2: "round-top (circular)",
                3: "round-top (circular)", 4: "speed table (trapezoidal)", 5: "sinusoidal"}
    if road_class == "B":
        # Each hump's family, and both dimensions within 10 % (measured: lengths within 2.9 %,
        # heights within 6.0 %), each error within two of its standard errors (measured: 1.3
        # at most; the road's correlated response is in them).
        for index, (dl, dh, ident) in errors.items():
            assert ident["family"] == families[index], (index, ident["family_best"])
            assert abs(dl) <= 0.10 and abs(dh) <= 0.10, (index, dl, dh)
            assert within_two_errors(dl, dh, ident), (index, dl, dh)
    elif hump_surface == "laid":
        # The same class C road with the humps laid on it: each family found (the best fit's;
        # the sinusoidal one's is not always told from the round-top's beyond doubt), both
        # dimensions within 10 % (measured: lengths within 1.7 %, heights within 6.6 %), each
        # error within two standard errors (measured: 0.7 at most).
        for index, (dl, dh, ident) in errors.items():
            assert ident["family_best"] == families[index], (index, ident["family_best"])
            assert abs(dl) <= 0.10 and abs(dh) <= 0.10, (index, dl, dh)
            assert within_two_errors(dl, dh, ident), (index, dl, dh)
    else:
        # Class C's roughness is twice class B's in height: under and around a hump it moves
        # the fit as a few millimetres of hump would (survey.md: 55 of 80 crossings within 10 %
        # on the bench's drives).  Measured here: the round-tops' lengths within 5.1 %, two of
        # their heights within 8.9 %, the 12 ft hump's 16 % high (fitted as a table); the
        # sinusoidal hump's length 19 % short (10 standard errors); every height within 1.2
        # standard errors; median errors 2.1 % (lengths) and 4.5 % (heights, 8.1 % with the
        # plain misfit).
        round_tops = [errors[index] for index in (1, 2, 3)]
        assert all(abs(dl) <= 0.10 for dl, _, _ in round_tops), round_tops
        assert sum(abs(dh) <= 0.10 for _, dh, _ in round_tops) >= 2, round_tops
        for index, (_, dh, ident) in errors.items():
            error_m = abs(dh) / (1 + dh) * ident["height_m"]
            assert error_m <= 2 * ident["height_standard_error_m"], (index, dh)
        assert np.median([abs(e[0]) for e in errors.values()]) <= 0.05
        assert np.median([abs(e[1]) for e in errors.values()]) <= 0.06
        assert sum(within_two_errors(*e) for e in errors.values()) >= 4
    # Pothole and other events are not identified.
    assert all(c["identification"] is None for c in result.crossings
               if c["kind"] != "raised_crossing")


def test_report_on_a_survey(route_file):
    out = route_file.with_name("report_drive.mcap")
    assert run_humps(["simulate-drive", route_file, "--vehicle", "bmw_e90", "--out", out])[0] == 0
    code, text, err = run_humps(["survey", out, "--vehicle", "bmw_e90", "--json"])
    assert code == 0, err
    saved = route_file.with_name("survey.json")
    saved.write_text(text)
    crossings = json.loads(text)["drives"][0]["crossings"]
    identified = [c for c in crossings if (c["identification"] or {}).get("series")]
    assert identified
    code, text, err = run_humps(["report", saved, "--out", route_file.with_name("rep")])
    assert code == 0, err
    page = route_file.with_name("rep") / "report.md"
    assert text.strip() == str(page)
    body = page.read_text()
    assert "![route](route_1.png)" in body
    assert body.count("| raised_crossing |") == len([c for c in crossings
                                                       if c["kind"] == "raised_crossing"])
    pngs = sorted(p.name for p in page.parent.glob("*.png"))
    assert len(pngs) == 1 + len(identified)
    assert all((page.parent / p).stat().st_size > 1000 for p in pngs)


def test_notes_for_a_slow_rate_and_no_gnss(tmp_path):
    route = tmp_path / "slow.yaml"
    data = route_dict(humps=3, seed=9, rate_hz=10.0, gnss=False)
    route.write_text(yaml.safe_dump(data))
    drive = tmp_path / "slow.csv"
    assert run_humps(["simulate-drive", route, "--vehicle", "bmw_e90", "--out", drive])[0] == 0
    assert not (tmp_path / "slow_location.csv").exists()
    code, text, err = run_humps(["survey", drive, "--vehicle", "bmw_e90"])
    assert code == 0, err
    notes = [line for line in err.splitlines() if line.startswith("humps survey: note: ")]
    assert len(notes) == 2, err
    assert any("data at 10 Hz carry the Wk band only to 4.5 Hz: no VDV, MTVV, weighted "
               "r.m.s. or comfort class (they need at least 20 Hz data)" in n for n in notes)
    assert any("no GNSS in the drive: no speeds (give --vehicle for the axle delay, at 20 Hz "
               "or more) and no positions" in n for n in notes)
    assert "GNSS none" in text


def test_imu_play_fix_and_speed_topic_bad_input_is_one_line(tmp_path):
    """--fix-topic and --speed-topic play a log's NavSatFix and TwistStamped: a CSV, or a log
    without them, is one line."""
    route = tmp_path / "no_gnss.yaml"
    route.write_text(yaml.safe_dump(dict(route_dict(humps=1, seed=2, gnss=False),
                                         length_m=150)))
    log, table = tmp_path / "no_gnss.mcap", tmp_path / "no_gnss.csv"
    for out in (log, table):
        assert run_humps(["simulate-drive", route, "--vehicle", "bmw_e90", "--out", out])[0] == 0
    code, _, err = run_humps(["imu-play", table, "--fix-topic", "/gnss/fix", "--wait", "0"])
    assert code == 2 and len(err.strip().splitlines()) == 1 and "--fix-topic" in err
    code, _, err = run_humps(["imu-play", log, "--fix-topic", "/gnss/fix", "--wait", "0"])
    assert code == 1 and len(err.strip().splitlines()) == 1
    assert "no sensor_msgs/NavSatFix to play on --fix-topic" in err
    code, _, err = run_humps(["imu-play", table, "--speed-topic", "/gnss/vel", "--wait", "0"])
    assert code == 2 and len(err.strip().splitlines()) == 1 and "--speed-topic" in err
    code, _, err = run_humps(["imu-play", log, "--speed-topic", "/gnss/vel", "--wait", "0"])
    assert code == 1 and len(err.strip().splitlines()) == 1
    assert "no geometry_msgs/TwistStamped to play on --speed-topic" in err
    # One topic for two types: refused before any publisher is made.
    for clash in (["--fix-topic", "/x", "--speed-topic", "x"], ["--topic", "/x", "--fix-topic",
                                                                  "/x"]):
        code, _, err = run_humps(["imu-play", log, *clash, "--wait", "0"])
        assert code == 2 and len(err.strip().splitlines()) == 1, err
        assert "the same topic as" in err and "Traceback" not in err

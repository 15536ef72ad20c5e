"""The survey on a stream (core.survey_stream): each crossing once, soon after it ended."""

import numpy as np
import pytest
from positions import metres_apart

from humps_sim.core import drive_sim as ds
from humps_sim.core import survey as sv
from humps_sim.core.survey_stream import EVERY_S, CrossingStream
from humps_sim.core.vehicles import get_vehicle

VEHICLE = get_vehicle("bmw_e90").params




def test_streamed_crossings_are_the_offline_ones_each_once_and_in_time():
    route = ds.route_from_dict({
        "humps": [{"at_m": 100 + 150 * i, "preset": p, "speed_kmh": v} for i, (p, v) in
                  enumerate([("uk_round_top", 20), ("us_22ft_table", 30), ("us_14ft", 40),
                             ("uk_flat_top", 15), ("us_12ft", 25)])],
        "events": [{"kind": "pothole", "at_m": 170}], "road_class": "B", "seed": 2,
        "cruise_speed_kmh": 45, "device": {"rotation_rpy_deg": [5, 5, 30]}})
    drive = ds.simulate_drive(route, VEHICLE, True)
    offline = sv.survey(sv.Recording(drive.imu_time_s, drive.acceleration, None,
                                     drive.gnss_time_s, drive.latitude_deg,
                                     drive.longitude_deg, drive.speed_mps), VEHICLE)
    stamps = 10 ** 18 + np.round(drive.imu_time_s * 1e9).astype(np.int64)
    fix_stamps = 10 ** 18 + np.round(drive.gnss_time_s * 1e9).astype(np.int64)
    stream = CrossingStream(VEHICLE)
    reported = []          # (crossing, the stream's time when it was reported)
    chunk = 10             # 0.1 s at 100 Hz, the node's drain period
    fed = 0
    for i in range(0, stamps.size, chunk):
        # The GNSS fixes and speeds as a NavSatFix and a TwistStamped topic deliver them:
        # each once it is due.
        due = int(np.searchsorted(fix_stamps, stamps[min(i + chunk, stamps.size) - 1],
                                  side="right"))
        if due > fed:
            stream.add_fixes(fix_stamps[fed:due], drive.latitude_deg[fed:due],
                             drive.longitude_deg[fed:due])
            stream.add_speeds(fix_stamps[fed:due], drive.speed_mps[fed:due])
            fed = due
        for c in stream.feed(stamps[i:i + chunk], drive.acceleration[i:i + chunk]):
            reported.append((c, (stamps[min(i + chunk, stamps.size) - 1] - 10 ** 18) / 1e9))
    reported += [(c, drive.imu_time_s[-1]) for c in stream.finish()]
    starts = [(c["start_ns"] - 10 ** 18) / 1e9 for c, _ in reported]
    assert len(starts) == len(set(np.round(starts, 1)))        # each once
    raised = [(c, at) for c, at in reported if c["kind"] == "raised_crossing"]
    assert len(raised) == len(offline.by_kind("raised_crossing")) == 5
    for (c, at), o, hump in zip(raised, offline.by_kind("raised_crossing"),
                                drive.truth["humps"]):
        # Its position from the fixes (1 Hz, 1.5 m noise on each axis): the hump's within
        # 5 m (3.3 times the noise).
        assert metres_apart(c, hump) < 5.0
        # Its speed from the receiver's (1 Hz, 0.05 m/s noise), within the survey's 5 % of
        # the truth's, as offline.
        assert c["speed_source"] == "gnss" == o["speed_source"]
        assert abs(c["speed_mps"] / hump["speed_mps"] - 1.0) <= 0.05
        # The same crossing as offline, its onset to within a sample or two.
        assert abs((c["start_ns"] - 10 ** 18) / 1e9 - o["start_s"]) < 0.05
        # Reported within 2 s of the end of its figures' window (its last activity + 1 s).
        end_of_window = (c["end_ns"] - 10 ** 18) / 1e9 + sv.POST_S
        assert at - end_of_window <= sv.MERGE_S - sv.POST_S + EVERY_S + 0.11 <= 2.0
        assert c["index"] >= 1 and c["vdv_z_mps175"] > 0


def gyro_drive():
    """Five humps without GNSS, 100 Hz with the gyro: the stream's speed is the axles' own."""
    route = ds.route_from_dict({
        "humps": [{"at_m": 100 + 150 * i, "preset": p, "speed_kmh": v} for i, (p, v) in
                  enumerate([("uk_round_top", 20), ("us_22ft_table", 30), ("us_14ft", 40),
                             ("uk_flat_top", 15), ("us_12ft", 25)])],
        "road_class": "B", "seed": 4, "cruise_speed_kmh": 45, "gnss": {"enabled": False},
        "device": {"rotation_rpy_deg": [5, 5, 30]}})
    return ds.simulate_drive(route, VEHICLE, True)


def streamed(drive, gyro):
    """The raised crossings the stream reports, fed 0.1 s at a time (the node's drain)."""
    stamps = 10 ** 18 + np.round(drive.imu_time_s * 1e9).astype(np.int64)
    stream = CrossingStream(VEHICLE)
    out = []
    for i in range(0, stamps.size, 10):
        out += stream.feed(stamps[i:i + 10], drive.acceleration[i:i + 10],
                           None if gyro is None else gyro[i:i + 10])
    return [c for c in out + stream.finish() if c["kind"] == "raised_crossing"]


def speed_errors(drive, crossings):
    assert len(crossings) == 5 and all(c["speed_source"] == "axle_delay" for c in crossings)
    return np.abs([c["speed_mps"] / hump["speed_mps"] - 1.0
                   for c, hump in zip(crossings, drive.truth["humps"])])


def test_with_the_gyro_streamed_speeds_are_the_axles_channels_within_3_percent():
    """Without GNSS, samples that carry the gyro's angular velocity give the live crossings the
    offline survey's speed from the two axles' channels (within 3 % of the truth), not the
    four impacts' timing (median 3.3 %, largest 36 % offline)."""
    drive = gyro_drive()
    # Measured: largest 1.3 %, median 0.25 % (the impacts' timing on the same drive: 2.4-3.1
    # %, median 2.6 %).
    with_gyro = speed_errors(drive, streamed(drive, drive.angular_velocity))
    assert with_gyro.max() <= 0.03 and np.median(with_gyro) <= 0.01


@pytest.mark.slow
def test_a_gyro_missing_from_some_samples_is_no_gyro():
    """A stream whose samples lack the angular velocity here and there (NaN rows) takes the
    four impacts' timing, exactly as one without any."""
    drive = gyro_drive()
    partial = drive.angular_velocity.copy()
    partial[::7] = np.nan
    timing = streamed(drive, None)
    assert [c["speed_mps"] for c in streamed(drive, partial)] == [c["speed_mps"] for c in timing]
    assert np.median(speed_errors(drive, timing)) > 0.015


def test_speeds_that_are_not_finite_or_are_negative_are_left_out():
    """A TwistStamped topic's bad speeds (a receiver without a velocity solution sends NaN)
    give nothing: the fixes' stamps read no speed from them, and the stream keeps the rest."""
    stream = CrossingStream(VEHICLE)
    stream.add_speeds([3, 1, 2, 4], [np.nan, 5.0, -1.0, np.inf])
    assert stream._speed_ns.tolist() == [1] and stream._speed_mps.tolist() == [5.0]
    stream.add_speeds(np.array([0], dtype=np.int64), [4.0])
    assert stream._speed_ns.tolist() == [0, 1] and stream._speed_mps.tolist() == [4.0, 5.0]

"""Survey a drive: every hump crossing in an IMU recording found, timed, rated and typed.

Pure functions, SI units, no ROS.  ``humps_sim/doc/survey.md`` describes the
method and its measured accuracy.  The steps:

1. **Grid**: the samples onto a uniform grid (linear; the rate from the
   stamps, snapped to whole hertz).  Stamps delivered in batches (several rows
   stamped alike) are first re-timed evenly between the batches' stamps
   (``core.batched_stamps``), or refused where they are too irregular for it.
2. **Mounting** (:func:`estimate_mounting`): "up" is the mean specific force
   (gravity; the car's own accelerations average out over a drive); the
   forward axis is the horizontal direction along which the slow
   acceleration follows the GNSS speed's derivative (or, without GNSS, the
   principal horizontal axis: its sign then stays unknown).  A device that
   turned or slid is refused (:func:`check_attitude`; the vertical would mix
   with the car's longitudinal accelerations), told from a hill: a road's
   grade turns the gravity direction about the car's lateral axis only,
   within a street's grades, and slowly.  A single vertical axis (the phone
   data sets) is taken as it is.
3. **Detection** (:func:`detect_events`): the vertical acceleration without
   gravity is split into a body band (moving averages: about 0.5-4 Hz, what
   a hump's length excites) and the rest (the wheels' impacts).  Its
   envelope (0.25 s running r.m.s. of the band above 0.5 Hz) is compared
   with the road's background: a low quantile of the envelope over 20 s
   around each sample (a hump is a small part of that stretch, so it does
   not raise its own floor).  An event is where the envelope exceeds
   ``THRESHOLD_FACTOR`` times the background (and ``MIN_LEVEL_MPS2``);
   stretches less than the longest axle delay apart are one event (front
   and rear axle).  With a GNSS speed, the body's heave along the road
   (:func:`heave_in_distance`: the vertical over the speed squared on a
   distance grid, integrated twice) finds the slow crossings whose body-band
   signal the road's hides: there the body follows the road, and a hump's
   rise of centimetres stands far out of a rough road's millimetres.
4. **Classification** (:func:`classify`): a raised crossing (hump, table,
   bump) moves the body: its body-band peak stands out of the body band's
   own background, and the body's largest upward velocity comes before its
   largest downward one (each axle lifts the body, then drops it), over the
   event from a second before it (a slow crossing's event may start at the
   rear axle's climb); the lift is also measured against the road's own
   velocity background.  A pothole drops the body first.  A drive shorter
   than the background's stretch has no such background, and there the
   body's first large excursion gives the sign.
   Anything else that triggers (a joint or a cover: wheel impacts without
   body motion) is another short event.  Where the rate carries the
   wheels' impacts (above 5 Hz), the delay between the front and the rear
   axle is the lag of the impacts' envelope autocorrelation within the event.
   A hand-cut window around one event (the phone data sets) is decided as a
   whole instead (:func:`classify_window`).
5. **Speed**: the GNSS speed at the crossing, fitted through the fixes
   around it with the IMU's forward acceleration (:func:`gnss_speed_at`), or
   the vehicle's wheelbase over the axle delay: with a gyro, the delay of the
   rear suspension's force behind the front one's (:func:`axle_channels`, the
   body's heave and pitch split by the vehicle's mass and inertia; the rear
   wheels meet the same road a wheelbase later), else the four wheel
   impacts' timing (:func:`impact_timing`).
6. **Figures** (:func:`crossing_figures`): ISO 2631-1 on the vertical axis
   over the crossing (from 0.5 s before the event to 1 s after it): the Wk
   weighted r.m.s., VDV, MTVV (1 s running r.m.s.), the unweighted peak,
   and the comfort class of Annex C from the MTVV (the running r.m.s. is an
   r.m.s. level, and unlike the window's r.m.s. it does not depend on where
   the window is cut).  The band the rate carries is stated with every
   figure; below ``MIN_WEIGHTED_RATE_HZ`` the Wk figures are not given
   (their 4-8 Hz peak would be missing).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from . import batched_stamps, iso2631
from .errors import HumpsError
from .iso2631_limits import comfort_reaction

MOVED_DEG = 10.0
"""Largest turn of a 30 s block's gravity direction from the drive's about the car's forward
axis [deg]: a grade does not turn it so; crossfall, banking and a half-minute's cornering
stay within it."""
MAX_GRADE_DEG = 11.3
"""Largest turn of a 30 s block's gravity direction from the drive's about the car's lateral
axis [deg]: a 20 % grade relative to the drive's mean.  City streets are built to 8-15 %
at most, the steepest public streets (20-35 %) are few and short; the São Paulo drives
reach 10.7 deg."""
MOVED_BLOCK_S = 30.0
STEP_S = 2.0
"""With a gyro: the device's turn is measured from the mean angle over this long centred this
long before a sample to the same centred this long after it (4 s apart) [s]."""
STEP_DEG = 8.0
"""... and a turn about the car's horizontal axes larger than this is a move [deg]: the
car's own pitch and roll change less within 4 s (a braking's dive about 1 deg, a hump's
pitch about 2 deg and back, a crest of a 30 km/h street a few deg; at most 1.3 deg on the
simulated drives)."""
GRADE_FOLLOW_DEG = 3.0
"""Where a 30 s block's grade differs from the drive's by more than this [deg], gravity's
part along the car's vertical follows the grade (below it, that part changes by less than
0.014 m/s^2, the sensor's noise)."""
BODY_FAST_S = 0.1
"""Moving average that keeps the body band (its first null at 10 Hz, -3 dB near 4.4 Hz)."""
BODY_SLOW_S = 1.0
"""Moving average subtracted to remove what is slower than the body modes (0.5 Hz and less)."""
ENVELOPE_S = 0.25
"""Running r.m.s. of the envelope [s]."""
ENVELOPE_MIN_SAMPLES = 4
"""... over at least this many samples: at 10 Hz 0.25 s is two or three, an r.m.s. so
variable that a class C road's envelope crosses the threshold every second or two and the
events merge over tens of seconds."""
BACKGROUND_S = 20.0
"""Stretch of road the background is taken over [s]."""
BACKGROUND_QUANTILE = 0.3
"""The background is this quantile of the envelope over the stretch: below the median, so a
few events in the stretch do not raise it."""
THRESHOLD_FACTOR = 2.5
"""An event's envelope exceeds the background by this factor."""
MIN_LEVEL_MPS2 = 0.12
"""... and this level [m/s^2] (a glass-smooth road's background is the sensor's noise)."""
BODY_FACTOR = 3.0
"""A raised crossing's body-band peak exceeds the body band's background by this factor."""
MIN_BODY_MPS2 = 0.35
"""... and this level [m/s^2]."""
MIN_LIFT_MPS = 0.12
"""A raised crossing lifts the body: its vertical velocity over the event peaks above this
[m/s] (measured on simulated drives: 0.19-0.53 m/s over the standard humps at 10-50 km/h,
0.04-0.08 m/s over potholes and joints)."""
FIRST_FRACTION = 0.35
"""The first excursion of the body's velocity larger than this fraction of its largest one
marks the onset, and gives the sign in a recording too short for a road background: over a
hump the body rises first, then comes down harder (the rear axle's descent adds to the
front's), so the largest excursion is often the downward one."""
VELOCITY_RMS_S = 1.0
"""Running r.m.s. of the body's velocity whose median over the stretch is the road's velocity
background [s]."""
FIRST_NOISE_FACTOR = 4.0
"""The onset's excursion also exceeds this many times the road's velocity background (its
r.m.s.): on a rough road the road's own excursions before a hump are larger than a fraction
of the hump's (measured on class C at 100 Hz: the humps' velocity peaks 4.5-15 times the
background, the road's own excursions up to about 3 times)."""
LIFT_NOISE_FACTOR = 4.0
"""A raised crossing's velocity peak exceeds this many times the road's velocity background:
a pothole on a rough road, its own lift small, took the road's for its own."""
MAX_AXLE_DELAY_S = 1.3
"""The longest front-to-rear axle delay looked for: 3.2 m at 9 km/h."""
MIN_AXLE_DELAY_S = 0.08
"""The shortest: 2.2 m at 100 km/h."""
MERGE_S = 2.0
"""Active stretches less than this apart are one event: a 9 m table at 10 km/h is quiet for
1.7 s between the rear axle's climb and the front axle's descent."""
CLASSIFY_LEAD_S = 1.0
"""The classification's window starts this long before the event [s]: the event may start at
the rear axle's climb, the front axle's having stayed under the threshold (a slow crossing
on a rough road), and the front axle's climb gives the sign."""
ONSET_LEAD_S = 0.5
"""The onset of an event other than a drive's raised crossing, and the sign in a recording
too short for a road background, are looked for from this long before the event [s] (the
longer window's first part holds the road before the crossing)."""
UP_NOISE_FACTOR = 2.0
"""A raised crossing's largest upward velocity exceeds this many times the road's velocity
background: a road excursion before a pothole, smaller, does not make it a rise (chosen
among 0, 2, 3 and 4 on three seeded drives: 3 and 4 lose humps at 10 Hz and on class C)."""
BASELINE_S = 1.0
"""The level before an event, its first excursion measured from: the median over this long
before it [s] (a causal baseline: a centred high-pass would put a lobe of the opposite sign
before every pulse)."""
HEAVE_SPACING_M = 0.05
"""The distance grid the body's heave is followed on [m]."""
HEAVE_SMOOTH_M = 1.0
"""The heave's moving average [m]: shorter than any hump."""
HEAVE_SLOW_M = (8.0, 15.0)
"""... minus each of these [m]: the road's long waves and the double integral's drift.  A hump
and a wheelbase are 5-12 m: the 15 m band keeps a table's or a 9 m flat-top's plateau with the
wheelbase, the 8 m band takes more of the road's long waves from under a 3.7-4.3 m hump.  The
heave is the larger of the two, each against its own background (class C, humps laid, seeds
3-9 at 10 Hz: 23 of 140 humps under 5.5 with the 15 m band alone, 4 with both; the road's
3 s stretches above 5.5: none and 1 of 182; the 8 m band alone loses the flat-tops)."""
HEAVE_SLOPE_HIGHPASS_M = 20.0
"""The road slope's drift removed over this distance before the second integral [m]."""
HEAVE_BACKGROUND_M = 300.0
"""The road's heave background: the median of its magnitude over this distance [m]."""
HEAVE_FACTOR = 5.5
"""A slow crossing's heave exceeds this many times the road's background."""
HEAVE_RAISED_FACTOR = 4.4
"""... and any raised crossing this many (where the drive has a GNSS speed): a pothole, a
joint or a road excursion that lifts the body's velocity first does not raise the road under
it (measured on seeds 3-5 of the test route on class C, both hump surfaces, 10-100 Hz: humps
4.5 and more, potholes, joints and hard brakings up to 4.3: between the two.  4.0 found one
more hump on seeds 3-9, and took a class B pothole at 10 Hz, heave 4.3, for a hump)."""
HEAVE_MIN_SPEED_MPS = 1.0
"""The speed a stop is counted at in the curvature (acceleration / speed^2)."""
HEAVE_HARD_BRAKING_MPS2 = 3.0
"""Without a gyro, the heave is not read where the car's longitudinal acceleration (its 1 s
average) exceeds this [m/s^2], nor within ``HEAVE_BRAKING_MARGIN_S`` of it: a hard braking
dives the body, which tilts the vertical towards the deceleration, and the sag that puts into
the vertical (a tenth of a m/s^2 for a second or two at 6 m/s^2) rises in the heave as a
hump's crest would.  With a gyro the dive is taken out.  A driver slowing for a hump brakes
at 1-2 m/s^2."""
HEAVE_BRAKING_MARGIN_S = 2.0
"""[s]: the dive's sag and the heave's smoothing over 15 m outlast the braking itself."""
FAST_SPEED_MPS = 40.0 / 3.6
FAST_ENVELOPE_FACTOR = 3.7
"""At a GNSS speed of ``FAST_SPEED_MPS`` and more, at ``WHEEL_BAND_MIN_RATE_HZ`` and more, a
raised crossing's envelope exceeds this many times its background: the heave, which finds the
slow crossings whose body-band signal the road hides, is not enough there, since a hump
crossed that fast shakes the body far above the road.  Measured on the test route (class B
and C, both hump surfaces, 100 and 50 Hz) at 40-50 km/h: seeds 3-9 (where it was chosen,
between the two) the humps 4.3 and more, 12 of the 13 road excursions the heave took for
humps 2.5-3.1; seeds 10-18 the humps 4.2 and more, 3 of those 4 excursions 2.6.  At 10 Hz the
envelope's four samples vary more (humps down to 2.9), so it is not applied there."""
WHEEL_BAND_MIN_RATE_HZ = 20.0
"""Below this rate the wheels' impacts (above 5 Hz) are not in the data: no axle delay."""
MIN_WEIGHTED_RATE_HZ = 20.0
"""Below this rate the Wk figures are not given: the band would end below 9 Hz and miss
Wk's 4-8 Hz peak, so they would not even be useful lower bounds."""
PRE_S = 0.5
POST_S = 1.0
"""The figures' window: from PRE_S before the event to POST_S after it [s]."""
WINDOW_FLOOR_QUANTILE = 0.2
"""A window's own background: this quantile of its envelope (the event fills much of it)."""
WINDOW_EVENT_S = 1.5
"""The strongest event's share of a window's body-band energy is counted over this long."""
WINDOW_PEAK_TO_FLOOR = 3.0
"""A window's strongest event exceeds its floor by this factor, or nothing stands out."""
WINDOW_MIN_ENERGY_SHARE = 0.7
"""... and holds this share of the window's body-band energy (measured on the real windows:
5 % of the regular-road windows above 0.71, the bumps' median 0.88-0.94)."""
WINDOW_MIN_LIFT_MPS = 0.08
"""A window's raised crossing lifts the body at least this fast [m/s] (metal bumps: 0.10 m/s
and more in 95 % of the real windows)."""
WINDOW_MIN_BODY_MPS2 = 1.0
"""... and its body band peaks above this [m/s^2] (a raised crossing or a pothole)."""
WINDOW_IMPACT_RMS_S = 0.1
"""A window's wheel impacts: the peaks of the 0.1 s running r.m.s. of the vertical above the
body's slow band (the 1 s average taken off: body and wheels together) [s]."""
WINDOW_MIN_AXLE_DELAY_S = 0.4
"""The two axles' impacts of a short bump are at least this far apart [s] (a 2.5-3 m wheelbase
at up to 22-27 km/h; closer peaks are one wheel's entry and exit of a hole, or the body's
rebound); at most ``MAX_AXLE_DELAY_S`` (the slowest crossings)."""
WINDOW_IMPACT_HALF_S = 0.25
"""An impact's sign is read within this long either side of its peak [s]."""
WINDOW_IMPACT_FRACTION = 0.3
"""... from its first excursion larger than this fraction of the impact's largest: a wheel
striking a ridge is pushed up first, one dropping into a hole falls first."""
WINDOW_MIN_PAIR_SHARE = 0.9
"""A short bump's two impacts, from ``WINDOW_EVENT_S`` / 2 before the first to as long after
the second, hold this share of the window's body-band energy (measured on the real windows:
all the bump windows above 0.9, their median 0.99; the regular road's median 0.58, one window
in 100 above 0.9)."""
DEFAULT_WHEELBASE_M = 2.7
AXLE_WINDOW_LEAD_S = 0.1
AXLE_WINDOW_S = 0.6
"""The stretch matched between the two axles' channels: from ``AXLE_WINDOW_LEAD_S`` before
the onset to ``AXLE_WINDOW_S`` after it [s] (the front axle's climb and, but for the slowest
crossings, its descent; the car keeps its speed while the front axle is on the hump, and
speeds up after it, where a longer stretch would shorten the delay)."""
AXLE_MIN_SCORE = 0.3
"""The two axles' channels must correlate at least this much at the delay for a speed."""
AXLE_SMOOTH_S = 0.05
"""The axles' channels are smoothed over this [s]: the differentiated gyro's noise is white,
the road's part of the channels mostly under 10 Hz."""
ALIAS_PEAK_RATIO = 0.9
ALIAS_SELF_SCORE = 0.5
"""An earlier delay whose correlation is within ``ALIAS_PEAK_RATIO`` of the best is taken
where the stretch's own channel matches itself at least ``ALIAS_SELF_SCORE`` at the gap
between the two (0.9 to 1.35 times it: the axle's own descent, the car speeding up after the
front axle leaves the hump)."""
SPEED_FIT_HALF_S = 3.0
"""The GNSS speed at a crossing is fitted over the fixes this long either side of it [s]: the
forward acceleration's integral through them, its offset and bias free (1 Hz fixes: about 6)."""
PITCH_HIGHPASS_S = 10.0
"""The body's pitch from the gyro, its slower part (the gyro's drift; a grade, which the fit's
bias takes) removed by a moving average this long [s]."""
KINDS = ("raised_crossing", "pothole", "other")


class SurveyError(HumpsError, ValueError):
    """A drive that cannot be surveyed: the message says why, in one line."""


@dataclass
class Recording:
    """One drive: IMU samples (gravity included) and, where recorded, GNSS.

    ``time_s`` [s] of the IMU samples and ``gnss_time_s`` on one time base;
    ``acceleration`` (n, 3) [m/s^2] in the device's axes, or (n, 1) for a
    recording of the vertical axis only; GNSS ``speed_mps`` may be all NaN
    (a receiver that gives positions only).
    """

    time_s: np.ndarray
    acceleration: np.ndarray
    angular_velocity: np.ndarray | None = None
    gnss_time_s: np.ndarray | None = None
    latitude_deg: np.ndarray | None = None
    longitude_deg: np.ndarray | None = None
    speed_mps: np.ndarray | None = None
    label: str = ""
    retimed_note: str | None = None   # the reader's note where it re-timed batched stamps

    @property
    def has_gnss(self) -> bool:
        return self.gnss_time_s is not None and len(self.gnss_time_s) >= 2


@dataclass
class Mounting:
    up: np.ndarray                  # unit vector in the device's axes
    forward: np.ndarray | None      # unit vector, or None (vertical axis only)
    gravity_mps2: float             # the data's own gravity level (calibration offset included)
    forward_source: str             # "gnss", "principal_axis" (sign unknown) or "none"
    forward_correlation: float | None = None
    rotation_rpy_deg: tuple | None = None   # device -> car, as --rotation takes it
    grade_range_deg: tuple | None = None    # 30 s blocks' pitch from the drive's up [deg]
    block_grade_deg: np.ndarray | None = field(default=None, repr=False)   # each block's

    def to_dict(self) -> dict:
        return {"up": [float(v) for v in self.up],
                "forward": None if self.forward is None else [float(v) for v in self.forward],
                "gravity_mps2": self.gravity_mps2, "forward_source": self.forward_source,
                "forward_correlation": self.forward_correlation,
                "rotation_rpy_deg": self.rotation_rpy_deg,
                "grade_range_deg": self.grade_range_deg}


@dataclass
class Event:
    start: int          # first sample of the event (grid index)
    end: int            # last
    peak_envelope_mps2: float
    threshold_mps2: float
    background_mps2: float
    starts_by_heave: bool = False   # its first active sample is the heave's, not the envelope's


@dataclass
class SurveyResult:
    crossings: list
    mounting: Mounting
    sample_rate_hz: float
    duration_s: float
    band: dict
    notes: list = field(default_factory=list)
    background_mps2: float = float("nan")
    peak_envelope_mps2: float = float("nan")

    def by_kind(self, kind: str) -> list:
        return [c for c in self.crossings if c["kind"] == kind]


# --------------------------------------------------------------------------- helpers

def moving_average(x: np.ndarray, n: int) -> np.ndarray:
    """Centred moving average over ``n`` samples (edges: the signal's end values held)."""
    n = max(int(n), 1)
    if n == 1:
        return np.asarray(x, dtype=float)
    x = np.asarray(x, dtype=float)
    left, right = n // 2, n - 1 - n // 2
    padded = np.concatenate([np.full(left, x[0]), x, np.full(right, x[-1])])
    c = np.concatenate([[0.0], np.cumsum(padded)])
    return (c[n:] - c[:-n]) / n


def _rolling_quantile(x: np.ndarray, rate_hz: float, span_s: float, q: float,
                      mirror: bool = False) -> np.ndarray:
    """The ``q`` quantile of ``x`` over ``span_s`` around each sample, vectorised by blocks:
    quantiles of blocks of span / 4, then the median of the four or five blocks around.
    At the ends the blocks are padded with the end block, or (``mirror``) with the blocks
    next to it."""
    n = x.size
    block = max(int(span_s * rate_hz / 4), 1)
    if n <= 4 * block:
        return np.full(n, float(np.quantile(x, q)))
    m = n // block
    blocks = np.quantile(x[:m * block].reshape(m, block), q, axis=1)
    if n > m * block:
        blocks = np.append(blocks, np.quantile(x[m * block:], q))
    if mirror and blocks.size >= 3:
        padded = np.concatenate([blocks[2:0:-1], blocks, blocks[-2:-4:-1]])
    else:
        padded = np.concatenate([np.full(2, blocks[0]), blocks, np.full(2, blocks[-1])])
    windows = np.lib.stride_tricks.sliding_window_view(padded, 5)
    smooth = np.median(windows, axis=1)
    centres = (np.arange(blocks.size) + 0.5) * block
    return np.interp(np.arange(n), centres, smooth)


def uniform_grid(time_s: np.ndarray, values: np.ndarray, rate_hz: float | None = None):
    """Samples onto t0 + k / rate: the rate from the stamps (snapped to whole hertz)."""
    t = np.asarray(time_s, dtype=float)
    if t.size < 10:
        raise SurveyError(f"only {t.size} IMU samples: nothing to survey")
    if np.any(np.diff(t) <= 0.0):
        order = np.argsort(t, kind="stable")
        t, values = t[order], values[order]
        keep = np.concatenate([[True], np.diff(t) > 0.0])
        t, values = t[keep], values[keep]
    if rate_hz is None:
        dt = float(np.median(np.diff(t)))
        rate_hz = 1.0 / dt
        if abs(rate_hz - round(rate_hz)) <= 0.005 * rate_hz and round(rate_hz) >= 1:
            rate_hz = float(round(rate_hz))
    n = int(math.floor((t[-1] - t[0]) * rate_hz + 1e-9)) + 1
    grid = t[0] + np.arange(n) / rate_hz
    values = np.asarray(values, dtype=float).reshape(t.size, -1)
    out = np.empty((n, values.shape[1]))
    for k in range(values.shape[1]):
        out[:, k] = np.interp(grid, t, values[:, k])
    return grid, out, float(rate_hz)


def _rpy_from_matrix(r: np.ndarray) -> tuple:
    # R = Rz(yaw) Ry(pitch) Rx(roll) (core.imu_stream.rpy_matrix's convention).
    pitch = math.asin(max(-1.0, min(1.0, -r[2, 0])))
    roll = math.atan2(r[2, 1], r[2, 2])
    yaw = math.atan2(r[1, 0], r[0, 0])
    return tuple(round(math.degrees(a), 3) for a in (roll, pitch, yaw))


# --------------------------------------------------------------------------- mounting

def estimate_mounting(time_s: np.ndarray, acceleration: np.ndarray, rate_hz: float,
                      gnss_time_s=None, gnss_speed_mps=None,
                      angular_velocity: np.ndarray | None = None) -> Mounting:
    """The device's up and forward axes (see the module docstring); SurveyError when the
    device moved during the drive (:func:`check_attitude`), ``angular_velocity`` (on the
    same grid) showing a turn of the device the accelerations alone cannot."""
    acc = np.asarray(acceleration, dtype=float)
    if acc.shape[1] == 1:
        level = float(np.median(acc[:, 0]))
        sign = 1.0 if level >= 0.0 else -1.0
        return Mounting(np.array([sign]), None, abs(level), "none")
    mean = acc.mean(axis=0)
    g = float(np.linalg.norm(mean))
    if not g > 0.0:
        raise SurveyError("the mean acceleration is zero: no gravity in the data (a survey "
                          "needs it to find the vertical)")
    up = mean / g
    horizontal = acc - np.outer(acc @ up, up)
    slow = np.stack([moving_average(horizontal[:, k], int(rate_hz)) for k in range(3)], axis=1)
    forward, source, corr, a = None, "principal_axis", None, None
    if gnss_time_s is not None and gnss_speed_mps is not None:
        tg = np.asarray(gnss_time_s, dtype=float)
        vg = np.asarray(gnss_speed_mps, dtype=float)
        ok = np.isfinite(vg)
        if ok.sum() >= 10:
            tg, vg = tg[ok], vg[ok]
            a_gnss = np.gradient(vg, tg)
            a = np.interp(time_s, tg, a_gnss)
            a = moving_average(a, int(rate_hz))
            denominator = float(a @ a)
            if denominator > 0.0:
                f = slow.T @ a / denominator
                norm = float(np.linalg.norm(f))
                if norm > 0.0:
                    f = f / norm
                    proj = slow @ f
                    sa, sp = float(np.std(a)), float(np.std(proj))
                    corr = float(np.mean((a - a.mean()) * (proj - proj.mean())) / (sa * sp)) \
                        if sa > 0 and sp > 0 else 0.0
                    if corr > 0.3:
                        forward, source = f, "gnss"
    if forward is None:
        cov = slow.T @ slow
        w, v = np.linalg.eigh(cov)
        forward = v[:, -1]
        source = "principal_axis"
    forward = forward - (forward @ up) * up
    forward = forward / np.linalg.norm(forward)
    left = np.cross(up, forward)
    rotation = np.vstack([forward, left, up])      # car = rotation @ device
    mounting = Mounting(up, forward, g, source, corr, _rpy_from_matrix(rotation))
    # The car's own longitudinal acceleration (the GNSS speed's derivative), where the
    # forward axis's sign is known: what is left of the forward specific force is the grade.
    check_attitude(mounting, time_s, acc, rate_hz, angular_velocity,
                   a if source == "gnss" else None)
    return mounting


def _block_attitude(acc_car: np.ndarray, rate_hz: float, block_s: float,
                    longitudinal: np.ndarray | None = None):
    """(pitch, roll) [deg] of each ``block_s`` block's median specific force in the car's
    axes: its turn from the drive's up about the lateral axis (towards forward) and about
    the forward axis (towards left); ``longitudinal`` [m/s^2], the car's own acceleration,
    taken out of the forward component first."""
    block = int(block_s * rate_hz)
    if longitudinal is not None:
        acc_car = acc_car.copy()
        acc_car[:, 0] -= longitudinal
    m = acc_car.shape[0] // block
    medians = np.median(acc_car[:m * block].reshape(m, block, 3), axis=1)
    return (np.degrees(np.arctan2(medians[:, 0], medians[:, 2])),
            np.degrees(np.arctan2(medians[:, 1], medians[:, 2])))


def check_attitude(mounting: Mounting, time_s: np.ndarray, acc: np.ndarray, rate_hz: float,
                   angular_velocity: np.ndarray | None = None,
                   longitudinal: np.ndarray | None = None) -> None:
    """SurveyError when the device moved during the drive; sets the mounting's grade.

    In the car's axes (the drive's mean up, the forward axis found) the median specific
    force of every 30 s block is turned from the drive's up by a pitch (about the car's
    lateral axis) and a roll (about its forward axis).  A road's grade turns gravity about
    the lateral axis only: a pitch within ``MAX_GRADE_DEG`` of the drive's mean is a hill
    (its 30 s median leaves the car's own braking and speeding up out, which last seconds).
    A roll beyond ``MOVED_DEG`` is no grade: the device turned (a road's crossfall and
    banking, and a half-minute's cornering, stay within it: 9.4 deg at most over the 17
    São Paulo drives).  With a gyro, a turn of the device about the car's horizontal axes
    of more than ``STEP_DEG`` within ``STEP_S`` is a move whatever the axis (the car's own
    attitude changes less in that time: a hump's or a braking's pitch, a crest's change of
    grade); without one, a turn about the lateral axis within the grade's bound cannot be
    told from a hill."""
    block = int(MOVED_BLOCK_S * rate_hz)
    forward, up = mounting.forward, mounting.up
    left = np.cross(up, forward)
    to_car = np.vstack([forward, left, up])
    if acc.shape[0] >= 2 * block:
        pitch, roll = _block_attitude(acc @ to_car.T, rate_hz, MOVED_BLOCK_S, longitudinal)
        mounting.grade_range_deg = (float(pitch.min()), float(pitch.max()))
        mounting.block_grade_deg = pitch

        def where(k):
            t = float(time_s[k * block] - time_s[0])
            return f"{t:.0f}-{t + MOVED_BLOCK_S:.0f} s"

        worst = int(np.argmax(np.abs(roll)))
        if abs(roll[worst]) > MOVED_DEG:
            raise SurveyError(
                f"the device moved during the drive: its gravity direction over "
                f"{where(worst)} is turned {abs(roll[worst]):.1f} deg about the car's forward "
                f"axis from the drive's (allowed {MOVED_DEG:g} deg; a road's grade turns it "
                "about the lateral axis only); survey the parts before and after the move "
                "separately")
        worst = int(np.argmax(np.abs(pitch)))
        if abs(pitch[worst]) > MAX_GRADE_DEG:
            raise SurveyError(
                f"the device moved during the drive: its gravity direction over "
                f"{where(worst)} is turned {abs(pitch[worst]):.1f} deg about the car's "
                f"lateral axis from the drive's, more than a road's grade gives (allowed "
                f"{MAX_GRADE_DEG:g} deg, a {100 * math.tan(math.radians(MAX_GRADE_DEG)):.0f} % "
                "grade); survey the parts before and after the move separately")
    if angular_velocity is None or angular_velocity.shape[0] != acc.shape[0]:
        return
    # The gyro's turn about the car's forward and lateral axes, its bias (the median rate)
    # removed: the change of its STEP_S mean from STEP_S before each sample to STEP_S after.
    rates = (np.asarray(angular_velocity, dtype=float) @ to_car.T)[:, :2]
    rates = rates - np.median(rates, axis=0)
    angle = np.degrees(np.cumsum(rates, axis=0) / rate_hz)
    n = int(round(STEP_S * rate_hz))
    if angle.shape[0] <= 2 * n + 1:
        return
    before = np.stack([moving_average(angle[:, k], n) for k in range(2)], axis=1)
    change = np.hypot(*(before[2 * n:] - before[:-2 * n]).T)
    worst = int(np.argmax(change))
    if change[worst] > STEP_DEG:
        t = float(time_s[worst + n] - time_s[0])
        raise SurveyError(
            f"the device moved during the drive: its gyro shows it turned {change[worst]:.1f} "
            f"deg about the car's horizontal axes within {2 * STEP_S:g} s at {t:.1f} s "
            f"(allowed {STEP_DEG:g} deg: more than the car's own pitch and roll change in that "
            "time); survey the parts before and after the move separately")


def follows_grade(mounting: Mounting) -> bool:
    """Whether the vertical follows the road's grade: the grade varies by more than
    ``GRADE_FOLLOW_DEG`` and the forward axis is the GNSS's (its sign known, so that the
    car's own acceleration is taken out of the blocks' pitch; without it the pitch of a
    flat drive's blocks reaches 5 deg from the driver's slowing and speeding up alone)."""
    return (mounting.forward_source == "gnss" and mounting.block_grade_deg is not None
            and max(map(abs, mounting.grade_range_deg)) > GRADE_FOLLOW_DEG)


def vertical_acceleration(values: np.ndarray, mounting: Mounting, rate_hz: float):
    """The car's vertical acceleration without gravity [m/s^2], along the drive's up.

    The device is fixed in the car, so the car's vertical axis is fixed in the device's
    axes whatever the road's grade: what a grade changes is gravity's part along it, g cos
    of the grade.  Where the vertical follows the grade (:func:`follows_grade`) that part
    is taken out at each 30 s block's grade, linear between the blocks' middles; turning
    the axis with gravity instead would take the car's braking into the vertical (a sixth
    of it at 10 deg)."""
    vertical = values @ mounting.up - mounting.gravity_mps2
    if not follows_grade(mounting):
        return vertical
    pitch = mounting.block_grade_deg
    block = int(MOVED_BLOCK_S * rate_hz)
    centres = (np.arange(pitch.size) + 0.5) * block
    theta = np.radians(np.interp(np.arange(values.shape[0]), centres, pitch))
    return vertical + mounting.gravity_mps2 * (1.0 - np.cos(theta))


# --------------------------------------------------------------------------- detection

@dataclass
class Signals:
    vertical: np.ndarray      # gravity removed [m/s^2]
    above: np.ndarray         # above ~0.5 Hz
    body: np.ndarray          # the body band, ~0.5-4 Hz
    smooth: np.ndarray        # the vertical below ~4 Hz, its slow part kept
    wheels: np.ndarray        # above the body band
    envelope: np.ndarray
    background: np.ndarray
    body_background: np.ndarray
    rate_hz: float
    velocity: np.ndarray | None = None             # the body band integrated [m/s]
    velocity_background: np.ndarray | None = None  # the road's r.m.s. of it [m/s]


def envelope_samples(rate_hz: float) -> int:
    """The envelope's running r.m.s. window in samples."""
    return max(int(round(ENVELOPE_S * rate_hz)), ENVELOPE_MIN_SAMPLES)


def signals(vertical: np.ndarray, rate_hz: float) -> Signals:
    """The bands, envelope and backgrounds of the vertical (module docstring, step 3)."""
    slow = moving_average(vertical, int(round(BODY_SLOW_S * rate_hz)))
    above = vertical - slow
    smooth = moving_average(vertical, int(round(BODY_FAST_S * rate_hz)))
    body = smooth - slow
    wheels = above - body
    # The envelope is the body band's: a hump moves the body, and the road's roughness,
    # broadband, puts most of its energy into the wheels' band above it.
    envelope = np.sqrt(np.maximum(moving_average(body * body,
                                                 envelope_samples(rate_hz)), 0.0))
    background = _rolling_quantile(envelope, rate_hz, BACKGROUND_S, BACKGROUND_QUANTILE)
    # The body's vertical velocity in the body band: the same difference of moving averages
    # taken of the vertical's integral, a finite filter of the signal (no drift, and no
    # offset from the recording's first samples, which the integral of the band would carry
    # to its end).  Its road background is the median of its running r.m.s. over the stretch.
    integral = np.cumsum(vertical - float(np.median(vertical))) / rate_hz
    velocity = (moving_average(integral, int(round(BODY_FAST_S * rate_hz)))
                - moving_average(integral, int(round(BODY_SLOW_S * rate_hz))))
    velocity_rms = np.sqrt(np.maximum(moving_average(velocity * velocity,
                                                     int(round(VELOCITY_RMS_S * rate_hz))),
                                      0.0))
    if vertical.size >= BACKGROUND_S * rate_hz:
        # Mirrored at the ends: an event near the end of a stream's buffer counts once in its
        # own background, not in every block the padding would repeat it into.
        velocity_background = _rolling_quantile(velocity_rms, rate_hz, BACKGROUND_S, 0.5,
                                                mirror=True)
    else:
        # Less road than one background stretch (a window cut around one event): the event
        # is much of it, so its median is the event's, not the road's; no such criterion.
        velocity_background = np.zeros(vertical.size)
    return Signals(vertical, above, body, smooth, wheels, envelope, background, background,
                   rate_hz, velocity, velocity_background)


def heave_in_distance(vertical: np.ndarray, rate_hz: float, grid_time_s: np.ndarray,
                      gnss_time_s, speed_mps) -> np.ndarray | None:
    """The body's heave followed along the road, against the road's own, on the time grid
    (None without a GNSS speed).

    Driven slowly over a hump the body follows the road: its acceleration is the speed
    squared times the road's curvature under the axles.  The vertical divided by the speed
    squared, on a distance grid, integrated twice, is the road's height as the body saw it,
    whatever the speed; a hump is a rise of several centimetres over its length and the
    wheelbase, where a class C road's heights over 2-15 m are a few millimetres.  In time
    the same crossing at 10 km/h is a body-band signal no larger than the road's."""
    if gnss_time_s is None or speed_mps is None:
        return None
    tg = np.asarray(gnss_time_s, dtype=float)
    vg = np.asarray(speed_mps, dtype=float)
    ok = np.isfinite(vg)
    if ok.sum() < 2:
        return None
    speed = np.maximum(np.interp(grid_time_s, tg[ok], vg[ok]), HEAVE_MIN_SPEED_MPS)
    distance = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]))]) / rate_hz
    if distance[-1] < 2.0 * HEAVE_BACKGROUND_M:
        return None
    a = moving_average(vertical - float(np.median(vertical)), int(round(BODY_FAST_S * rate_hz)))
    ds = HEAVE_SPACING_M
    along = np.arange(0.0, distance[-1], ds)
    curvature = np.interp(along, distance, a / speed ** 2)
    slope = np.cumsum(curvature) * ds
    slope -= moving_average(slope, int(round(HEAVE_SLOPE_HIGHPASS_M / ds)))
    height = np.cumsum(slope) * ds
    smooth = moving_average(height, int(round(HEAVE_SMOOTH_M / ds)))
    relative = None
    for slow_m in HEAVE_SLOW_M:
        # Each band against its own background: a hump stands out most in the band that
        # matches its length with the wheelbase.
        heave = smooth - moving_average(height, int(round(slow_m / ds)))
        background = _rolling_quantile(np.abs(heave), 1.0 / ds, HEAVE_BACKGROUND_M, 0.5)
        band = heave / np.maximum(background, 1e-6)
        relative = band if relative is None else np.maximum(relative, band)
    return np.interp(distance, along, relative)


def _heave_rise(heave: np.ndarray, event: Event, rate_hz: float) -> int:
    """Where the heave last rose above half its factor before its peak within ``event``
    (looked for from ``MAX_AXLE_DELAY_S`` before the event)."""
    s = max(event.start - int(round(MAX_AXLE_DELAY_S * rate_hz)), 0)
    segment = np.nan_to_num(heave[s:event.end + 1])
    peak = int(np.argmax(segment))
    below = np.flatnonzero(segment[:peak + 1] <= 0.5 * HEAVE_FACTOR)
    return s + (int(below[-1]) + 1 if below.size else 0)


def detect_events(sig: Signals, threshold_factor: float = THRESHOLD_FACTOR,
                  min_level_mps2: float = MIN_LEVEL_MPS2,
                  heave: np.ndarray | None = None) -> list[Event]:
    """Stretches where the envelope stands out of the road's background (module docstring)."""
    threshold = np.maximum(threshold_factor * sig.background, min_level_mps2)
    by_envelope = sig.envelope > threshold
    above = by_envelope
    if heave is not None:
        above = by_envelope | (np.nan_to_num(heave) > HEAVE_FACTOR)
    active = np.flatnonzero(above)
    if active.size == 0:
        return []
    rate = sig.rate_hz
    breaks = np.flatnonzero(np.diff(active) > MERGE_S * rate)
    starts = np.concatenate([[active[0]], active[breaks + 1]])
    ends = np.concatenate([active[breaks], [active[-1]]])
    events = []
    lead = envelope_samples(rate) // 2
    for s, e in zip(starts, ends):
        # The envelope leads and lags the signal by half its window.
        s0 = max(int(s) - lead, 0)
        e0 = min(int(e) + lead, sig.envelope.size - 1)
        peak = float(sig.envelope[s:e + 1].max())
        events.append(Event(s0, e0, peak, float(threshold[s:e + 1].min()),
                            float(sig.background[s:e + 1].mean()), not bool(by_envelope[s])))
    return events


def impact_autocorrelation(sig: Signals, event: Event):
    """The normalised autocorrelation of the wheels' impact envelope over ``event`` (index:
    lag in samples), or None where the rate does not carry the impacts."""
    rate = sig.rate_hz
    if rate < WHEEL_BAND_MIN_RATE_HZ:
        return None
    pad = int(0.3 * rate)
    s, e = max(event.start - pad, 0), min(event.end + pad, sig.wheels.size - 1)
    w = sig.wheels[s:e + 1]
    env = moving_average(w * w, max(int(round(0.03 * rate)), 1))
    env = env - env.mean()
    n = env.size
    full = np.correlate(env, env, mode="full")[n - 1:]
    if n < 3 or full[0] <= 0.0:
        return None
    return full / full[0]


def axle_delay(sig: Signals, event: Event, low_s: float = MIN_AXLE_DELAY_S,
               high_s: float = MAX_AXLE_DELAY_S):
    """Delay [s] between the front and the rear axle's impacts within ``event`` and its
    score (the normalised autocorrelation there, 0-1); (None, 0) when the rate does not carry
    the impacts or the event shows no second one.  The wheel's own entry-to-exit lag (length
    / speed) is a peak as well: give a narrow ``low_s``-``high_s`` where the speed is known."""
    rate = sig.rate_hz
    ac = impact_autocorrelation(sig, event)
    if ac is None:
        return None, 0.0
    n = ac.size
    lo, hi = max(int(low_s * rate), 1), min(int(high_s * rate), n - 2)
    if hi <= lo + 1:
        return None, 0.0
    k = lo + int(np.argmax(ac[lo:hi + 1]))
    score = float(ac[k])
    if score <= 0.1 or k in (lo, hi):
        return None, max(score, 0.0)
    # Parabolic interpolation of the peak: a tenth of a sample.
    y0, y1, y2 = ac[k - 1], ac[k], ac[k + 1]
    denominator = y0 - 2.0 * y1 + y2
    shift = 0.5 * (y0 - y2) / denominator if denominator < 0.0 else 0.0
    return (k + shift) / rate, score


def impact_timing(sig: Signals, onset: int, end: int, wheelbase_m: float):
    """(speed [m/s], hump length [m]) whose four wheel impacts line up with the impact
    envelope from ``onset``: the front wheel at t0 and t0 + L / v, the rear at t0 + wb / v
    and t0 + (L + wb) / v, t0 within 0.1 s of the onset; None under 20 Hz.

    The four times are the same with L and wb swapped (v' = v wb / L, L' = wb^2 / L): timing
    alone cannot tell a hump longer than the wheelbase from a shorter one.  The solution with
    L >= wb is returned first (every standard hump and table is longer than a car's
    wheelbase), the swapped one second."""
    rate = sig.rate_hz
    if rate < WHEEL_BAND_MIN_RATE_HZ:
        return None
    s = max(onset - int(0.2 * rate), 0)
    e = min(end + int(1.5 * rate), sig.wheels.size - 1)
    w = sig.wheels[s:e + 1]
    # The square root of the energy envelope: every one of the four impacts must count,
    # not the largest alone.
    env = np.sqrt(moving_average(w * w, max(int(round(0.03 * rate)), 1)))
    t = np.arange(env.size) / rate
    t0 = (onset - s) / rate + np.arange(-0.1, 0.1001, 2.0 / rate)
    speeds = np.exp(np.arange(math.log(2.0), math.log(33.0), math.log(1.005)))
    # Lengths near the wheelbase would count two impacts twice (L / v = wb / v).
    lengths = np.exp(np.arange(math.log(1.25 * wheelbase_m), math.log(12.0), math.log(1.02)))
    def envelope_at(delay_m):
        # The envelope at each (t0, speed) and a delay of delay_m / speed after t0.
        return np.interp(t0[:, None] + delay_m / speeds[None, :], t, env, left=0.0, right=0.0)

    # The front's first impact and the rear's do not depend on the length: summed once, in
    # the order the four impacts are added, so every length's score is the same to the bit.
    front_first, rear_first = envelope_at(0.0), envelope_at(wheelbase_m)
    best = (-1.0, None)
    for length in lengths:
        score = front_first + envelope_at(length)
        score += rear_first
        score += envelope_at(length + wheelbase_m)
        k = int(np.argmax(score))
        if score.flat[k] > best[0]:
            best = (float(score.flat[k]), (float(speeds[k % speeds.size]), float(length)))
    if best[1] is None or best[0] <= 0.0:
        return None
    v, length = best[1]
    return (v, length), (v * wheelbase_m / length, wheelbase_m ** 2 / length)


def axle_channels(vertical: np.ndarray, pitch_rate: np.ndarray, rate_hz: float, vehicle,
                  imu_behind_cg_m: float = 0.3) -> tuple[np.ndarray, np.ndarray]:
    """The front and the rear suspension's force on the body per unit of its mass [m/s^2],
    in the wheels' band, from the vertical at the device and the body's pitch rate (nose
    down positive, :func:`body_pitch`'s axis).

    The body's heave and pitch obey m z'' = F_f + F_r and I theta'' = l_r F_r - l_f F_f:
    two equations that give the two forces, the vehicle's mass, inertia and axle positions
    known, and the heave at the CG from the device's (``imu_behind_cg_m`` behind it:
    z'' = z_device'' - x theta'').  A wheel impact then stands in its own axle's channel
    only, and the rear channel is the front one a wheelbase later: the rear wheels meet the
    same road, hump and roughness alike."""
    pitch_acc = np.gradient(np.asarray(pitch_rate, dtype=float)) * rate_hz
    heave = vertical - imu_behind_cg_m * pitch_acc
    lf, lr = vehicle.cg_to_front_axle_m, vehicle.cg_to_rear_axle_m
    radius2 = vehicle.body_pitch_inertia_kgm2 / vehicle.body_mass_kg
    front = (lr * heave - radius2 * pitch_acc) / (lf + lr)
    rear = (lf * heave + radius2 * pitch_acc) / (lf + lr)
    n = int(round(BODY_FAST_S * rate_hz))
    m = int(round(AXLE_SMOOTH_S * rate_hz))
    return (moving_average(front - moving_average(front, n), m),
            moving_average(rear - moving_average(rear, n), m))


def _lag_correlation(anchor: np.ndarray, other: np.ndarray, start: int, lags: np.ndarray,
                     direction: int) -> np.ndarray:
    """The normalised correlation of ``anchor`` with ``other`` from ``start`` + ``direction``
    x each lag (-1 where the stretch runs off the recording)."""
    n = anchor.size
    a = anchor - anchor.mean()
    out = np.full(lags.size, -1.0)
    first = start + direction * lags
    ok = (first >= 0) & (first + n <= other.size)
    if not ok.any() or not (a @ a) > 0.0:
        return out
    windows = np.lib.stride_tricks.sliding_window_view(other, n)[first[ok]]
    windows = windows - windows.mean(axis=1, keepdims=True)
    norms = np.sqrt(np.einsum("ij,ij->i", windows, windows) * (a @ a))
    out[ok] = np.where(norms > 0.0, windows @ a / np.where(norms > 0.0, norms, 1.0), 0.0)
    return out


def axle_delay_between_channels(front: np.ndarray, rear: np.ndarray, onset: int,
                                rate_hz: float, low_s: float = MIN_AXLE_DELAY_S,
                                high_s: float = MAX_AXLE_DELAY_S):
    """Delay [s] of the rear axle's channel behind the front one's at a crossing, and the
    correlation there (:func:`axle_channels`); (None, score) where it is not above
    ``AXLE_MIN_SCORE``.

    The stretch from the onset is matched both ways: the front channel's along the rear one
    (the onset the front axle's climb) and the rear channel's back along the front one (an
    onset that is the rear axle's climb, the front one's having stayed under the
    threshold); the better match is taken.  Where the front axle is on the hump the car's
    speed is the crossing's (the truth's wheelbase over the front-to-rear delay)."""
    lead = int(round(AXLE_WINDOW_LEAD_S * rate_hz))
    n = int(round((AXLE_WINDOW_LEAD_S + AXLE_WINDOW_S) * rate_hz))
    start = max(onset - lead, 0)
    if start + n > front.size:
        return None, 0.0
    # One lag either side of the range, so that its ends can be interpolated or refused.
    lags = np.arange(max(int(low_s * rate_hz) - 1, 1), int(high_s * rate_hz) + 2)
    best = None
    for anchor, other, direction in ((front, rear, 1), (rear, front, -1)):
        score = _lag_correlation(anchor[start:start + n], other, start, lags, direction)
        k = 1 + int(np.argmax(score[1:-1]))
        if best is None or score[k] > best[1][best[0]]:
            best = (k, score, anchor, direction)
    k, score, anchor, direction = best
    # A hump's entry and exit strike alike: a stretch holding the front axle's climb alone
    # can match the rear axle's descent (delay + its time over the hump) as well as its
    # climb.  An earlier peak nearly as good, as far before the best as the stretch's own
    # channel matches itself later (its own axle's descent), is the climb.
    for i in range(1, k if direction == 1 else 1):
        gap = lags[k] - lags[i]
        if (score[i] >= ALIAS_PEAK_RATIO * score[k] and score[i] >= score[i - 1]
                and score[i] >= score[i + 1] and gap >= MIN_AXLE_DELAY_S * rate_hz):
            own = _lag_correlation(anchor[start:start + n], anchor, start,
                                   np.arange(max(int(0.9 * gap), 1), int(1.35 * gap) + 2),
                                   direction)
            if own.max() >= ALIAS_SELF_SCORE:
                k = i
                break
    if score[k] < AXLE_MIN_SCORE:
        return None, float(max(score[k], 0.0))
    # Parabolic interpolation of the peak: a tenth of a sample.
    y0, y1, y2 = score[k - 1], score[k], score[k + 1]
    denominator = y0 - 2.0 * y1 + y2
    shift = 0.5 * (y0 - y2) / denominator if denominator < 0.0 else 0.0
    return float((lags[k] + shift) / rate_hz), float(y1)


def axle_order_sign(channels_by_sign: dict, onsets, rate_hz: float) -> float:
    """Which of two pitch signs (+1, -1: the forward axis's, unknown without GNSS) puts the
    rear axle's channel behind the front one's: the one whose channels correlate better at
    a positive delay, summed over the events (``onsets``).  The front wheels meet every
    hump, joint and stretch of road before the rear ones."""
    totals = {}
    for sign, (front, rear) in channels_by_sign.items():
        totals[sign] = sum(axle_delay_between_channels(front, rear, int(o), rate_hz)[1]
                           for o in onsets)
    return max(totals, key=totals.get)


def classify(sig: Signals, event: Event, heave_raised: bool = False,
             heave_lead_s: float = 0.0, axle_delay_s: float | None = None) -> dict:
    """The event's kind, its onset (the front axle's first impact) and the features it was
    decided on (module docstring, step 4).  ``heave_raised``: the road under the body rose
    as a hump does (:func:`heave_in_distance`), so the event is a raised crossing whatever its
    velocity's order, its onset looked for as a raised crossing's, from ``heave_lead_s``
    further back (for an event the heave started: the axle delay at the car's speed, since
    the heave crosses its threshold late in a slow crossing, up to a wheelbase's time after
    the front axle's climb).  ``axle_delay_s``: the front-to-rear delay at the GNSS speed
    (None: not known)."""
    rate = sig.rate_hz
    lead = int(round((CLASSIFY_LEAD_S + (heave_lead_s if heave_raised else 0.0)) * rate))
    s = max(event.start - lead, 0)
    a = sig.smooth[s:event.end + 1]
    # The body's vertical velocity over the event: at rest (vertically) before and after
    # it, so the acceleration's mean over the window is its level, removed.  A raised
    # crossing lifts the body before it drops it (each axle climbs, then descends),
    # a pothole drops it first; the velocity is smoother than the acceleration, whose
    # largest lobe is often the one coming down.
    b = np.cumsum(a - a.mean()) / rate
    peak = float(np.max(np.abs(b)))
    body_background = float(sig.body_background[event.start:event.end + 1].mean())
    body_level = max(BODY_FACTOR * body_background, MIN_BODY_MPS2)
    velocity_background = float(sig.velocity_background[event.start:event.end + 1].mean())
    # The same from ONSET_LEAD_S before the event, its level the median over BASELINE_S
    # before that: what the onset is measured on, and the sign of a window's event.
    since = max(event.start - s - int(round(ONSET_LEAD_S * rate)), 0)
    base = sig.vertical[max(s + since - int(BASELINE_S * rate), 0):s + since + 1]
    a0 = sig.smooth[s + since:event.end + 1] - float(np.median(base))
    b0 = np.cumsum(a0 - a0.mean()) / rate
    peak0 = float(np.max(np.abs(b0)))
    accel_peak = float(np.max(np.abs(a0)))
    if velocity_background > 0.0:
        # A drive: whether the largest upward velocity comes before the largest downward one
        # (a road excursion before the hump, or an event that starts after the front axle's
        # climb, cannot reverse it as they reversed the first excursion's sign), the upward
        # one standing out of the road's velocity background.
        highest, lowest = int(np.argmax(b)), int(np.argmin(b))
        rises_first = peak > 0 and highest < lowest
        upward = rises_first and b[highest] >= UP_NOISE_FACTOR * velocity_background
        if (heave_raised and not upward and axle_delay_s is not None
                and axle_delay_s <= 0.5 * BODY_SLOW_S):
            # The road rose under the body, but the window's own velocity shows no rise
            # standing out before the drop: its mean, taken over a window the event's end cuts
            # mid-rebound, tilts it (a fast crossing, the climb's lift small beside the
            # descent's).  The body band's velocity (a finite filter, no tilt) finds the
            # climb, its largest upward value before its largest downward one, where both
            # axles' climbs lie within half its high-pass (slower, the band bends the
            # crossing's velocity out of shape).
            band = sig.velocity[s:event.end + 1]
            drop = int(np.argmin(band))
            climb = int(np.argmax(band[:drop + 1]))
            if band[climb] >= UP_NOISE_FACTOR * velocity_background:
                b, highest = band, climb
        if heave_raised:
            rises_first = upward = True
    else:
        # Less road than the background's stretch (a window cut around one event): no road
        # excursions to tell from the event's, and the window may be cut after the rear
        # axle's descent; the first large excursion from ONSET_LEAD_S before the event.
        peak = peak0
        big = np.flatnonzero(np.abs(b0) >= FIRST_FRACTION * peak0)
        rises_first = upward = peak0 > 0 and b0[int(big[0])] > 0
    first_sign = 1.0 if rises_first else -1.0
    # The onset: where the acceleration that started the first large excursion of that
    # sign departed (larger than FIRST_FRACTION of the largest and FIRST_NOISE_FACTOR times
    # the background).  For a raised crossing in a drive it is looked for within the
    # longest axle delay before the largest upward velocity (the front axle's climb or the
    # rear's), else from ONSET_LEAD_S before the event: the window's first part holds the
    # road before the crossing, whose excursions would move it early.
    if velocity_background > 0.0 and upward:
        since = max(highest - int(round((MAX_AXLE_DELAY_S + 0.2) * rate)), 0)
        a0 = a[since:] - float(np.median(base))
        b0 = b[since:]
        peak0 = peak
    first_level = max(FIRST_FRACTION * peak0, FIRST_NOISE_FACTOR * velocity_background)
    big = np.flatnonzero(first_sign * b0 >= first_level)
    if big.size == 0 and velocity_background > 0.0 and upward:
        # The largest upward velocity stands out of the road's by less than the onset's
        # factor (a slow or a low-rate crossing): a smaller excursion before it cannot be
        # told from the road's own, so the largest is the climb.
        big = np.array([highest - since])
    if big.size == 0:
        big = np.flatnonzero(first_sign * b0 >= FIRST_FRACTION * peak0)
    first = int(big[0]) if big.size else int(np.argmax(first_sign * b0))
    onset = first
    while onset > 0 and np.sign(a0[onset]) != first_sign:
        onset -= 1
    while (onset > 0 and abs(a0[onset - 1]) > 0.1 * accel_peak
           and np.sign(a0[onset - 1]) == first_sign):
        onset -= 1
    onset += since
    moves_body = float(np.max(np.abs(sig.body[event.start:event.end + 1]))) >= body_level
    lifts = peak >= max(MIN_LIFT_MPS, LIFT_NOISE_FACTOR * velocity_background)
    if heave_raised or (moves_body and lifts and upward):
        kind = "raised_crossing"
    elif moves_body and not rises_first:
        kind = "pothole"
    else:
        kind = "other"
    return {"kind": kind, "body_peak_mps2": accel_peak, "body_level_mps2": body_level,
            "velocity_peak_mps": peak, "velocity_background_mps": velocity_background,
            "first_excursion": "up" if first_sign > 0 else "down",
            "onset": s + onset, "rises_first": rises_first}


# --------------------------------------------------------------------------- figures

def band_statement(rate_hz: float) -> dict:
    """What the rate carries of the Wk band, and which figures it supports."""
    covered = min(80.0, iso2631.BAND_EDGE_FRACTION * rate_hz)
    weighted = rate_hz >= MIN_WEIGHTED_RATE_HZ
    return {"wk_nominal_hz": [0.5, 80.0], "wk_covered_hz": [0.5, covered],
            "weighted_figures": weighted,
            "weighted_figures_are_lower_bounds": weighted and covered < 80.0,
            "peak_band_hz": [0.0, 0.5 * rate_hz]}


def crossing_figures(weighted: np.ndarray | None, sig: Signals, start: int, end: int) -> dict:
    """ISO 2631-1 figures of the vertical axis over samples ``start..end`` (inclusive)."""
    rate = sig.rate_hz
    s = max(start - int(PRE_S * rate), 0)
    e = min(end + int(POST_S * rate), sig.vertical.size - 1)
    segment = sig.above[s:e + 1]
    figures = {"window_s": [s / rate, e / rate], "peak_mps2": float(np.max(np.abs(segment))),
               "awz_wk_mps2": None, "vdv_z_mps175": None, "mtvv_z_mps2": None,
               "comfort_class": None}
    if weighted is not None:
        aw = weighted[s:e + 1]
        figures["awz_wk_mps2"] = float(np.sqrt(np.mean(aw * aw)))
        figures["vdv_z_mps175"] = float((np.sum(aw ** 4) / rate) ** 0.25)
        running = iso2631.running_rms(aw, rate)
        if running.size:
            mtvv = float(running.max())
            figures["mtvv_z_mps2"] = mtvv
            figures["comfort_class"] = comfort_reaction(mtvv)
    return figures


# --------------------------------------------------------------------------- the survey

def _interp_or_none(t: float, times, values):
    if times is None or values is None or len(times) < 2:
        return None
    values = np.asarray(values, dtype=float)
    ok = np.isfinite(values)
    if ok.sum() < 2 or t < times[0] - 1.0 or t > times[-1] + 1.0:
        return None
    return float(np.interp(t, np.asarray(times)[ok], values[ok]))


def body_pitch(gyro: np.ndarray | None, mounting: Mounting, rate_hz: float):
    """The body's pitch [rad] (nose down positive, about the car's left axis) from the gyro,
    its median rate (the bias) and its slower part (drift; a grade) removed; None without a
    gyro or a forward axis."""
    if gyro is None or mounting.forward is None or gyro.shape[1] != 3:
        return None
    rate = gyro @ np.cross(mounting.up, mounting.forward)
    pitch = np.cumsum(rate - float(np.median(rate))) / rate_hz
    return pitch - moving_average(pitch, int(round(PITCH_HIGHPASS_S * rate_hz)))


def forward_speed_change(values: np.ndarray, pitch: np.ndarray | None, mounting: Mounting,
                         rate_hz: float) -> np.ndarray | None:
    """The integral [m/s] of the car's longitudinal acceleration from the first sample, on the
    grid: the specific force along the forward axis plus gravity's part that the body's pitch
    (:func:`body_pitch`, where a gyro was recorded) puts into it, g sin(pitch); None without
    a forward axis.  A hump pitches the body by a degree or two for a second, 0.2-0.3 m/s^2 of
    gravity along the forward axis, as much as the driver's braking: left in, it moves the
    speed by up to 5 % at 10 km/h."""
    if mounting.forward is None or values.shape[1] != 3:
        return None
    along = values @ mounting.forward
    if pitch is not None:
        # The specific force along the pitched forward axis is a cos(pitch) - g sin(pitch).
        along = along + mounting.gravity_mps2 * np.sin(pitch)
    return np.concatenate([[0.0], np.cumsum(0.5 * (along[1:] + along[:-1]))]) / rate_hz


def gnss_speed_at(t: float, gnss_time_s, speed_mps, grid_time_s: np.ndarray,
                  speed_change: np.ndarray | None):
    """The car's speed [m/s] at ``t`` (the recording's time base), or None where the GNSS
    gives none there.  With the IMU's forward acceleration (``speed_change``, its integral on
    ``grid_time_s``), the fixes within ``SPEED_FIT_HALF_S`` fit the speed as that integral plus
    an offset and a constant bias (least squares): between 1 Hz fixes the driver brakes for a
    hump and speeds up after it, and a line between two fixes cuts the dip's corner (up to
    4 % high at the hump).  Without it, or with fewer than 3 fixes, the line between fixes."""
    if gnss_time_s is None or speed_mps is None or len(gnss_time_s) < 2:
        return None
    tg = np.asarray(gnss_time_s, dtype=float)
    vg = np.asarray(speed_mps, dtype=float)
    ok = np.isfinite(vg)
    if ok.sum() < 2 or t < tg[ok][0] - 1.0 or t > tg[ok][-1] + 1.0:
        return None
    tg, vg = tg[ok], vg[ok]
    near = np.abs(tg - t) <= SPEED_FIT_HALF_S
    if speed_change is None or near.sum() < 3 or t < grid_time_s[0] or t > grid_time_s[-1]:
        return float(np.interp(t, tg, vg))
    change = np.interp(tg[near], grid_time_s, speed_change)
    span = np.stack([np.ones(int(near.sum())), tg[near] - t], axis=1)
    # The speed at t is the offset (the bias's term is zero there).
    offset = float(np.linalg.lstsq(span, vg[near] - change, rcond=None)[0][0])
    return float(offset + np.interp(t, grid_time_s, speed_change))


def survey(recording: Recording, vehicle=None,
           threshold_factor: float = THRESHOLD_FACTOR, identify: bool = False,
           imu_behind_cg_m: float = 0.3, unilateral_tyre: bool = True) -> SurveyResult:
    """Every crossing of ``recording`` (see the module docstring).

    ``vehicle`` (VehicleParams): the drive's car, for the speed from the
    axle delay (its wheelbase; its mass, pitch inertia and axle positions to
    tell the axles apart, with the device ``imu_behind_cg_m`` behind the CG);
    None: no axle-delay speed.  ``identify``
    (with a vehicle): fit each raised crossing's hump (``core.hump_identify``)
    with the device ``imu_behind_cg_m`` behind the CG.
    """
    wheelbase_m = None if vehicle is None else vehicle.wheelbase_m
    notes = []
    acc = np.asarray(recording.acceleration, dtype=float)
    gyro = recording.angular_velocity
    if gyro is not None and acc.shape[1] == 3 and len(gyro) == len(acc):
        acc = np.hstack([acc, np.asarray(gyro, dtype=float)])
    try:
        time_s, samples, retimed = batched_stamps.retime(recording.time_s, acc)
    except batched_stamps.BatchedStampsError as exc:
        raise SurveyError(str(exc)) from None
    if retimed:
        notes.append(retimed)
    grid, samples, rate = uniform_grid(time_s, samples)
    values, gyro = (samples[:, :3], samples[:, 3:]) if samples.shape[1] == 6 else (samples,
                                                                                   None)
    time0 = float(grid[0])
    mounting = estimate_mounting(grid, values, rate, recording.gnss_time_s,
                                 recording.speed_mps, gyro)
    vertical = vertical_acceleration(values, mounting, rate)
    if follows_grade(mounting):
        low, high = mounting.grade_range_deg
        notes.append(f"the road's grade turns gravity {low:+.1f} to {high:+.1f} deg about the "
                     "car's lateral axis from the drive's mean (30 s medians): gravity's "
                     "part along the car's vertical follows it")
    sig = signals(vertical, rate)
    pitch = body_pitch(gyro, mounting, rate)
    heave = None
    if recording.has_gnss:
        # The braking's dive tilts the vertical towards the car's deceleration (its sine's
        # part of it): a slow sag the heave would take for the road's.
        along = values @ mounting.forward if mounting.forward is not None and \
            values.shape[1] == 3 else None
        level = vertical if pitch is None or along is None else vertical - np.sin(pitch) * along
        heave = heave_in_distance(level, rate, grid, recording.gnss_time_s,
                                  recording.speed_mps)
        if heave is not None and pitch is None and along is not None:
            braking = np.abs(moving_average(along, int(round(rate)))) > HEAVE_HARD_BRAKING_MPS2
            near = moving_average(braking.astype(float),
                                  int(round(2.0 * HEAVE_BRAKING_MARGIN_S * rate))) > 0.0
            heave = np.where(near, np.nan, heave)
    events = detect_events(sig, threshold_factor, heave=heave)
    band = band_statement(rate)
    weighted = iso2631.weight(vertical, rate, "Wk") if band["weighted_figures"] else None
    if not band["weighted_figures"]:
        notes.append(f"data at {rate:g} Hz carry the Wk band only to "
                     f"{band['wk_covered_hz'][1]:g} Hz: no VDV, MTVV, weighted r.m.s. or "
                     f"comfort class (they need at least {MIN_WEIGHTED_RATE_HZ:g} Hz data); "
                     f"peaks cover 0-{0.5 * rate:g} Hz")
    elif band["weighted_figures_are_lower_bounds"]:
        notes.append(f"data at {rate:g} Hz carry the Wk band only to "
                     f"{band['wk_covered_hz'][1]:g} Hz of 80 Hz: the weighted figures are "
                     "lower bounds")
    if not recording.has_gnss:
        notes.append("no GNSS in the drive: "
                     + ("speeds from the axle delay with the vehicle's wheelbase, no positions"
                        if wheelbase_m and rate >= WHEEL_BAND_MIN_RATE_HZ else
                        "no speeds (give --vehicle for the axle delay, at 20 Hz or more) and "
                        "no positions"))
    elif rate < WHEEL_BAND_MIN_RATE_HZ and wheelbase_m:
        notes.append(f"data at {rate:g} Hz do not carry the wheels' impacts: speeds from "
                     "GNSS only, no axle delay")
    speed_change = forward_speed_change(values, pitch, mounting, rate) \
        if recording.has_gnss and recording.speed_mps is not None else None
    axles = None
    # The pitch's sign is the forward axis's: known with GNSS, else voted by the axles below.
    pitch_sign = 1.0 if mounting.forward_source == "gnss" else None
    if (wheelbase_m and rate >= WHEEL_BAND_MIN_RATE_HZ and gyro is not None
            and mounting.forward is not None and values.shape[1] == 3
            and not (recording.has_gnss and recording.speed_mps is not None)):
        # No GNSS speed: the axle delay between the front and the rear axle's channels, the
        # gyro's pitch telling them apart.  Without GNSS the forward axis's sign is unknown,
        # so is the pitch's: the crossings themselves tell it (the front axle comes first).
        pitch_rate = gyro @ np.cross(mounting.up, mounting.forward)
        by_sign = {sign: axle_channels(vertical, sign * pitch_rate, rate, vehicle,
                                       imu_behind_cg_m) for sign in (1.0, -1.0)}
        sign = 1.0 if mounting.forward_source == "gnss" else \
            axle_order_sign(by_sign, [e.start for e in events], rate)
        axles = by_sign[sign]
        pitch_sign = sign
    motion = {}
    if (identify and gyro is not None and mounting.forward is not None and gyro.shape[1] == 3
            and pitch_sign is not None):
        # The identification fits the body's pitch rate (the gyro in the car's axes) too;
        # with its sign unknown (no GNSS, no axles' vote) it fits the vertical alone.
        motion["pitch_rate_radps"] = pitch_sign * (gyro @ np.cross(mounting.up,
                                                                   mounting.forward))
    crossings = []
    unmatched_axles = 0
    for event in events:
        heave_peak = None
        if heave is not None and np.any(np.isfinite(heave[event.start:event.end + 1])):
            heave_peak = float(np.nanmax(heave[event.start:event.end + 1]))
        # The road under the body rose as a hump does: a slow crossing, whose body-band signal
        # the road's can hide and whose velocity's order the road's can reverse.
        heave_raised = heave_peak is not None and heave_peak >= HEAVE_FACTOR
        heave_lead = 0.0
        if heave_raised:
            v = gnss_speed_at(time0 + event.start / rate, recording.gnss_time_s,
                              recording.speed_mps, grid, speed_change)
            if v and v > 0.5:
                heave_lead = min((wheelbase_m or DEFAULT_WHEELBASE_M) / v, MAX_AXLE_DELAY_S)
        crossing_delay = heave_lead if heave_lead > 0.0 else None
        kind = classify(sig, event, heave_raised, heave_lead if event.starts_by_heave else 0.0,
                        crossing_delay)
        if heave_raised and not event.starts_by_heave and heave_lead > 0.0:
            # The front axle climbs before the road under the body began to rise (the heave
            # lags it by up to a wheelbase's time): an onset after that rise is the rear
            # axle's, or later; looked for again from one axle delay further back.
            rise = _heave_rise(heave, event, rate)
            if kind["onset"] > rise:
                kind = classify(sig, event, True, heave_lead, crossing_delay)
        kind["heave_peak"] = heave_peak
        if (heave_peak is not None and kind["kind"] == "raised_crossing"
                and heave_peak < HEAVE_RAISED_FACTOR):
            kind["kind"] = "other"
        t_start = kind["onset"] / rate
        t_end = event.end / rate
        gnss_speed = None
        if recording.has_gnss and recording.speed_mps is not None:
            # The speed between the front and the rear axle's impacts (what the axle delay
            # measures too): at the onset plus half the delay that speed gives.
            base = wheelbase_m or DEFAULT_WHEELBASE_M
            gnss_speed = gnss_speed_at(time0 + t_start, recording.gnss_time_s,
                                       recording.speed_mps, grid, speed_change)
            for _ in range(2):
                if gnss_speed and gnss_speed > 0.5:
                    gnss_speed = gnss_speed_at(time0 + t_start + 0.5 * base / gnss_speed,
                                               recording.gnss_time_s, recording.speed_mps,
                                               grid, speed_change)
        if (kind["kind"] == "raised_crossing" and gnss_speed is not None
                and gnss_speed >= FAST_SPEED_MPS and rate >= WHEEL_BAND_MIN_RATE_HZ
                and event.peak_envelope_mps2 < FAST_ENVELOPE_FACTOR * event.background_mps2):
            kind["kind"] = "other"
        # Look for the rear axle where the speed says it is; without a speed, anywhere.
        low, high = MIN_AXLE_DELAY_S, MAX_AXLE_DELAY_S
        base = wheelbase_m or DEFAULT_WHEELBASE_M
        if gnss_speed and gnss_speed > 0.5:
            # Narrow: the wheel's own entry-to-exit lag (length / speed) is a peak too.
            low, high = 0.85 * base / gnss_speed, 1.15 * base / gnss_speed
        delay, pair_score = axle_delay(sig, event, max(low, MIN_AXLE_DELAY_S),
                                       min(high, MAX_AXLE_DELAY_S))
        axle_speed = wheelbase_m / delay if (delay and wheelbase_m) else None
        timing = None
        if axles is not None and gnss_speed is None:
            # The rear axle's channel is the front one's a wheelbase later, the road's
            # roughness included: no impacts to count, the crossing's kind aside.
            delay, pair_score = axle_delay_between_channels(*axles, kind["onset"], rate)
            axle_speed = wheelbase_m / delay if delay else None
            if delay is None and kind["kind"] == "raised_crossing":
                unmatched_axles += 1
        elif wheelbase_m and gnss_speed is None and kind["kind"] == "raised_crossing":
            # No gyro to tell the axles apart: the four impacts' timing instead.
            timing = impact_timing(sig, kind["onset"], event.end, wheelbase_m)
            if timing is not None:
                axle_speed = timing[0][0]
                delay = wheelbase_m / axle_speed
        if gnss_speed is not None:
            speed, source = gnss_speed, "gnss"
        elif axle_speed is not None:
            speed, source = axle_speed, "axle_delay"
        else:
            speed, source = None, None
        margin = 1.0 - event.threshold_mps2 / event.peak_envelope_mps2
        if heave_raised:
            margin = max(margin, 1.0 - HEAVE_FACTOR / heave_peak)
        body_margin = min(kind["body_peak_mps2"] / kind["body_level_mps2"], 2.0) / 2.0
        confidence = margin * (0.5 + 0.25 * body_margin + 0.25 * min(pair_score, 1.0))
        entry = {"index": len(crossings) + 1, "kind": kind["kind"],
                 "start_s": t_start, "end_s": t_end,
                 "speed_mps": speed, "speed_source": source,
                 "speed_gnss_mps": gnss_speed, "speed_axle_delay_mps": axle_speed,
                 "axle_delay_s": delay, "axle_pair_score": pair_score,
                 "latitude_deg": _interp_or_none(time0 + t_start, recording.gnss_time_s,
                                                 recording.latitude_deg),
                 "longitude_deg": _interp_or_none(time0 + t_start, recording.gnss_time_s,
                                                  recording.longitude_deg),
                 "confidence": float(max(0.0, min(1.0, confidence))),
                 "peak_envelope_mps2": event.peak_envelope_mps2,
                 "background_mps2": event.background_mps2,
                 "body_peak_mps2": kind["body_peak_mps2"],
                 "first_excursion": kind["first_excursion"],
                 "velocity_peak_mps": kind["velocity_peak_mps"],
                 "velocity_background_mps": kind["velocity_background_mps"],
                 # The road height under the body against its background (None: no GNSS
                 # speed or too short a drive), and whether the body's velocity peaks up
                 # before down.
                 "heave_to_background": kind["heave_peak"],
                 "body_rises_first": kind.get("rises_first")}
        entry.update(crossing_figures(weighted, sig, event.start, event.end))
        entry["identification"] = None
        if identify and vehicle is not None and kind["kind"] == "raised_crossing":
            from .hump_identify import identify as identify_hump

            times = np.arange(vertical.size) / rate
            ident = identify_hump(times, vertical, t_start, t_end, speed, vehicle,
                                  event.background_mps2, imu_behind_cg_m, unilateral_tyre,
                                  **motion)
            if timing is not None and source == "axle_delay":
                # The impacts' timing has two solutions; the model tells them apart.
                other = identify_hump(times, vertical, t_start, t_end, timing[1][0], vehicle,
                                      event.background_mps2, imu_behind_cg_m,
                                      unilateral_tyre, **motion)
                if other.get("residual_rms_mps2", math.inf) < ident.get("residual_rms_mps2",
                                                                        math.inf):
                    ident = other
                    entry["speed_axle_delay_mps"] = entry["speed_mps"] = timing[1][0]
                    entry["axle_delay_s"] = wheelbase_m / timing[1][0]
            entry["identification"] = ident
            if source == "axle_delay" and timing is not None and ident.get("identified"):
                # The fit's speed uses the whole crossing, not only the impacts' timing.
                entry["speed_mps"] = ident["model_speed_mps"]
                entry["speed_source"] = "axle_delay_model_fit"
        entry["band"] = {"wk_covered_hz": band["wk_covered_hz"],
                         "peak_band_hz": band["peak_band_hz"]}
        crossings.append(entry)
    if unmatched_axles:
        notes.append(f"{unmatched_axles} raised crossing(s) without a speed: their front and "
                     "rear axles' signals do not match at any delay (correlation under "
                     f"{AXLE_MIN_SCORE:g}), so the axle delay cannot be told")
    result = SurveyResult(crossings, mounting, rate, float(grid[-1] - grid[0]), band, notes,
                          float(np.median(sig.background)), float(np.max(sig.envelope)))
    return result


# --------------------------------------------------------------------------- one window

def window_features(recording: Recording) -> dict:
    """What :func:`classify_window` decides on: one hand-cut window around one event.

    Such a window (the phone data sets: a few seconds cut around a bump, a pothole or
    nothing) holds too little road for the drive's background, and the event fills much of
    it; so the window's strongest event is measured against the window's own quiet part
    (a low quantile of its envelope) and against itself (how much of the window's body-band
    energy the event holds).  The window's two axle impacts (:func:`_window_impacts`) carry
    a short bump, which barely moves the body as a whole."""
    grid, values, rate = uniform_grid(recording.time_s, recording.acceleration)
    mounting = estimate_mounting(grid, values, rate)
    vertical = values @ mounting.up - mounting.gravity_mps2
    sig = signals(vertical, rate)
    n = vertical.size
    peak_at = int(np.argmax(sig.envelope))
    peak = float(sig.envelope[peak_at])
    floor = float(np.quantile(sig.envelope, WINDOW_FLOOR_QUANTILE))
    # The body's velocity over the window, at rest at both ends (a window is cut around
    # one event), as classify measures it over an event.
    a = sig.smooth - float(np.median(sig.smooth))
    b = np.cumsum(a - a.mean()) / rate
    v_peak = float(np.max(np.abs(b)))
    big = np.flatnonzero(np.abs(b) >= FIRST_FRACTION * v_peak) if v_peak > 0 else np.zeros(1, int)
    first_sign = float(np.sign(b[int(big[0])])) if v_peak > 0 else 0.0
    half = int(round(WINDOW_EVENT_S * rate / 2))
    s, e = max(peak_at - half, 0), min(peak_at + half + 1, n)
    energy = sig.body * sig.body
    total = float(energy.sum())
    wheels_energy = float(np.sum(sig.wheels[s:e] ** 2))
    body_to_wheels = math.sqrt(float(energy[s:e].sum()) / wheels_energy) \
        if wheels_energy > 0 else math.inf
    # The lift's share of the velocity: how much of the body's velocity swing the strongest
    # event holds against the rest of the window.
    outside = np.concatenate([b[:s], b[e:]])
    velocity_outside = float(np.max(np.abs(outside))) if outside.size else 0.0
    impacts = _window_impacts(sig, energy, total)
    return {"samples": n, "sample_rate_hz": rate, "peak_envelope_mps2": peak,
            "floor_envelope_mps2": floor,
            "peak_to_floor": peak / floor if floor > 0 else math.inf,
            "body_peak_mps2": float(np.max(np.abs(sig.body))),
            "velocity_peak_mps": v_peak, "first_excursion": "up" if first_sign > 0 else "down",
            "event_energy_share": float(energy[s:e].sum()) / total if total > 0 else 0.0,
            "peak_s": peak_at / rate,
            "body_to_wheels": body_to_wheels, "velocity_outside_mps": velocity_outside,
            "wheels_rms_mps2": float(np.sqrt(np.mean(sig.wheels ** 2))),
            "body_rms_mps2": float(np.sqrt(np.mean(sig.body ** 2))), **impacts}


def _window_impacts(sig: Signals, energy: np.ndarray, total: float) -> dict:
    """A window's two axle impacts: the strongest peak of the impact envelope and the
    strongest one an axle delay from it, each impact's first sharp excursion's sign, and the
    share of the window's body-band energy the pair holds.

    A short bump (a bolt-down strip) barely moves the body as a whole, but each axle's wheel
    strikes it: two sharp impacts, the front's and the rear's, the wheelbase over the speed
    apart, each pushing the body up before it drops back.  A pothole's wheels fall first."""
    rate = sig.rate_hz
    above = sig.above
    n = above.size
    envelope = np.sqrt(np.maximum(moving_average(above * above,
                                                 int(round(WINDOW_IMPACT_RMS_S * rate))), 0.0))
    strongest = int(np.argmax(envelope))
    lag = np.abs(np.arange(n) - strongest)
    candidates = np.flatnonzero((lag >= int(round(WINDOW_MIN_AXLE_DELAY_S * rate)))
                                & (lag <= int(round(MAX_AXLE_DELAY_S * rate))))
    if candidates.size == 0 or total <= 0:
        return {"impact_pair": False, "impact_delay_s": math.nan,
                "impact_first_excursions": ("none", "none"), "pair_energy_share": 0.0}
    other = int(candidates[np.argmax(envelope[candidates])])
    first, second = sorted((strongest, other))
    half = int(round(WINDOW_IMPACT_HALF_S * rate))

    def first_excursion(i: int) -> str:
        seg = above[max(i - half, 0):min(i + half + 1, n)]
        big = np.flatnonzero(np.abs(seg) >= WINDOW_IMPACT_FRACTION * float(np.max(np.abs(seg))))
        sign = float(seg[int(big[0])])
        return "up" if sign > 0 else "down" if sign < 0 else "none"

    around = int(round(WINDOW_EVENT_S * rate / 2))
    pair_share = float(energy[max(first - around, 0):min(second + around + 1, n)].sum()) / total
    return {"impact_pair": True, "impact_delay_s": (second - first) / rate,
            "impact_first_excursions": (first_excursion(first), first_excursion(second)),
            "pair_energy_share": pair_share}


def classify_window(recording: Recording) -> dict:
    """The kind of a hand-cut window's one event: ``raised_crossing``, ``pothole``,
    ``other`` or ``none`` (nothing stands out of the window), with its features."""
    f = window_features(recording)
    loud = (f["peak_to_floor"] >= WINDOW_PEAK_TO_FLOOR
            and f["peak_envelope_mps2"] >= MIN_LEVEL_MPS2
            and f["body_peak_mps2"] >= WINDOW_MIN_BODY_MPS2)
    stands_out = (f["peak_to_floor"] >= WINDOW_PEAK_TO_FLOOR
                  and f["event_energy_share"] >= WINDOW_MIN_ENERGY_SHARE
                  and f["peak_envelope_mps2"] >= MIN_LEVEL_MPS2)
    # A short bump: both axles' impacts, an axle delay apart, strike upward, and the pair
    # holds the window's energy (the one event's share counted over both axles).
    short_bump = (loud and f["impact_first_excursions"] == ("up", "up")
                  and f["pair_energy_share"] >= WINDOW_MIN_PAIR_SHARE)
    if short_bump:
        kind = "raised_crossing"
    elif not stands_out:
        kind = "none"
    elif (f["first_excursion"] == "up" and f["velocity_peak_mps"] >= WINDOW_MIN_LIFT_MPS
          and f["body_peak_mps2"] >= WINDOW_MIN_BODY_MPS2):
        kind = "raised_crossing"
    elif f["first_excursion"] == "down" and f["body_peak_mps2"] >= WINDOW_MIN_BODY_MPS2:
        kind = "pothole"
    else:
        kind = "other"
    return dict(f, kind=kind, short_bump=short_bump)


def no_crossings_message(result: SurveyResult) -> str:
    """What the data look like when nothing was found (the one-line error)."""
    return (f"no crossings found: over {result.duration_s:.1f} s at {result.sample_rate_hz:g} "
            f"Hz the vertical acceleration's envelope peaks at {result.peak_envelope_mps2:.3g} "
            f"m/s^2 against a road background of {result.background_mps2:.3g} m/s^2 (an event "
            f"must exceed {THRESHOLD_FACTOR:g} times it and {MIN_LEVEL_MPS2:g} m/s^2)")


__all__ = ["Recording", "Mounting", "SurveyResult", "SurveyError", "survey",
           "estimate_mounting", "detect_events", "classify", "axle_delay", "signals",
           "band_statement", "crossing_figures", "no_crossings_message", "KINDS",
           "classify_window", "window_features"]

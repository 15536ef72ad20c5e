"""Fit vehicle parameters to a measured hump crossing (``humps calibrate``).

The pieces, all pure functions of arrays:

1. :func:`seat_series`: raw IMU samples (REP 145: gravity included) -> the
   seat frame's vertical acceleration with gravity removed and the pitch
   rate, on a uniform grid (the same axis map, gravity modes and linear
   resampling as ``core.imu_stream``), and the at-rest level that tells
   wrong units.
2. :func:`detect_crossings`: the crossings of a log (bursts of vertical
   acceleration well above the at-rest noise, separated by quiet), each
   with its front-axle event (the onset), its end, the at-rest noise and
   bias before it; a log without a crossing, a crossing cut off by the end
   of the log, or no rest before it, is a :class:`CalibrationError`.
3. :func:`estimate_speed`: a coarse search for the speed (the rear-axle
   event follows the front one by wheelbase / speed) with the start
   vehicle; the fit then refines it (:func:`fit_vehicle`).
4. :func:`fit_vehicle`: bounded non-linear least squares
   (``scipy.optimize.least_squares``) of the simulated against the measured
   vertical acceleration at the IMU's position (and pitch rate where the
   IMU has a gyro) over each crossing's window, from several starting
   points, several crossings at once (vehicle parameters shared, the time
   offset and the speed per crossing); standard errors from the Jacobian
   at the optimum, correlations, identifiability flags.

The model is the core's half-car through ``chain``'s public functions
(``road_excitation``, ``vehicle_response``, ``body_vertical_acceleration``);
:func:`imu_point_response` gives its output at the IMU's position.
Conventions: the IMU's position is measured behind the body's CG (m; ahead
is negative), pitch theta > 0 nose down, which is a positive rate about the
seat's y axis (REP 103: x forward, y left, z up).
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass, field, fields, replace

import numpy as np

from . import chain
from .errors import HumpsError
from .imu_stream import StreamConfig, quaternion_matrices, resample
from .params import HumpDesign, ParameterError, RunOptions, VehicleParams, kmh_to_mps, unrounded_kmh

DEFAULT_FIT = ("front_spring_stiffness_npm", "rear_spring_stiffness_npm",
               "front_damper_extension_nspm", "rear_damper_extension_nspm")
"""Suspension stiffness and damping per axle: what a hump crossing determines best."""

FITTABLE = ("body_mass_kg", "front_unsprung_mass_kg", "rear_unsprung_mass_kg",
            "body_pitch_inertia_kgm2", "front_tyre_stiffness_npm", "rear_tyre_stiffness_npm",
            "front_spring_stiffness_npm", "rear_spring_stiffness_npm",
            "front_tyre_damping_nspm", "rear_tyre_damping_nspm",
            "front_damper_extension_nspm", "front_damper_compression_nspm",
            "rear_damper_extension_nspm", "rear_damper_compression_nspm")
"""VehicleParams fields ``fit_vehicle`` accepts (geometry and exponents stay as given:
the speed estimate needs the wheelbase, and the exponents are a model choice)."""

TIED = {"front_damper_compression_nspm": "front_damper_extension_nspm",
        "rear_damper_compression_nspm": "rear_damper_extension_nspm"}
"""A damper's compression rate follows its extension rate (keeping the start vehicle's
ratio) unless it is fitted itself."""

BOUND_FACTOR = 5.0
"""A vehicle parameter is searched within [start / 5, start * 5]."""
SPEED_BOUND_FACTOR = 1.3
"""An estimated speed is refined within [coarse / 1.3, coarse * 1.3]."""
OFFSET_BOUND_S = 0.25
"""The front-axle event is refined within +-0.25 s of its detected onset."""
SIM_RATE_HZ = 1000.0
"""The model's rate: RK4 at 1 ms resolves the wheel hop (10-15 Hz) to well under 0.1 %."""
RELATIVE_SE_LIMIT = 0.10
"""A parameter with a relative standard error above 10 % is not identifiable."""
CORRELATION_LIMIT = 0.98
"""|correlation| above this with another parameter: not identifiable on its own."""
MIN_REST_S = 0.5
"""Rest (or steady driving on a smooth road) needed before a crossing: bias and noise."""
SETTLE_S = 1.0
"""Quiet time needed after a crossing's last activity before the end of the log."""
PRE_WINDOW_S = 0.5
"""The fit window starts this long before the detected onset (it anchors the offset)."""
POST_WINDOW_S = 1.5
"""... and ends this long after the last activity (the body's decay)."""
RESIDUAL_LIMIT = 3.0
"""A fit whose residual RMS exceeds this many times the at-rest noise does not explain the
data (a wrong geometry, speed or start vehicle): its rates are not results.  The worked
example's fit is at 1.07 times, a height given 10 % wrong at 2.6 times."""


class CalibrationError(HumpsError, ValueError):
    """The data cannot be calibrated against: the message says why, in one line."""


# --------------------------------------------------------------------------- the IMU series

@dataclass(frozen=True)
class SeatSeries:
    """IMU data in the seat's axes, gravity removed, on a uniform grid.

    ``time_s`` from the first sample; ``vertical_mps2`` the z acceleration;
    ``pitch_rate_radps`` the rate about y (None without a gyro);
    ``raw_mps2`` (n, 3) the mapped acceleration *with* gravity (for the
    at-rest level); ``gaps_s`` the (start, end) of jumps longer than the
    stream's ``max_gap_s`` (bridged by the grid, so a crossing must not
    contain one).
    """

    time_s: np.ndarray
    vertical_mps2: np.ndarray
    pitch_rate_radps: np.ndarray | None
    raw_mps2: np.ndarray
    sample_rate_hz: float
    gravity: str
    gravity_mps2: float
    gaps_s: tuple = ()
    dropped: int = 0


def _rate_from_stamps(stamps_ns: np.ndarray) -> float:
    # As core.imu_stream: the mean of the regular intervals, snapped to whole hertz.
    intervals = np.diff(stamps_ns).astype(float)
    median = float(np.median(intervals))
    regular = intervals[(intervals > 0.5 * median) & (intervals < 1.5 * median)]
    rate = 1e9 / float(np.mean(regular if regular.size else intervals))
    if abs(rate - round(rate)) <= 0.005 * rate and round(rate) >= 1:
        rate = float(round(rate))
    return rate


def seat_series(stamps_ns, acceleration, angular_velocity=None, orientation=None,
                config: StreamConfig | None = None) -> SeatSeries:
    """Raw IMU samples -> :class:`SeatSeries` (see the module docstring).

    Samples with a NaN, a zero stamp or a stamp not after the previous one
    are dropped (counted in ``dropped``); gravity is removed as
    ``config.gravity`` says (``static``: g along the seat's z after the axis
    map; ``orientation``: by each sample's quaternion; ``none``).
    """
    config = config or StreamConfig(window_s=0.0, head_estimate=False)
    stamps = np.asarray(stamps_ns, dtype=np.int64).reshape(-1)
    n = stamps.size
    acc = np.asarray(acceleration, dtype=float).reshape(n, 3)
    gyro = None if angular_velocity is None else np.asarray(angular_velocity,
                                                              dtype=float).reshape(n, 3)
    quat = None if orientation is None else np.asarray(orientation, dtype=float).reshape(n, 4)
    good = (stamps != 0) & np.all(np.isfinite(acc), axis=1)
    if gyro is not None:
        good &= np.all(np.isfinite(gyro), axis=1)
    use_quat = config.gravity == "orientation" and quat is not None
    if use_quat:
        good &= np.all(np.isfinite(quat), axis=1)
    keep = np.flatnonzero(good)
    if keep.size:
        # Time must move forward: keep a sample only after the largest stamp before it.
        before = np.maximum.accumulate(np.concatenate([[np.iinfo(np.int64).min],
                                                       stamps[keep][:-1]]))
        keep = keep[stamps[keep] > before]
    if keep.size < 10:
        raise CalibrationError(f"only {keep.size} usable IMU samples: nothing to calibrate")
    stamps, acc = stamps[keep], acc[keep]
    gyro = None if gyro is None else gyro[keep]
    mapping = config.mapping
    raw = acc @ mapping.T
    g = config.gravity_mps2
    if use_quat:
        g_sensor = g * quaternion_matrices(quat[keep])[:, 2, :]
        free = (acc - g_sensor) @ mapping.T
    elif config.gravity == "none":
        free = raw.copy()
    else:
        free = raw.copy()
        free[:, 2] -= g
    rate = config.sample_rate_hz or _rate_from_stamps(stamps)
    period_ns = int(round(1e9 / rate))
    grid = stamps[0] + period_ns * np.arange((int(stamps[-1] - stamps[0])) // period_ns + 1,
                                             dtype=np.int64)
    columns = [free[:, 2:3], raw]
    if gyro is not None:
        columns.append((gyro @ mapping.T)[:, 1:2])
    values = resample(stamps, np.hstack(columns), grid)
    jumps = np.flatnonzero(np.diff(stamps) > config.max_gap_s * 1e9)
    gaps = tuple(((stamps[i] - stamps[0]) / 1e9, (stamps[i + 1] - stamps[0]) / 1e9)
                 for i in jumps)
    return SeatSeries(time_s=(grid - grid[0]) / 1e9, vertical_mps2=values[:, 0],
                      pitch_rate_radps=values[:, 4] if gyro is not None else None,
                      raw_mps2=values[:, 1:4], sample_rate_hz=float(rate),
                      gravity=config.gravity, gravity_mps2=g, gaps_s=gaps,
                      dropped=int(n - keep.size))


# --------------------------------------------------------------------------- crossings

@dataclass(frozen=True)
class Crossing:
    """One crossing found in a :class:`SeatSeries` (times in s from its first sample).

    ``front_event_s``: the detected onset (the front axle meeting the hump,
    to within the detection's lag); ``end_s``: the last sample above the
    threshold; ``window_s``: the samples the fit compares; ``rest_s``: the
    quiet stretch before it that gave the bias (its mean, removed) and the
    noise (its standard deviation).
    """

    index: int
    front_event_s: float
    end_s: float
    window_s: tuple
    rest_s: tuple
    bias_vertical_mps2: float
    noise_vertical_mps2: float
    bias_pitch_rate_radps: float | None
    noise_pitch_rate_radps: float | None
    rest_level_mps2: float
    threshold_mps2: float


def _moving_average(x: np.ndarray, n: int) -> np.ndarray:
    if n <= 1:
        return x
    kernel = np.ones(n) / n
    return np.convolve(x, kernel, mode="same")


def detect_crossings(series: SeatSeries, threshold_sigma: float = 8.0,
                     min_level_mps2: float = 0.2, quiet_s: float = 2.0,
                     check_units: bool = True) -> list[Crossing]:
    """The crossings of ``series``; a :class:`CalibrationError` when there is none usable.

    A sample is active where the vertical acceleration, smoothed over 30 ms,
    departs from the log's median by more than ``threshold_sigma`` times the
    noise (estimated from the first differences, robustly: a crossing is a
    small part of a log) and at least ``min_level_mps2``.  Active samples
    less than ``quiet_s`` apart belong to one crossing.  The onset is walked
    back from the first active sample to where the departure fell below
    two noise levels.
    """
    t, a = series.time_s, series.vertical_mps2
    rate = series.sample_rate_hz
    g = series.gravity_mps2
    if check_units and series.gravity != "none":
        # Before anything else: data in other units would find no crossing, or a wrong one.
        level = float(np.median(np.linalg.norm(series.raw_mps2, axis=1)))
        if not 0.8 * g <= level <= 1.2 * g:
            raise CalibrationError(
                f"the at-rest level (the acceleration's typical magnitude) is {level:.4g} "
                f"m/s^2, far from g = {g:g} m/s^2: wrong units (data in g need --units g) or "
                "no gravity in the data (then --gravity none)")
    diff = np.diff(a)
    noise = float(1.4826 * np.median(np.abs(diff - np.median(diff))) / math.sqrt(2.0))
    noise = max(noise, 1e-6)
    smooth = _moving_average(a - np.median(a), max(1, int(round(0.03 * rate))))
    threshold = max(threshold_sigma * noise, min_level_mps2)
    active = np.flatnonzero(np.abs(smooth) > threshold)
    duration = t[-1]
    if active.size == 0:
        raise CalibrationError(
            f"no crossing found: the vertical acceleration never departs from its at-rest "
            f"level by more than {threshold:.3g} m/s^2 (max {np.max(np.abs(smooth)):.3g} "
            f"m/s^2 over {duration:.1f} s; noise {noise:.3g} m/s^2)")
    breaks = np.flatnonzero(np.diff(active) > quiet_s * rate)
    groups = np.split(active, breaks + 1)
    crossings = []
    previous_end = 0.0
    for number, group in enumerate(groups):
        first, last = int(group[0]), int(group[-1])
        onset = first
        while onset > 0 and abs(smooth[onset - 1]) > 2.0 * noise:
            onset -= 1
        onset_s, end_s = float(t[onset]), float(t[last])
        where = f"crossing {number + 1} (onset at {onset_s:.2f} s)"
        rest_end = onset_s - 0.1
        rest_start = max(previous_end + SETTLE_S if number else 0.0, rest_end - 5.0)
        if rest_end - rest_start < MIN_REST_S:
            raise CalibrationError(
                f"{where}: only {max(rest_end - rest_start, 0.0):.2f} s of rest before it; "
                f"record at least {MIN_REST_S:g} s at rest or in steady driving first")
        if duration - end_s < SETTLE_S:
            raise CalibrationError(
                f"{where}: cut off by the end of the log (still moving at {end_s:.2f} s of "
                f"{duration:.2f} s); record at least {SETTLE_S:g} s after the hump")
        rest = (t >= rest_start) & (t <= rest_end)
        raw_mean = series.raw_mps2[rest].mean(axis=0)
        level = float(np.linalg.norm(raw_mean))
        if check_units and series.gravity != "none" and not 0.8 * g <= level <= 1.2 * g:
            raise CalibrationError(
                f"{where}: the at-rest acceleration is {level:.4g} m/s^2, far from g = "
                f"{g:g} m/s^2: wrong units (data in g need --units g) or no gravity in the "
                "data (then --gravity none)")
        window = (max(onset_s - PRE_WINDOW_S, rest_start), min(end_s + POST_WINDOW_S, duration))
        for gap in series.gaps_s:
            if gap[1] > window[0] and gap[0] < window[1]:
                raise CalibrationError(f"{where}: a gap in the samples from {gap[0]:.3f} to "
                                       f"{gap[1]:.3f} s lies inside the crossing")
        q = series.pitch_rate_radps
        crossings.append(Crossing(
            index=number, front_event_s=onset_s, end_s=end_s, window_s=window,
            rest_s=(rest_start, rest_end),
            bias_vertical_mps2=float(a[rest].mean()), noise_vertical_mps2=float(a[rest].std()),
            bias_pitch_rate_radps=None if q is None else float(q[rest].mean()),
            noise_pitch_rate_radps=None if q is None else float(q[rest].std()),
            rest_level_mps2=level, threshold_mps2=threshold))
        previous_end = end_s
    return crossings


# --------------------------------------------------------------------------- the model

def imu_point_response(vehicle: VehicleParams, design: HumpDesign, speed_mps: float,
                       duration_s: float, imu_behind_cg_m: float,
                       sample_rate_hz: float = SIM_RATE_HZ, unilateral_tyre: bool = False):
    """The model at the IMU: time (s, front axle meets the hump at 0), vertical
    acceleration (m/s^2) and pitch rate (rad/s), or None when the run diverged."""
    options = RunOptions(duration_s=duration_s, sample_rate_hz=sample_rate_hz)
    excitation = chain.road_excitation(design, speed_mps, options, vehicle.wheelbase_m)
    motion = chain.vehicle_response(vehicle, excitation, unilateral_tyre)
    if not motion.success:
        return None
    time = np.arange(options.samples) * options.sample_period_s
    return (time, chain.body_vertical_acceleration(imu_behind_cg_m, motion),
            motion.body_pitch_rate_radps)


@dataclass(frozen=True)
class CrossingData:
    """What the fit compares for one crossing (measured series cut to its window).

    ``speed_mps`` is the given or first-estimated speed, ``estimate_speed``
    whether the fit refines it; ``front_event_s`` the detected onset (the
    fit refines it unless the time offset is fixed).
    """

    time_s: np.ndarray
    vertical_mps2: np.ndarray
    pitch_rate_radps: np.ndarray | None
    noise_vertical_mps2: float
    noise_pitch_rate_radps: float | None
    design: HumpDesign
    speed_mps: float
    estimate_speed: bool
    front_event_s: float
    label: str = ""


def crossing_data(series: SeatSeries, crossing: Crossing, design: HumpDesign,
                  speed_mps: float | None, use_pitch_rate: bool = True,
                  label: str = "") -> CrossingData:
    """Cut a crossing's window out of ``series``, bias removed.

    ``speed_mps`` None: to be estimated (filled in by :func:`estimate_speed`).
    """
    mask = (series.time_s >= crossing.window_s[0]) & (series.time_s <= crossing.window_s[1])
    q = series.pitch_rate_radps
    use_q = use_pitch_rate and q is not None
    return CrossingData(
        time_s=series.time_s[mask], vertical_mps2=series.vertical_mps2[mask]
        - crossing.bias_vertical_mps2,
        pitch_rate_radps=(q[mask] - crossing.bias_pitch_rate_radps) if use_q else None,
        noise_vertical_mps2=max(crossing.noise_vertical_mps2, 1e-3),
        noise_pitch_rate_radps=max(crossing.noise_pitch_rate_radps, 1e-4) if use_q else None,
        design=design, speed_mps=float(speed_mps) if speed_mps else float("nan"),
        estimate_speed=speed_mps is None, front_event_s=crossing.front_event_s, label=label)


def _sim_duration(data: CrossingData, speed_mps: float) -> float:
    # Long enough for the latest offset the bounds allow, fixed per evaluation grid.
    span = data.time_s[-1] - (data.front_event_s - OFFSET_BOUND_S) + 0.05
    return float(min(max(span, 0.5), 600.0))


def predicted(vehicle: VehicleParams, data: CrossingData, speed_mps: float,
              front_event_s: float, imu_behind_cg_m: float,
              sample_rate_hz: float = SIM_RATE_HZ, unilateral_tyre: bool = False):
    """Model vertical acceleration and pitch rate at the measured times (rest before the
    front axle meets the hump at ``front_event_s``); None when the run diverged."""
    run = imu_point_response(vehicle, data.design, speed_mps, _sim_duration(data, speed_mps),
                             imu_behind_cg_m, sample_rate_hz, unilateral_tyre)
    if run is None:
        return None
    tau, acc, rate = run
    local = data.time_s - front_event_s
    a = np.interp(local, tau, acc, left=0.0, right=acc[-1])
    q = None if data.pitch_rate_radps is None else np.interp(local, tau, rate, left=0.0,
                                                              right=rate[-1])
    return a, q


def axle_delay_speed(series: SeatSeries, crossing: Crossing, wheelbase_m: float,
                     design: HumpDesign, low_kmh: float = 5.0, high_kmh: float = 120.0):
    """The speed [m/s] at which the wheels' impacts in the crossing line up, or None where
    the rate does not carry them (under 20 Hz).

    Each wheel strikes at the hump's entry and exit: at t0, t0 + L / v (the
    front wheel), t0 + wheelbase / v and t0 + (L + wheelbase) / v (the rear
    one), t0 near the detected onset.  The (t0, v) whose four times collect
    the most of the wheels' impact envelope (``core.survey``'s band above the
    body modes) is taken; anchoring at the onset keeps the wheel's own entry
    to exit lag from passing for the axle delay.  It bounds the speed search
    of :func:`estimate_speed`, whose shape match alone, from a start vehicle
    far from the truth, can prefer a speed twice the truth's.
    """
    from . import survey

    rate = series.sample_rate_hz
    if rate < survey.WHEEL_BAND_MIN_RATE_HZ:
        return None
    sig = survey.signals(series.vertical_mps2, rate)
    env = survey.moving_average(sig.wheels * sig.wheels, max(int(round(0.03 * rate)), 1))
    t = np.arange(env.size) / rate
    onset = crossing.front_event_s
    t0 = onset + np.arange(-0.1, 0.1001, 1.0 / rate)
    speeds = kmh_to_mps(np.exp(np.arange(math.log(low_kmh), math.log(high_kmh),
                                          math.log(1.003))))
    score = np.zeros((t0.size, speeds.size))
    for d in (0.0, design.length_m, wheelbase_m, design.length_m + wheelbase_m):
        times = t0[:, None] + d / speeds[None, :]
        score += np.interp(times, t, env, left=0.0, right=0.0)
    i, k = np.unravel_index(int(np.argmax(score)), score.shape)
    if not score[i, k] > 0.0:
        return None
    return float(speeds[k])


def estimate_speed(vehicle: VehicleParams, data: CrossingData, imu_behind_cg_m: float,
                   low_kmh: float = 5.0, high_kmh: float = 120.0,
                   unilateral_tyre: bool = False) -> tuple[float, float]:
    """A first speed (m/s) and front-axle event (s) from the start vehicle.

    The rear axle meets the hump a wheelbase / speed after the front one, and
    each wheel is on the hump for length / speed: the speed sets where the
    rear-axle event and both exits fall.  For candidate speeds (a 4 %
    geometric grid, then 0.5 % steps around the best) and front-axle events
    near the onset (10 ms, then 2 ms steps), the model's shape (scaled by
    its best amplitude, since the start vehicle's rates are not the
    truth's) is compared with the measurement; the best pair is returned.
    :func:`fit_vehicle` refines both, with their standard errors.
    """
    m = data.vertical_mps2

    def search(speeds, offsets, best):
        for v in speeds:
            run = imu_point_response(vehicle, data.design, float(v), _sim_duration(data, v),
                                     imu_behind_cg_m, 500.0, unilateral_tyre)
            if run is None:
                continue
            tau, acc, _ = run
            for t0 in offsets:
                s = np.interp(data.time_s - t0, tau, acc, left=0.0, right=acc[-1])
                ss = float(s @ s)
                if ss <= 0.0:
                    continue
                scale = max(float(s @ m) / ss, 0.0)
                cost = float(np.sum((m - scale * s) ** 2))
                if cost < best[0]:
                    best = (cost, float(v), float(t0))
        return best

    coarse = kmh_to_mps(np.exp(np.arange(math.log(low_kmh), math.log(high_kmh),
                                          math.log(1.04))))
    best = search(coarse, data.front_event_s + np.arange(-0.1, 0.1001, 0.01),
                  (math.inf, float(coarse[0]), data.front_event_s))
    fine = best[1] * np.exp(np.arange(-8, 9) * math.log(1.005))
    best = search(fine, best[2] + np.arange(-0.01, 0.01001, 0.002), best)
    return best[1], best[2]


# --------------------------------------------------------------------------- the fit

@dataclass
class CalibrationResult:
    """The fitted vehicle and how well the data determine it.

    ``fitted``, ``standard_error``, ``relative_standard_error`` and
    ``identifiable`` are keyed by the VehicleParams field; ``correlation``
    is over ``parameter_names`` (vehicle parameters first, then each
    crossing's time offset and speed where fitted); ``crossings`` holds per
    crossing the speed (km/h) and its standard error (None when given), the
    front-axle event and axle delay (s) with their standard errors, the
    residual RMS; ``evaluations`` counts model runs.
    """

    vehicle: VehicleParams
    start: VehicleParams
    fitted: dict
    start_values: dict
    standard_error: dict
    relative_standard_error: dict
    identifiable: dict
    tied: dict
    parameter_names: list
    correlation: np.ndarray
    residual_rms_mps2: float
    noise_rms_mps2: float
    residual_rms_pitch_radps: float | None
    noise_pitch_radps: float | None
    crossings: list
    evaluations: int
    starts: list
    warnings: list
    success: bool
    message: str
    series: list = field(default_factory=list)
    unilateral_tyre: bool = False      # the tyre law of the model fitted


class _Problem:
    """Parameter vector <-> vehicle and crossing values; residuals; Jacobian."""

    def __init__(self, start: VehicleParams, crossings, names, imu_behind_cg_m, fit_offset,
                 sample_rate_hz, workers, unilateral_tyre=False):
        self.start = start
        self.unilateral_tyre = bool(unilateral_tyre)
        self.crossings = list(crossings)
        self.names = list(names)
        self.imu = float(imu_behind_cg_m)
        self.rate = sample_rate_hz
        self.workers = workers
        self.evaluations = 0
        self._count_lock = threading.Lock()    # the Jacobian's columns may run on threads
        self.p0 = np.array([getattr(start, n) for n in self.names], dtype=float)
        self.ratios = {}
        for tied, leader in TIED.items():
            if tied not in self.names and leader in self.names:
                lead = getattr(start, leader)
                self.ratios[tied] = (leader, getattr(start, tied) / lead if lead > 0 else 1.0)
        # Per crossing: index of its offset and its log speed in x (or None).
        self.slots = []
        k = len(self.names)
        labels = list(self.names)
        for i, c in enumerate(self.crossings):
            off = spd = None
            tag = c.label or f"crossing_{i + 1}"
            if fit_offset:
                off, k = k, k + 1
                labels.append(f"{tag}.front_event_s")
            if c.estimate_speed:
                spd, k = k, k + 1
                labels.append(f"{tag}.speed_mps")
            self.slots.append((off, spd))
        self.labels = labels
        self.size = k
        lower = np.full(k, -math.log(BOUND_FACTOR))
        upper = np.full(k, math.log(BOUND_FACTOR))
        for off, spd in self.slots:
            if off is not None:
                lower[off], upper[off] = -OFFSET_BOUND_S, OFFSET_BOUND_S
            if spd is not None:
                lower[spd], upper[spd] = -math.log(SPEED_BOUND_FACTOR), math.log(SPEED_BOUND_FACTOR)
        self.lower, self.upper = lower, upper
        self.sizes = [c.time_s.size * (2 if c.pitch_rate_radps is not None else 1)
                      for c in self.crossings]

    def vehicle(self, x) -> VehicleParams:
        values = dict(zip(self.names, self.p0 * np.exp(x[:len(self.names)])))
        for tied, (leader, ratio) in self.ratios.items():
            values[tied] = values[leader] * ratio
        return replace(self.start, **{k: float(v) for k, v in values.items()})

    def crossing_values(self, x, i):
        c = self.crossings[i]
        off, spd = self.slots[i]
        t0 = c.front_event_s + (x[off] if off is not None else 0.0)
        v = c.speed_mps * (math.exp(x[spd]) if spd is not None else 1.0)
        return t0, v

    def block(self, vehicle, x, i) -> np.ndarray:
        c = self.crossings[i]
        t0, v = self.crossing_values(x, i)
        with self._count_lock:
            self.evaluations += 1
        out = predicted(vehicle, c, v, t0, self.imu, self.rate, self.unilateral_tyre)
        if out is None:
            # A diverged run: a large, finite residual keeps the solver away from it.
            return np.full(self.sizes[i], 1e3)
        a, q = out
        r = (a - c.vertical_mps2) / c.noise_vertical_mps2
        if q is not None:
            r = np.concatenate([r, (q - c.pitch_rate_radps) / c.noise_pitch_rate_radps])
        return r

    def residuals(self, x) -> np.ndarray:
        try:
            vehicle = self.vehicle(x)
        except ParameterError:
            return np.full(sum(self.sizes), 1e3)
        return np.concatenate([self.block(vehicle, x, i) for i in range(len(self.crossings))])

    def jacobian(self, x, step=1e-6):
        """Forward differences; a crossing's own offset and speed touch only its block."""
        base = self.residuals(x)
        starts = np.cumsum([0] + self.sizes)
        jac = np.zeros((base.size, self.size))
        columns = []
        for j in range(self.size):
            h = step if x[j] + step <= self.upper[j] else -step
            xj = x.copy()
            xj[j] += h
            columns.append((j, h, xj))

        def column(item):
            j, h, xj = item
            if j < len(self.names):
                return j, (self.residuals(xj) - base) / h, None
            i = next(i for i, s in enumerate(self.slots) if j in s)
            vehicle = self.vehicle(xj)
            return j, (self.block(vehicle, xj, i) - base[starts[i]:starts[i + 1]]) / h, i

        if self.workers > 1:
            from concurrent.futures import ThreadPoolExecutor

            with ThreadPoolExecutor(max_workers=self.workers) as pool:
                results = list(pool.map(column, columns))
        else:
            results = [column(item) for item in columns]
        for j, values, i in results:
            if i is None:
                jac[:, j] = values
            else:
                jac[starts[i]:starts[i + 1], j] = values
        return jac


def _starting_points(size_vehicle: int, total: int, starts: int, seed: int) -> list:
    rng = np.random.default_rng(seed)
    points = [np.zeros(total)]
    for _ in range(max(starts, 1) - 1):
        x = np.zeros(total)
        # Spread over a factor of two either way: the start vehicle is a library car, the
        # truth a car of the same kind, rarely further off than that.
        x[:size_vehicle] = rng.uniform(-math.log(2.0), math.log(2.0), size_vehicle)
        points.append(x)
    return points


def fit_vehicle(start: VehicleParams, crossings, fit=DEFAULT_FIT, imu_behind_cg_m: float = 0.0,
                fit_time_offset: bool = True, starts: int = 3, seed: int = 0,
                sample_rate_hz: float = SIM_RATE_HZ, workers: int = 1,
                keep_series: bool = True, unilateral_tyre: bool = False) -> CalibrationResult:
    """Fit ``fit`` (VehicleParams fields) to ``crossings`` (:class:`CrossingData`).

    Parameters are searched as log(value / start value) within a factor of
    ``BOUND_FACTOR``; each crossing's front-axle event (within
    ``OFFSET_BOUND_S`` of its onset) unless ``fit_time_offset`` is False,
    and its speed where ``estimate_speed`` (as log, within
    ``SPEED_BOUND_FACTOR``).  Residuals are the measured minus simulated
    vertical acceleration and pitch rate, each divided by its at-rest
    noise.  ``starts`` starting points (the start vehicle first, the others
    seeded, within a factor of two); the best optimum is kept.

    The covariance is s^2 (J^T J)^-1 with s^2 the residual variance per
    degree of freedom (so a noise level estimated too low does not shrink
    the errors); the standard error of a value p = p0 exp(x) is p se(x).
    A parameter is flagged not identifiable when its relative standard
    error exceeds ``RELATIVE_SE_LIMIT``, its |correlation| with another
    parameter exceeds ``CORRELATION_LIMIT``, or it ends on a bound.
    """
    from scipy.optimize import least_squares

    names = list(dict.fromkeys(fit))
    for name in names:
        if name not in FITTABLE:
            raise ParameterError("fit", name, "VehicleParams fields among " + ", ".join(FITTABLE))
    if not names:
        raise ParameterError("fit", [], "at least one parameter")
    crossings = list(crossings)
    if not crossings:
        raise ParameterError("crossings", [], "at least one crossing")
    for c in crossings:
        if not (c.speed_mps > 0.0):
            raise ParameterError("speed_mps", c.speed_mps, "> 0 (estimate it first)")
    problem = _Problem(start, crossings, names, imu_behind_cg_m, fit_time_offset,
                       sample_rate_hz, workers, unilateral_tyre)
    m = sum(problem.sizes)
    if m <= problem.size:
        raise CalibrationError(f"{m} samples for {problem.size} parameters: too few")
    runs = []
    for x0 in _starting_points(len(names), problem.size, starts, seed):
        result = least_squares(problem.residuals, x0, jac=problem.jacobian,
                               bounds=(problem.lower, problem.upper), x_scale="jac",
                               method="trf", xtol=1e-8, ftol=1e-8, gtol=1e-8, max_nfev=100)
        runs.append(result)
    best = min(runs, key=lambda r: r.cost)
    x = best.x
    jac = problem.jacobian(x)
    residual = problem.residuals(x)
    dof = max(m - problem.size, 1)
    s2 = float(residual @ residual) / dof
    u, sv, vt = np.linalg.svd(jac, full_matrices=False)
    tiny = sv <= sv[0] * 1e-12 if sv.size else np.zeros(0, bool)
    inv_sv2 = np.where(tiny, np.inf, 1.0 / np.where(tiny, 1.0, sv) ** 2)
    # A singular direction makes the parameters along it undetermined: infinite variance.
    with np.errstate(invalid="ignore"):
        cov = s2 * (vt.T * np.where(np.isinf(inv_sv2), 1e30, inv_sv2)) @ vt
    se_x = np.sqrt(np.maximum(np.diag(cov), 0.0))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(se_x, se_x)
    corr = np.clip(np.nan_to_num(corr), -1.0, 1.0)
    vehicle = problem.vehicle(x)
    fitted, se, rel, ident, start_values = {}, {}, {}, {}, {}
    warnings = []
    for j, name in enumerate(names):
        value = float(getattr(vehicle, name))
        fitted[name] = value
        start_values[name] = float(getattr(start, name))
        se[name] = float(value * se_x[j]) if se_x[j] < 1e3 else float("inf")
        rel[name] = float(se_x[j]) if se_x[j] < 1e3 else float("inf")
        others = np.abs(np.delete(corr[j], j)) if problem.size > 1 else np.zeros(0)
        worst = float(others.max()) if others.size else 0.0
        on_bound = abs(x[j] - problem.lower[j]) < 1e-6 or abs(x[j] - problem.upper[j]) < 1e-6
        reasons = []
        if rel[name] > RELATIVE_SE_LIMIT:
            reasons.append(f"relative standard error {rel[name]:.0%}")
        if worst > CORRELATION_LIMIT:
            k = int(np.argmax(np.where(np.arange(problem.size) == j, 0.0, np.abs(corr[j]))))
            reasons.append(f"correlation {corr[j, k]:+.3f} with {problem.labels[k]}")
        if on_bound:
            reasons.append("ended on its search bound (start / 5 or start * 5)")
        ident[name] = not reasons
        if reasons:
            warnings.append(f"{name} is not identifiable from these crossings: "
                            + "; ".join(reasons))
    per_crossing, series = [], []
    starts_idx = np.cumsum([0] + problem.sizes)
    acc_res, acc_noise, q_res, q_noise = [], [], [], []
    for i, c in enumerate(crossings):
        off, spd = problem.slots[i]
        t0, v = problem.crossing_values(x, i)
        block = residual[starts_idx[i]:starts_idx[i + 1]]
        n_a = c.time_s.size
        ra = block[:n_a] * c.noise_vertical_mps2
        acc_res.append(ra)
        acc_noise.append(c.noise_vertical_mps2)
        entry = {"label": c.label or f"crossing_{i + 1}", "design": c.design.describe(),
                 "speed_kmh": unrounded_kmh(v), "speed_estimated": c.estimate_speed,
                 "speed_standard_error_kmh": float(unrounded_kmh(v * se_x[spd])) if spd is not None
                 else None,
                 "front_event_s": t0,
                 "front_event_standard_error_s": float(se_x[off]) if off is not None else None,
                 "axle_delay_s": vehicle.wheelbase_m / v,
                 "axle_delay_standard_error_s": float(vehicle.wheelbase_m / v * se_x[spd])
                 if spd is not None else None,
                 "rear_event_s": t0 + vehicle.wheelbase_m / v,
                 "window_s": [float(c.time_s[0]), float(c.time_s[-1])],
                 "samples": int(n_a),
                 "residual_rms_mps2": float(np.sqrt(np.mean(ra ** 2))),
                 "noise_rms_mps2": c.noise_vertical_mps2}
        if c.pitch_rate_radps is not None:
            rq = block[n_a:] * c.noise_pitch_rate_radps
            q_res.append(rq)
            q_noise.append(c.noise_pitch_rate_radps)
            entry["residual_rms_pitch_radps"] = float(np.sqrt(np.mean(rq ** 2)))
            entry["noise_rms_pitch_radps"] = c.noise_pitch_rate_radps
        if spd is not None and abs(x[spd]) > math.log(SPEED_BOUND_FACTOR) - 1e-6:
            warnings.append(f"{entry['label']}: the speed ended on its search bound; the "
                            "estimate is not reliable (give --speed-kmh)")
        per_crossing.append(entry)
        if keep_series:
            out = predicted(vehicle, c, v, t0, imu_behind_cg_m, sample_rate_hz,
                            unilateral_tyre)
            series.append({"time_s": c.time_s, "measured_mps2": c.vertical_mps2,
                           "simulated_mps2": out[0] if out else None,
                           "measured_pitch_rate_radps": c.pitch_rate_radps,
                           "simulated_pitch_rate_radps": out[1] if out else None,
                           "front_event_s": t0, "rear_event_s": entry["rear_event_s"],
                           "sample_rate_hz": 1.0 / float(np.median(np.diff(c.time_s))),
                           "label": entry["label"]})
    res_a = np.concatenate(acc_res)
    noise_a = float(np.sqrt(np.mean(np.square(acc_noise))))
    rms_a = float(np.sqrt(np.mean(res_a ** 2)))
    rms_q = float(np.sqrt(np.mean(np.concatenate(q_res) ** 2))) if q_res else None
    noise_q = float(np.sqrt(np.mean(np.square(q_noise)))) if q_noise else None
    if rms_a > 2.0 * noise_a:
        warnings.append(f"the residual RMS ({rms_a:.3g} m/s^2) is {rms_a / noise_a:.1f} times "
                        f"the at-rest noise ({noise_a:.3g} m/s^2): the model does not explain "
                        "the data well (hump geometry, IMU position, speed or the unfitted "
                        "parameters may be wrong)")
    tied = {t: f"{leader} x {ratio:.6g}" for t, (leader, ratio) in problem.ratios.items()}
    return CalibrationResult(
        vehicle=vehicle, start=start, fitted=fitted, start_values=start_values,
        standard_error=se, relative_standard_error=rel, identifiable=ident, tied=tied,
        parameter_names=list(problem.labels), correlation=corr,
        residual_rms_mps2=rms_a, noise_rms_mps2=noise_a, residual_rms_pitch_radps=rms_q,
        noise_pitch_radps=noise_q, crossings=per_crossing, evaluations=problem.evaluations,
        starts=[{"cost": float(r.cost), "nfev": int(r.nfev), "status": int(r.status)}
                for r in runs],
        warnings=warnings, success=bool(best.success), message=str(best.message),
        series=series, unilateral_tyre=bool(unilateral_tyre))


def result_summary(result: CalibrationResult) -> dict:
    """The JSON-ready dict of ``humps calibrate --json`` (without the series)."""
    from .modal import modal_analysis

    try:
        modal = modal_analysis(result.vehicle).to_dict()
    except ValueError as exc:
        modal = {"error": str(exc)}
    first = result.crossings[0]
    return {
        "fitted": result.fitted,
        "start": result.start_values,
        "standard_error": result.standard_error,
        "relative_standard_error": result.relative_standard_error,
        "identifiable": result.identifiable,
        "tied": result.tied,
        "correlation": {"parameters": result.parameter_names,
                        "matrix": [[float(v) for v in row] for row in result.correlation]},
        "residual_rms_mps2": result.residual_rms_mps2,
        "noise_rms_mps2": result.noise_rms_mps2,
        "residual_rms_pitch_radps": result.residual_rms_pitch_radps,
        "noise_rms_pitch_radps": result.noise_pitch_radps,
        "speed_kmh": first["speed_kmh"],
        "speed_standard_error_kmh": first["speed_standard_error_kmh"],
        "crossings": result.crossings,
        "modal": modal,
        "evaluations": result.evaluations,
        "starts": result.starts,
        "warnings": result.warnings,
        "success": result.success,
        "message": result.message,
        "tyre": "unilateral" if result.unilateral_tyre else "bilateral",
        "vehicle": {f.name: float(getattr(result.vehicle, f.name)) for f in fields(VehicleParams)},
    }


__all__ = ["DEFAULT_FIT", "FITTABLE", "TIED", "CalibrationError", "SeatSeries", "seat_series",
           "Crossing", "detect_crossings", "imu_point_response", "CrossingData", "crossing_data",
           "predicted", "estimate_speed", "CalibrationResult", "fit_vehicle", "result_summary"]

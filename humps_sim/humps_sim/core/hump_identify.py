"""What hump a surveyed crossing probably is, given the car: shape family, length, height.

Pure functions, SI units, no ROS.  The model is the calibration's
(``core.calibration.imu_point_response``: the product's half-car through
``chain``, started at rest, the front axle meeting the hump at the crossing's
front-axle event) with the vehicle known; what is fitted is the road.  Two
channels where the drive has a gyro: the vertical acceleration at the device
and the body's pitch rate, each divided by its own level over the road
before the crossing (``LEVEL_SPAN_S``).  The pitch rate answers the front
and the rear wheel's inputs with opposite signs where the vertical adds them:
roughness that moves the vertical as a higher or lower hump would moves the
pitch rate otherwise, and the heights' median error on a class B road halved.

1. **Search**: for each shape family (``FAMILIES``) and lengths on a
   geometric grid, the model at height ``H0`` is placed at front-axle events
   near the survey's onset and scaled to its best amplitude (the body's
   response grows nearly in proportion to the height); the best (family,
   length, event, scale) starts the fit.
2. **Fit**: ``scipy.optimize.least_squares`` over log length, log height,
   the front-axle event and log speed (within ``SPEED_BOUND`` of the
   survey's speed: the model's speed is constant, the driver's is not), the
   misfit weighed by the road's own covariance (generalised least squares,
   :func:`road_covariance`): the model driven over an ISO 8608 road at the
   crossing's speed gives the covariance of the road's response in both
   channels and between them (every class has the standard's spectrum shape,
   so one run scaled to the drive's level before the crossing stands for its
   road), plus ``ROAD_FLOOR`` of white (more at walking pace); the residual is whitened by its
   Cholesky factor: the bands where the road's response is strongest weigh
   least, and the road's response in one channel is not counted again in the
   other.
3. **Uncertainty**: the larger of two standard errors per parameter: the
   generalised fit's (J_w^T J_w)^-1 times the whitened residual's variance per
   degree of freedom and its correlation time, and a sandwich
   (J^T J)^-1 M (J^T J)^-1 on the unwhitened residual, M each channel's J^T J
   times its residual variance per degree of freedom times its residual's
   correlation time in samples (:func:`correlation_time`), times 1 + rho with
   two channels (:func:`cross_correlation`: both see one road).  The first
   alone put the design within two standard errors of a table's length on
   only 81 % of class C's crossings (the covariance holds the road, not the
   model's constant speed).  A length or height whose relative standard error
   exceeds ``RELATIVE_SE_LIMIT``, or which ends on a bound, is "not
   identifiable", and so is the family when another's plain misfit (its
   unwhitened sum of squares) is within ``FAMILY_MARGIN`` of the best's.

Tried and not kept (figures in ``humps_sim/doc/survey.md``, "Identification"): the model
following the car's measured speed through the crossing (the wheels' inputs laid in distance,
as the drive simulator lays them), the braking's dive (the half-car's pitch mode driven by the
measured deceleration, its gain fitted), the body's free motion at the window's start (its
two slowest modes fitted), a slow drift in each channel: each within one or two humps of 40
of the fit without it, either way; the road under the hump as a chord (its slopes under and
after the hump against the road's before it, fitted with the hump): fewer within 10 % on
class C.  On a smooth road the heights are within 0.7 % (median):
the road's roughness, not these simplifications, is what is left.
"""

from __future__ import annotations

import math

import numpy as np

from . import chain
from .calibration import imu_point_response
from .params import HumpDesign, RunOptions, VehicleParams

FAMILIES = {"round-top (circular)": ("circular", 0.2),
            "speed table (trapezoidal)": ("trapezoidal", 0.2),
            "sinusoidal": ("sinusoidal", 0.2)}
"""Shape families tried; the trapezoid's ramp ratio is fitted too (searched from these)."""
RAMP_RATIOS = (0.11, 0.2, 0.3)
STARTS_PER_FAMILY = 2
SECOND_START_MARGIN = 1.2
"""A family's second start is refined only when its grid cost is within this factor of the
family's best start's (with every second start refined, the bench's 320 crossings came out
alike: the same counts within 10 % and within two standard errors, at twice the CPU)."""
MAX_REFINE_EVALUATIONS = 40
"""Per refinement (finite-difference Jacobians not counted): the starts that converge do so
in 12-37; one that crawls along the length-speed ridge took 79 and 70 Jacobians, a second on
its own, for the same result (the bench's 320 crossings fitted alike with 80)."""
RAMP_BOUNDS = (0.05, 0.45)
LENGTHS_M = tuple(np.round(np.geomspace(0.6, 12.0, 32), 3))
"""10 % apart: a long table's ramps down come (length / speed) after its ramps up, and a
grid 22 % apart left them further from the truth than the fit can walk (the wheel hop's
period makes the cost ripple in the length)."""
H0_M = 0.075
SPEED_BOUND = 1.15
RELATIVE_SE_LIMIT = 0.10
FAMILY_MARGIN = 1.05
"""A family whose cost is within 5 % of the best one's is as good: the family is then not
identifiable (a short round-top and a short table excite the car alike)."""
SIM_RATE_HZ = 500.0
PRE_S = 0.6
REAR_LEAD_MAX_S = 1.3
"""The longest time from the front axle's climb to the rear one's the fit looks back [s]."""
POST_S = 2.0
CORRELATION_LAGS_S = 0.5
PITCH_WEIGHT = 1.0
"""The pitch rate's weight against the vertical's, each channel divided by its own level over
the road before the crossing (``LEVEL_SPAN_S``)."""
LEVEL_SPAN_S = 3.0
ROAD_FLOOR = 0.3
"""What the fit's road covariance adds on its diagonal, as a share of the road's variance
before the crossing: the IMU's noise and what the model does not hold (its constant speed,
the braking's dive), white.  0.03 let the whitening follow the road's spectrum into bands the
hump hardly reaches and lost slow crossings; 0.1 and 0.3 did alike, 1 began to weigh as the
plain misfit does."""
FLOOR_FULL_SPEED_MPS = 20.0 / 3.6
"""Below this speed the floor grows as (this / speed)^4 (1.2 at 10 km/h): with 0.3 at every
speed the whitened fit put the heights of 10 km/h crossings 11-21 % low where the plain
misfit had them within 10 %."""
ROAD_RUN_S = 40.0
"""The model's run over the ISO 8608 road the road's covariance is taken from."""


def correlation_time(residual: np.ndarray, rate_hz: float) -> float:
    """How many samples of ``residual`` make one independent one: 1 + 2 sum of its
    autocorrelation over lags up to ``CORRELATION_LAGS_S`` (stopped at its first zero)."""
    x = residual - residual.mean()
    r0 = float(x @ x)
    if r0 <= 0.0:
        return 1.0
    tau = 1.0
    for k in range(1, min(int(CORRELATION_LAGS_S * rate_hz), x.size - 1) + 1):
        rho = float(x[:-k] @ x[k:]) / r0
        if rho <= 0.0:
            break
        tau += 2.0 * rho
    return tau


def cross_correlation(a: np.ndarray, b: np.ndarray, rate_hz: float) -> float:
    """The largest |correlation| between ``a`` and ``b`` shifted by up to
    ``CORRELATION_LAGS_S`` either way."""
    a = a - a.mean()
    b = b - b.mean()
    norm = math.sqrt(float(a @ a) * float(b @ b))
    if norm <= 0.0:
        return 0.0
    lags = min(int(CORRELATION_LAGS_S * rate_hz), a.size - 1)
    full = np.correlate(a, b, mode="full")
    middle = a.size - 1
    return float(min(np.max(np.abs(full[middle - lags:middle + lags + 1])) / norm, 1.0))


def _run(vehicle, shape, ramp, length, height, speed, duration, lever, unilateral):
    """The model's time (front axle at the hump at 0), vertical acceleration and pitch rate
    at the device at a constant speed, or None."""
    try:
        design = HumpDesign(shape, float(length), float(height), ramp)
    except ValueError:
        return None
    return imu_point_response(vehicle, design, float(speed), float(duration), lever,
                              SIM_RATE_HZ, unilateral)


def road_covariance(vehicle: VehicleParams, speed_mps: float, rate_hz: float, n_samples: int,
                    pitch_weight: float, imu_behind_cg_m: float, level_mps2: float
                    ) -> np.ndarray:
    """The covariance of the road's response over a window of ``n_samples`` at ``rate_hz``:
    the vertical acceleration's block, then (``pitch_weight`` > 0) the pitch rate's times
    ``pitch_weight``, and their cross blocks.

    The model (linear tyre) driven at ``speed_mps`` over an ISO 8608 road: every class has
    the standard's spectrum shape (waviness 2), so one class's run, its vertical scaled to
    ``level_mps2`` (the drive's level before the crossing), stands for the drive's road.  Plus
    ``ROAD_FLOOR`` times that variance, white, on the diagonal (more below
    ``FLOOR_FULL_SPEED_MPS``)."""
    from . import iso8608
    duration = min(ROAD_RUN_S, 0.9 * iso8608.RUN_ROAD_LENGTH_M / speed_mps)
    flat = HumpDesign("sinusoidal", 0.5, 1e-6, 0.2)
    options = RunOptions(duration_s=duration, sample_rate_hz=SIM_RATE_HZ)
    excitation = chain.road_excitation(flat, float(speed_mps), options, vehicle.wheelbase_m,
                                       iso8608.RoadSurface("C", 0))
    motion = chain.vehicle_response(vehicle, excitation, False)
    sim_t = np.arange(options.samples) * options.sample_period_s
    # The model starts at rest: its first 2 s are its start-up, not the road's response.
    grid = np.arange(2.0, duration, 1.0 / rate_hz)
    acc = np.interp(grid, sim_t, chain.body_vertical_acceleration(imu_behind_cg_m, motion))
    series = [acc - acc.mean()]
    if pitch_weight:
        rate = np.interp(grid, sim_t, motion.body_pitch_rate_radps)
        series.append((rate - rate.mean()) * pitch_weight)
    scale = level_mps2 ** 2 / float(np.var(acc))
    size = 1 << int(math.ceil(math.log2(2 * grid.size)))
    spectra = [np.fft.rfft(x, size) for x in series]
    lags = (np.arange(n_samples)[:, None] - np.arange(n_samples)[None, :]) % size
    # c[k] = the mean of x_i(t + k) x_j(t) (the biased estimate: a covariance that stays
    # positive definite); the block (i, j)[r, s] = c[r - s].
    cov = np.block([[(np.fft.irfft(a * np.conj(b), size) / grid.size * scale)[lags]
                     for b in spectra] for a in spectra])
    floor = ROAD_FLOOR * max(1.0, FLOOR_FULL_SPEED_MPS / speed_mps) ** 4
    cov[np.diag_indices_from(cov)] += floor * level_mps2 ** 2
    return cov


def _sandwich_se(jac, scaled, raw, channels, rate_hz, two_channels):
    """Standard errors (J^T J)^-1 M (J^T J)^-1, M each channel's J^T J times its residual
    variance per degree of freedom times its residual's correlation time, times 1 + rho
    with two channels."""
    n_par = jac.shape[1]
    dof_factor = scaled.size / max(scaled.size - n_par, 1)
    bread = np.linalg.pinv(jac.T @ jac)
    meat = np.zeros((n_par, n_par))
    for part in channels:
        r = scaled[part]
        s2 = float(r @ r) / r.size * dof_factor * correlation_time(raw[part], rate_hz)
        meat += s2 * (jac[part].T @ jac[part])
    if two_channels:
        meat *= 1.0 + cross_correlation(scaled[channels[0]], scaled[channels[1]], rate_hz)
    return np.sqrt(np.maximum(np.diag(bread @ meat @ bread), 0.0))


def identify(time_s: np.ndarray, vertical_mps2: np.ndarray, onset_s: float, end_s: float,
             speed_mps: float, vehicle: VehicleParams, noise_mps2: float,
             imu_behind_cg_m: float = 0.3, unilateral_tyre: bool = True,
             pitch_rate_radps: np.ndarray | None = None) -> dict:
    """Fit the hump under one crossing (module docstring); a dict of the result.

    ``time_s``/``vertical_mps2``: the drive's vertical acceleration without
    gravity; ``onset_s``/``end_s`` the survey's crossing; ``speed_mps`` its
    speed (GNSS or axle delay); ``noise_mps2`` the road's background level;
    ``pitch_rate_radps``: the body's pitch rate on ``time_s`` (the gyro in
    the car's axes, nose down positive), or None: fitted with the vertical.
    """
    from scipy.linalg import cholesky, solve_triangular
    from scipy.optimize import least_squares

    # The survey's onset is the front axle's climb, or the rear one's where the front's stayed
    # under the road's level (slow crossings of a long table on class C: 0.5-0.7 s late at
    # 15-32 km/h): the fit tries both, so its window begins a wheelbase's time before the
    # onset.  The road's level and the vertical's offset stay measured before the onset
    # itself (measured from before the window instead: 289 of the bench's 320 crossings
    # within 10 % against 288, the test's class C heights median 6.5 % off against 4.4 %).
    rear_lead_s = (min(vehicle.wheelbase_m / speed_mps, REAR_LEAD_MAX_S)
                   if speed_mps and speed_mps > 0 else 0.0)
    first_s = onset_s - rear_lead_s
    mask = (time_s >= first_s - PRE_S) & (time_s <= end_s + POST_S)
    t = time_s[mask]
    y = vertical_mps2[mask]
    base_mask = (time_s >= onset_s - PRE_S - 1.0) & (time_s < onset_s - 0.1)
    base = vertical_mps2[base_mask]
    y = y - (float(np.median(base)) if base.size else 0.0)
    noise = max(float(noise_mps2), 1e-3)
    if t.size < 20 or not speed_mps or speed_mps <= 0:
        return {"identified": False, "reason": "no speed for the crossing (GNSS or the axle "
                "delay is needed)" if not speed_mps else "too few samples"}
    rate_hz = 1.0 / float(np.median(np.diff(t)))
    # The pitch rate as a second channel, weighted as the vertical is: each by its level over
    # the road before the crossing (the road's response is what neither model holds).
    q = None
    weight_q = 0.0
    if pitch_rate_radps is not None and PITCH_WEIGHT > 0.0:
        qq = np.asarray(pitch_rate_radps, dtype=float)
        q_base = qq[base_mask]
        q = qq[mask] - (float(np.median(q_base)) if q_base.size else 0.0)
        span = (time_s >= onset_s - PRE_S - LEVEL_SPAN_S) & (time_s < onset_s - 0.1)
        level_v = float(np.std(vertical_mps2[span])) if span.sum() > 10 else 0.0
        level_q = float(np.std(qq[span])) if span.sum() > 10 else 0.0
        if level_v > 0.0 and level_q > 0.0 and np.all(np.isfinite(q)):
            weight_q = PITCH_WEIGHT * level_v / level_q
        else:
            q = None
    measured_all = np.concatenate([y, q * weight_q]) if q is not None else y
    # The misfit weighed by the road's own covariance (generalised least squares): the
    # residual whitened by the Cholesky factor of the road response's covariance.
    span = (time_s >= onset_s - PRE_S - LEVEL_SPAN_S) & (time_s < onset_s - 0.1)
    level = float(np.std(vertical_mps2[span])) if span.sum() > 10 else noise
    whiten = None
    try:
        chol = cholesky(road_covariance(vehicle, speed_mps, rate_hz, t.size,
                                        weight_q if q is not None else 0.0, imu_behind_cg_m,
                                        max(level, 1e-3)), lower=True)

        def whiten(v, chol=chol):
            return solve_triangular(chol, v, lower=True, check_finite=False)
    except (np.linalg.LinAlgError, ValueError):
        chol = None

    def stacked(acc, rate):
        return np.concatenate([acc, rate * weight_q]) if q is not None else acc

    evaluations = 0
    # Per family and grid length: the best (cost, start) over events and ramps.
    grid = {family: {} for family in FAMILIES}
    offsets = np.arange(-0.25, 0.2501, 0.01)
    if rear_lead_s > 0.25:
        offsets = np.concatenate([offsets - rear_lead_s, offsets])
    duration = float(t[-1] - onset_s + rear_lead_s + 0.4)
    for family, (shape, ramp0) in FAMILIES.items():
        for length, ramp in [(L, r) for L in LENGTHS_M
                             for r in (RAMP_RATIOS if shape == "trapezoidal" else (ramp0,))]:
            run = _run(vehicle, shape, ramp, length, H0_M, speed_mps, duration,
                       imu_behind_cg_m, unilateral_tyre)
            evaluations += 1
            if run is None:
                continue
            tau, acc, rate = run
            # Every offset at once: one row of the model per offset, each scaled to its best
            # height (the model is linear in the height at the grid's nominal H0_M).
            local = (t[None, :] - onset_s - offsets[:, None]).ravel()
            rows = np.interp(local, tau, acc, left=0.0, right=acc[-1]).reshape(offsets.size, -1)
            if q is not None:
                rows = np.hstack([rows, weight_q * np.interp(local, tau, rate, left=0.0,
                                                             right=rate[-1]).reshape(
                                                                 offsets.size, -1)])
            ss = np.einsum("ij,ij->i", rows, rows)
            usable = ss > 0.0
            if not np.any(usable):
                continue
            scale = np.maximum(rows[usable] @ measured_all / ss[usable], 1e-3)
            costs = np.sum((measured_all[None, :] - scale[:, None] * rows[usable]) ** 2, axis=1)
            best = int(np.argmin(costs))
            if costs[best] < grid[family].get(length, (math.inf,))[0]:
                grid[family][length] = (float(costs[best]), (
                    float(length), H0_M * float(scale[best]),
                    float(offsets[usable][best]), ramp))
    if not any(grid.values()):
        return {"identified": False, "reason": "the model ran for no candidate shape"}
    results = {}
    starts = []
    for family, (shape, _) in FAMILIES.items():
        # The grid's two best local minima in length (a table's length trades against its
        # ramps, a slow crossing's against the speed): each refined, the better kept.
        costs = [grid[family].get(length, (math.inf, None)) for length in LENGTHS_M]
        minima = [i for i in range(len(costs)) if costs[i][1] is not None
                  and (i == 0 or costs[i][0] <= costs[i - 1][0])
                  and (i == len(costs) - 1 or costs[i][0] <= costs[i + 1][0])]
        ranked_minima = sorted(minima, key=lambda i: costs[i][0])[:STARTS_PER_FAMILY]
        for i in ranked_minima:
            if costs[i][0] <= SECOND_START_MARGIN * costs[ranked_minima[0]][0]:
                starts.append((family, shape, costs[i][1]))
    for family, shape, (length0, height0, off0, ramp0) in starts:
        fit_ramp = shape == "trapezoidal"
        x0 = [math.log(length0), math.log(max(min(height0, 0.3), 0.01)), off0, 0.0]
        # The time offset stays by the hypothesis its start came from.
        centre = -rear_lead_s if off0 < -0.25 else 0.0
        lower = [math.log(0.3), math.log(0.005), centre - 0.35, -math.log(SPEED_BOUND)]
        upper = [math.log(15.0), math.log(0.3), centre + 0.35, math.log(SPEED_BOUND)]
        scales = [0.1, 0.1, 0.02, 0.05]
        if fit_ramp:
            x0.append(ramp0)
            lower.append(RAMP_BOUNDS[0])
            upper.append(RAMP_BOUNDS[1])
            scales.append(0.05)
        lower, upper = np.array(lower), np.array(upper)
        x0 = np.clip(np.array(x0), lower + 1e-9, upper - 1e-9)
        count = [0]

        def model_minus_measured(x, shape=shape, ramp0=ramp0, fit_ramp=fit_ramp):
            length, height = math.exp(x[0]), math.exp(x[1])
            if shape == "circular" and height > length / 2.0:
                return None
            ramp = float(x[4]) if fit_ramp else ramp0
            run = _run(vehicle, shape, ramp, length, height, speed_mps * math.exp(x[3]),
                       duration + 0.4, imu_behind_cg_m, unilateral_tyre)
            if run is None:
                return None
            tau, acc, rate = run
            local = t - onset_s - x[2]
            return stacked(np.interp(local, tau, acc, left=0.0, right=acc[-1]),
                           np.interp(local, tau, rate, left=0.0, right=rate[-1])) - measured_all

        def residuals(x, model_minus_measured=model_minus_measured, count=count):
            count[0] += 1
            raw = model_minus_measured(x)
            if raw is None:
                return np.full(measured_all.size, 1e3)
            return whiten(raw) if whiten is not None else raw / noise

        fit = least_squares(residuals, x0, bounds=(lower, upper), method="trf",
                            x_scale=np.array(scales), diff_step=1e-4,
                            max_nfev=MAX_REFINE_EVALUATIONS)
        evaluations += count[0]
        if family not in results or fit.cost < results[family][0].cost:
            results[family] = (fit, shape, lower, upper, model_minus_measured)
    ranked = sorted(results.items(), key=lambda kv: kv[1][0].cost)
    family, (fit, shape, lower, upper, model_minus_measured) = ranked[0]
    raw = model_minus_measured(fit.x)
    raw = np.zeros(measured_all.size) if raw is None else raw
    x = fit.x
    jac = fit.jac
    # The road's response makes neighbouring residuals alike: each channel's variance per
    # independent sample, not per sample, scales its part of the covariance (a sandwich over
    # the channels, which differ in how alike their neighbours are).  The two channels see
    # one road: their parts add with up to (1 + rho) of their sum, rho the largest
    # correlation between the channels' residuals within the correlation lags.
    n_t = y.size
    channels = [slice(0, n_t)] + ([slice(n_t, 2 * n_t)] if q is not None else [])
    try:
        if whiten is not None:
            r = fit.fun
            s2 = float(r @ r) / max(r.size - x.size, 1) * correlation_time(r, rate_hz)
            se_gls = np.sqrt(np.maximum(np.diag(np.linalg.pinv(jac.T @ jac) * s2), 0.0))
            se = np.maximum(se_gls, _sandwich_se(chol @ jac / noise, raw / noise, raw,
                                                 channels, rate_hz, q is not None))
        else:
            se = _sandwich_se(jac, fit.fun, raw, channels, rate_hz, q is not None)
    except np.linalg.LinAlgError:
        se = np.full(x.size, np.inf)
    # The family stands when its fit beats the next family's by FAMILY_MARGIN in the plain
    # misfit (the unwhitened sum of squares, both channels), on which that margin was chosen.
    def plain_cost(entry):
        raw_misfit = entry[4](entry[0].x)
        return math.inf if raw_misfit is None else float(raw_misfit @ raw_misfit)

    best_cost = float(raw @ raw)
    raw = raw[:y.size]
    length, height = math.exp(x[0]), math.exp(x[1])
    on_bound = [abs(x[i] - lower[i]) < 1e-6 or abs(x[i] - upper[i]) < 1e-6 for i in range(2)]
    length_ok = se[0] <= RELATIVE_SE_LIMIT and not on_bound[0]
    height_ok = se[1] <= RELATIVE_SE_LIMIT and not on_bound[1]
    runner_up = plain_cost(ranked[1][1]) if len(ranked) > 1 else math.inf
    family_ok = runner_up > FAMILY_MARGIN * best_cost
    residual_rms = float(np.sqrt(np.mean(raw ** 2)))
    return {
        "identified": bool(length_ok and height_ok),
        "family": family if family_ok else None,
        "family_best": family, "family_runner_up": ranked[1][0] if len(ranked) > 1 else None,
        "family_cost_ratio": float(runner_up / best_cost) if best_cost > 0 else None,
        "shape": shape, "ramp_ratio": float(x[4]) if shape == "trapezoidal" else None,
        "length_m": length, "length_standard_error_m": float(length * se[0]),
        "length_identifiable": bool(length_ok),
        "height_m": height, "height_standard_error_m": float(height * se[1]),
        "height_identifiable": bool(height_ok),
        "front_axle_s": float(onset_s + x[2]),
        "model_speed_mps": float(speed_mps * math.exp(x[3])),
        "residual_rms_mps2": residual_rms, "background_mps2": noise,
        "evaluations": int(evaluations),
        # Measured and fitted over the fit's window (times from the front-axle event), for
        # the report's figure: the model is the measurement plus the fit's residual.
        "series": {"time_s": [round(float(v), 4) for v in t - (onset_s + x[2])],
                   "measured_mps2": [round(float(v), 4) for v in y],
                   "model_mps2": [round(float(v), 4) for v in y + raw]},
        "reason": None if (length_ok and height_ok) else "relative standard error above "
                  f"{RELATIVE_SE_LIMIT:.0%} or a value on its bound",
    }


__all__ = ["identify", "FAMILIES"]

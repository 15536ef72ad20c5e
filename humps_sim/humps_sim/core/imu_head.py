"""The driver's head from a vehicle-mounted IMU: real data through the 10-DOF driver.

An IMU fixed to the car body ``imu_behind_cg_m`` behind the centre of gravity
(negative: ahead of it) measures the vertical acceleration of that point,
a_p = Z_p'' (gravity removed), and the body's pitch rate omega = theta' (rad/s,
positive nose down: REP 103's rotation about +y with x forward, y left, z up,
the half-car's convention).  Integrated, they give the point's vertical
motion Z_p, Z_p' and the pitch theta, theta'; the body's heave at the CG is
z_b = Z_p - l_p sin(theta), and from there ``driver.seat_point_motion`` and
``driver.respond`` give the head accelerations exactly as for a simulated
run.  Nothing about the road or the suspension is needed.

Drift.  An accelerometer bias integrated twice and a gyro bias integrated
once grow without bound, so every integration is followed by a first-order
high-pass s / (s + w_c):

    Z_p  = A / (s + w_c)^2,     Z_p' = s A / (s + w_c)^2,
    theta = Omega / (s + w_c),  theta' = s Omega / (s + w_c),

(the velocities are the exact derivatives of the displacements, so the
driver sees a consistent motion).  A constant bias then gives a constant
offset (A_0 / w_c^2, Omega_0 / w_c), which the driver does not feel: the
filters start in the steady state of the first sample, and the driver starts
in the static equilibrium of the first seat-point position (the response to
u - u(0) from rest, which the driver's linearity makes the same
accelerations).  The price is the high-pass's effect on the motion itself:
by linearity the vertical head acceleration comes out as (s/(s + w_c))^2
applied to the true one, 0.07-0.18 % low in r.m.s. at the default
f_c = 0.05 Hz on the simulator's hump runs; the horizontal head figures,
driven by theta^2 through Q = l (1 - cos theta), feel the high-pass's phase
lead at the body's pitch frequency and are within 4 % (doc/iso2631.md).

Data slower than ``MIN_INTERNAL_RATE_HZ`` are first interpolated to it with
the same band-limited interpolator as the ISO weightings; the bilinear
integrators and the driver's exact first-order-hold discretisation then add
under 0.2 % to the head r.m.s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from . import driver as driver_model
from . import kernels
from .dsp import Interpolator, bilinear_section, sos_filter, steady_state
from .params import DriverParams, ParameterError, VehicleParams, check_range

MIN_INTERNAL_RATE_HZ = 1000.0
"""Lowest rate the integrators and the driver run at [Hz].  Measured on the
simulator's hump runs decimated to 200 and 50 Hz: head r.m.s. a_z within
0.09-0.18 % of the true one at 1 kHz internally, 0.6-0.75 % at 200 Hz (the
bilinear integrators and the first-order hold of the seat-point motion)."""
DEFAULT_HIGHPASS_HZ = 0.05
_WARP_HZ = 2.0     # pre-warp frequency of the integrators: the body modes (1-2 Hz)


@dataclass(frozen=True)
class HeadEstimatorOptions:
    """Where the IMU is and how drift is removed."""

    imu_behind_cg_m: float = 0.0    # [m] IMU position behind the CG (negative: ahead)
    highpass_hz: float = DEFAULT_HIGHPASS_HZ   # [Hz] corner of each integration's high-pass
    seat_dof: bool = False
    head_gravity: bool = False

    def __post_init__(self):
        check_range("imu_behind_cg_m", self.imu_behind_cg_m, -10.0, 10.0,
                    low_open=False, high_open=False)
        check_range("highpass_hz", self.highpass_hz, 0.0, 5.0, high_open=False)
        for name in ("seat_dof", "head_gravity"):
            if not isinstance(getattr(self, name), bool):
                raise ParameterError(name, getattr(self, name), "true or false")


def integrator_sections(highpass_hz: float, rate_hz: float) -> dict:
    """Digital sections of the four drift-free integrators at ``rate_hz``."""
    wc = 2.0 * math.pi * highpass_hz
    warp = min(_WARP_HZ, 0.4 * rate_hz)
    double = (1.0, 2.0 * wc, wc * wc)
    single = (0.0, 1.0, wc)

    def row(b, a):
        return np.array([bilinear_section(b, a, warp, rate_hz)])

    return {
        "displacement": row((0.0, 0.0, 1.0), double),    # 1 / (s + wc)^2
        "velocity": row((0.0, 1.0, 0.0), double),        # s / (s + wc)^2
        "angle": row((0.0, 0.0, 1.0), single),           # 1 / (s + wc)
        "angular_rate": row((0.0, 1.0, 0.0), single),    # s / (s + wc)
    }


@dataclass(frozen=True)
class BodyMotion:
    """Heave and pitch of the body at the CG, and their rates (m, m/s, rad, rad/s)."""

    sample_period_s: float
    heave_m: np.ndarray
    heave_velocity_mps: np.ndarray
    pitch_rad: np.ndarray
    pitch_rate_radps: np.ndarray


@dataclass(frozen=True)
class HeadEstimate:
    """Head accelerations estimated from an IMU, at the data rate (m/s^2)."""

    sample_rate_hz: float
    head_vertical_acceleration_mps2: np.ndarray             # z5''
    head_horizontal_acceleration_mps2: np.ndarray           # lh phi'' (the paper's a_x,head)
    head_absolute_horizontal_acceleration_mps2: np.ndarray  # x4'' + lh phi''


def _check_inputs(vertical_acceleration, pitch_rate):
    a = np.asarray(vertical_acceleration, dtype=float)
    w = np.zeros_like(a) if pitch_rate is None else np.asarray(pitch_rate, dtype=float)
    if a.ndim != 1 or w.shape != a.shape:
        raise ParameterError("pitch_rate", f"shape {w.shape}",
                             f"a 1-D array of the vertical acceleration's length {a.shape}")
    if a.size == 0:
        raise ParameterError("vertical_acceleration", "[]", "at least one sample")
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(w))):
        raise ParameterError("vertical_acceleration", "NaN or infinite values", "finite values")
    return a, w


class _Integrators:
    """The four drift-free integrators, streaming, starting in the first sample's steady state."""

    def __init__(self, highpass_hz: float, rate_hz: float):
        self.sos = integrator_sections(highpass_hz, rate_hz)
        self.states = None

    def process(self, a, w):
        if self.states is None:
            first = {"displacement": a[0], "velocity": a[0], "angle": w[0], "angular_rate": w[0]}
            self.states = {k: steady_state(s, first[k]) for k, s in self.sos.items()}
        zp = sos_filter(self.sos["displacement"], a, self.states["displacement"])
        zpd = sos_filter(self.sos["velocity"], a, self.states["velocity"])
        th = sos_filter(self.sos["angle"], w, self.states["angle"])
        thd = sos_filter(self.sos["angular_rate"], w, self.states["angular_rate"])
        return zp, zpd, th, thd


def _body_from_point(lever, zp, zpd, th, thd):
    s, c = np.sin(th), np.cos(th)
    return zp - lever * s, zpd - lever * thd * c


def body_motion_from_imu(vertical_acceleration, pitch_rate, sample_rate_hz: float,
                         imu_behind_cg_m: float = 0.0,
                         highpass_hz: float = DEFAULT_HIGHPASS_HZ) -> BodyMotion:
    """Heave and pitch at the CG from the IMU point's vertical acceleration and the pitch rate.

    ``pitch_rate`` may be None (no gyro: no pitch).  No interpolation: the
    integrators run at ``sample_rate_hz``.
    """
    a, w = _check_inputs(vertical_acceleration, pitch_rate)
    options = HeadEstimatorOptions(imu_behind_cg_m, highpass_hz)
    integ = _Integrators(options.highpass_hz, float(sample_rate_hz))
    zp, zpd, th, thd = integ.process(a, w)
    zb, zbd = _body_from_point(options.imu_behind_cg_m, zp, zpd, th, thd)
    return BodyMotion(1.0 / float(sample_rate_hz), zb, zbd, th, thd)


def estimate_head(vertical_acceleration, pitch_rate, sample_rate_hz: float,
                  vehicle: VehicleParams | None = None, driver: DriverParams | None = None,
                  options: HeadEstimatorOptions | None = None) -> HeadEstimate:
    """Head accelerations for a whole record, with ``driver.respond``.

    ``vertical_acceleration`` [m/s^2] (gravity removed) at the IMU point and
    ``pitch_rate`` [rad/s] (or None), sampled at ``sample_rate_hz``; the
    result is at the same samples.  :class:`HeadStream` gives the same
    numbers chunk by chunk, in bounded memory.
    """
    a, w = _check_inputs(vertical_acceleration, pitch_rate)
    stream = HeadStream(sample_rate_hz, vehicle, driver, options, use_respond=True)
    parts = [stream.process(a, w), stream.flush()]
    return HeadEstimate(stream.rate,
                        *[np.concatenate([p[i] for p in parts])[:a.size] for i in range(3)])


_Z5, _X4, _PHI = (driver_model.DOF_NAMES.index(name) for name in ("z5", "x4", "phi"))


@dataclass(frozen=True)
class _Stepper:
    """The whole driver's exact first-order-hold step, for streaming.

    ``driver.respond`` integrates from rest only; carrying a state across
    chunks needs the step itself.  Built from the driver's public
    ``assemble`` and ``state_space`` with the same matrix-exponential
    construction, so ``HeadStream`` reproduces ``respond`` (a test holds it
    to 1e-9 of the head acceleration).
    """

    phi: np.ndarray
    gamma_now: np.ndarray
    gamma_next: np.ndarray
    state_to_acceleration: np.ndarray
    input_to_acceleration: np.ndarray


@lru_cache(maxsize=16)
def _stepper(driver: DriverParams, sample_period_s: float, seat_dof: bool,
             head_gravity: bool, gravity_mps2: float) -> _Stepper:
    matrices = driver_model.assemble(driver, seat_dof, head_gravity, gravity_mps2)
    a, b = driver_model.state_space(matrices)
    ns, nw, h = a.shape[0], b.shape[1], float(sample_period_s)
    # expm of [[A, B, 0], [0, 0, I/h], [0, 0, 0]] h maps [s, w_k, dw] over one
    # step for inputs linear in between: s_{k+1} = Phi s_k + G1 w_k + G2 (w_{k+1} - w_k).
    big = np.zeros((ns + 2 * nw, ns + 2 * nw))
    big[:ns, :ns] = a * h
    big[:ns, ns:ns + nw] = b * h
    big[ns:ns + nw, ns + nw:] = np.eye(nw)
    import scipy.linalg  # here: it takes 0.2 s to import, and a process that does not
    # discretise the driver (the road, half-car and recorder nodes, most commands) skips it
    e = scipy.linalg.expm(big)
    g1, g2 = e[:ns, ns:ns + nw], e[:ns, ns + nw:]
    n = matrices.n_dof
    return _Stepper(np.ascontiguousarray(e[:ns, :ns]), np.ascontiguousarray(g1 - g2),
                    np.ascontiguousarray(g2), a[n:, :].copy(), b[n:, :].copy())


class HeadStream:
    """The head estimate chunk by chunk: integrator and driver states carried across calls.

    ``process(a, w)`` returns (head_vertical, head_horizontal,
    head_absolute_horizontal) for the samples it can complete (``latency``
    samples are held back when the data are interpolated); ``flush()`` the
    rest.  With ``use_respond`` (one call on the whole record) the driver is
    run by ``driver.respond`` itself; otherwise by the same exact
    discretisation, stepped from the carried state.
    """

    def __init__(self, sample_rate_hz: float, vehicle: VehicleParams | None = None,
                 driver: DriverParams | None = None,
                 options: HeadEstimatorOptions | None = None, use_respond: bool = False):
        self.rate = check_range("sample_rate_hz", sample_rate_hz, 0.0, 1e6, high_open=False)
        self.vehicle = vehicle or VehicleParams()
        self.driver = driver or DriverParams()
        self.options = options or HeadEstimatorOptions()
        self.factor = internal_factor_for(self.rate)
        self.internal_rate = self.factor * self.rate
        self._interp = ([Interpolator(self.factor), Interpolator(self.factor)]
                        if self.factor > 1 else None)
        self.latency = self._interp[0].latency if self._interp else 0
        self._skip = self.latency
        self._integ = _Integrators(self.options.highpass_hz, self.internal_rate)
        self._use_respond = use_respond
        self._responded = False
        self._u0 = None
        self._state = None
        self._last_input = None
        self._last = None
        self._disc = _stepper(self.driver, 1.0 / self.internal_rate, self.options.seat_dof,
                              self.options.head_gravity, self.vehicle.gravity_mps2)

    def process(self, a, w=None):
        a = np.asarray(a, dtype=float)
        w = np.zeros_like(a) if w is None else np.asarray(w, dtype=float)
        if a.size == 0:
            return np.zeros(0), np.zeros(0), np.zeros(0)
        self._last = (float(a[-1]), float(w[-1]))
        if self._interp is not None:
            a, w = self._interp[0].process(a), self._interp[1].process(w)
        zp, zpd, th, thd = self._integ.process(a, w)
        zb, zbd = _body_from_point(self.options.imu_behind_cg_m, zp, zpd, th, thd)
        points = driver_model.seat_point_motion(self.vehicle, zb, zbd, th, thd)
        if self._u0 is None:
            # Start in the static equilibrium of the first position: the
            # response to u - u(0) from rest has the same accelerations.
            self._u0 = points.u[0].copy()
        shifted = driver_model.SeatPointMotion(points.u - self._u0, points.udot)
        z, x_rel, x_abs = self._respond(shifted)
        if self.factor > 1:
            z, x_rel, x_abs = z[::self.factor], x_rel[::self.factor], x_abs[::self.factor]
        if self._skip:
            drop = min(self._skip, z.size)
            self._skip -= drop
            z, x_rel, x_abs = z[drop:], x_rel[drop:], x_abs[drop:]
        return z, x_rel, x_abs

    def _respond(self, motion: driver_model.SeatPointMotion):
        """Head accelerations of this chunk, the driver's state carried to the next one."""
        lever = self.driver.head_lever_m
        inputs = np.hstack([motion.u, motion.udot])
        if self._use_respond:
            if self._responded:
                raise RuntimeError("use_respond handles one call (plus flush) only")
            self._responded = True
            r = driver_model.respond(self.driver, motion, 1.0 / self.internal_rate,
                                     self.options.seat_dof, self.options.head_gravity,
                                     self.vehicle.gravity_mps2)
            self._state = np.concatenate([r.q[-1], r.qdot[-1]])
            self._last_input = inputs[-1].copy()
            return (r.head_vertical_acceleration, r.head_horizontal_acceleration,
                    r.head_absolute_horizontal_acceleration)
        disc = self._disc
        ns = disc.phi.shape[0]
        n = inputs.shape[0]
        if self._state is None:
            # The first sample is the driver at rest (in the shifted coordinates).
            self._state = np.zeros(ns)
            states = np.zeros((n, ns))
            steps, out = inputs, states[1:]
        else:
            # The step from the previous chunk's last sample to this chunk's first.
            states = np.empty((n, ns))
            steps, out = np.vstack([self._last_input, inputs]), states
        if steps.shape[0] >= 2:
            forcing = steps[:-1] @ disc.gamma_now.T + steps[1:] @ disc.gamma_next.T
            kernels.recursion(disc.phi, np.ascontiguousarray(forcing), self._state, out)
        self._last_input = inputs[-1].copy()
        qddot = states @ disc.state_to_acceleration.T + inputs @ disc.input_to_acceleration.T
        return (qddot[:, _Z5], lever * qddot[:, _PHI],
                qddot[:, _X4] + lever * qddot[:, _PHI])

    def flush(self):
        """The samples held back by the interpolator's look-ahead (the last input held)."""
        if self._last is None or self.latency == 0:
            return np.zeros(0), np.zeros(0), np.zeros(0)
        if self._use_respond:
            # respond() has run on the first call; step the held tail without it.
            self._use_respond = False
        pending = self.latency - self._skip
        n = self.latency
        out = self.process(np.full(n, self._last[0]), np.full(n, self._last[1]))
        return tuple(o[:max(pending, 0)] for o in out)


def internal_factor_for(rate_hz: float) -> int:
    """Interpolation factor bringing ``rate_hz`` to at least ``MIN_INTERNAL_RATE_HZ``."""
    return max(1, int(math.ceil(MIN_INTERNAL_RATE_HZ / rate_hz - 1e-9)))


__all__ = ["HeadEstimatorOptions", "HeadEstimate", "HeadStream", "BodyMotion",
           "body_motion_from_imu", "estimate_head", "integrator_sections",
           "MIN_INTERNAL_RATE_HZ", "DEFAULT_HIGHPASS_HZ"]

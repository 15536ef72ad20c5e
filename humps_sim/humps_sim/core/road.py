"""Hump profiles as wheel displacement and velocity against time (Eqs. 1-16).

Time origin: the front wheel reaches the hump at t = 0.  Every shape lasts
T = L / v at the wheel; the rear wheel sees the same profile delayed by
t_d = (l_f + l_r) / v.  All functions are vectorised: ``t`` may be any array
and ``speed_mps`` a scalar or an array broadcastable against it.
"""

from __future__ import annotations

import numpy as np

from . import kernels
from .params import HumpDesign


def profile(design: HumpDesign, speed_mps, t):
    """Height (m) and vertical velocity (m/s) of a wheel at time ``t`` (s).

    Zero outside 0 <= t <= T.  Velocities are the analytic slopes times the
    speed (the circular arc included), never finite differences.
    """
    t = np.asarray(t, dtype=float)
    v = np.asarray(speed_mps, dtype=float)
    if v.ndim == 0:
        # One speed (every run): the formulas are evaluated on the samples on
        # the hump only, typically a tenth to a half of a run.
        z = np.zeros(t.shape)
        zdot = np.zeros(t.shape)
        inside = (t >= 0.0) & (t <= design.length_m / float(v))
        z[inside], zdot[inside] = _on_hump(design, float(v), t[inside])
        return z, zdot
    t, v = np.broadcast_arrays(t, v)
    inside = (t >= 0.0) & (t <= design.length_m / v)
    # Clip so that the formulas are evaluated only on the hump.
    z, zdot = _on_hump(design, v, np.clip(t, 0.0, design.length_m / v))
    return np.where(inside, z, 0.0), np.where(inside, zdot, 0.0)


def _on_hump(design: HumpDesign, v, tau):
    """Height and vertical velocity at times ``tau`` within [0, L / v]."""
    length, height = design.length_m, design.height_m
    duration = length / v
    shape = design.shape
    if shape == "half_sine":
        phase = np.pi * tau / duration
        return height * np.sin(phase), height * np.pi / duration * np.cos(phase)
    if shape == "sinusoidal":
        phase = 2.0 * np.pi * tau / duration
        return 0.5 * height * (1.0 - np.cos(phase)), height * np.pi / duration * np.sin(phase)
    if shape == "trapezoidal":
        ramp = design.ramp_ratio * duration
        rate = height / ramp
        rising = tau < ramp
        falling = tau > duration - ramp
        z = np.where(rising, rate * tau, np.where(falling, rate * (duration - tau), height))
        zdot = np.where(rising, rate, np.where(falling, -rate, 0.0))
        return z, zdot
    if shape == "circular":
        radius = circular_radius(design)
        x = v * tau - 0.5 * length          # horizontal position from the top
        root = np.sqrt(np.maximum(radius * radius - x * x, 0.0))
        return root - (radius - height), -v * x / root
    raise AssertionError(shape)  # pragma: no cover - HumpDesign validates the shape


def circular_radius(design: HumpDesign) -> float:
    """Radius of the arc through both hump edges with its top at H (Eq. 5)."""
    half = 0.5 * design.length_m
    return (half * half + design.height_m ** 2) / (2.0 * design.height_m)


def rear_delay_s(wheelbase_m: float, speed_mps):
    """Time between the front and the rear wheel crossing the same point."""
    return wheelbase_m / np.asarray(speed_mps, dtype=float)


def wheel_inputs(design: HumpDesign, speed_mps, t, wheelbase_m: float):
    """Front and rear wheel excitation at ``t``.

    Returns ``(z_front, zdot_front, z_rear, zdot_rear)``; the rear input is
    the front one delayed by ``rear_delay_s`` (Eq. 16 prints t + t_d, a
    misprint: the rear wheel reaches the hump later, not earlier).
    """
    t = np.asarray(t, dtype=float)
    z_f, zdot_f = profile(design, speed_mps, t)
    z_r, zdot_r = profile(design, speed_mps, t - rear_delay_s(wheelbase_m, speed_mps))
    return z_f, zdot_f, z_r, zdot_r


def wheel_inputs_on_steps(design: HumpDesign, speed_mps: float, step_s: float,
                          wheelbase_m: float, out: np.ndarray) -> np.ndarray:
    """``wheel_inputs`` on a run's grid t_j = j ``step_s``, j < out.shape[1], into ``out`` (4, n).

    One compiled pass without the GIL (``kernels.road_inputs``): the formulas
    of ``_on_hump`` in the same order, evaluated on the samples on the hump
    only; sin and cos may differ from numpy's in the last bit.
    """
    v = float(speed_mps)
    radius = circular_radius(design) if design.shape == "circular" else 0.0
    kernels.road_inputs(design.shape_index, design.length_m, design.height_m, design.ramp_ratio,
                        radius, v, float(step_s), float(rear_delay_s(wheelbase_m, v)), out)
    return out


def kink_times(design: HumpDesign, speed_mps: float, wheelbase_m: float) -> np.ndarray:
    """Times (s) where an input's velocity or acceleration jumps, front and rear.

    Integrators land step boundaries on these to keep their order.
    """
    duration = design.length_m / speed_mps
    edges = [0.0, duration]
    if design.shape == "trapezoidal":
        edges += [design.ramp_ratio * duration, (1.0 - design.ramp_ratio) * duration]
    delay = wheelbase_m / speed_mps
    return np.array(sorted(set(edges + [e + delay for e in edges])))


def sample_grid(duration_s: float, sample_rate_hz: float) -> np.ndarray:
    """The run's time grid: 0, 1/rate, ..., duration (inclusive)."""
    n = int(round(duration_s * sample_rate_hz)) + 1
    return np.arange(n) / sample_rate_hz

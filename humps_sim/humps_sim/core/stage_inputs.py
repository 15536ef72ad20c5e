"""Checks of what a pipeline stage takes in: one run's sampled series and scalars.

The half-car, driver and comfort stages each take the previous stage's
output for one run: arrays sampled uniformly from the run's start, their
sample period, and a few scalars, next to the run's (echoed) options.  A
message built by another program may hold anything, so before computing
every field is checked against the run it claims to belong to, and the
first one out of range raises :class:`ParameterError` naming it (``prefix``
is the message's name, e.g. ``road_excitation``), its value and what is
allowed.  Nothing is replaced by a default.

What is checked (the ranges follow from the run's ``RunOptions``, whose own
limits are in ``params``; nothing here adds limits of its own):

- every array holds exactly the samples the run's duration and sample rate
  give (``2 n - 1`` on the half-step grid of the road input, ``n`` after),
  so arrays of different lengths, or of a length the run does not have,
  are refused naming the first one that is wrong;
- every sample is a finite number (the first NaN or infinity is named with
  its index);
- the sample period is the run's (``1 / sample_rate_hz``; half that for
  the road input);
- the scalars agree with the arrays they summarise (``min_tyre_force_n``,
  ``lift_off``) and with the model (a unilateral tyre never pulls, so its
  contact force is never negative), and the wheelbase is the vehicle's.

A finite sample is not bounded further (the model has no limit of its own
for a road height or an acceleration: input that makes it diverge is
reported so by the half-car and the driver), nor is the driver stage's
``min_tyre_force_n``, passed on from the half-car with no arrays to compare.

ROS-free: the ROS layer (``humps_sim.ros.conversions``) passes the fields in.
"""

from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np

from .params import ParameterError, RunOptions

PERIOD_REL_TOL = 1e-9
"""Relative tolerance of a sample period (or a wheelbase) against the run's: the
stages compute it with the same expression, so they agree to the last bit; a
message from elsewhere may have rounded it."""


def _number(name: str, value: Any, allowed: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise ParameterError(name, value, allowed)
    value = float(value)
    if not math.isfinite(value):
        raise ParameterError(name, value, allowed)
    return value


def check_matches(name: str, value: Any, expected: float, because: str, unit: str) -> float:
    """``value`` is finite and equals ``expected`` (to PERIOD_REL_TOL); return it."""
    allowed = f"{expected:.12g} {unit} ({because})"
    value = _number(name, value, allowed)
    if not math.isclose(value, expected, rel_tol=PERIOD_REL_TOL, abs_tol=0.0):
        raise ParameterError(name, value, allowed)
    return value


def check_sample_period(name: str, value: Any, options: RunOptions, half_step: bool = False,
                        rate_name: str = "request.sample_rate_hz") -> float:
    """The period of a run's arrays: 1 / sample_rate_hz, or half that on the road's grid."""
    if half_step:
        expected = 0.5 * options.sample_period_s
        because = (f"half the period of {rate_name} = {options.sample_rate_hz:g} Hz: the road "
                   "input is sampled at h / 2")
    else:
        expected = options.sample_period_s
        because = f"the period of {rate_name} = {options.sample_rate_hz:g} Hz"
    return check_matches(name, value, expected, because, "s")


def check_series(prefix: str, arrays: Mapping[str, Any], samples: int,
                 because: str) -> dict[str, np.ndarray]:
    """Every array of ``arrays`` holds ``samples`` finite numbers; return them as float64.

    Lengths first (all of them, so that a mismatch is named before a bad
    sample), then the values.
    """
    out = {}
    for name, values in arrays.items():
        data = np.asarray(values, dtype=np.float64)
        if data.ndim != 1 or data.size != samples:
            length = int(data.size) if data.ndim == 1 else f"shape {data.shape}"
            raise ParameterError(f"len({prefix}.{name})", length, f"{samples} ({because})")
        out[name] = data
    for name, data in out.items():
        bad = np.flatnonzero(~np.isfinite(data))
        if bad.size:
            index = int(bad[0])
            raise ParameterError(f"{prefix}.{name}[{index}]", float(data[index]),
                                 f"a finite number ({bad.size} of {samples} samples are not)")
    return out


def _samples_because(prefix: str, options: RunOptions, what: str) -> str:
    return (f"{what}: {prefix}.request.duration_s = {options.duration_s:g} s at "
            f"{prefix}.request.sample_rate_hz = {options.sample_rate_hz:g} Hz")


def check_road_spans(prefix: str, options: RunOptions, wheelbase_m: Any, sample_period_s: Any,
                     samples: Any, wheels: Mapping[str, tuple[Any, Mapping[str, Any]]],
                     vehicle_wheelbase_m: float | None = None
                     ) -> dict[str, tuple[int, dict[str, np.ndarray]]]:
    """The half-car's input as spans (``core.spans``): wheelbase, half-step period, the grid's
    length (2 n - 1), and per wheel (``wheels``: name -> (first index field name and value,
    arrays)) arrays of one length whose span lies on the grid, every sample finite.

    ``wheels`` maps a wheel's first-index field name (``front_first_index``) to
    (its value, {array field name: values}).
    """
    _check_wheelbase(prefix, wheelbase_m, vehicle_wheelbase_m)
    check_sample_period(f"{prefix}.sample_period_s", sample_period_s, options, half_step=True,
                        rate_name=f"{prefix}.request.sample_rate_hz")
    grid = 2 * options.samples - 1
    because = _samples_because(prefix, options, f"2 x {options.samples} - 1 half steps")
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) \
            or int(samples) != grid:
        raise ParameterError(f"{prefix}.samples", samples, f"{grid} ({because})")
    out = {}
    for index_name, (first, arrays) in wheels.items():
        names = list(arrays)
        data = {name: np.asarray(arrays[name], dtype=np.float64) for name in names}
        length = data[names[0]].size
        for name in names[1:]:
            if data[name].ndim != 1 or data[name].size != length:
                raise ParameterError(f"len({prefix}.{name})", int(data[name].size),
                                     f"{length}, len({prefix}.{names[0]}) (one span per wheel)")
        if isinstance(first, bool) or not isinstance(first, (int, np.integer)) \
                or not 0 <= int(first) <= grid - length:
            raise ParameterError(f"{prefix}.{index_name}", first,
                                 f"an integer in [0, {grid - length}] (the span of {length} "
                                 f"samples must lie on the grid of {grid})")
        checked = check_series(prefix, data, length, "the span's length")
        out[index_name] = (int(first), checked)
    return out


def _check_wheelbase(prefix: str, wheelbase_m: Any, vehicle_wheelbase_m: float | None) -> None:
    if vehicle_wheelbase_m is None:
        _number(f"{prefix}.wheelbase_m", wheelbase_m, "a finite number > 0")
        if float(wheelbase_m) <= 0.0:
            raise ParameterError(f"{prefix}.wheelbase_m", float(wheelbase_m), "> 0")
    else:
        check_matches(f"{prefix}.wheelbase_m", wheelbase_m, vehicle_wheelbase_m,
                      "the wheelbase of the vehicle this node holds, cg_to_front_axle_m + "
                      "cg_to_rear_axle_m", "m")


def _no_pull(prefix: str) -> str:
    return f">= 0 ({prefix}.request.unilateral_tyre is true: a tyre cannot pull on the road)"


def _check_tyre(prefix: str, min_tyre_force_n: Any, lift_off: Any, unilateral_tyre: bool,
                smallest: float | None) -> float:
    name = f"{prefix}.min_tyre_force_n"
    if smallest is not None:
        value = check_matches(name, min_tyre_force_n, smallest,
                              "the smallest of front_tyre_force_n and rear_tyre_force_n", "N")
    else:
        value = _number(name, min_tyre_force_n, "a finite number"
                        + (" " + _no_pull(prefix) if unilateral_tyre else ""))
    if unilateral_tyre and value < 0.0:
        raise ParameterError(name, value, _no_pull(prefix))
    expected = bool(value <= 0.0)
    if bool(lift_off) != expected:
        raise ParameterError(f"{prefix}.lift_off", bool(lift_off),
                             f"{expected} (min_tyre_force_n = {value:g} N: lift-off is a "
                             "contact force <= 0)")
    return value


def check_vehicle_motion(prefix: str, options: RunOptions, unilateral_tyre: bool,
                         sample_period_s: Any, arrays: Mapping[str, Any],
                         min_tyre_force_n: Any, lift_off: Any) -> dict[str, np.ndarray]:
    """The driver's input: period, n samples of every array, tyre forces and their summary.

    ``arrays`` holds ``front_tyre_force_n`` and ``rear_tyre_force_n`` among the others.
    """
    check_sample_period(f"{prefix}.sample_period_s", sample_period_s, options,
                        rate_name=f"{prefix}.request.sample_rate_hz")
    out = check_series(prefix, arrays, options.samples,
                       _samples_because(prefix, options, f"{options.samples} samples"))
    if unilateral_tyre:
        for name in ("front_tyre_force_n", "rear_tyre_force_n"):
            negative = np.flatnonzero(out[name] < 0.0)
            if negative.size:
                raise ParameterError(f"{prefix}.{name}[{int(negative[0])}]",
                                     float(out[name][negative[0]]), _no_pull(prefix))
    smallest = float(min(out["front_tyre_force_n"].min(), out["rear_tyre_force_n"].min()))
    _check_tyre(prefix, min_tyre_force_n, lift_off, unilateral_tyre, smallest)
    return out


def check_body_motion(prefix: str, options: RunOptions, unilateral_tyre: bool,
                      sample_period_s: Any, arrays: Mapping[str, Any],
                      min_tyre_force_n: Any, lift_off: Any) -> dict[str, np.ndarray]:
    """The driver's input: period, n samples of every array, the tyre summary (finite, never
    negative for a unilateral tyre, ``lift_off`` agreeing with it)."""
    check_sample_period(f"{prefix}.sample_period_s", sample_period_s, options,
                        rate_name=f"{prefix}.request.sample_rate_hz")
    out = check_series(prefix, arrays, options.samples,
                       _samples_because(prefix, options, f"{options.samples} samples"))
    _check_tyre(prefix, min_tyre_force_n, lift_off, unilateral_tyre, None)
    return out


SEAT_FIELD = "seat_vertical_acceleration_mps2"
BODY_FIELD = "body_vertical_acceleration_mps2"


def check_driver_series(prefix: str, options: RunOptions, unilateral_tyre: bool,
                        sample_period_s: Any, arrays: Mapping[str, Any],
                        min_tyre_force_n: Any, lift_off: Any) -> dict[str, np.ndarray]:
    """The comfort stage's input: period, n samples of every array, the tyre summary.

    Without the seat's own degree of freedom the seat moves with the body: its
    array (``SEAT_FIELD``) is then empty and the body's is returned for it, or,
    as in logs written before the seat array was left out, equal to the body's.
    """
    check_sample_period(f"{prefix}.sample_period_s", sample_period_s, options,
                        rate_name=f"{prefix}.request.sample_rate_hz")
    arrays = dict(arrays)
    seat = np.asarray(arrays[SEAT_FIELD], dtype=np.float64)
    seat_from_body = not options.seat_dof and seat.size == 0
    if seat_from_body:
        del arrays[SEAT_FIELD]
    out = check_series(prefix, arrays, options.samples,
                       _samples_because(prefix, options, f"{options.samples} samples"))
    if seat_from_body:
        out[SEAT_FIELD] = out[BODY_FIELD]
    elif not options.seat_dof and not np.array_equal(out[SEAT_FIELD], out[BODY_FIELD]):
        index = int(np.flatnonzero(out[SEAT_FIELD] != out[BODY_FIELD])[0])
        raise ParameterError(f"{prefix}.{SEAT_FIELD}[{index}]", float(out[SEAT_FIELD][index]),
                             f"empty, or {prefix}.{BODY_FIELD}[{index}] = "
                             f"{float(out[BODY_FIELD][index]):g} ({prefix}.request.seat_dof is "
                             "false: the seat moves with the body)")
    _check_tyre(prefix, min_tyre_force_n, lift_off, unilateral_tyre, None)
    return out

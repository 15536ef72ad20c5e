"""A series carried as its non-zero span comes back bit for bit (core.spans), ROS-free."""

import numpy as np
import pytest

from humps_sim.core import chain, iso8608, spans
from humps_sim.core.params import HumpDesign, RunOptions, VehicleParams

OPTIONS = RunOptions(duration_s=4.0, sample_rate_hz=1000.0)
WHEELBASE = VehicleParams().wheelbase_m


def round_trip(rows: np.ndarray) -> tuple[np.ndarray, tuple[int, int]]:
    start, stop = spans.nonzero_span(*rows)
    return spans.expand_spans(rows.shape[1], start, [r[start:stop] for r in rows]), (start, stop)


@pytest.mark.parametrize("shape", ["circular", "sinusoidal", "half_sine", "trapezoidal"])
@pytest.mark.parametrize("speed_mps", [2.8, 8.3, 16.7])
def test_a_smooth_roads_wheel_inputs_come_back_bit_for_bit(shape, speed_mps):
    inputs = chain.road_excitation(HumpDesign(shape, 3.5), speed_mps, OPTIONS, WHEELBASE).inputs
    for wheel in (0, 2):
        rows = inputs[wheel:wheel + 2]
        back, (start, stop) = round_trip(rows)
        assert np.array_equal(back.view(np.uint64), rows.view(np.uint64))
        # The span is the wheel's crossing of the hump: L / v at the half-step grid, +-1.
        crossing = 3.5 / speed_mps / (0.5 * OPTIONS.sample_period_s)
        assert abs((stop - start) - crossing) <= 2, (start, stop, crossing)


def test_negative_zero_is_kept_inside_the_span():
    rows = np.zeros((2, 20))
    rows[0, 3] = -0.0
    rows[1, 8] = 1.5
    back, span = round_trip(rows)
    assert span == (3, 9)
    assert np.array_equal(back.view(np.uint64), rows.view(np.uint64))
    assert np.signbit(back[0, 3])


def test_an_all_zero_series_is_an_empty_span():
    rows = np.zeros((2, 7))
    back, span = round_trip(rows)
    assert span == (0, 0) and np.array_equal(back, rows)


def test_an_iso_8608_road_travels_whole():
    surface = iso8608.road_surface("C", 3)
    inputs = chain.road_excitation(HumpDesign("half_sine", 3.5), 8.3, OPTIONS, WHEELBASE,
                                   surface).inputs
    # zero_start: each wheel's input starts from 0, so the span starts at the first step.
    start, stop = spans.nonzero_span(*inputs[0:2])
    assert start <= 1 and stop == inputs.shape[1]
    back, _ = round_trip(inputs[0:2])
    assert np.array_equal(back.view(np.uint64), inputs[0:2].view(np.uint64))


def test_expanding_into_a_reused_buffer_clears_what_was_there():
    out = np.full((2, 10), 7.0)
    spans.expand_spans(10, 4, [np.ones(2), np.ones(2)], out)
    expected = np.zeros((2, 10))
    expected[:, 4:6] = 1.0
    assert np.array_equal(out, expected)

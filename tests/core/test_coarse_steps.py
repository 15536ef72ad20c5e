"""Steps of COARSE_SAMPLES h where the road is zero for good (after the hump, smooth road).

From its quiet sample on, a run's half-car is autonomous, so ``kernels._coarse_lanes``
integrates it with RK4 steps of 4 h and interpolates the samples inside each step (cubic
Hermite on the state, the accelerations and tyre forces from the derivative there). These
tests hold it to what the fine steps give: the same bits up to the quiet sample, and after it
within 1e-4 of each signal's largest value for what the chain takes (body motion, tyre
forces; measured at most 5.1e-5, a sinusoidal hump at 60 km/h with the unilateral tyre) and
5e-4 for the wheels' own motion (measured 1.7e-4); the chain's budget against the accurate
reference is 1e-3 (test_accuracy.py). A rough road never goes quiet; a run that diverges in
the coarse part is stopped there.
"""

from __future__ import annotations

import numpy as np
import pytest

from humps_sim.core import chain, halfcar, iso8608, kernels
from humps_sim.core.params import HumpDesign, RunOptions, VehicleParams

VEHICLE = VehicleParams()
OPTIONS = RunOptions()          # 8 s at 0.5 ms, the paper's run
H = OPTIONS.sample_period_s


def _road(design, speed_mps, surface=None):
    return chain.road_excitation(design, speed_mps, OPTIONS, VEHICLE.wheelbase_m,
                                 surface).inputs


def _quiet(road) -> int:
    quiet = np.empty(1, dtype=np.int64)
    kernels.quiet_from(road[None], quiet)
    return int(quiet[0])


def test_the_quiet_sample_is_the_first_from_which_the_road_is_zero():
    road = _road(HumpDesign("half_sine", 3.5), 20 / 3.6)
    quiet = _quiet(road)
    assert 0 < quiet < OPTIONS.samples - 1
    assert not np.any(road[:, 2 * quiet:]), "zero from the quiet sample on"
    assert np.any(road[:, 2 * quiet - 2:2 * quiet]), "and not one sample earlier"
    # The rear wheel leaves the hump (L + wheelbase) / v after the front reaches it.
    assert quiet * H == pytest.approx((3.5 + VEHICLE.wheelbase_m) / (20 / 3.6), abs=0.01)
    assert _quiet(np.zeros_like(road)) == 0
    rough = _road(HumpDesign("half_sine", 3.5), 20 / 3.6, iso8608.road_surface("C", 3))
    assert _quiet(rough) == OPTIONS.samples - 1, "a rough road never goes quiet"


CASES = [(shape, length, kmh) for shape, length in (("half_sine", 3.5), ("circular", 3.5),
                                                    ("trapezoidal", 4.5), ("sinusoidal", 3.5))
         for kmh in (10, 22, 60)]


@pytest.mark.parametrize("shape, length, kmh", CASES)
@pytest.mark.parametrize("unilateral", [False, True])
def test_coarse_steps_agree_with_steps_of_h(shape, length, kmh, unilateral):
    road = _road(HumpDesign(shape, length), kmh / 3.6)
    quiet = _quiet(road)
    coarse = halfcar.integrate(VEHICLE, road, H, unilateral)
    fine = halfcar.integrate(VEHICLE, road, H, unilateral, coarse_after_road=False)
    assert coarse.success and fine.success
    for name, body in (("states", 4), ("accelerations", 2), ("tyre_forces_n", 2)):
        a, b = getattr(coarse, name), getattr(fine, name)
        np.testing.assert_array_equal(a[:quiet + 1], b[:quiet + 1], err_msg=name)
        scale = np.max(np.abs(b), axis=0)
        worst = np.max(np.abs(a - b), axis=0) / np.where(scale > 0, scale, 1.0)
        # What the chain takes (body heave, pitch, their rates and accelerations, the tyre
        # forces) within 1e-4; the wheels' own motion, at the wheel-hop frequency, 5e-4.
        assert np.all(worst[:body] < 1e-4), (name, worst)
        assert np.all(worst < 5e-4), (name, worst)


def test_a_rough_road_is_integrated_with_steps_of_h_throughout():
    road = _road(HumpDesign("half_sine", 3.5), 30 / 3.6, iso8608.road_surface("B", 1))
    coarse = halfcar.integrate(VEHICLE, road, H)
    fine = halfcar.integrate(VEHICLE, road, H, coarse_after_road=False)
    for name in ("states", "accelerations", "tyre_forces_n"):
        np.testing.assert_array_equal(getattr(coarse, name), getattr(fine, name))


def test_a_run_that_diverges_in_the_coarse_part_is_stopped_there():
    # A flat road is quiet from sample 0; a tyre damping of -1e6 N s/m (no valid car has
    # one: packed directly) makes the wheels' oscillation grow until it overflows.
    road = np.zeros((4, 2 * OPTIONS.samples - 1))
    packed = halfcar.pack_parameters(VEHICLE)
    packed[kernels._P_CF1] = -1e6
    response = halfcar.integrate(VEHICLE, road, H, packed=packed)
    assert not response.success and "diverged" in response.message
    finite = np.all(np.isfinite(response.states), axis=1)
    stop = int(np.argmin(finite))
    assert 0 < stop < OPTIONS.samples - 1
    assert finite[:stop].all() and not finite[stop:].any(), "finite, then NaN from the stop"
    # The same in a group of four, beside runs that do not diverge.
    hump = _road(HumpDesign("half_sine", 3.5), 20 / 3.6)
    roads = np.stack([hump, road, hump, road])
    lanes = halfcar.integrate_lanes(VEHICLE, roads, H, packed=packed)
    alone = [halfcar.integrate(VEHICLE, r, H, packed=packed) for r in roads]
    for a, b in zip(lanes, alone):
        assert a.success == b.success
        np.testing.assert_array_equal(a.states, b.states)

"""The km/h <-> m/s conversions every module uses: the bits of the expressions they
replaced (``v / 3.6``, ``v * 3.6``), so outputs written with them did not move."""

import numpy as np

from humps_sim.core.params import PAPER_SPEEDS_KMH, kmh_to_mps, mps_to_kmh, unrounded_kmh

RNG = np.random.default_rng(31)
SPEEDS = np.concatenate([RNG.uniform(0.0, 360.0, 2000), RNG.uniform(0.0, 1.0, 500),
                         np.arange(0.0, 361.0, 0.1)])


def test_kmh_to_mps_is_the_division_to_the_bit():
    for v in SPEEDS.tolist():
        assert kmh_to_mps(v) == v / 3.6
    for v in range(0, 361):
        assert kmh_to_mps(v) == v / 3.6
    assert np.array_equal(kmh_to_mps(SPEEDS), SPEEDS / 3.6)


def test_unrounded_kmh_is_the_product_to_the_bit():
    for v in SPEEDS.tolist():
        assert unrounded_kmh(v) == v * 3.6
    assert np.array_equal(unrounded_kmh(SPEEDS), SPEEDS * 3.6)


def test_a_speed_asked_in_kmh_comes_back_as_asked():
    """mps_to_kmh rounds the last bit unrounded_kmh keeps: 30 km/h is 30.0 again."""
    assert unrounded_kmh(kmh_to_mps(30.0)) != 30.0
    for v in list(PAPER_SPEEDS_KMH) + [0.5, 22.0, 47.5, 130.0, 360.0]:
        assert mps_to_kmh(kmh_to_mps(v)) == v

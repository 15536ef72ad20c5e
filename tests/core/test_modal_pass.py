"""The driver's modal pass, block by block: what its blocks must not change.

``kernels._modal_pass`` forms the head outputs MODAL_BLOCK samples at a time
(the basis, the modes' inputs and the outputs vectorised over a block, only the
recurrence step by step).  A user relies on two things of that: the response is
causal and continuous across the block edges (a run cut short at any sample
equals the longer run up to there), and a build padded with zero modes and
outputs gives the same numbers as the build for the driver's own counts.
Both are equalities: the same operations in the same order give the same bits.
"""

import numpy as np
import pytest

from humps_sim.core import chain, kernels
from humps_sim.core import driver as driver_model
from humps_sim.core.params import DriverParams, HumpDesign, RunOptions, VehicleParams

VEHICLE = VehicleParams()
DRIVER = DriverParams()
BLOCK = kernels.MODAL_BLOCK


@pytest.fixture(scope="module")
def modal_inputs():
    """The paper driver's modal arrays and a real body motion (half-sine 3.5 m, 30 km/h)."""
    excitation = chain.road_excitation(HumpDesign("half_sine", 3.5), 30 / 3.6, RunOptions(),
                                       VEHICLE.wheelbase_m)
    m = chain.vehicle_response(VEHICLE, excitation)
    disc = driver_model.discretise(DRIVER, m.sample_period_s, False, False, 9.81)
    levers = (VEHICLE.thigh_point_behind_cg_m, VEHICLE.pelvis_point_behind_cg_m,
              VEHICLE.back_point_behind_cg_m)
    modal = driver_model._modal_outputs(disc, (8, 9, 7), levers)
    assert modal is not None, "the paper's driver diagonalises"
    arrays, rows = modal
    body = tuple(np.ascontiguousarray(x, dtype=float)
                 for x in (m.body_heave_m, m.body_heave_velocity_mps, m.body_pitch_rad,
                           m.body_pitch_rate_radps))
    return arrays, len(rows), body


def head_outputs(arrays, rows, body, samples):
    out = np.empty((rows, samples))
    kernels.modal_head_outputs(*arrays, *(x[:samples] for x in body), out)
    return out


@pytest.mark.parametrize("samples", [1, 2, BLOCK - 1, BLOCK, BLOCK + 1, 3 * BLOCK + 17])
def test_a_run_cut_short_equals_the_longer_run_up_to_its_end(modal_inputs, samples):
    """Cut at, next to and between block edges: equal bit for bit to the whole run's start.
    This catches what depends on the run's length (a last block's size, a tail written
    past the end); a state lost at a block edge is the same in both runs, and is
    caught by the comparison with the recurrence step by step below."""
    arrays, rows, body = modal_inputs
    whole = head_outputs(arrays, rows, body, body[0].size)
    assert body[0].size % BLOCK != 0, "the whole run ends inside a block too"
    assert np.all(np.isfinite(whole)) and np.max(np.abs(whole)) > 0.1
    np.testing.assert_array_equal(head_outputs(arrays, rows, body, samples), whole[:, :samples])


def step_by_step(arrays, body, samples):
    """The modal form's definition, one step at a time in complex numpy arithmetic:
    out_k = Re(C xi_k) + D y_k, xi_{k+1} = lam xi_k + B y_k, xi_0 = -G y_0."""
    lam_re, lam_im, in_re, in_im, out_re, out_im, feedthrough, start_re, start_im = arrays
    lam, b = lam_re + 1j * lam_im, (in_re + 1j * in_im).T
    c, g = out_re + 1j * out_im, (start_re + 1j * start_im).T
    zb, vb, th, om = body
    y = np.stack([zb, vb, np.sin(th), 1.0 - np.cos(th), om * np.cos(th), om * np.sin(th)])
    xi = -g @ y[:, 0]
    out = np.empty((c.shape[0], samples))
    for k in range(samples):
        out[:, k] = (c @ xi).real + feedthrough @ y[:, k]
        xi = lam * xi + b @ y[:, k]
    return out


def test_the_blocks_equal_the_recurrence_step_by_step(modal_inputs):
    """Over three blocks and part of a fourth, against the definition evaluated
    independently: equal to 1e-12 of the peak.  Measured 1.2e-14 (complex numpy products
    round differently from the kernel's real ones); a state reset at a block edge was
    0.6 m/s^2 off, of the order of the signal."""
    arrays, rows, body = modal_inputs
    samples = 3 * BLOCK + 17
    reference = step_by_step(arrays, body, samples)
    fast = head_outputs(arrays, rows, body, samples)
    scale = np.max(np.abs(reference))
    assert scale > 0.1
    np.testing.assert_allclose(fast, reference, rtol=0, atol=1e-12 * scale)


def test_no_samples_is_no_output(modal_inputs):
    arrays, rows, body = modal_inputs
    assert head_outputs(arrays, rows, body, 0).shape == (rows, 0)


@pytest.mark.parametrize("modes, outputs", [(11, 4), (kernels.MODAL_MAX_MODES,
                                                      kernels.MODAL_MAX_OUTPUTS)])
def test_a_padded_build_gives_the_same_numbers(modal_inputs, modes, outputs):
    """The builds for the seat's counts and for any driver, given the paper driver's 9 modes
    and 3 outputs (zero modes and outputs added), equal its own build bit for bit."""
    arrays, rows, body = modal_inputs
    own = head_outputs(arrays, rows, body, body[0].size)
    padded = np.empty_like(own)
    kernels._modal_pass(modes, outputs, tuple(arrays) + body + (padded,))
    np.testing.assert_array_equal(padded, own)

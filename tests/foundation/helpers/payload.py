"""Deterministic test payloads of the humps interfaces, and their digests.

Imported by the helper processes (as ``payload``, from this directory) and
by the tests (by path), so that both sides build the same data and compare
digests of what arrived with what was sent.
"""
import array
import hashlib

import numpy as np

#: samples in a run-sized array: 8 s at 2 kHz, both ends included
RUN_SAMPLES = 16001


def float_array(n, seed):
    """A reproducible ``array.array('d')`` of n samples (what float64[] fields hold).

    float64[] fields store an ``array.array('d')``; their setters also take a
    list or a numpy array and convert it.
    """
    values = np.random.default_rng(seed).standard_normal(n)
    out = array.array('d')
    out.frombytes(values.astype('<f8').tobytes())
    return out


def digest(values):
    """sha256 of the float64 samples, as little-endian bytes."""
    return hashlib.sha256(np.asarray(values, dtype='<f8').tobytes()).hexdigest()


def hump_design():
    from humps_msgs.msg import HumpDesign
    return HumpDesign(shape=HumpDesign.TRAPEZOIDAL, length_m=3.7, height_m=0.075, ramp_ratio=0.25)


def run_request(run_id):
    from humps_msgs.msg import RunRequest
    req = RunRequest(run_id=run_id, design=hump_design(), speed_mps=25.0 / 3.6, duration_s=8.0,
                     sample_rate_hz=2000.0, unilateral_tyre=True, seat_dof=True,
                     window_start_s=0.5, window_end_s=-1.0)
    req.header.frame_id = 'humps_test'
    req.header.stamp.sec = 1234
    req.header.stamp.nanosec = 567
    return req


DRIVER_ARRAYS = ('head_vertical_acceleration_mps2', 'head_horizontal_acceleration_mps2',
                 'head_absolute_horizontal_acceleration_mps2', 'seat_vertical_acceleration_mps2',
                 'body_vertical_acceleration_mps2')


def driver_response(run_id, n=RUN_SAMPLES):
    """A run-sized DriverResponse whose arrays depend on run_id and the field."""
    from humps_msgs.msg import DriverResponse
    msg = DriverResponse(run_id=run_id, request=run_request(run_id), sample_period_s=1.0 / 2000.0,
                         min_tyre_force_n=1234.5, lift_off=False, success=True,
                         error_msg='all good: ünïcødé survives')
    msg.header.frame_id = 'driver'
    for i, name in enumerate(DRIVER_ARRAYS):
        setattr(msg, name, float_array(n, seed=run_id * 100 + i))
    return msg


def driver_summary(msg):
    """The facts of a DriverResponse that the tests compare, as a JSON-able dict."""
    out = {name: {'len': len(getattr(msg, name)), 'sha256': digest(getattr(msg, name))}
           for name in DRIVER_ARRAYS}
    req = msg.request
    out.update(run_id=msg.run_id, request_run_id=req.run_id, frame_id=msg.header.frame_id,
               speed_mps=req.speed_mps, shape=req.design.shape, length_m=req.design.length_m,
               height_m=req.design.height_m, ramp_ratio=req.design.ramp_ratio,
               unilateral_tyre=req.unilateral_tyre, seat_dof=req.seat_dof,
               window_end_s=req.window_end_s, request_stamp=[req.header.stamp.sec, req.header.stamp.nanosec],
               sample_period_s=msg.sample_period_s, min_tyre_force_n=msg.min_tyre_force_n,
               lift_off=msg.lift_off, success=msg.success, error_msg=msg.error_msg)
    return out

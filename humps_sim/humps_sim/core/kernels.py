"""The core's compiled kernels, all in one module.

Compiled with numba, ahead of time for this machine when ``ros_ws/setup.sh``
has built them (every kernel with ``export=``: ``compiled.py`` says how a
call reaches the build, and why a fresh process should not import numba),
else just in time and cached on disk.  numba's on-disk cache is keyed on
the source file of each function: a kernel living in ``halfcar.py`` was
recompiled (about 1 s) after any edit to that module's Python code.  Here
they sit apart from the code that calls them, import nothing but numpy (and
numba when the JIT is needed), and so stay cached across edits to the rest
of the package; an edit here makes the build stale until setup rebuilds it.
Nothing in this module knows about parameters objects: arrays and floats
in, arrays out.

Kernels (all ``nogil``: callers run independent runs on threads):

- ``road_inputs``: the wheels' inputs on the run's half-step grid
  (``road.wheel_inputs_on_steps``);
- ``halfcar_derivative_once``: the half-car's right-hand side at one state
  (the integrator's own, for tests and the reference integration);
- ``rk4_halfcar``: the non-linear half-car, classical RK4 on a road input
  sampled at the half step, one run or LANES runs in lock-step (SIMD)
  (``halfcar.integrate_lanes``);
- ``head_outputs``: the seated driver's head (and seat) accelerations from the
  body motion, the exact first-order-hold recursion of the two blocks that
  reach the head, in one pass (``driver.head_accelerations``);
- ``modal_head_outputs``: the same in modal form (diagonal recursion), what
  ``driver.head_accelerations`` uses when the blocks diagonalise well, in
  blocks of MODAL_BLOCK samples (only the recurrence step by step);
- ``recursion``: x <- Phi x + f over a run, the one state recursion shared by
  ``driver.respond`` and ``imu_head.HeadStream``;
- ``run_metrics``: every per-run sum the comfort metrics need (r.m.s. sums,
  peaks, the ISO 2631 weightings and their r.m.s., VDV and MTVV sums) in one
  pass over the series (``chain.comfort_metrics``);
- ``sos_filter``: a biquad cascade over a signal (``dsp.sos_filter``).
"""

from __future__ import annotations

import numpy as np

from .compiled import literally, njit

# Argument types of the kernels built ahead of time (compiled.parse_argument).
F1, F2, F3, I1 = "f8[::1]", "f8[:, ::1]", "f8[:, :, ::1]", "i8[::1]"
_HALFCAR_ARGS = (F3, "f8", F1, I1, "b1", I1, F3, F3, F3, I1)

# Reassociation and contraction (FMA) only: no assumption that values are
# finite, so a diverged run still shows as NaN or inf in the outputs.
_FAST = {"reassoc", "contract", "nsz"}


# --- sin and cos ------------------------------------------------------------------------------
# fdlibm's kernels (__kernel_sin, __kernel_cos) after a two-constant Cody-Waite
# reduction by pi/2: within 1 ulp of libm for the pitch angles of a car (and
# anywhere below 1e5 rad), one reduction for both, no library call.

_S1, _S2, _S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
_S4, _S5, _S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
_C1, _C2, _C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
_C4, _C5, _C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11
_TWO_OVER_PI = 6.36619772367581382433e-01
_PIO2_1 = 1.57079632673412561417e+00
_PIO2_1T = 6.07710050650619224932e-11


@njit(cache=True, inline="always")
def sincos(x):
    """(sin x, cos x); the quadrant chosen by selects, so loops over lanes vectorise."""
    n = np.floor(x * _TWO_OVER_PI + 0.5)
    r = (x - n * _PIO2_1) - n * _PIO2_1T
    z = r * r
    s = r + z * r * (_S1 + z * (_S2 + z * (_S3 + z * (_S4 + z * (_S5 + z * _S6)))))
    hz = 0.5 * z
    w = 1.0 - hz
    c = w + (((1.0 - w) - hz)
             + z * z * (_C1 + z * (_C2 + z * (_C3 + z * (_C4 + z * (_C5 + z * _C6))))))
    q = n - 4.0 * np.floor(0.25 * n)
    sin_x = s if q == 0.0 else (c if q == 1.0 else (-s if q == 2.0 else -c))
    cos_x = c if q == 0.0 else (-s if q == 1.0 else (-c if q == 2.0 else s))
    return sin_x, cos_x


# --- road -----------------------------------------------------------------------------------------
# Shape codes: the index in params.SHAPES.
SHAPE_CIRCULAR, SHAPE_SINUSOIDAL, SHAPE_HALF_SINE, SHAPE_TRAPEZOIDAL = 0, 1, 2, 3


@njit(cache=True, inline="always")
def _on_hump(shape, length, height, ramp_ratio, radius, v, duration, tau):
    """Height and vertical velocity at tau in [0, L / v]: road._on_hump's operations, with
    sin and cos of the phase from one ``sincos`` (within 1 ulp of numpy's)."""
    if shape == SHAPE_HALF_SINE:
        s, c = sincos(np.pi * tau / duration)
        return height * s, height * np.pi / duration * c
    if shape == SHAPE_SINUSOIDAL:
        s, c = sincos(2.0 * np.pi * tau / duration)
        return 0.5 * height * (1.0 - c), height * np.pi / duration * s
    if shape == SHAPE_TRAPEZOIDAL:
        ramp = ramp_ratio * duration
        rate = height / ramp
        if tau < ramp:
            return rate * tau, rate
        if tau > duration - ramp:
            return rate * (duration - tau), -rate
        return height, 0.0
    x = v * tau - 0.5 * length
    root = np.sqrt(max(radius * radius - x * x, 0.0))
    return root - (radius - height), -v * x / root


@njit(cache=True, nogil=True,
      export=("i8", "f8", "f8", "f8", "f8", "f8", "f8", "f8", F2))
def road_inputs(shape, length, height, ramp_ratio, radius, v, step, rear_delay, out):
    """out (4, n): front z, z', rear z, z' at t_j = j step (road.wheel_inputs_on_steps).

    Zero off the hump; a wheel is on it while 0 <= t - delay <= L / v.
    """
    duration = length / v
    n = out.shape[1]
    for row in range(4):
        for j in range(n):
            out[row, j] = 0.0
    for wheel in range(2):
        delay = 0.0 if wheel == 0 else rear_delay
        for j in range(n):
            tau = j * step - delay
            if tau < 0.0:
                continue
            if tau > duration:
                break
            z, zdot = _on_hump(shape, length, height, ramp_ratio, radius, v, duration, tau)
            out[2 * wheel, j] = z
            out[2 * wheel + 1, j] = zdot


# --- half-car -----------------------------------------------------------------------------------
# Layout of the packed parameter vector (halfcar.pack_parameters).
_P_MB, _P_MF, _P_MR, _P_IB, _P_LF, _P_LR = 0, 1, 2, 3, 4, 5
_P_KF1, _P_KR1, _P_KF2, _P_KR2 = 6, 7, 8, 9
_P_NF1, _P_NR1, _P_NF2, _P_NR2 = 10, 11, 12, 13
_P_CF1, _P_CR1, _P_CF2U, _P_CF2D, _P_CR2U, _P_CR2D = 14, 15, 16, 17, 18, 19
_P_SF1, _P_SR1, _P_SF2, _P_SR2, _P_G = 20, 21, 22, 23, 24
_P_INV_MB, _P_INV_MF, _P_INV_MR, _P_INV_IB = 25, 26, 27, 28


# --- half-car over lanes -----------------------------------------------------------------------
# ``rk4_halfcar`` integrates LANES runs (the same car, each on its own road)
# in lock-step: every per-step quantity is a row of LANES contiguous values
# in one scratch buffer, so the compiled loop over the lanes is SIMD (4
# doubles on AVX2) and needs no run-time alias checks (one buffer, constant
# offsets).  The same source compiled for one lane serves a single run.  It
# is built without fast-math flags on purpose: plain IEEE operations give
# each lane the same bits whether it ran in a vector register or alone, so a
# run's numbers do not depend on which runs shared its batch (the pipeline,
# one run per message, equals the core's batches exactly).
LANES = 4

# Spring laws: linear, the paper's 1.25 and 1.5 (a sqrt, not a pow), any other.
SPRING_LINEAR, SPRING_1_25, SPRING_1_5, SPRING_POWER = 0, 1, 2, 3
# For a build: the law of each spring read from the data, or the paper's
# (1.25 on the tyres, 1.5 on the springs) known to it.
SPRING_ANY, SPRING_PAPER = -1, -2

# Rows of the scratch buffer (each LANES wide): the stage state, the road at
# the stage time, the four stages' derivatives and contact forces, the state,
# the finiteness probe (_any_not_finite).
_R_STAGE, _R_ROAD, _R_K1, _R_K2, _R_K3, _R_K4, _R_X, _R_PROBE, _R_ROWS = (0, 8, 12, 22, 32,
                                                                 42, 52, 60, 61)


def spring_codes(exponents) -> np.ndarray:
    """The spring-law code of each exponent (front tyre, rear tyre, front, rear spring)."""
    table = {1.0: SPRING_LINEAR, 1.25: SPRING_1_25, 1.5: SPRING_1_5}
    return np.array([table.get(float(n), SPRING_POWER) for n in exponents], dtype=np.int64)


@njit(cache=True, inline="always")
def _lane_spring(k_eff, code, n, e, any_law):
    """A spring's force k_eff |e|^n sign(e), its law by code: selects, no branch, for 0-2.

    ``any_law`` False (a constant at the call) leaves ``pow`` out, so that the
    loop over lanes vectorises; both roots are taken for every law (a select
    of values, not a branch).
    """
    a = abs(e)
    root = np.sqrt(a)
    p = a * root if code == SPRING_1_5 else (a * np.sqrt(root) if code == SPRING_1_25 else a)
    if any_law and code == SPRING_POWER:
        p = a ** n
    return k_eff * p if e >= 0.0 else -k_eff * p


@njit(cache=True, inline="always")
def _lane_derivative(W, b, out, any_law, unilateral, q, codes, probe_at=-1):
    """Rows out..out+9 of b <- f(stage state, road) of every lane: 8 derivatives, 2 contact forces.

    ``probe_at`` >= 0 (a constant at the call): row probe_at <- 0 for a lane
    whose stage state and 8 derivatives are all finite, NaN otherwise
    (``_any_not_finite``), formed in the same SIMD loop, from the values
    already in registers.

    ``q``: the parameters as a tuple of scalars, read once per run (loads
    from the parameter array inside the loop could alias the buffer, for
    the compiler); ``codes``: the four spring laws, a tuple.
    """
    (lf, lr, g, kf1, kr1, kf2, kr2, nf1, nr1, nf2, nr2, cf1, cr1, cf2u, cf2d, cr2u, cr2d,
     sf1, sr1, sf2, sr2, inv_mb, inv_mf, inv_mr, inv_ib) = q
    code_f1, code_r1, code_f2, code_r2 = codes
    for lane in range(W):
        zb, vb = b[0 * W + lane], b[1 * W + lane]
        th, om = b[2 * W + lane], b[3 * W + lane]
        zf, vf = b[4 * W + lane], b[5 * W + lane]
        zr, vr = b[6 * W + lane], b[7 * W + lane]
        s, c = sincos(th)
        # Tyres: elongation from the unloaded length (tension positive).
        e_f1 = zf - b[(_R_ROAD + 0) * W + lane] - sf1
        e_r1 = zr - b[(_R_ROAD + 2) * W + lane] - sr1
        tension_f1 = (_lane_spring(kf1, code_f1, nf1, e_f1, any_law)
                      + cf1 * (vf - b[(_R_ROAD + 1) * W + lane]))
        tension_r1 = (_lane_spring(kr1, code_r1, nr1, e_r1, any_law)
                      + cr1 * (vr - b[(_R_ROAD + 3) * W + lane]))
        contact_f = -tension_f1
        contact_r = -tension_r1
        if unilateral:
            # A tyre pushes on the road but cannot pull on it.
            contact_f = contact_f if contact_f >= 0.0 else 0.0
            contact_r = contact_r if contact_r >= 0.0 else 0.0
        # Suspensions: front attachment moves z_b - l_f sin(theta), rear z_b + l_r sin(theta).
        e_f2 = zb - zf - lf * s - sf2
        e_r2 = zb - zr + lr * s - sr2
        rate_f2 = vb - vf - lf * om * c
        rate_r2 = vb - vr + lr * om * c
        c_f2 = cf2u if rate_f2 >= 0.0 else cf2d
        c_r2 = cr2u if rate_r2 >= 0.0 else cr2d
        tension_f2 = _lane_spring(kf2, code_f2, nf2, e_f2, any_law) + c_f2 * rate_f2
        tension_r2 = _lane_spring(kr2, code_r2, nr2, e_r2, any_law) + c_r2 * rate_r2
        b[(out + 0) * W + lane] = vb
        b[(out + 1) * W + lane] = -(tension_f2 + tension_r2) * inv_mb - g
        b[(out + 2) * W + lane] = om
        b[(out + 3) * W + lane] = c * (tension_f2 * lf - tension_r2 * lr) * inv_ib
        b[(out + 4) * W + lane] = vf
        b[(out + 5) * W + lane] = (tension_f2 + contact_f) * inv_mf - g
        b[(out + 6) * W + lane] = vr
        b[(out + 7) * W + lane] = (tension_r2 + contact_r) * inv_mr - g
        b[(out + 8) * W + lane] = contact_f
        b[(out + 9) * W + lane] = contact_r
        if probe_at >= 0:
            # v * 0 is 0 for a finite v and NaN otherwise: one sum tells.
            probe = 0.0
            for m in range(8):
                probe += b[(_R_STAGE + m) * W + lane] * 0.0 + b[(out + m) * W + lane] * 0.0
            b[probe_at * W + lane] = probe


@njit(cache=True, inline="always")
def _parameters(p):
    """The packed parameters as the tuple of scalars ``_lane_derivative`` reads."""
    return (p[_P_LF], p[_P_LR], p[_P_G], p[_P_KF1], p[_P_KR1], p[_P_KF2], p[_P_KR2],
            p[_P_NF1], p[_P_NR1], p[_P_NF2], p[_P_NR2], p[_P_CF1], p[_P_CR1], p[_P_CF2U],
            p[_P_CF2D], p[_P_CR2U], p[_P_CR2D], p[_P_SF1], p[_P_SR1], p[_P_SF2], p[_P_SR2],
            p[_P_INV_MB], p[_P_INV_MF], p[_P_INV_MR], p[_P_INV_IB])


@njit(cache=True, nogil=True,
      export=(F1, "f8", "f8", "f8", "f8", F1, I1, "b1", F1, F1))
def halfcar_derivative_once(x, zf_road, vf_road, zr_road, vr_road, p, codes, unilateral, dx,
                            tyre):
    """dx <- f(x, road), tyre <- contact forces (N, compression positive), for one state.

    The integrator's own right-hand side (one lane, any spring law), for the
    tests and the reference integration: they check the integration, not a
    second copy of the model.
    """
    b = np.zeros(_R_ROWS)
    for m in range(8):
        b[_R_STAGE + m] = x[m]
    b[_R_ROAD + 0], b[_R_ROAD + 1], b[_R_ROAD + 2], b[_R_ROAD + 3] = (zf_road, vf_road, zr_road,
                                                                      vr_road)
    _lane_derivative(1, b, _R_K1, True, unilateral, _parameters(p),
                     (codes[0], codes[1], codes[2], codes[3]))
    for m in range(8):
        dx[m] = b[_R_K1 + m]
    tyre[0] = b[_R_K1 + 8]
    tyre[1] = b[_R_K1 + 9]


@njit(cache=True, inline="always")
def _laws(law, codes):
    """``law``: one spring law for all four springs, known to the build (the
    others' roots drop out of the loop), or SPRING_ANY: each from ``codes``."""
    if law == SPRING_ANY:
        return (codes[0], codes[1], codes[2], codes[3])
    if law == SPRING_PAPER:
        return (SPRING_1_25, SPRING_1_25, SPRING_1_5, SPRING_1_5)
    return (law, law, law, law)


@njit(cache=True, nogil=True,
      export=(F3, I1))
def quiet_from(roads, quiet):
    """quiet[lane] <- the first output sample from which the lane's road is zero for good.

    ``roads`` (lanes, 4, 2 n - 1) at the half step: every half-step sample
    j >= 2 quiet[lane] is exactly zero in all four rows, so from that sample
    on the half-car is autonomous (a smooth road after the hump); n - 1 when
    the road is not zero at the end (an ISO 8608 road), 0 when it is zero
    throughout.
    """
    n_half = roads.shape[2]
    for lane in range(roads.shape[0]):
        last = -1
        for j in range(n_half - 1, -1, -1):
            if (roads[lane, 0, j] != 0.0 or roads[lane, 1, j] != 0.0
                    or roads[lane, 2, j] != 0.0 or roads[lane, 3, j] != 0.0):
                last = j
                break
        n_out = (n_half + 1) // 2
        quiet[lane] = min(last // 2 + 1, n_out - 1)


@njit(cache=True, inline="always")
def _stage(W, b, k_at, scale):
    """The stage state of every lane <- x + scale * (the derivative rows at k_at)."""
    for m in range(8):
        for lane in range(W):
            b[(_R_STAGE + m) * W + lane] = (b[(_R_X + m) * W + lane]
                                            + scale * b[(k_at + m) * W + lane])


@njit(cache=True, inline="always")
def _rk4_end(W, b, sixth, out_at):
    """Rows out_at..+7 <- x + sixth (k1 + 2 k2 + 2 k3 + k4), the RK4 step's end state."""
    for m in range(8):
        for lane in range(W):
            b[(out_at + m) * W + lane] = b[(_R_X + m) * W + lane] + sixth * (
                b[(_R_K1 + m) * W + lane] + 2.0 * b[(_R_K2 + m) * W + lane]
                + 2.0 * b[(_R_K3 + m) * W + lane] + b[(_R_K4 + m) * W + lane])


@njit(cache=True, inline="always")
def _write_sample(W, b, x_at, f_at, lane, i, states, accelerations, tyre_forces):
    """Sample i of ``lane`` <- the state at rows x_at and its derivative at f_at."""
    for m in range(8):
        states[lane, m, i] = b[(x_at + m) * W + lane]
    accelerations[lane, 0, i] = b[(f_at + 1) * W + lane]
    accelerations[lane, 1, i] = b[(f_at + 3) * W + lane]
    accelerations[lane, 2, i] = b[(f_at + 5) * W + lane]
    accelerations[lane, 3, i] = b[(f_at + 7) * W + lane]
    tyre_forces[lane, 0, i] = b[(f_at + 8) * W + lane]
    tyre_forces[lane, 1, i] = b[(f_at + 9) * W + lane]


@njit(cache=True, inline="always")
def _any_not_finite(W, b, probe_at):
    """Whether the last ``_lane_derivative`` probed into row probe_at found a lane not finite.

    A lane's probe is non-zero exactly when its stage state or derivative
    holds a NaN or an infinity; the caller looks at single lanes only then.
    The probe is formed inside the derivative's SIMD loop because a probe
    per lane afterwards runs in scalar multiplies and adds (the half-car's
    time: tests/bench/bench_core.py, doc/performance.md).
    """
    found = False
    for lane in range(W):
        found |= b[probe_at * W + lane] != 0.0
    return found


@njit(cache=True, nogil=True)
def _rk4_lanes(W, any_law, law, road, h, p, codes, unilateral, quiet, states, accelerations,
               tyre_forces, stopped):
    # Compiled once per lane count and law set, each a constant: the lane
    # loops get a known trip count and vectorise.  Each lane is integrated
    # (and watched for divergence) up to its sample quiet[lane]; the lanes
    # run on together up to the last of those, and ``_coarse_lanes`` then
    # writes every lane's samples after its own.
    literally(W)
    literally(any_law)
    literally(law)
    q = _parameters(p)
    laws = _laws(law, codes)
    n_out = states.shape[2]
    b = np.zeros(_R_ROWS * W)
    half = 0.5 * h
    sixth = h / 6.0
    running = W
    until = 0
    for lane in range(W):
        stopped[lane] = -1
        until = max(until, quiet[lane])
    for i in range(n_out):
        j = 2 * i
        for m in range(8):
            for lane in range(W):
                b[(_R_STAGE + m) * W + lane] = b[(_R_X + m) * W + lane]
        for r in range(4):
            for lane in range(W):
                b[(_R_ROAD + r) * W + lane] = road[lane, r, j]
        _lane_derivative(W, b, _R_K1, any_law, unilateral, q, laws, _R_PROBE)
        for lane in range(W):
            _write_sample(W, b, _R_X, _R_K1, lane, i, states, accelerations, tyre_forces)
        if _any_not_finite(W, b, _R_PROBE):
            for lane in range(W):
                if stopped[lane] < 0 and i <= quiet[lane] and b[_R_PROBE * W + lane] != 0.0:
                    stopped[lane] = i
                    running -= 1
        if running == 0 or i == until:
            break
        _stage(W, b, _R_K1, half)
        for r in range(4):
            for lane in range(W):
                b[(_R_ROAD + r) * W + lane] = road[lane, r, j + 1]
        _lane_derivative(W, b, _R_K2, any_law, unilateral, q, laws)
        _stage(W, b, _R_K2, half)
        _lane_derivative(W, b, _R_K3, any_law, unilateral, q, laws)
        _stage(W, b, _R_K3, h)
        for r in range(4):
            for lane in range(W):
                b[(_R_ROAD + r) * W + lane] = road[lane, r, j + 2]
        _lane_derivative(W, b, _R_K4, any_law, unilateral, q, laws)
        _rk4_end(W, b, sixth, _R_X)


# Rows of the coarse pass's buffer beyond _R_ROWS: the state at the step's
# end, the derivative there, the derivative at an interpolated sample, the probes
# of the interpolated sample and of the step's end.
_C_X1, _C_F1, _C_FM, _C_PROBE, _C_PROBE_END, _C_ROWS = 61, 69, 79, 89, 90, 91
# Output samples a coarse step spans (its step is this many h).
COARSE_SAMPLES = 4


@njit(cache=True, nogil=True)
def _coarse_lanes(W, any_law, law, h, p, codes, unilateral, quiet, states, accelerations,
                  tyre_forces, stopped):
    """Every lane's samples after quiet[lane], where its road is zero: RK4 steps of S h.

    S = COARSE_SAMPLES.  With no road input the half-car is autonomous, so
    each lane goes on from its own state at its own sample, the lanes in
    lock-step over the steps taken (not over time).  Each step gives S
    samples: its end, and the S - 1 inside it by cubic Hermite interpolation
    of the state between the ends (x and f(x) at both), whose accelerations
    and tyre forces are f at the interpolated state: S + 3 derivative
    evaluations per S samples instead of 4 S.  A lane that diverged before
    its quiet sample is left alone.
    """
    literally(W)
    literally(any_law)
    literally(law)
    q = _parameters(p)
    laws = _laws(law, codes)
    n_out = states.shape[2]
    b = np.zeros(_C_ROWS * W)      # the road rows stay zero
    S = COARSE_SAMPLES
    step = S * h
    half = 0.5 * step
    sixth = step / 6.0
    steps = 0
    for lane in range(W):
        if stopped[lane] < 0:
            steps = max(steps, (n_out - quiet[lane] + S - 2) // S)
        for m in range(8):
            b[(_R_X + m) * W + lane] = states[lane, m, quiet[lane]]
            b[(_R_STAGE + m) * W + lane] = states[lane, m, quiet[lane]]
    _lane_derivative(W, b, _R_K1, any_law, unilateral, q, laws)
    for k in range(steps):
        _stage(W, b, _R_K1, half)
        _lane_derivative(W, b, _R_K2, any_law, unilateral, q, laws)
        _stage(W, b, _R_K2, half)
        _lane_derivative(W, b, _R_K3, any_law, unilateral, q, laws)
        _stage(W, b, _R_K3, step)
        _lane_derivative(W, b, _R_K4, any_law, unilateral, q, laws)
        _rk4_end(W, b, sixth, _C_X1)
        for m in range(8):
            for lane in range(W):
                b[(_R_STAGE + m) * W + lane] = b[(_C_X1 + m) * W + lane]
        _lane_derivative(W, b, _C_F1, any_law, unilateral, q, laws, _C_PROBE_END)
        for r in range(1, S):
            # Cubic Hermite basis at theta = r / S (the end derivatives scaled by the step).
            t = r / S
            h00 = (2.0 * t - 3.0) * t * t + 1.0
            h01 = 1.0 - h00
            h10 = ((t - 2.0) * t + 1.0) * t * step
            h11 = (t - 1.0) * t * t * step
            for m in range(8):
                for lane in range(W):
                    b[(_R_STAGE + m) * W + lane] = (
                        h00 * b[(_R_X + m) * W + lane] + h01 * b[(_C_X1 + m) * W + lane]
                        + h10 * b[(_R_K1 + m) * W + lane] + h11 * b[(_C_F1 + m) * W + lane])
            _lane_derivative(W, b, _C_FM, any_law, unilateral, q, laws, _C_PROBE)
            bad = _any_not_finite(W, b, _C_PROBE)
            for lane in range(W):
                i = quiet[lane] + S * k + r
                if stopped[lane] < 0 and i < n_out:
                    _write_sample(W, b, _R_STAGE, _C_FM, lane, i, states, accelerations,
                                  tyre_forces)
                    if bad and b[_C_PROBE * W + lane] != 0.0:
                        stopped[lane] = i
        bad = _any_not_finite(W, b, _C_PROBE_END)
        for lane in range(W):
            i = quiet[lane] + S * (k + 1)
            if stopped[lane] < 0 and i < n_out:
                _write_sample(W, b, _C_X1, _C_F1, lane, i, states, accelerations, tyre_forces)
                if bad and b[_C_PROBE_END * W + lane] != 0.0:
                    stopped[lane] = i
        for m in range(8):
            for lane in range(W):
                b[(_R_X + m) * W + lane] = b[(_C_X1 + m) * W + lane]
        for m in range(10):
            for lane in range(W):
                b[(_R_K1 + m) * W + lane] = b[(_C_F1 + m) * W + lane]


@njit(cache=True, nogil=True)
def _halfcar(W, any_law, law, road, h, p, codes, unilateral, quiet, states, accelerations,
             tyre_forces, stopped):
    """Fine RK4 steps of h up to each lane's quiet sample, steps of COARSE_SAMPLES h after it."""
    _rk4_lanes(W, any_law, law, road, h, p, codes, unilateral, quiet, states, accelerations,
               tyre_forces, stopped)
    _coarse_lanes(W, any_law, law, h, p, codes, unilateral, quiet, states, accelerations,
                  tyre_forces, stopped)


@njit(cache=True, nogil=True,
      export=_HALFCAR_ARGS)
def rk4_halfcar(road, h, p, codes, unilateral, quiet, states, accelerations, tyre_forces,
                stopped):
    """RK4 of one run of a car; road[0, :, j] is its road at t = j h / 2.

    ``road`` (1, 4, 2 n - 1); writes ``states`` (1, 8, n),
    ``accelerations`` (1, 4, n) and ``tyre_forces`` (1, 2, n) at the output
    samples; ``stopped[0]`` is the first sample whose state or derivative is
    not finite (-1: none), where the integration stops.  ``codes``:
    ``spring_codes`` of p's exponents, any law.  ``quiet``: ``quiet_from``
    of the road, or n - 1 for steps of h throughout.
    """
    _halfcar(1, True, SPRING_ANY, road, h, p, codes, unilateral, quiet, states, accelerations,
             tyre_forces, stopped)


def rk4_halfcar_lanes(road, h, p, codes, unilateral, quiet, states, accelerations, tyre_forces,
                      stopped):
    """``rk4_halfcar`` of LANES runs of one car in lock-step (arrays LANES long in front).

    The spring laws must be codes 0-2 (no ``SPRING_POWER``).  A lane that
    stopped runs on with the others (its later samples are the caller's to
    discard); all stop when every lane has.  Each lane's numbers equal
    ``rk4_halfcar``'s for its run alone, bit for bit.  The build is chosen
    here, in Python, so that only the spring laws a process uses are ever
    compiled (each build is a minute of compilation on a cold cache).
    """
    if codes[0] == codes[1] == codes[2] == codes[3] == SPRING_LINEAR:
        build = _lanes_linear      # the fleet's cars: linear springs, no root at all
    elif codes[0] == codes[1] == SPRING_1_25 and codes[2] == codes[3] == SPRING_1_5:
        build = _lanes_paper
    else:
        build = _lanes_any
    build(road, h, p, codes, unilateral, quiet, states, accelerations, tyre_forces, stopped)


@njit(cache=True, nogil=True,
      export=_HALFCAR_ARGS)
def _lanes_linear(road, h, p, codes, unilateral, quiet, states, accelerations, tyre_forces,
                  stopped):
    _halfcar(LANES, False, SPRING_LINEAR, road, h, p, codes, unilateral, quiet, states,
             accelerations, tyre_forces, stopped)


@njit(cache=True, nogil=True,
      export=_HALFCAR_ARGS)
def _lanes_paper(road, h, p, codes, unilateral, quiet, states, accelerations, tyre_forces,
                 stopped):
    _halfcar(LANES, False, SPRING_PAPER, road, h, p, codes, unilateral, quiet, states,
             accelerations, tyre_forces, stopped)


@njit(cache=True, nogil=True,
      export=_HALFCAR_ARGS)
def _lanes_any(road, h, p, codes, unilateral, quiet, states, accelerations, tyre_forces,
               stopped):
    _halfcar(LANES, False, SPRING_ANY, road, h, p, codes, unilateral, quiet, states,
             accelerations, tyre_forces, stopped)


# --- driver ---------------------------------------------------------------------------------------

@njit(cache=True, nogil=True,
      export=(F2, F2, F1, F2))
def recursion(phi, forcing, state, out):
    """out[k] = state after step k; state <- phi state + forcing[k] (updated in place).

    Time runs along the first axis of ``forcing`` and ``out`` (n, ns).
    """
    ns = phi.shape[0]
    nxt = np.zeros(ns)
    for k in range(forcing.shape[0]):
        for i in range(ns):
            acc = forcing[k, i]
            for j in range(ns):
                acc += phi[i, j] * state[j]
            nxt[i] = acc
        for i in range(ns):
            state[i] = nxt[i]
            out[k, i] = nxt[i]


# Which contact-point input an index of w = [u, u'] is: the point (thigh,
# pelvis, back) is index % 3, the kind index // 3 (Z, Q, Z', Q').
@njit(cache=True, inline="always")
def _contact_inputs(input_ids, levers, zb, vb, s, c, om, w):
    for j in range(input_ids.shape[0]):
        lever = levers[input_ids[j] % 3]
        kind = input_ids[j] // 3
        if kind == 0:
            w[j] = zb + lever * s
        elif kind == 1:
            w[j] = lever * (1.0 - c)
        elif kind == 2:
            w[j] = vb + lever * om * c
        else:
            w[j] = lever * om * s


@njit(cache=True, inline="always")
def _add_product(matrix_t, vector, out):
    """out += matrix @ vector, given matrix transposed (independent rows innermost)."""
    for j in range(vector.shape[0]):
        v = vector[j]
        for i in range(out.shape[0]):
            out[i] += matrix_t[j, i] * v


@njit(cache=True, inline="always")
def _block_sample(phi_t, forcing_t, out_state_t, out_input_t, input_ids, levers, zb, vb, s, c,
                  om, state, nxt, w, acc, out, k):
    """One block at sample k: out[:, k] = S x_k + D w_k; x <- Phi x + H w_k."""
    _contact_inputs(input_ids, levers, zb, vb, s, c, om, w)
    for o in range(acc.shape[0]):
        acc[o] = 0.0
    _add_product(out_state_t, state, acc)
    _add_product(out_input_t, w, acc)
    for o in range(acc.shape[0]):
        out[o, k] = acc[o]
    for i in range(nxt.shape[0]):
        nxt[i] = 0.0
    _add_product(phi_t, state, nxt)
    _add_product(forcing_t, w, nxt)
    for i in range(nxt.shape[0]):
        state[i] = nxt[i]


@njit(cache=True, nogil=True,
      export=(F2, F2, F2, F2, F2, I1, F2, F2, F2, F2, F2, I1, F1, F1, F1, F1, F1, F2, F2))
def head_outputs(a_phi_t, a_forcing_t, a_state_t, a_input_t, a_g2_t, a_ids,
                 b_phi_t, b_forcing_t, b_state_t, b_input_t, b_g2_t, b_ids,
                 levers, zb, vb, th, om, out_a, out_b):
    """Two blocks' output accelerations, from rest, in one pass over the run.

    Each block is in the shifted state x_k = s_k - G2 w_k of the first-order
    hold (s_{k+1} = Phi s_k + G1 w_k + G2 w_{k+1}), for which
    x_{k+1} = Phi x_k + (Phi G2 + G1) w_k and the outputs are
    S x_k + (S G2 + I) w_k: one input product per step instead of two.
    The contact-point inputs are formed from the body motion on the fly,
    sin and cos of the pitch once per sample for both blocks.  Matrices come
    transposed (``*_t``); ``*_g2_t`` is G2, for the start from rest.
    """
    n = zb.shape[0]
    a_state = np.zeros(a_phi_t.shape[0])
    a_nxt = np.zeros(a_phi_t.shape[0])
    a_w = np.zeros(a_ids.shape[0])
    a_acc = np.zeros(out_a.shape[0])
    b_state = np.zeros(b_phi_t.shape[0])
    b_nxt = np.zeros(b_phi_t.shape[0])
    b_w = np.zeros(b_ids.shape[0])
    b_acc = np.zeros(out_b.shape[0])
    if n == 0:
        return
    # From rest: s_0 = 0, so x_0 = -G2 w_0.
    s, c = sincos(th[0])
    _contact_inputs(a_ids, levers, zb[0], vb[0], s, c, om[0], a_w)
    _add_product(a_g2_t, a_w, a_nxt)
    _contact_inputs(b_ids, levers, zb[0], vb[0], s, c, om[0], b_w)
    _add_product(b_g2_t, b_w, b_nxt)
    for i in range(a_state.shape[0]):
        a_state[i] = -a_nxt[i]
    for i in range(b_state.shape[0]):
        b_state[i] = -b_nxt[i]
    for k in range(n):
        s, c = sincos(th[k])
        _block_sample(a_phi_t, a_forcing_t, a_state_t, a_input_t, a_ids, levers, zb[k], vb[k],
                      s, c, om[k], a_state, a_nxt, a_w, a_acc, out_a, k)
        _block_sample(b_phi_t, b_forcing_t, b_state_t, b_input_t, b_ids, levers, zb[k], vb[k],
                      s, c, om[k], b_state, b_nxt, b_w, b_acc, out_b, k)


# The body-motion basis of every contact-point input (driver.contact_basis):
# y = [z_b, z_b', sin th, 1 - cos th, th' cos th, th' sin th].
N_BASIS = 6


@njit(cache=True, inline="always")
def _basis(zb, vb, s, c, om, y):
    y[0] = zb
    y[1] = vb
    y[2] = s
    y[3] = 1.0 - c
    y[4] = om * c
    y[5] = om * s


# Mode and output counts the modal pass is compiled for (padded with zero
# modes and outputs up to the next): the paper's driver (9 modes, 3
# outputs), with the seat (11, 4), and any other (the head blocks hold at
# most 16 states and 4 outputs).
_PAPER_MODES, _PAPER_OUTPUTS = 9, 3
_SEAT_MODES, _SEAT_OUTPUTS = 11, 4
MODAL_MAX_MODES, MODAL_MAX_OUTPUTS = 16, 4


@njit(cache=True, nogil=True,
      export=(F1, F1, F2, F2, F2, F2, F2, F2, F2, F1, F1, F1, F1, F2))
def modal_head_outputs(lam_re, lam_im, in_re, in_im, out_re, out_im, feedthrough, start_re,
                       start_im, zb, vb, th, om, out):
    """The head's output accelerations in modal form, from rest, in one pass.

    The blocks reaching the head, each in the shifted first-order-hold state
    of ``head_outputs``, diagonalised (x = V xi): one complex multiply per
    mode per step instead of a dense state product.  Only one mode of each
    complex-conjugate pair is kept (its output weight doubled, the real part
    taken), real modes have zero imaginary parts.  The inputs enter through
    the six-term body-motion basis y, so the contact points cost no branch:

        out[:, k] = Re(C xi_k) + D y_k,   xi_{k+1} = lam xi_k + B y_k,
        xi_0 = -G y_0.

    ``in_*`` is B^T (basis, modes), ``out_*`` C (outputs, modes),
    ``feedthrough`` D (outputs, basis), ``start_*`` G^T (basis, modes).  At
    most ``MODAL_MODES_SIZES[-1]`` modes and ``MODAL_MAX_OUTPUTS`` outputs.
    """
    modes, rows = lam_re.shape[0], out.shape[0]
    if rows > MODAL_MAX_OUTPUTS or modes > MODAL_MAX_MODES:
        raise ValueError("modal_head_outputs: too many modes or outputs")
    arrays = (lam_re, lam_im, in_re, in_im, out_re, out_im, feedthrough, start_re, start_im, zb,
              vb, th, om, out)
    if modes <= _PAPER_MODES and rows <= _PAPER_OUTPUTS:
        _modal_pass(_PAPER_MODES, _PAPER_OUTPUTS, arrays)
    elif modes <= _SEAT_MODES and rows <= _SEAT_OUTPUTS:
        _modal_pass(_SEAT_MODES, _SEAT_OUTPUTS, arrays)
    else:
        _modal_pass(MODAL_MAX_MODES, MODAL_MAX_OUTPUTS, arrays)


# Samples per block of the modal pass (its block arrays hold the basis, and
# every mode's inputs and states, for that many samples): 64, 128 and 256
# run alike, 512 markedly slower.
MODAL_BLOCK = 128


@njit(cache=True, nogil=True)
def _modal_pass(M, R, arrays):
    """``modal_head_outputs`` for M modes and R outputs, constants of the build.

    Block by block of MODAL_BLOCK samples, in four passes, so that only the
    recurrence runs step by step: the body-motion basis y (sincos, vectorised
    over the samples), every mode's input B y (vectorised over the samples),
    the modal recurrence (the modes interleaved, each step's states kept),
    then the outputs Re(C xi) + D y (vectorised over the samples).  Every
    value is formed by the same operations in the same order as in one pass
    step by step (plain IEEE, no fast-math), so the numbers are the same bit
    for bit; the block passes are what vectorise, which a single step-by-step
    loop does not (doc/model.md; timed by tests/bench/bench_core.py's
    evaluation).  With both counts known the
    compiler unrolls the loops over modes; modes and outputs beyond the
    data's are zero.
    """
    literally(M)
    literally(R)
    (lam_re, lam_im, in_re, in_im, out_re, out_im, feedthrough, start_re, start_im, zb, vb, th,
     om, out) = arrays
    modes = lam_re.shape[0]
    rows = out.shape[0]
    n = zb.shape[0]
    if n == 0:
        return
    # The recurrence's state and poles at constant offsets of one buffer, so
    # that the compiler sees they alias nothing else.
    xr_at, xi_at, lr_at, li_at = 0, M, 2 * M, 3 * M
    state = np.zeros(4 * M)
    b_re = np.zeros((N_BASIS, M))
    b_im = np.zeros((N_BASIS, M))
    c_re = np.zeros((R, M))
    c_im = np.zeros((R, M))
    d = np.zeros((R, N_BASIS))
    for m in range(modes):
        state[lr_at + m] = lam_re[m]
        state[li_at + m] = lam_im[m]
        for j in range(N_BASIS):
            b_re[j, m] = in_re[j, m]
            b_im[j, m] = in_im[j, m]
        for r in range(rows):
            c_re[r, m] = out_re[r, m]
            c_im[r, m] = out_im[r, m]
    for r in range(rows):
        for j in range(N_BASIS):
            d[r, j] = feedthrough[r, j]
    s, c = sincos(th[0])
    y0, y1, y2, y3, y4, y5 = zb[0], vb[0], s, 1.0 - c, om[0] * c, om[0] * s
    for m in range(modes):
        xr = 0.0
        xi = 0.0
        for j, yj in enumerate((y0, y1, y2, y3, y4, y5)):
            xr -= start_re[j, m] * yj
            xi -= start_im[j, m] * yj
        state[xr_at + m] = xr
        state[xi_at + m] = xi
    y = np.empty((N_BASIS, MODAL_BLOCK))
    u_re = np.empty((M, MODAL_BLOCK))
    u_im = np.empty((M, MODAL_BLOCK))
    h_re = np.empty((M, MODAL_BLOCK))
    h_im = np.empty((M, MODAL_BLOCK))
    acc = np.empty(MODAL_BLOCK)
    for first in range(0, n, MODAL_BLOCK):
        size = min(MODAL_BLOCK, n - first)
        for q in range(size):
            s, c = sincos(th[first + q])
            w = om[first + q]
            y[0, q] = zb[first + q]
            y[1, q] = vb[first + q]
            y[2, q] = s
            y[3, q] = 1.0 - c
            y[4, q] = w * c
            y[5, q] = w * s
        for m in range(M):
            for q in range(size):
                u_re[m, q] = (b_re[0, m] * y[0, q] + b_re[1, m] * y[1, q]
                              + b_re[2, m] * y[2, q] + b_re[3, m] * y[3, q]
                              + b_re[4, m] * y[4, q] + b_re[5, m] * y[5, q])
                u_im[m, q] = (b_im[0, m] * y[0, q] + b_im[1, m] * y[1, q]
                              + b_im[2, m] * y[2, q] + b_im[3, m] * y[3, q]
                              + b_im[4, m] * y[4, q] + b_im[5, m] * y[5, q])
        for q in range(size):
            for m in range(M):
                xr = state[xr_at + m]
                xi = state[xi_at + m]
                h_re[m, q] = xr
                h_im[m, q] = xi
                lr = state[lr_at + m]
                li = state[li_at + m]
                state[xr_at + m] = lr * xr - li * xi + u_re[m, q]
                state[xi_at + m] = lr * xi + li * xr + u_im[m, q]
        for r in range(rows):
            for q in range(size):
                acc[q] = 0.0
            for m in range(M):
                w_re = c_re[r, m]
                w_im = c_im[r, m]
                for q in range(size):
                    acc[q] += w_re * h_re[m, q] - w_im * h_im[m, q]
            for q in range(size):
                out[r, first + q] = acc[q] + (d[r, 0] * y[0, q] + d[r, 1] * y[1, q]
                                              + d[r, 2] * y[2, q] + d[r, 3] * y[3, q]
                                              + d[r, 4] * y[4, q] + d[r, 5] * y[5, q])


@njit(cache=True, nogil=True,
      export=("f8", F1, F1, F1, F1, F1))
def body_point_acceleration(lever, heave_acc, pitch_acc, th, om, out):
    """Vertical acceleration of the body point ``lever`` behind the CG."""
    for k in range(th.shape[0]):
        s, c = sincos(th[k])
        out[k] = heave_acc[k] + lever * (pitch_acc[k] * c - om[k] * om[k] * s)


# --- metrics --------------------------------------------------------------------------------------
# Result slots of run_metrics.
M_SUM_AZ, M_SUM_AX, M_SUM_AX_ABS, M_SUM_SEAT, M_SUM_BODY = 0, 1, 2, 3, 4
M_PEAK_AZ, M_PEAK_AX = 5, 6
M_WZ_SUM2, M_WZ_SUM4, M_WZ_PEAK, M_WZ_RUN = 7, 8, 9, 10
M_WX_SUM2 = 11
M_WS_SUM2, M_WS_SUM4, M_WS_PEAK, M_WS_RUN = 12, 13, 14, 15
M_SIZE = 16


@njit(cache=True, inline="always", fastmath=_FAST)
def _steady_state(sos, x, state):
    """Biquad states for an input that has been ``x`` forever (dsp.steady_state)."""
    for s in range(sos.shape[0]):
        b0, b1, b2, a1, a2 = sos[s, 0], sos[s, 1], sos[s, 2], sos[s, 4], sos[s, 5]
        gain = (b0 + b1 + b2) / (1.0 + a1 + a2)
        y = gain * x
        state[s, 1] = b2 * x - a2 * y
        state[s, 0] = y - b0 * x
        x = y


@njit(cache=True, inline="always", fastmath=_FAST)
def _biquads(sos, v, state):
    """One sample through the cascade, transposed direct form II (iso2631's kernel)."""
    for s in range(sos.shape[0]):
        out = sos[s, 0] * v + state[s, 0]
        state[s, 0] = sos[s, 1] * v - sos[s, 4] * out + state[s, 1]
        state[s, 1] = sos[s, 2] * v - sos[s, 5] * out
        v = out
    return v


# The three weighting cascades of a run side by side, one lane each (head a_z
# and seat with Wk, absolute head a_x with Wd; the fourth lane idle), each
# section's coefficients and states a row of 4 lanes in one buffer: rows
# b0, b1, b2, a1, a2 (one per section), the two states, the lanes' value.
_MAX_PACKED_SECTIONS = 4
_LB0, _LB1, _LB2, _LA1, _LA2, _LS0, _LS1 = 0, 4, 8, 12, 16, 20, 24
_LV, _LROWS = 28, 29


@njit(cache=True, inline="always", fastmath=_FAST)
def _packed_biquads(f):
    """One sample of each lane's value (row _LV) through its cascade, the lanes in one vector.

    Each lane computes what ``_biquads`` computes for its cascade, in the
    same order; a cascade of fewer sections is padded with pass-through
    ones (b0 = 1, the rest 0: out = v exactly).
    """
    for s in range(_MAX_PACKED_SECTIONS):
        for lane in range(4):
            v = f[_LV * 4 + lane]
            out = f[(_LB0 + s) * 4 + lane] * v + f[(_LS0 + s) * 4 + lane]
            f[(_LS0 + s) * 4 + lane] = (f[(_LB1 + s) * 4 + lane] * v
                                        - f[(_LA1 + s) * 4 + lane] * out
                                        + f[(_LS1 + s) * 4 + lane])
            f[(_LS1 + s) * 4 + lane] = (f[(_LB2 + s) * 4 + lane] * v
                                        - f[(_LA2 + s) * 4 + lane] * out)
            f[_LV * 4 + lane] = out


@njit(cache=True, nogil=True, fastmath=_FAST,
      export=(F1, F1, F1, F1, F1, "i8", "i8", F2, "f8", F2, "f8", "i8", F1))
def run_metrics(az, ax, ax_abs, seat, body, start, stop, sos_z, gain_z, sos_x, gain_x, window,
                result):
    """All per-run sums of the comfort metrics, in one pass.

    Unweighted: sums of squares of the head a_z, a_x, absolute a_x, seat and
    body over samples start <= k < stop, peaks of |a_z|, |a_x| there.
    Weighted (ISO 2631-1): a_z and the seat with ``sos_z`` (Wk), the
    absolute a_x with ``sos_x`` (Wd), each over the whole run from the
    steady state of its first sample; over the window their sums of squares
    and fourth powers, peak, and the largest running sum of squares over
    ``window`` consecutive samples (the MTVV's, -1 if the window is shorter),
    from the prefix sums as ``iso2631.running_rms`` forms them.

    The three cascades run side by side in one vector (``_packed_biquads``)
    when each has at most four sections (the paper's rates: Wk 4, Wd 3),
    one after the other otherwise; the sums and peaks are kept in locals and
    the ring's slots are stepped, not taken modulo: one cascade after the
    other leaves the filters' arithmetic scalar, and a sum kept in
    ``result`` costs a load and a store per sample (doc/model.md, "The
    comfort metrics: one pass"; timed by tests/bench/bench_core.py).
    """
    for m in range(M_SIZE):
        result[m] = 0.0
    n = az.shape[0]
    st_z = np.zeros((sos_z.shape[0], 2))
    st_s = np.zeros((sos_z.shape[0], 2))
    st_x = np.zeros((sos_x.shape[0], 2))
    ring_z = np.zeros(window + 1)
    ring_s = np.zeros(window + 1)
    best_z = -1.0
    best_s = -1.0
    c_z = 0.0
    c_s = 0.0
    if n == 0:
        return
    _steady_state(sos_z, az[0], st_z)
    _steady_state(sos_z, seat[0], st_s)
    _steady_state(sos_x, ax_abs[0], st_x)
    packed = (sos_z.shape[0] <= _MAX_PACKED_SECTIONS
              and sos_x.shape[0] <= _MAX_PACKED_SECTIONS)
    f = np.zeros(_LROWS * 4)
    if packed:
        for lane, (sos, st) in enumerate(((sos_z, st_z), (sos_z, st_s), (sos_x, st_x))):
            for sec in range(_MAX_PACKED_SECTIONS):
                if sec < sos.shape[0]:
                    f[(_LB0 + sec) * 4 + lane] = sos[sec, 0]
                    f[(_LB1 + sec) * 4 + lane] = sos[sec, 1]
                    f[(_LB2 + sec) * 4 + lane] = sos[sec, 2]
                    f[(_LA1 + sec) * 4 + lane] = sos[sec, 4]
                    f[(_LA2 + sec) * 4 + lane] = sos[sec, 5]
                    f[(_LS0 + sec) * 4 + lane] = st[sec, 0]
                    f[(_LS1 + sec) * 4 + lane] = st[sec, 1]
                else:
                    f[(_LB0 + sec) * 4 + lane] = 1.0
    # In locals, not result[]: there every sum was a load and a store per sample.
    sum_az = sum_ax = sum_ax_abs = sum_seat = sum_body = 0.0
    peak_az = peak_ax = 0.0
    wz_sum2 = wz_sum4 = ws_sum2 = ws_sum4 = wx_sum2 = 0.0
    wz_peak = ws_peak = 0.0
    count = 0
    slot = 0            # count % (window + 1)
    old = 0             # (count - window) % (window + 1), once count >= window
    for k in range(n):
        if packed:
            f[_LV * 4 + 0] = az[k]
            f[_LV * 4 + 1] = seat[k]
            f[_LV * 4 + 2] = ax_abs[k]
            _packed_biquads(f)
            wz = gain_z * f[_LV * 4 + 0]
            ws = gain_z * f[_LV * 4 + 1]
            wx = gain_x * f[_LV * 4 + 2]
        else:
            wz = gain_z * _biquads(sos_z, az[k], st_z)
            ws = gain_z * _biquads(sos_z, seat[k], st_s)
            wx = gain_x * _biquads(sos_x, ax_abs[k], st_x)
        if k < start or k >= stop:
            continue
        a = az[k]
        b = ax[k]
        sum_az += a * a
        sum_ax += b * b
        sum_ax_abs += ax_abs[k] * ax_abs[k]
        sum_seat += seat[k] * seat[k]
        sum_body += body[k] * body[k]
        if abs(a) > peak_az:
            peak_az = abs(a)
        if abs(b) > peak_ax:
            peak_ax = abs(b)
        qz = wz * wz
        qs = ws * ws
        wz_sum2 += qz
        wz_sum4 += qz * qz
        ws_sum2 += qs
        ws_sum4 += qs * qs
        wx_sum2 += wx * wx
        if abs(wz) > wz_peak:
            wz_peak = abs(wz)
        if abs(ws) > ws_peak:
            ws_peak = abs(ws)
        # Prefix sums c_0 = 0, c_{m+1} = c_m + q_m (np.cumsum's order), kept
        # for the last window + 1 samples.
        ring_z[slot] = c_z
        ring_s[slot] = c_s
        c_z += qz
        c_s += qs
        count += 1
        slot = slot + 1 if slot < window else 0
        if count >= window:
            rz = (c_z - ring_z[old]) / window
            rs = (c_s - ring_s[old]) / window
            if rz > best_z:
                best_z = rz
            if rs > best_s:
                best_s = rs
            old = old + 1 if old < window else 0
    result[M_SUM_AZ] = sum_az
    result[M_SUM_AX] = sum_ax
    result[M_SUM_AX_ABS] = sum_ax_abs
    result[M_SUM_SEAT] = sum_seat
    result[M_SUM_BODY] = sum_body
    result[M_PEAK_AZ] = peak_az
    result[M_PEAK_AX] = peak_ax
    result[M_WZ_SUM2] = wz_sum2
    result[M_WZ_SUM4] = wz_sum4
    result[M_WZ_PEAK] = wz_peak
    result[M_WX_SUM2] = wx_sum2
    result[M_WS_SUM2] = ws_sum2
    result[M_WS_SUM4] = ws_sum4
    result[M_WS_PEAK] = ws_peak
    result[M_WZ_RUN] = best_z
    result[M_WS_RUN] = best_s


# --- streaming filters -----------------------------------------------------------------------

@njit(cache=True, nogil=True, export=(F2, F1, F2, F1))
def sos_filter(sos, x, state, y):
    """Cascade of biquads, transposed direct form II, state (n_sections, 2) updated in place."""
    n_sec = sos.shape[0]
    for k in range(x.shape[0]):
        v = x[k]
        for s in range(n_sec):
            out = sos[s, 0] * v + state[s, 0]
            state[s, 0] = sos[s, 1] * v - sos[s, 4] * out + state[s, 1]
            state[s, 1] = sos[s, 2] * v - sos[s, 5] * out
            v = out
        y[k] = v

"""Linear 10-DOF seated driver (Eqs. 32-43, Table 2), optional seat DOF.

DOF order ``q = [z1, x1, z2, x2, z3, x3, z4, x4, z5, phi]`` (MATLAB
``N = [m1, m1, m2, m2, m3, m3, m4, m4, m5, m5]``), then ``z_s`` when the
seat DOF is on.  The model is ``M q'' + C q' + K q = K_in u + C_in u'`` where
``u = [Z_th, Z_ch, Z_bc, Q_th, Q_ch, Q_bc]`` are the vertical and horizontal
displacements of the thigh, pelvis and back contact points on the car body.

K and C are assembled element by element: each spring/damper has an
elongation ``e = a . q - b . u``, and contributes ``k a a^T`` to K and
``k a b^T`` to K_in.  A rigid translation of the driver together with its
contact points then stretches nothing, by construction (the MATLAB listing's
``-k5h lh`` coupling breaks that; see model.md).

The driver is linear and time-invariant and the car does not feel it, so it
is integrated after the car by an exact discretisation for inputs that are
linear between samples (first-order hold, via one matrix exponential), and
the input terms of the whole run are one matrix product; only the state
recursion runs step by step, compiled with numba.  The vertical and the
horizontal DOFs share no element, so they are integrated as two independent
systems (half the work of one 20-state system).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from . import kernels
from .params import DriverParams, VehicleParams

DOF_NAMES = ("z1", "x1", "z2", "x2", "z3", "x3", "z4", "x4", "z5", "phi")
SEAT_DOF_NAME = "zs"
INPUT_NAMES = ("Z_th", "Z_ch", "Z_bc", "Q_th", "Q_ch", "Q_bc")

_Z1, _X1, _Z2, _X2, _Z3, _X3, _Z4, _X4, _Z5, _PHI, _ZS = range(11)
_ZTH, _ZCH, _ZBC, _QTH, _QCH, _QBC = range(6)


@dataclass(frozen=True)
class DriverMatrices:
    """M, C, K (n x n) and the input matrices K_in, C_in (n x 6)."""

    mass: np.ndarray
    damping: np.ndarray
    stiffness: np.ndarray
    input_stiffness: np.ndarray
    input_damping: np.ndarray
    dof_names: tuple

    @property
    def n_dof(self) -> int:
        return self.mass.shape[0]


def assemble(driver: DriverParams, seat_dof: bool = False, head_gravity: bool = False,
             gravity_mps2: float = 9.81) -> DriverMatrices:
    """Assemble M, C, K, K_in, C_in from Table 2.

    With ``seat_dof`` the seat is a mass on (k_s, c_s) above the pelvis
    point, and the driver's vertical contacts ride on it (shifted by the
    body's pitch, Eq. 43).  ``head_gravity`` adds the pendulum term of Eq. 41
    with the sign of a head balanced above its neck joint (-m5 g lh).
    """
    d = driver
    n = 11 if seat_dof else 10
    lh = d.head_lever_m
    mass = np.diag([d.m1, d.m1, d.m2, d.m2, d.m3, d.m3, d.m4, d.m4 + d.m5, d.m5,
                    d.head_inertia_kgm2 + d.m5 * lh * lh] + ([d.seat_mass_kg] if seat_dof else []))
    mass[_X4, _PHI] = mass[_PHI, _X4] = d.m5 * lh

    stiffness = np.zeros((n, n))
    damping = np.zeros((n, n))
    input_stiffness = np.zeros((n, 6))
    input_damping = np.zeros((n, 6))

    def element(k, c, dofs, inputs=()):
        a = np.zeros(n)
        b = np.zeros(6)
        for index, weight in dofs:
            a[index] += weight
        for index, weight in inputs:
            b[index] += weight
        stiffness[:] += k * np.outer(a, a)
        damping[:] += c * np.outer(a, a)
        input_stiffness[:] += k * np.outer(a, b)
        input_damping[:] += c * np.outer(a, b)

    def contact(dof, point):
        """Elongation terms of a vertical contact spring at a body point."""
        if seat_dof:
            # The contact rides on the seat, offset by the pitch between this
            # point and the seat mount (the pelvis point).
            return [(dof, 1.0), (_ZS, -1.0)], [(point, 1.0), (_ZCH, -1.0)]
        return [(dof, 1.0)], [(point, 1.0)]

    for k, c, dof, point in ((d.k1v, d.c1v, _Z1, _ZTH), (d.k2v, d.c2v, _Z2, _ZCH),
                             (d.k4v, d.c4v, _Z4, _ZBC), (d.k5v, d.c5v, _Z5, _ZBC)):
        dofs, inputs = contact(dof, point)
        element(k, c, dofs, inputs)
    element(d.k32, d.c32, [(_Z3, 1.0), (_Z2, -1.0)])
    element(d.k42, d.c42, [(_Z4, 1.0), (_Z2, -1.0)])
    element(d.k43, d.c43, [(_Z4, 1.0), (_Z3, -1.0)])
    element(d.k54, d.c54, [(_Z5, 1.0), (_Z4, -1.0)])
    if seat_dof:
        element(d.seat_stiffness_npm, d.seat_damping_nspm, [(_ZS, 1.0)], [(_ZCH, 1.0)])
    element(d.k1h, d.c1h, [(_X1, 1.0)], [(_QTH, 1.0)])
    element(d.k21, d.c21, [(_X2, 1.0), (_X1, -1.0)])
    element(d.k2h, d.c2h, [(_X2, 1.0)], [(_QCH, 1.0)])
    element(d.k34, d.c34, [(_X3, 1.0), (_X4, -1.0)])
    element(d.k4h, d.c4h, [(_X4, 1.0)], [(_QBC, 1.0)])
    # The head's horizontal spring acts at the head, x4 + lh phi.
    element(d.k5h, d.c5h, [(_X4, 1.0), (_PHI, lh)], [(_QBC, 1.0)])
    element(d.kr, d.cr, [(_PHI, 1.0)])
    if head_gravity:
        stiffness[_PHI, _PHI] -= d.m5 * gravity_mps2 * lh
    names = DOF_NAMES + ((SEAT_DOF_NAME,) if seat_dof else ())
    return DriverMatrices(mass, damping, stiffness, input_stiffness, input_damping, names)


def state_space(matrices: DriverMatrices):
    """First-order form s' = A s + B w with s = [q, q'] and w = [u, u']."""
    n = matrices.n_dof
    mass_inv = np.linalg.inv(matrices.mass)
    a = np.zeros((2 * n, 2 * n))
    a[:n, n:] = np.eye(n)
    a[n:, :n] = -mass_inv @ matrices.stiffness
    a[n:, n:] = -mass_inv @ matrices.damping
    b = np.zeros((2 * n, 12))
    b[n:, :6] = mass_inv @ matrices.input_stiffness
    b[n:, 6:] = mass_inv @ matrices.input_damping
    return a, b


def coupled_blocks(matrices: DriverMatrices) -> list[np.ndarray]:
    """Groups of DOFs that M, C and K couple (connected components).

    The seated driver's vertical DOFs (z1..z5, and the seat) and its
    horizontal ones (x1..x4, phi) share no element, so they are two
    independent systems: integrating them apart halves the work.
    """
    n = matrices.n_dof
    linked = (np.abs(matrices.mass) + np.abs(matrices.damping) + np.abs(matrices.stiffness)) > 0
    label = -np.ones(n, dtype=int)
    blocks = []
    for start in range(n):
        if label[start] >= 0:
            continue
        stack, members = [start], []
        label[start] = len(blocks)
        while stack:
            i = stack.pop()
            members.append(i)
            for j in np.flatnonzero(linked[i]):
                if label[j] < 0:
                    label[j] = len(blocks)
                    stack.append(j)
        blocks.append(np.array(sorted(members)))
    return blocks


@dataclass(frozen=True)
class _Block:
    """One independent group of DOFs, discretised on its own inputs."""

    dofs: np.ndarray           # DOF indices of the block
    inputs: np.ndarray         # indices into w = [u, u'] that drive it
    phi: np.ndarray            # state transition over one step, state [q_b, q_b']
    gamma_now: np.ndarray      # weight of w_k (its inputs only)
    gamma_next: np.ndarray     # weight of w_{k+1}
    state_to_acceleration: np.ndarray   # -M_b^-1 [K_b, C_b]
    input_to_acceleration: np.ndarray   # M_b^-1 [K_in, C_in] on its inputs


@dataclass(frozen=True)
class _Discretisation:
    matrices: DriverMatrices
    blocks: tuple


def _discretise_block(a: np.ndarray, b: np.ndarray, h: float):
    ns, nw = a.shape[0], b.shape[1]
    # expm of [[A, B, 0], [0, 0, I/h], [0, 0, 0]] h maps [s, w_k, dw] over
    # one step for w linear in between: s_{k+1} = Phi s_k + G1 w_k + G2 dw.
    big = np.zeros((ns + 2 * nw, ns + 2 * nw))
    big[:ns, :ns] = a * h
    big[:ns, ns:ns + nw] = b * h
    big[ns:ns + nw, ns + nw:] = np.eye(nw)
    import scipy.linalg  # here: it takes 0.2 s to import, and a process that does not
    # discretise the driver (the road, half-car and recorder nodes, most commands) skips it
    e = scipy.linalg.expm(big)
    gamma1 = e[:ns, ns:ns + nw]
    gamma2 = e[:ns, ns + nw:]
    return (np.ascontiguousarray(e[:ns, :ns]), np.ascontiguousarray(gamma1 - gamma2),
            np.ascontiguousarray(gamma2))


@lru_cache(maxsize=32)
def discretise(driver: DriverParams, sample_period_s: float, seat_dof: bool = False,
               head_gravity: bool = False, gravity_mps2: float = 9.81) -> _Discretisation:
    """Exact first-order-hold discretisation of the driver at step h, block by block."""
    matrices = assemble(driver, seat_dof, head_gravity, gravity_mps2)
    blocks = []
    for dofs in coupled_blocks(matrices):
        sub = DriverMatrices(matrices.mass[np.ix_(dofs, dofs)],
                             matrices.damping[np.ix_(dofs, dofs)],
                             matrices.stiffness[np.ix_(dofs, dofs)],
                             matrices.input_stiffness[dofs], matrices.input_damping[dofs],
                             tuple(matrices.dof_names[i] for i in dofs))
        a, b = state_space(sub)
        used = np.flatnonzero(np.any(b != 0.0, axis=0))
        b = b[:, used]
        phi, gamma_now, gamma_next = _discretise_block(a, b, float(sample_period_s))
        m = len(dofs)
        blocks.append(_Block(dofs, used, phi, gamma_now, gamma_next, a[m:, :].copy(),
                             b[m:, :].copy()))
    return _Discretisation(matrices, tuple(blocks))


def _propagate(block: _Block, inputs: np.ndarray) -> np.ndarray:
    """The block's states (2 m, n_samples) from rest for its inputs (k, n_samples)."""
    n_samples = inputs.shape[1]
    if n_samples < 2:
        return np.zeros((block.phi.shape[0], n_samples))
    # The input part is one matrix product for the whole run (BLAS); only
    # the state recursion is sequential.  Time-major for the shared kernel.
    forcing = inputs[:, :-1].T @ block.gamma_now.T + inputs[:, 1:].T @ block.gamma_next.T
    out = np.zeros((n_samples, block.phi.shape[0]))
    kernels.recursion(block.phi, np.ascontiguousarray(forcing), np.zeros(block.phi.shape[0]),
                      out[1:])
    return out.T


@dataclass(frozen=True)
class DriverResponse:
    """Driver time series at the output samples (SI units)."""

    q: np.ndarray              # (n, n_dof) displacements
    qdot: np.ndarray           # (n, n_dof) velocities
    qddot: np.ndarray          # (n, n_dof) accelerations
    dof_names: tuple
    head_lever_m: float

    @property
    def head_vertical_acceleration(self) -> np.ndarray:
        """a_z,head = z5'' (m/s^2)."""
        return self.qddot[:, _Z5]

    @property
    def head_horizontal_acceleration(self) -> np.ndarray:
        """a_x,head = lh phi'' (m/s^2), as MATLAB ``axh`` and the paper's objective."""
        return self.head_lever_m * self.qddot[:, _PHI]

    @property
    def head_absolute_horizontal_acceleration(self) -> np.ndarray:
        """x4'' + lh phi'' (m/s^2): the head's horizontal acceleration in the car."""
        return self.qddot[:, _X4] + self.head_lever_m * self.qddot[:, _PHI]

    @property
    def seat_vertical_acceleration(self):
        """z_s'' with the seat DOF, else None."""
        if SEAT_DOF_NAME in self.dof_names:
            return self.qddot[:, _ZS]
        return None


@dataclass(frozen=True)
class SeatPointMotion:
    """Motion of the three contact points on the car body.

    ``u`` and ``udot``: (n, 6) in ``INPUT_NAMES`` order (m, m/s).
    """

    u: np.ndarray
    udot: np.ndarray


def seat_point_motion(vehicle: VehicleParams, body_heave, body_heave_rate, body_pitch,
                      body_pitch_rate) -> SeatPointMotion:
    """Contact-point motion from the body's heave and pitch.

    Points lie l behind the CG: Z = z_b + l sin(theta), Q = l (1 - cos(theta)),
    Z' = z_b' + l theta' cos(theta), Q' = l theta' sin(theta) (the MATLAB line
    has a sign slip in Q').
    """
    zb = np.asarray(body_heave, dtype=float)
    vb = np.asarray(body_heave_rate, dtype=float)
    th = np.asarray(body_pitch, dtype=float)
    om = np.asarray(body_pitch_rate, dtype=float)
    s, c = np.sin(th), np.cos(th)
    n = zb.shape[0]
    u = np.empty((n, 6))
    udot = np.empty((n, 6))
    points = (vehicle.thigh_point_behind_cg_m, vehicle.pelvis_point_behind_cg_m,
              vehicle.back_point_behind_cg_m)
    for i, lever in enumerate(points):
        u[:, i] = zb + lever * s
        udot[:, i] = vb + lever * om * c
        u[:, 3 + i] = lever * (1.0 - c)
        udot[:, 3 + i] = lever * om * s
    return SeatPointMotion(u, udot)


def respond(driver: DriverParams, motion: SeatPointMotion, sample_period_s: float,
            seat_dof: bool = False, head_gravity: bool = False,
            gravity_mps2: float = 9.81) -> DriverResponse:
    """Driver response, from rest, to the contact-point motion."""
    disc = discretise(driver, float(sample_period_s), bool(seat_dof), bool(head_gravity),
                      float(gravity_mps2))
    inputs = np.vstack([motion.u.T, motion.udot.T])       # (12, n_samples)
    n_samples, n = inputs.shape[1], disc.matrices.n_dof
    # One row per DOF: every block writes whole contiguous rows.
    q = np.empty((n, n_samples))
    qdot = np.empty((n, n_samples))
    qddot = np.empty((n, n_samples))
    for block in disc.blocks:
        block_inputs = inputs[block.inputs]
        states = _propagate(block, block_inputs)
        m = len(block.dofs)
        q[block.dofs] = states[:m]
        qdot[block.dofs] = states[m:]
        # q'' = M^-1 (K_in u + C_in u' - K q - C q'), as two products for the run.
        qddot[block.dofs] = (block.state_to_acceleration @ states
                             + block.input_to_acceleration @ block_inputs)
    return DriverResponse(q.T, qdot.T, qddot.T, disc.matrices.dof_names, driver.head_lever_m)


@dataclass(frozen=True)
class HeadAccelerations:
    """What the comfort metrics need from the driver (m/s^2), at the output samples."""

    vertical: np.ndarray               # z5''
    horizontal: np.ndarray             # lh phi'' (the paper's a_x)
    absolute_horizontal: np.ndarray    # x4'' + lh phi''
    seat_vertical: np.ndarray | None   # z_s'' with the seat DOF, else None


def head_accelerations(driver: DriverParams, vehicle: VehicleParams, body_heave,
                       body_heave_rate, body_pitch, body_pitch_rate, sample_period_s: float,
                       seat_dof: bool = False, head_gravity: bool = False,
                       gravity_mps2: float = 9.81) -> HeadAccelerations:
    """The head's (and seat's) accelerations from the body motion, from rest.

    The same discretisation as ``respond``, but only the blocks that hold
    z5, phi, x4 (and z_s) are integrated, only their output accelerations
    are formed, and the contact-point motion is computed inside the
    compiled loop: the thigh-only and the upper-body horizontal blocks do
    not reach the head's outputs, so the chain does not pay for them.
    ``respond`` still gives the full q, q', q''.
    """
    disc = discretise(driver, float(sample_period_s), bool(seat_dof), bool(head_gravity),
                      float(gravity_mps2))
    zb, vb, th, om = (np.ascontiguousarray(x, dtype=float)
                      for x in (body_heave, body_heave_rate, body_pitch, body_pitch_rate))
    levers = np.array([vehicle.thigh_point_behind_cg_m, vehicle.pelvis_point_behind_cg_m,
                       vehicle.back_point_behind_cg_m])
    wanted = (_Z5, _PHI, _X4) + ((_ZS,) if seat_dof else ())
    modal = _modal_outputs(disc, wanted, tuple(float(x) for x in levers))
    if modal is not None:
        arrays, rows = modal
        out = np.empty((len(rows), zb.shape[0]))
        kernels.modal_head_outputs(*arrays, zb, vb, th, om, out)
        found = dict(zip(rows, out))
    else:
        (a, ids_a, rows_a), (b, ids_b, rows_b) = _output_blocks(disc, wanted)
        out_a = np.empty((len(rows_a), zb.shape[0]))
        out_b = np.empty((len(rows_b), zb.shape[0]))
        kernels.head_outputs(*a, ids_a, *b, ids_b, levers, zb, vb, th, om, out_a, out_b)
        found = dict(zip(rows_a, out_a))
        found.update(zip(rows_b, out_b))
    lh = driver.head_lever_m
    horizontal = lh * found[_PHI]
    return HeadAccelerations(found[_Z5], horizontal, found[_X4] + horizontal,
                             found.get(_ZS))


_OUTPUT_BLOCKS: dict = {}


def _kept(store: dict, disc: _Discretisation, key: tuple, build):
    """``build()``, kept in ``store`` per discretisation (``discretise`` keeps those) and key.

    Keyed on the discretisation's id, checked against the object itself, so a
    new discretisation that reuses a freed id is never served a stale entry.
    """
    full = (id(disc), *key)
    hit = store.get(full)
    if hit is None or hit[0] is not disc:
        if len(store) > 64:
            store.clear()
        hit = store[full] = (disc, build())
    return hit[1]


def _output_blocks(disc: _Discretisation, wanted: tuple):
    """``_head_blocks``, kept per discretisation."""
    return _kept(_OUTPUT_BLOCKS, disc, (wanted,), lambda: _head_blocks(disc, wanted))


def _head_blocks(disc: _Discretisation, wanted: tuple):
    """Per block holding ``wanted`` DOFs, in the shifted state x = s - G2 w of
    ``kernels.head_outputs``: (Phi, H = Phi G2 + G1, the output rows of S and
    of D = S G2 + I, and G2), transposed for the kernel; its input ids; its output DOFs.
    Exactly two blocks hold the head's DOFs: the vertical chain (z5, and z_s
    with the seat) and the upper-body horizontal one (x4, phi)."""
    def transposed(matrix):
        return np.ascontiguousarray(matrix.T)

    selected = []
    for block in disc.blocks:
        rows = [int(d) for d in block.dofs if d in wanted]
        if not rows:
            continue
        local = [int(np.flatnonzero(block.dofs == d)[0]) for d in rows]
        state_out = block.state_to_acceleration[local]
        forcing = block.phi @ block.gamma_next + block.gamma_now
        input_out = state_out @ block.gamma_next + block.input_to_acceleration[local]
        matrices = tuple(transposed(m) for m in (block.phi, forcing, state_out, input_out,
                                                  block.gamma_next))
        selected.append((matrices, np.ascontiguousarray(block.inputs, dtype=np.int64), rows))
    if len(selected) != 2:
        raise AssertionError("the head's DOFs are expected in two blocks")  # pragma: no cover
    return selected


# Above this condition number of a block's eigenvector matrix the modal form
# would lose more than about 1e-8 of the outputs to rounding (eps * cond), so
# the direct form is used instead.  The paper's driver has 2e2 and 5e2.
MODAL_CONDITION_LIMIT = 1e8


def contact_basis(input_ids: np.ndarray, levers) -> np.ndarray:
    """(inputs, 6): each contact-point input of w = [u, u'] in the basis
    y = [z_b, z_b', sin th, 1 - cos th, th' cos th, th' sin th] (kernels._basis).

    Z = z_b + l sin th, Q = l (1 - cos th), Z' = z_b' + l th' cos th,
    Q' = l th' sin th (``seat_point_motion``); the point is id % 3, the kind id // 3.
    """
    basis = np.zeros((len(input_ids), kernels.N_BASIS))
    for j, ident in enumerate(int(i) for i in input_ids):
        lever, kind = levers[ident % 3], ident // 3
        if kind == 0:
            basis[j, 0], basis[j, 2] = 1.0, lever
        elif kind == 1:
            basis[j, 3] = lever
        elif kind == 2:
            basis[j, 1], basis[j, 4] = 1.0, lever
        else:
            basis[j, 5] = lever
    return basis


_MODAL: dict = {}


def _modal_outputs(disc: _Discretisation, wanted: tuple, levers: tuple):
    """``_modal_form``, kept per discretisation, outputs and levers (None: use the direct form)."""
    return _kept(_MODAL, disc, (wanted, levers), lambda: _modal_form(disc, wanted, levers))


def _modal_form(disc: _Discretisation, wanted: tuple, levers: tuple):
    """The head blocks of ``_head_blocks`` diagonalised, for ``kernels.modal_head_outputs``.

    Per block, Phi = V diag(lam) V^-1 and xi = V^-1 x: the inputs become
    B = V^-1 H L, the start G = V^-1 G2 L, the outputs C = S V and the
    feedthrough D L, with L the block's ``contact_basis``.  Of each conjugate
    pair only the mode with positive imaginary part is kept and its output
    weight doubled (the pair's sum is twice its real part).  The blocks'
    modes are stacked into one list; an output row has zero weight on the
    other block's modes.  Returns None when a block is too ill-conditioned
    to diagonalise (``MODAL_CONDITION_LIMIT``).
    """
    selected = _head_blocks(disc, wanted)
    n_out = sum(len(rows) for _, _, rows in selected)
    lams, inputs, starts, outputs, feedthrough, rows_all = [], [], [], [], [], []
    row = 0
    for (phi_t, forcing_t, state_t, input_t, g2_t), ids, rows in selected:
        phi, forcing, state_out, input_out, g2 = (m.T for m in (phi_t, forcing_t, state_t,
                                                                 input_t, g2_t))
        lam, vectors = np.linalg.eig(phi)
        if not np.all(np.isfinite(lam)) or np.linalg.cond(vectors) > MODAL_CONDITION_LIMIT:
            return None
        basis = contact_basis(ids, levers)
        inverse = np.linalg.inv(vectors)
        keep = lam.imag >= 0.0
        weight = np.where(lam.imag > 0.0, 2.0, 1.0)[keep]
        lams.append(lam[keep])
        inputs.append((inverse @ forcing @ basis)[keep])
        starts.append((inverse @ g2 @ basis)[keep])
        block_out = np.zeros((n_out, int(keep.sum())), dtype=complex)
        block_out[row:row + len(rows)] = (state_out @ vectors)[:, keep] * weight
        outputs.append(block_out)
        block_feed = np.zeros((n_out, kernels.N_BASIS))
        block_feed[row:row + len(rows)] = input_out @ basis
        feedthrough.append(block_feed)
        rows_all += rows
        row += len(rows)
    lam = np.concatenate(lams)
    if lam.size > kernels.MODAL_MAX_MODES or len(rows_all) > kernels.MODAL_MAX_OUTPUTS:
        return None
    b = np.concatenate(inputs).T
    g = np.concatenate(starts).T
    c = np.concatenate(outputs, axis=1)
    d = np.sum(feedthrough, axis=0)
    arrays = tuple(np.ascontiguousarray(x, dtype=float) for x in (
        lam.real, lam.imag, b.real, b.imag, c.real, c.imag, d, g.real, g.imag))
    return arrays, rows_all

"""Non-linear 4-DOF half-car (Eqs. 17-31 in the MATLAB ``compV`` form).

State ``x = [z_b, z_b', theta, theta', z_f, z_f', z_r, z_r']``: displacements
from static equilibrium (m, rad), z up, theta > 0 nose down.  Springs follow
F = 100^(n-1) k sgn(e) |e|^n with the elongation e in metres measured from the
unloaded length (tension positive); the static compressions are solved from
that same law, so that with no hump every state stays exactly at rest.

The integrator is classical RK4 at the run's output step h, fed with the road
input sampled on the half-step grid (t = j h / 2), i.e. exactly at the RK4
stage times.  That makes the half-car a function of the sampled road
excitation alone, so a node that receives the excitation over a topic
computes the same numbers as the in-process core.  The inner loop is compiled
with numba (cached on disk, so only the first call after an install pays the
compile).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from .params import VehicleParams

# Layout of the packed parameter vector handed to the compiled kernel.
_P_MB, _P_MF, _P_MR, _P_IB, _P_LF, _P_LR = 0, 1, 2, 3, 4, 5
_P_KF1, _P_KR1, _P_KF2, _P_KR2 = 6, 7, 8, 9          # 100^(n-1) k, effective
_P_NF1, _P_NR1, _P_NF2, _P_NR2 = 10, 11, 12, 13
_P_CF1, _P_CR1, _P_CF2U, _P_CF2D, _P_CR2U, _P_CR2D = 14, 15, 16, 17, 18, 19
_P_SF1, _P_SR1, _P_SF2, _P_SR2, _P_G = 20, 21, 22, 23, 24
# Reciprocal masses and inertia: a division is several times the latency of
# a multiplication, and the RK4 stages are one dependent chain.
_P_INV_MB, _P_INV_MF, _P_INV_MR, _P_INV_IB = 25, 26, 27, 28
_P_SIZE = 29


@dataclass(frozen=True)
class StaticDeflections:
    """Static compressions (m) of the tyres and suspension springs."""

    front_tyre_m: float
    rear_tyre_m: float
    front_spring_m: float
    rear_spring_m: float


def axle_loads(vehicle: VehicleParams) -> tuple[float, float]:
    """Body mass carried by the front and rear axle (kg), Eqs. 29-30."""
    wheelbase = vehicle.wheelbase_m
    front = vehicle.body_mass_kg * vehicle.cg_to_rear_axle_m / wheelbase
    rear = vehicle.body_mass_kg * vehicle.cg_to_front_axle_m / wheelbase
    return front, rear


def _effective_stiffness(k: float, n: float) -> float:
    # The paper's 100^(n-1) makes the power-law spring equal the linear k at
    # 1 cm deflection.
    return 100.0 ** (n - 1.0) * k


def static_deflections(vehicle: VehicleParams) -> StaticDeflections:
    """Solve F(Delta) = static load for each spring, with the 100^(n-1) factor.

    Front tyre carries (m_bf + m_f) g, rear tyre (m_br + m_r) g, front spring
    m_bf g, rear spring m_br g (Eq. 31 swaps these; the MATLAB ``solve``
    drops the factor).
    """
    g = vehicle.gravity_mps2
    m_bf, m_br = axle_loads(vehicle)

    def solve(load_n, k, n):
        return (load_n / _effective_stiffness(k, n)) ** (1.0 / n)

    return StaticDeflections(
        front_tyre_m=solve((m_bf + vehicle.front_unsprung_mass_kg) * g,
                           vehicle.front_tyre_stiffness_npm, vehicle.front_tyre_exponent),
        rear_tyre_m=solve((m_br + vehicle.rear_unsprung_mass_kg) * g,
                          vehicle.rear_tyre_stiffness_npm, vehicle.rear_tyre_exponent),
        front_spring_m=solve(m_bf * g, vehicle.front_spring_stiffness_npm,
                             vehicle.front_spring_exponent),
        rear_spring_m=solve(m_br * g, vehicle.rear_spring_stiffness_npm,
                            vehicle.rear_spring_exponent),
    )


def pack_parameters(vehicle: VehicleParams) -> np.ndarray:
    """The parameter vector the compiled kernel reads."""
    static = static_deflections(vehicle)
    p = np.zeros(_P_SIZE)
    p[_P_MB] = vehicle.body_mass_kg
    p[_P_MF] = vehicle.front_unsprung_mass_kg
    p[_P_MR] = vehicle.rear_unsprung_mass_kg
    p[_P_IB] = vehicle.body_pitch_inertia_kgm2
    p[_P_LF] = vehicle.cg_to_front_axle_m
    p[_P_LR] = vehicle.cg_to_rear_axle_m
    p[_P_KF1] = _effective_stiffness(vehicle.front_tyre_stiffness_npm, vehicle.front_tyre_exponent)
    p[_P_KR1] = _effective_stiffness(vehicle.rear_tyre_stiffness_npm, vehicle.rear_tyre_exponent)
    p[_P_KF2] = _effective_stiffness(vehicle.front_spring_stiffness_npm,
                                     vehicle.front_spring_exponent)
    p[_P_KR2] = _effective_stiffness(vehicle.rear_spring_stiffness_npm,
                                     vehicle.rear_spring_exponent)
    p[_P_NF1] = vehicle.front_tyre_exponent
    p[_P_NR1] = vehicle.rear_tyre_exponent
    p[_P_NF2] = vehicle.front_spring_exponent
    p[_P_NR2] = vehicle.rear_spring_exponent
    p[_P_CF1] = vehicle.front_tyre_damping_nspm
    p[_P_CR1] = vehicle.rear_tyre_damping_nspm
    p[_P_CF2U] = vehicle.front_damper_extension_nspm
    p[_P_CF2D] = vehicle.front_damper_compression_nspm
    p[_P_CR2U] = vehicle.rear_damper_extension_nspm
    p[_P_CR2D] = vehicle.rear_damper_compression_nspm
    p[_P_SF1] = static.front_tyre_m
    p[_P_SR1] = static.rear_tyre_m
    p[_P_SF2] = static.front_spring_m
    p[_P_SR2] = static.rear_spring_m
    p[_P_G] = vehicle.gravity_mps2
    p[_P_INV_MB] = 1.0 / vehicle.body_mass_kg
    p[_P_INV_MF] = 1.0 / vehicle.front_unsprung_mass_kg
    p[_P_INV_MR] = 1.0 / vehicle.rear_unsprung_mass_kg
    p[_P_INV_IB] = 1.0 / vehicle.body_pitch_inertia_kgm2
    return p


@njit(cache=True, inline="always")
def _power_spring(k_eff, n, e):
    a = abs(e)
    # sqrt is several times cheaper than pow, and the paper's exponents are
    # exactly 1.5 and 1.25.
    if n == 1.5:
        p = a * np.sqrt(a)
    elif n == 1.25:
        p = a * np.sqrt(np.sqrt(a))
    elif n == 1.0:
        p = a
    else:
        p = a ** n
    return k_eff * p if e >= 0.0 else -k_eff * p


@njit(cache=True)
def _derivative(x, zf_road, vf_road, zr_road, vr_road, p, unilateral, dx, tyre):
    """dx <- f(x, road); tyre <- contact forces (N, compression positive)."""
    zb, vb, th, om, zf, vf, zr, vr = x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7]
    lf = p[_P_LF]
    lr = p[_P_LR]
    s = np.sin(th)
    c = np.cos(th)
    # Tyres: elongation from the unloaded length (tension positive).
    e_f1 = zf - zf_road - p[_P_SF1]
    e_r1 = zr - zr_road - p[_P_SR1]
    tension_f1 = _power_spring(p[_P_KF1], p[_P_NF1], e_f1) + p[_P_CF1] * (vf - vf_road)
    tension_r1 = _power_spring(p[_P_KR1], p[_P_NR1], e_r1) + p[_P_CR1] * (vr - vr_road)
    contact_f = -tension_f1
    contact_r = -tension_r1
    if unilateral:
        # A tyre pushes on the road but cannot pull on it.
        if contact_f < 0.0:
            contact_f = 0.0
        if contact_r < 0.0:
            contact_r = 0.0
    # Suspensions: front attachment moves z_b - l_f sin(theta), rear z_b + l_r sin(theta).
    e_f2 = zb - zf - lf * s - p[_P_SF2]
    e_r2 = zb - zr + lr * s - p[_P_SR2]
    rate_f2 = vb - vf - lf * om * c
    rate_r2 = vb - vr + lr * om * c
    c_f2 = p[_P_CF2U] if rate_f2 >= 0.0 else p[_P_CF2D]
    c_r2 = p[_P_CR2U] if rate_r2 >= 0.0 else p[_P_CR2D]
    tension_f2 = _power_spring(p[_P_KF2], p[_P_NF2], e_f2) + c_f2 * rate_f2
    tension_r2 = _power_spring(p[_P_KR2], p[_P_NR2], e_r2) + c_r2 * rate_r2
    g = p[_P_G]
    dx[0] = vb
    dx[1] = -(tension_f2 + tension_r2) * p[_P_INV_MB] - g
    dx[2] = om
    dx[3] = c * (tension_f2 * lf - tension_r2 * lr) * p[_P_INV_IB]
    dx[4] = vf
    dx[5] = (tension_f2 + contact_f) * p[_P_INV_MF] - g
    dx[6] = vr
    dx[7] = (tension_r2 + contact_r) * p[_P_INV_MR] - g
    tyre[0] = contact_f
    tyre[1] = contact_r


@njit(cache=True, nogil=True)
def _rk4_kernel(road_half, h, p, unilateral, states, accelerations, tyre_forces):
    """RK4 over the grid; road_half[:, j] is the road at t = j h / 2.

    Returns False (and stops) as soon as a state is not finite.
    """
    n_out = states.shape[0]
    x = np.zeros(8)
    xs = np.zeros(8)
    k1 = np.zeros(8)
    k2 = np.zeros(8)
    k3 = np.zeros(8)
    k4 = np.zeros(8)
    tyre = np.zeros(2)
    dummy = np.zeros(2)
    for i in range(n_out):
        j = 2 * i
        _derivative(x, road_half[0, j], road_half[1, j], road_half[2, j], road_half[3, j],
                    p, unilateral, k1, tyre)
        for m in range(8):
            states[i, m] = x[m]
        accelerations[i, 0] = k1[1]
        accelerations[i, 1] = k1[3]
        accelerations[i, 2] = k1[5]
        accelerations[i, 3] = k1[7]
        tyre_forces[i, 0] = tyre[0]
        tyre_forces[i, 1] = tyre[1]
        finite = True
        for m in range(8):
            if not np.isfinite(k1[m]) or not np.isfinite(x[m]):
                finite = False
        if not finite:
            return False
        if i == n_out - 1:
            break
        for m in range(8):
            xs[m] = x[m] + 0.5 * h * k1[m]
        _derivative(xs, road_half[0, j + 1], road_half[1, j + 1], road_half[2, j + 1],
                    road_half[3, j + 1], p, unilateral, k2, dummy)
        for m in range(8):
            xs[m] = x[m] + 0.5 * h * k2[m]
        _derivative(xs, road_half[0, j + 1], road_half[1, j + 1], road_half[2, j + 1],
                    road_half[3, j + 1], p, unilateral, k3, dummy)
        for m in range(8):
            xs[m] = x[m] + h * k3[m]
        _derivative(xs, road_half[0, j + 2], road_half[1, j + 2], road_half[2, j + 2],
                    road_half[3, j + 2], p, unilateral, k4, dummy)
        for m in range(8):
            x[m] = x[m] + h / 6.0 * (k1[m] + 2.0 * k2[m] + 2.0 * k3[m] + k4[m])
    return True


@dataclass(frozen=True)
class HalfCarResponse:
    """Half-car time series at the output samples.

    ``states`` (n, 8) in the module's state order; ``accelerations`` (n, 4):
    body heave (m/s^2), body pitch (rad/s^2), front and rear wheel (m/s^2);
    ``tyre_forces_n`` (n, 2): front and rear contact force, compression
    positive, static load included.
    """

    states: np.ndarray
    accelerations: np.ndarray
    tyre_forces_n: np.ndarray
    success: bool
    message: str

    @property
    def min_tyre_force_n(self) -> float:
        return float(np.min(self.tyre_forces_n)) if self.tyre_forces_n.size else float("nan")

    def lift_off(self) -> bool:
        """True where a tyre would have pulled on the road (or lost contact)."""
        return bool(self.min_tyre_force_n <= 0.0)


def integrate(vehicle: VehicleParams, road_half: np.ndarray, sample_period_s: float,
              unilateral_tyre: bool = False, packed: np.ndarray | None = None) -> HalfCarResponse:
    """Integrate the half-car over a sampled road input.

    Parameters
    ----------
    vehicle : VehicleParams
    road_half : ndarray, shape (4, 2 n - 1)
        Front displacement (m), front velocity (m/s), rear displacement,
        rear velocity, sampled every ``sample_period_s / 2`` from t = 0.
    sample_period_s : float
        Output (and RK4) step h (s).
    unilateral_tyre : bool
        Tyres cannot pull on the road.
    packed : ndarray, optional
        ``pack_parameters(vehicle)``, to skip repacking in batch loops.
    """
    road_half = np.ascontiguousarray(road_half, dtype=float)
    if road_half.ndim != 2 or road_half.shape[0] != 4 or road_half.shape[1] % 2 != 1:
        raise ValueError("road_half must have shape (4, 2 n - 1), sampled at h / 2")
    n_out = (road_half.shape[1] + 1) // 2
    p = pack_parameters(vehicle) if packed is None else packed
    # Allocated one row per quantity and handed over transposed: the kernel
    # writes (n, 8) as documented, and every column the chain takes out
    # (states[:, 0], ...) is then a contiguous array, not a strided view.
    states = np.zeros((8, n_out)).T
    accelerations = np.zeros((4, n_out)).T
    tyre_forces = np.zeros((2, n_out)).T
    ok = _rk4_kernel(road_half, float(sample_period_s), p, bool(unilateral_tyre),
                     states, accelerations, tyre_forces)
    message = "ok" if ok else "half-car integration diverged (non-finite state)"
    return HalfCarResponse(states, accelerations, tyre_forces, bool(ok), message)


def derivative(vehicle: VehicleParams, x, road, unilateral_tyre: bool = False,
               packed: np.ndarray | None = None):
    """f(x, road) for one state (used by the reference integration in tests).

    ``road`` = (z_f, z_f', z_r, z_r').  Returns (dx, contact forces).
    """
    p = pack_parameters(vehicle) if packed is None else packed
    dx = np.zeros(8)
    tyre = np.zeros(2)
    _derivative(np.asarray(x, dtype=float), float(road[0]), float(road[1]), float(road[2]),
                float(road[3]), p, bool(unilateral_tyre), dx, tyre)
    return dx, tyre

"""A drive along a route, as an IMU and a GNSS receiver in the car would record it.

Pure functions, SI units, no ROS.  The route is a straight road with humps
at distances along it, short road events that are not humps (potholes,
joints), hard brakings, and an ISO 8608 class of roughness between them;
the driver slows before each hump and accelerates after it, so the speed
varies through every crossing.  The road is therefore an input in
*distance*: the wheels' heights are the profile at the front wheel's
distance x(t) and at x(t) - wheelbase, their vertical velocities dz/dx times
v(t), and the product's half-car (``core.halfcar``) integrates the body's
heave and pitch on that excitation.  The device sits on the body at a
position behind the CG, rotated from the car's axes; it measures the
specific force (gravity included, tilted with the body's pitch, the car's
longitudinal acceleration along its forward axis) and the body's pitch rate
in its own axes, with bias and white noise, at its rate.  A 1 Hz GNSS gives
positions with noise and the speed.

``humps simulate-drive`` (``cli/survey.py``) reads a route file, runs
:func:`simulate_drive` and writes the recording and its truth;
``humps_sim/doc/survey.md`` describes the route file.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from . import halfcar, iso8608, road
from .dsp import sos_filter, steady_state
from .errors import INPUT_WRONG, HumpsError
from .imu_stream import rpy_matrix
from .params import HumpDesign, ParameterError, VehicleParams, check_range, kmh_to_mps

SIM_RATE_HZ = 1000.0
"""Rate the half-car is integrated at [Hz] (RK4; the body modes are 1-15 Hz)."""
PROFILE_SPACING_M = 0.01
"""Sample spacing of the road profile [m]: a 3.7 m hump is 370 samples."""
EARTH_RADIUS_M = 6378137.0
"""WGS 84 equatorial radius: the local tangent plane's scale (a route of a few km)."""
TYRE_FOOTPRINT_M = 0.2
"""Length over which a tyre envelopes the road: the roughness, potholes and joints are
averaged over it (a point contact would pass their shortest wavelengths to the wheel as
impacts no tyre transmits).  The humps are not: they are much longer, and the calibration's
model (point contact) sees them as they are laid here."""
FADE_IN_M = 20.0
"""The road's roughness fades in over this distance from the route's start [m]."""
BRAKING_PITCH_RAD_PER_MPS2 = 0.0035
"""The body's quasi-static pitch per m/s^2 of deceleration (nose down when
braking): about 1 degree at 0.5 g, a typical passenger car's dive."""
BRAKING_PITCH_HZ = 1.5
"""Natural frequency of the body's pitch response to braking (critically damped)."""


class RouteError(HumpsError, ValueError):
    """A route that cannot be driven: the message names the field and the allowed range."""

    exit_code = INPUT_WRONG


@dataclass(frozen=True)
class HumpOnRoute:
    at_m: float                 # where the hump starts along the road
    design: HumpDesign
    speed_mps: float            # the speed the driver slows to
    name: str = ""              # the preset's name, when it is one


@dataclass(frozen=True)
class RoadEvent:
    """A short event that is not a hump: ``pothole`` (a dip of ``depth_m``), ``joint`` (a
    raised plate or expansion joint of ``height_m``), each ``length_m`` long; or
    ``braking`` (the driver brakes at ``decel_mps2`` from ``at_m`` to ``to_speed_mps``)."""

    kind: str
    at_m: float
    length_m: float = 0.0
    depth_m: float = 0.0
    height_m: float = 0.0
    decel_mps2: float = 0.0
    to_speed_mps: float = 0.0


EVENT_KINDS = ("pothole", "joint", "braking")
HUMP_SURFACES = ("laid", "on_road")
"""How a hump's surface meets the road's roughness: "laid" (new asphalt laid to its
template: its profile on the chord between the road at its two edges) or "on_road" (the
roughness continues under the profile, as a hump that follows the old surface)."""


@dataclass(frozen=True)
class ImuSpec:
    rate_hz: float = 100.0
    noise_mps2: float = 0.03
    bias_mps2: tuple = (0.04, -0.02, 0.06)
    gyro: bool = True
    gyro_noise_radps: float = 0.003
    gyro_bias_radps: tuple = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class GnssSpec:
    rate_hz: float = 1.0
    position_noise_m: float = 1.5
    speed_noise_mps: float = 0.05
    origin_deg: tuple = (52.2053, 0.1218)   # latitude, longitude of the route's start
    heading_deg: float = 30.0               # direction of the road, from north towards east
    enabled: bool = True


@dataclass(frozen=True)
class Route:
    humps: tuple
    events: tuple = ()
    cruise_speed_mps: float = kmh_to_mps(40.0)
    road_class: str | None = "B"
    length_m: float = 0.0                   # 0: 100 m after the last feature
    decel_mps2: float = 1.2                 # slowing before a hump
    accel_mps2: float = 0.8                 # speeding up after it
    device_rotation_rpy_deg: tuple = (0.0, 0.0, 0.0)
    device_behind_cg_m: float = 0.3
    imu: ImuSpec = field(default_factory=ImuSpec)
    gnss: GnssSpec = field(default_factory=GnssSpec)
    seed: int = 0
    hump_surface: str = "on_road"           # "laid": its own profile; "on_road": roughness too

    @property
    def total_length_m(self) -> float:
        if self.length_m > 0.0:
            return self.length_m
        ends = [h.at_m + h.design.length_m for h in self.humps]
        ends += [e.at_m + e.length_m for e in self.events]
        return (max(ends) if ends else 0.0) + 100.0


# --------------------------------------------------------------------------- speed and road

def speed_profile(route: Route, x_m: np.ndarray, wheelbase_m: float) -> np.ndarray:
    """The driver's speed [m/s] at distance ``x_m`` (the front axle's position).

    The cruise speed, lowered before each hump so that the driver reaches the
    hump's speed at its start (constant deceleration), held while the front
    axle is on the hump, then raised again (constant acceleration) from the
    hump's end: the rear axle crosses faster than the front one.  A braking
    event brakes from its point at its deceleration down to its speed, then
    accelerates back.  Everywhere the lowest of these constraints holds.
    """
    v2 = np.full(x_m.shape, route.cruise_speed_mps ** 2)
    start = 0.0
    for h in route.humps:
        vh2 = h.speed_mps ** 2
        end = h.at_m + h.design.length_m
        before = vh2 + 2.0 * route.decel_mps2 * (h.at_m - x_m)
        after = vh2 + 2.0 * route.accel_mps2 * (x_m - end)
        limit = np.where(x_m < h.at_m, before, np.where(x_m > end, after, vh2))
        v2 = np.minimum(v2, limit)
    for e in route.events:
        if e.kind != "braking":
            continue
        vb2 = e.to_speed_mps ** 2
        # The braking starts at at_m: the speed there is what it would be without it.
        v_at = float(np.interp(e.at_m, x_m, np.sqrt(v2)))
        stop = e.at_m + (v_at ** 2 - vb2) / (2.0 * e.decel_mps2)
        limit = np.where(x_m < e.at_m, np.inf,
                         np.where(x_m < stop, v_at ** 2 - 2.0 * e.decel_mps2 * (x_m - e.at_m),
                                  vb2 + 2.0 * route.accel_mps2 * (x_m - stop)))
        v2 = np.minimum(v2, limit)
    # Start from rest is not modelled: the recording starts at cruise (steady driving).
    del start
    return np.sqrt(np.maximum(v2, 0.25))


def road_profile(route: Route, x_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Height z [m] and slope dz/dx of the road at ``x_m`` (a uniform grid from 0)."""
    z = np.zeros(x_m.shape)
    dzdx = np.zeros(x_m.shape)
    spacing = float(x_m[1] - x_m[0])
    if route.road_class:
        # ISO 8608's on-road band reaches 10 cycles/m; a 0.02 m grid carries it.
        rx, rz, rs = iso8608.iso8608_profile_with_slope(route.road_class, x_m[-1] + 1.0,
                                                        max(spacing, 0.02), seed=route.seed)
        z += np.interp(x_m, rx, rz)
        dzdx += np.interp(x_m, rx, rs)
    for e in route.events:
        if e.kind in ("pothole", "joint"):
            u = (x_m - e.at_m) / e.length_m
            inside = (u >= 0.0) & (u <= 1.0)
            amplitude = -e.depth_m if e.kind == "pothole" else e.height_m
            if e.kind == "pothole":
                # A dip with smooth edges (a raised cosine): the tyre rolls into it.
                z[inside] += amplitude * 0.5 * (1.0 - np.cos(2.0 * np.pi * u[inside]))
                dzdx[inside] += amplitude * np.pi / e.length_m * np.sin(2.0 * np.pi * u[inside])
            else:
                # A plate: steep 2 cm ramps (a tyre's step over its edge), flat between.
                ramp = min(0.02, 0.25 * e.length_m) / e.length_m
                rise = np.clip(np.minimum(u, 1.0 - u) / ramp, 0.0, 1.0)
                shape = 0.5 * (1.0 - np.cos(np.pi * rise))
                slope = 0.5 * np.pi * np.sin(np.pi * rise) / (ramp * e.length_m)
                slope = np.where(u < 0.5, slope, -slope) * (rise < 1.0)
                z[inside] += amplitude * shape[inside]
                dzdx[inside] += amplitude * slope[inside]
    if route.hump_surface == "laid":
        # A hump is new asphalt laid to its template on the old road: its surface is its
        # design profile on the chord between the road's heights at its two edges; the old
        # road's roughness under it does not show through.
        for h in route.humps:
            a, b = np.searchsorted(x_m, [h.at_m, h.at_m + h.design.length_m])
            if b - a >= 2:
                za, zb = z[a], z[min(b, len(z) - 1)]
                chord = (zb - za) / max(x_m[min(b, len(z) - 1)] - x_m[a], spacing)
                z[a:b] = za + chord * (x_m[a:b] - x_m[a])
                dzdx[a:b] = chord
    footprint = max(int(round(TYRE_FOOTPRINT_M / spacing)), 1)
    kernel = np.ones(footprint) / footprint
    z = np.convolve(z, kernel, mode="same")
    dzdx = np.convolve(dzdx, kernel, mode="same")
    # The car starts at rest on a level road: the roughness fades in over the first
    # FADE_IN_M, or the half-car would start with a jolt no recording of a drive shows.
    u = np.clip(x_m / FADE_IN_M, 0.0, 1.0)
    fade = u * u * (3.0 - 2.0 * u)
    dfade = 6.0 * u * (1.0 - u) / FADE_IN_M
    z, dzdx = z * fade, dzdx * fade + z * dfade
    for h in route.humps:
        hz, hs = road.profile(h.design, 1.0, x_m - h.at_m)   # speed 1: time = distance
        z += hz
        dzdx += hs
    return z, dzdx


# --------------------------------------------------------------------------- the drive

@dataclass
class Drive:
    """What the devices recorded and the truth.

    ``imu_time_s`` from the recording's start; ``acceleration`` (n, 3)
    [m/s^2] specific force in the device's axes (gravity included),
    ``angular_velocity`` (n, 3) [rad/s] or None; GNSS at ``gnss_time_s``:
    latitude, longitude [deg], altitude [m], speed [m/s].  ``truth``: the
    route's humps and events as they happened (times, positions, speeds).
    """

    imu_time_s: np.ndarray
    acceleration: np.ndarray
    angular_velocity: np.ndarray | None
    gnss_time_s: np.ndarray
    latitude_deg: np.ndarray
    longitude_deg: np.ndarray
    altitude_m: np.ndarray
    speed_mps: np.ndarray
    truth: dict


def _lat_lon(route: Route, east_m, north_m):
    lat0, lon0 = route.gnss.origin_deg
    lat = lat0 + np.degrees(north_m / EARTH_RADIUS_M)
    lon = lon0 + np.degrees(east_m / (EARTH_RADIUS_M * math.cos(math.radians(lat0))))
    return lat, lon


def metres_between(lat_a_deg, lon_a_deg, lat_b_deg, lon_b_deg):
    """Distance [m] between two positions [deg], on the tangent plane at b (``_lat_lon``'s
    plane: exact enough over a route's few kilometres)."""
    north = np.radians(np.subtract(lat_a_deg, lat_b_deg)) * EARTH_RADIUS_M
    east = (np.radians(np.subtract(lon_a_deg, lon_b_deg)) * EARTH_RADIUS_M
            * np.cos(np.radians(lat_b_deg)))
    return np.hypot(north, east)


def _boxcar(x: np.ndarray, n: int) -> np.ndarray:
    """Mean over the ``n`` samples ending at each one (causal, as a sensor's averaging)."""
    if n <= 1:
        return x
    c = np.concatenate([np.zeros(1), np.cumsum(x)])
    out = np.empty_like(x)
    out[n - 1:] = (c[n:] - c[:-n]) / n
    out[:n - 1] = c[1:n] / np.arange(1, n)
    return out


def _second_order_lowpass(x: np.ndarray, rate_hz: float, f_hz: float) -> np.ndarray:
    """Critically damped: two exact first-order lags (one biquad), from the first sample's
    steady state."""
    a = math.exp(-2.0 * math.pi * f_hz / rate_hz)
    # (1 - a)^2 / (1 - a z^-1)^2 as a biquad row [b0 b1 b2 1 a1 a2].
    sos = np.array([[(1.0 - a) ** 2, 0.0, 0.0, 1.0, -2.0 * a, a * a]])
    return sos_filter(sos, x, steady_state(sos, float(x[0])))


def simulate_drive(route: Route, vehicle: VehicleParams, unilateral_tyre: bool = False
                   ) -> Drive:
    """Drive ``route`` with ``vehicle``; the recording and its truth (see :class:`Drive`)."""
    wheelbase = vehicle.wheelbase_m
    length = route.total_length_m
    rng = np.random.default_rng(route.seed + 1)
    # Distance grid: the rear axle starts at 0, the front one a wheelbase ahead.
    x = np.arange(0.0, length + wheelbase + 1.0, PROFILE_SPACING_M)
    v_of_x = speed_profile(route, x, wheelbase)
    z_of_x, s_of_x = road_profile(route, x)
    # Time at each distance (trapezoidal 1/v), then the front axle's distance in time.
    t_of_x = np.concatenate([[0.0], np.cumsum(0.5 * (1.0 / v_of_x[1:] + 1.0 / v_of_x[:-1])
                                              * np.diff(x))])
    start_x = wheelbase
    t0 = float(np.interp(start_x, x, t_of_x))
    duration = float(t_of_x[-1] - t0) - 0.5
    h = 1.0 / SIM_RATE_HZ
    n = int(duration * SIM_RATE_HZ) + 1
    t_half = np.arange(2 * n - 1) * (0.5 * h)
    front = np.interp(t_half + t0, t_of_x, x)
    rear = front - wheelbase
    v_front = np.interp(front, x, v_of_x)
    v_rear = np.interp(rear, x, v_of_x)
    z_front = np.interp(front, x, z_of_x)
    z_rear = np.interp(rear, x, z_of_x)
    inputs = np.empty((4, 2 * n - 1))
    inputs[0] = z_front - z_front[0]
    inputs[1] = np.interp(front, x, s_of_x) * v_front
    inputs[2] = z_rear - z_rear[0]
    inputs[3] = np.interp(rear, x, s_of_x) * v_rear
    response = halfcar.integrate(vehicle, inputs, h, unilateral_tyre, coarse_after_road=False)
    if not response.success:
        raise RouteError(f"the half-car diverged on this route ({response.message}): lower the "
                         "speeds or the humps")
    t = np.arange(n) * h
    s, acc = response.states, response.accelerations
    heave_acc, pitch, pitch_rate, pitch_acc = acc[:, 0], s[:, 2], s[:, 3], acc[:, 1]
    x_car = front[::2]
    speed = v_front[::2]
    a_long = np.gradient(speed, h)
    # The body dives when braking (the half-car has no longitudinal dynamics).
    dive = _second_order_lowpass(-BRAKING_PITCH_RAD_PER_MPS2 * a_long, SIM_RATE_HZ,
                                 BRAKING_PITCH_HZ)
    dive_rate = np.gradient(dive, h)
    dive_acc = np.gradient(dive_rate, h)
    theta = pitch + dive
    theta_rate = pitch_rate + dive_rate
    theta_acc = pitch_acc + dive_acc
    lever = route.device_behind_cg_m
    # The point `lever` behind the CG (x = -lever): vertical z_b - x sin(theta) with theta
    # nose down, so z_p = z_b + lever sin(theta); its second derivative.
    a_vertical = heave_acc + lever * (np.cos(theta) * theta_acc - np.sin(theta) * theta_rate ** 2)
    a_forward = a_long + lever * theta_rate ** 2 * np.cos(theta)  # centripetal, tiny
    g = vehicle.gravity_mps2
    fx_w, fz_w = a_forward, a_vertical + g
    c, sn = np.cos(theta), np.sin(theta)
    # Body axes (x forward, y left, z up) pitched nose down by theta about +y.
    f_body = np.stack([c * fx_w - sn * fz_w, np.zeros(n), sn * fx_w + c * fz_w], axis=1)
    w_body = np.stack([np.zeros(n), theta_rate, np.zeros(n)], axis=1)
    mount = rpy_matrix(*route.device_rotation_rpy_deg)       # device axes -> car axes
    # Sample at the IMU's rate.
    rate = route.imu.rate_hz
    t_imu = np.arange(0.0, t[-1], 1.0 / rate)
    # A MEMS IMU averages over its output period before it delivers a sample (its digital
    # low-pass follows the output rate): without it, the 10-15 Hz wheel hop would alias
    # into a 10 Hz stream's body band, which no real sensor does.
    width = max(int(round(SIM_RATE_HZ / rate)), 1)

    def sampled(series):
        return np.stack([np.interp(t_imu, t, _boxcar(series[:, k], width)) for k in range(3)],
                        axis=1)

    f_dev = sampled(f_body) @ mount
    w_dev = sampled(w_body) @ mount
    f_dev += np.asarray(route.imu.bias_mps2, float) + rng.normal(0.0, route.imu.noise_mps2,
                                                                 f_dev.shape)
    gyro = None
    if route.imu.gyro:
        gyro = w_dev + np.asarray(route.imu.gyro_bias_radps, float) + rng.normal(
            0.0, route.imu.gyro_noise_radps, w_dev.shape)
    # GNSS: the car's position (its front axle; a GNSS antenna's offset does not matter here).
    heading = math.radians(route.gnss.heading_deg)
    if route.gnss.enabled:
        t_gnss = np.arange(0.0, t[-1], 1.0 / route.gnss.rate_hz)
        along = np.interp(t_gnss, t, x_car)
        east = along * math.sin(heading) + rng.normal(0.0, route.gnss.position_noise_m,
                                                     t_gnss.size)
        north = along * math.cos(heading) + rng.normal(0.0, route.gnss.position_noise_m,
                                                      t_gnss.size)
        lat, lon = _lat_lon(route, east, north)
        alt = 50.0 + rng.normal(0.0, 2.0 * route.gnss.position_noise_m, t_gnss.size)
        v_gnss = np.abs(np.interp(t_gnss, t, speed) + rng.normal(0.0, route.gnss.speed_noise_mps,
                                                                 t_gnss.size))
    else:
        t_gnss = lat = lon = alt = v_gnss = np.zeros(0)

    def time_at(distance):
        return float(np.interp(distance, x, t_of_x) - t0)

    def position(distance):
        la, lo = _lat_lon(route, distance * math.sin(heading), distance * math.cos(heading))
        return float(la), float(lo)

    humps = []
    for i, hmp in enumerate(route.humps):
        tf = time_at(hmp.at_m)
        tr = time_at(hmp.at_m + wheelbase)
        la, lo = position(hmp.at_m)
        humps.append({
            "index": i + 1, "at_m": hmp.at_m, "front_axle_s": tf, "rear_axle_s": tr,
            "end_s": time_at(hmp.at_m + wheelbase + hmp.design.length_m),
            "speed_mps": wheelbase / (tr - tf),
            "speed_at_front_mps": float(np.interp(hmp.at_m, x, v_of_x)),
            "planned_speed_mps": hmp.speed_mps,
            "latitude_deg": la, "longitude_deg": lo, "preset": hmp.name or None,
            "design": {"shape": hmp.design.shape, "length_m": hmp.design.length_m,
                       "height_m": hmp.design.height_m, "ramp_ratio": hmp.design.ramp_ratio}})
    events = []
    for e in route.events:
        la, lo = position(e.at_m)
        entry = {"kind": e.kind, "at_m": e.at_m, "time_s": time_at(e.at_m),
                 "latitude_deg": la, "longitude_deg": lo,
                 "speed_mps": float(np.interp(e.at_m, x, v_of_x))}
        if e.kind == "pothole":
            entry.update(length_m=e.length_m, depth_m=e.depth_m)
        elif e.kind == "joint":
            entry.update(length_m=e.length_m, height_m=e.height_m)
        else:
            entry.update(decel_mps2=e.decel_mps2, to_speed_mps=e.to_speed_mps)
        events.append(entry)
    truth = {"humps": humps, "events": events, "wheelbase_m": wheelbase,
             "duration_s": float(t_imu[-1]), "imu_rate_hz": rate,
             "device_rotation_rpy_deg": list(route.device_rotation_rpy_deg),
             "device_behind_cg_m": lever, "road_class": route.road_class,
             "hump_surface": route.hump_surface,
             "gnss": route.gnss.enabled}
    return Drive(t_imu, f_dev, gyro, t_gnss, np.asarray(lat), np.asarray(lon),
                 np.asarray(alt), np.asarray(v_gnss), truth)


# --------------------------------------------------------------------------- route files

def _number(where: str, value, low: float, high: float, low_open=True, high_open=True) -> float:
    try:
        return check_range(where, value, low, high, low_open=low_open, high_open=high_open)
    except ParameterError as exc:
        raise RouteError(str(exc)) from None


def _design(where: str, item: dict) -> tuple[HumpDesign, str]:
    from .presets import preset

    if "preset" in item:
        try:
            return preset(str(item["preset"])).design, str(item["preset"])
        except ParameterError as exc:
            raise RouteError(f"{where}.preset: {exc}") from None
    spec = item.get("design")
    if not isinstance(spec, dict):
        raise RouteError(f"{where}: give preset: NAME or design: {{shape, length_m, height_m}}")
    try:
        return HumpDesign(str(spec.get("shape")), float(spec.get("length_m", 0.0)),
                          float(spec.get("height_m", 0.1)),
                          float(spec.get("ramp_ratio", 0.2))), ""
    except (ParameterError, TypeError, ValueError) as exc:
        raise RouteError(f"{where}.design: {exc}") from None


def _triple(where: str, value, default) -> tuple:
    if value is None:
        return tuple(default)
    if not isinstance(value, (list, tuple)) or len(value) != 3:
        raise RouteError(f"{where}: allowed a list of three numbers, not {value!r}")
    return tuple(_number(f"{where}[{i}]", v, -1e6, 1e6) for i, v in enumerate(value))


_ROUTE_KEYS = {"humps", "events", "cruise_speed_kmh", "road_class", "length_m", "decel_mps2",
               "accel_mps2", "device", "imu", "gnss", "seed", "hump_surface"}


def route_from_dict(data: dict) -> Route:
    """A :class:`Route` from a route file's mapping; a bad field is a RouteError naming it."""
    if not isinstance(data, dict):
        raise RouteError("the route file must be a mapping (humps:, events:, ...)")
    unknown = sorted(set(data) - _ROUTE_KEYS)
    if unknown:
        raise RouteError(f"unknown route field(s) {', '.join(unknown)}: allowed "
                         + ", ".join(sorted(_ROUTE_KEYS)))
    cruise = kmh_to_mps(_number("cruise_speed_kmh", data.get("cruise_speed_kmh", 40.0), 5.0,
                                130.0, low_open=False, high_open=False))
    humps = []
    for i, item in enumerate(data.get("humps") or []):
        where = f"humps[{i}]"
        if not isinstance(item, dict):
            raise RouteError(f"{where}: a mapping with at_m, preset or design, speed_kmh")
        design, name = _design(where, item)
        at = _number(f"{where}.at_m", item.get("at_m"), 0.0, 1e6, low_open=False)
        speed = kmh_to_mps(_number(f"{where}.speed_kmh", item.get("speed_kmh", 20.0), 3.0,
                                   130.0, low_open=False, high_open=False))
        humps.append(HumpOnRoute(at, design, min(speed, cruise), name))
    humps.sort(key=lambda h: h.at_m)
    for a, b in zip(humps, humps[1:]):
        if b.at_m < a.at_m + a.design.length_m + 20.0:
            raise RouteError(f"humps at {a.at_m:g} m and {b.at_m:g} m: allowed at least 20 m "
                             "between one hump's end and the next one's start")
    events = []
    for i, item in enumerate(data.get("events") or []):
        where = f"events[{i}]"
        if not isinstance(item, dict) or item.get("kind") not in EVENT_KINDS:
            raise RouteError(f"{where}.kind: allowed one of {', '.join(EVENT_KINDS)}")
        kind = item["kind"]
        at = _number(f"{where}.at_m", item.get("at_m"), 0.0, 1e6, low_open=False)
        if kind == "pothole":
            events.append(RoadEvent(kind, at, length_m=_number(
                f"{where}.length_m", item.get("length_m", 0.6), 0.05, 3.0, high_open=False),
                depth_m=_number(f"{where}.depth_m", item.get("depth_m", 0.04), 0.0, 0.3,
                                high_open=False)))
        elif kind == "joint":
            events.append(RoadEvent(kind, at, length_m=_number(
                f"{where}.length_m", item.get("length_m", 0.15), 0.04, 2.0, high_open=False),
                height_m=_number(f"{where}.height_m", item.get("height_m", 0.015), 0.0, 0.1,
                                 high_open=False)))
        else:
            events.append(RoadEvent(kind, at, decel_mps2=_number(
                f"{where}.decel_mps2", item.get("decel_mps2", 6.0), 0.5, 10.0, high_open=False),
                to_speed_mps=kmh_to_mps(_number(f"{where}.to_speed_kmh",
                                                item.get("to_speed_kmh", 10.0), 3.0, 130.0,
                                                low_open=False))))
    hump_surface = data.get("hump_surface", "on_road")
    if hump_surface not in HUMP_SURFACES:
        raise RouteError(f"hump_surface: {hump_surface!r}: allowed "
                         + " or ".join(HUMP_SURFACES))
    road_class = data.get("road_class", "B")
    if road_class is not None and str(road_class).upper() not in tuple("ABCDEFGH"):
        raise RouteError(f"road_class: {road_class!r}: allowed A to H or null (smooth)")
    device = data.get("device") or {}
    imu = data.get("imu") or {}
    gnss = data.get("gnss") or {}
    for name, block, keys in (
            ("device", device, {"rotation_rpy_deg", "position_behind_cg_m"}),
            ("imu", imu, {"rate_hz", "noise_mps2", "bias_mps2", "gyro", "gyro_noise_radps"}),
            ("gnss", gnss, {"rate_hz", "position_noise_m", "speed_noise_mps", "origin_deg",
                            "heading_deg", "enabled"})):
        if not isinstance(block, dict):
            raise RouteError(f"{name}: a mapping")
        extra = sorted(set(block) - keys)
        if extra:
            raise RouteError(f"{name}: unknown field(s) {', '.join(extra)}: allowed "
                             + ", ".join(sorted(keys)))
    imu_spec = ImuSpec(
        rate_hz=_number("imu.rate_hz", imu.get("rate_hz", 100.0), 10.0, 500.0, low_open=False,
                        high_open=False),
        noise_mps2=_number("imu.noise_mps2", imu.get("noise_mps2", 0.03), 0.0, 5.0,
                           low_open=False),
        bias_mps2=_triple("imu.bias_mps2", imu.get("bias_mps2"), (0.04, -0.02, 0.06)),
        gyro=bool(imu.get("gyro", True)),
        gyro_noise_radps=_number("imu.gyro_noise_radps", imu.get("gyro_noise_radps", 0.003),
                                 0.0, 1.0, low_open=False))
    origin = gnss.get("origin_deg", (52.2053, 0.1218))
    if not isinstance(origin, (list, tuple)) or len(origin) != 2:
        raise RouteError("gnss.origin_deg: allowed [latitude, longitude]")
    gnss_spec = GnssSpec(
        rate_hz=_number("gnss.rate_hz", gnss.get("rate_hz", 1.0), 0.1, 20.0, high_open=False),
        position_noise_m=_number("gnss.position_noise_m", gnss.get("position_noise_m", 1.5),
                                 0.0, 50.0, low_open=False),
        speed_noise_mps=_number("gnss.speed_noise_mps", gnss.get("speed_noise_mps", 0.05),
                                0.0, 5.0, low_open=False),
        origin_deg=(_number("gnss.origin_deg[0]", origin[0], -85.0, 85.0),
                    _number("gnss.origin_deg[1]", origin[1], -180.0, 180.0,
                            low_open=False, high_open=False)),
        heading_deg=_number("gnss.heading_deg", gnss.get("heading_deg", 30.0), -360.0, 360.0,
                            low_open=False, high_open=False),
        enabled=bool(gnss.get("enabled", True)))
    return Route(
        humps=tuple(humps), events=tuple(sorted(events, key=lambda e: e.at_m)),
        cruise_speed_mps=cruise,
        road_class=None if road_class is None else str(road_class).upper(),
        length_m=_number("length_m", data.get("length_m", 0.0), 0.0, 200000.0, low_open=False),
        decel_mps2=_number("decel_mps2", data.get("decel_mps2", 1.2), 0.2, 8.0),
        accel_mps2=_number("accel_mps2", data.get("accel_mps2", 0.8), 0.2, 5.0),
        device_rotation_rpy_deg=_triple("device.rotation_rpy_deg",
                                        device.get("rotation_rpy_deg"), (0.0, 0.0, 0.0)),
        device_behind_cg_m=_number("device.position_behind_cg_m",
                                   device.get("position_behind_cg_m", 0.3), -3.0, 3.0),
        imu=imu_spec, gnss=gnss_spec,
        seed=int(_number("seed", data.get("seed", 0), -1, 2 ** 31, low_open=True)),
        hump_surface=hump_surface)


__all__ = ["Route", "HumpOnRoute", "RoadEvent", "ImuSpec", "GnssSpec", "Drive", "RouteError",
           "speed_profile", "road_profile", "simulate_drive", "route_from_dict", "SIM_RATE_HZ"]

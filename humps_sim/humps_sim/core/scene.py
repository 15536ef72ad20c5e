"""The crossing as a scene: the road, the car and the driver posed at instants of a run.

Pure functions, SI units, no ROS.  ``crossing_from_excitation`` gathers what
the picture needs from a run: the half-car's states (body heave and pitch,
both unsprung masses' positions, both tyre forces), the driver's
displacements and the head's accelerations, integrated with the very
functions the pipeline's stages run (``halfcar.integrate`` as the half-car
node calls it, ``chain.driver_response`` for the accelerations the comfort
node reads), so the scene's numbers are the run's.  ``scene_frames`` poses
simple shapes from them at a display rate.

**Frame** (``SCENE_FRAME``): x forward along the road, z up, y to the left;
the origin is on the road's level under the body's centre of gravity and
moves along the road with the car at its speed, so the car stays in view
and the hump passes under it from front to back.  The road's level is the
flat road before the hump.

**What is to scale and what is not.**  The model has no geometry beyond
the axle positions, the seat's contact points and the head lever; the
body's outline, the wheels' radius, the heights of the centre of gravity
and of the seat, and the rest positions of the driver's masses are display
choices (``SceneGeometry``).  Every vertical motion of the car, its wheels
and the road is drawn to scale: the hump's height, the heave, the pitch,
the wheels' travel and the tyres' deflection (a wheel's circle reaches
below the road by the tyre's compression; with the unilateral tyre a wheel
whose tyre force is zero shows a gap to the road and is coloured
``LIFTED_COLOUR``).  The occupant's displacements relative to the seat's
contact point (a few mm) are magnified by ``occupant_scale``, which a text
marker states in every frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import chain, halfcar
from . import driver as driver_model
from .params import (
    DriverParams,
    ParameterError,
    RunOptions,
    VehicleParams,
    check_range,
    unrounded_kmh,
)

SCENE_FRAME = "crossing"
DEFAULT_FRAME_RATE_HZ = 60.0
# Target on-screen size of the occupant's largest relative displacement, for the automatic
# scale (a few centimetres: visible beside a car 1.5 m tall without leaving the seat).
OCCUPANT_DISPLAY_M = 0.04
ROAD_POINT_SPACING_M = 0.025

BODY_COLOUR = (0.20, 0.45, 0.80, 0.35)
WHEEL_COLOUR = (0.10, 0.10, 0.10, 1.0)
LIFTED_COLOUR = (0.90, 0.15, 0.10, 1.0)
ROAD_COLOUR = (0.45, 0.40, 0.35, 1.0)
SEAT_COLOUR = (0.35, 0.25, 0.20, 1.0)
OCCUPANT_COLOUR = (0.95, 0.70, 0.45, 1.0)
HEAD_COLOUR = (0.95, 0.55, 0.35, 1.0)
TEXT_COLOUR = (1.0, 1.0, 1.0, 1.0)

OCCUPANT_MASSES = ("thigh", "pelvis", "viscera", "upper_torso", "head")


@dataclass(frozen=True)
class SceneGeometry:
    """Display geometry the model does not define (m), in the body's frame at rest.

    Offsets are from the centre of gravity, x forward, z up; the driver's
    masses are placed from the pelvis contact point (``pelvis_point_behind_cg_m``).
    """

    wheel_radius_m: float = 0.30
    wheel_width_m: float = 0.20
    cg_height_m: float = 0.55            # above the road at rest
    front_overhang_m: float = 0.85        # beyond the front axle
    rear_overhang_m: float = 0.95         # beyond the rear axle
    body_bottom_below_cg_m: float = 0.25
    body_top_above_cg_m: float = 0.85
    body_width_m: float = 1.6
    seat_size_m: tuple = (0.45, 0.45, 0.08)
    # Rest offsets of thigh, pelvis, viscera, upper torso and head from the pelvis point.
    occupant_offsets_m: tuple = ((0.30, 0.10), (0.0, 0.10), (0.0, 0.28), (-0.02, 0.48),
                                 (-0.02, 0.72))
    occupant_sizes_m: tuple = ((0.40, 0.16, 0.12), (0.18, 0.34, 0.14), (0.20, 0.32, 0.20),
                               (0.22, 0.40, 0.22), (0.20, 0.17, 0.22))
    view_ahead_m: float = 6.0
    view_behind_m: float = 6.0


@dataclass(frozen=True)
class Crossing:
    """A run's series at the output samples, what the scene is drawn from (SI units).

    Displacements are from static equilibrium, z up, pitch > 0 nose down (the
    half-car's convention).  ``road_*``: the road's height (above the flat road
    before the hump) at distance ``road_distance_m`` from the hump's start,
    where the front wheel is at t = 0.
    """

    sample_period_s: float
    speed_mps: float
    cg_to_front_axle_m: float
    cg_to_rear_axle_m: float
    front_static_tyre_deflection_m: float
    rear_static_tyre_deflection_m: float
    seat_point_behind_cg_m: float
    head_lever_m: float
    road_distance_m: np.ndarray
    road_height_m: np.ndarray
    front_road_m: np.ndarray          # the road under each wheel at each sample
    rear_road_m: np.ndarray
    body_heave_m: np.ndarray
    body_pitch_rad: np.ndarray
    front_wheel_m: np.ndarray         # unsprung masses' vertical displacements
    rear_wheel_m: np.ndarray
    front_tyre_force_n: np.ndarray
    rear_tyre_force_n: np.ndarray
    seat_point_vertical_m: np.ndarray    # the pelvis contact point on the body
    seat_point_horizontal_m: np.ndarray
    seat_m: np.ndarray | None            # the seat's mass with the seat DOF, else None
    occupant_vertical_m: np.ndarray      # (n, 5): z1 .. z5
    occupant_horizontal_m: np.ndarray    # (n, 4): x1 .. x4
    head_pitch_rad: np.ndarray
    head_vertical_acceleration_mps2: np.ndarray
    head_horizontal_acceleration_mps2: np.ndarray

    @property
    def samples(self) -> int:
        return self.body_heave_m.size

    @property
    def time_s(self) -> np.ndarray:
        return np.arange(self.samples) * self.sample_period_s

    def cg_distance_m(self, sample) -> np.ndarray:
        """Distance of the centre of gravity along the road from the hump's start."""
        return self.speed_mps * np.asarray(sample) * self.sample_period_s \
            - self.cg_to_front_axle_m

    def relative_occupant_peak_m(self) -> float:
        """Largest displacement of the pelvis, viscera, upper torso, head (or the seat)
        relative to the seat point.  The thigh is left out: it rests on a soft cushion
        (a 1.6 Hz mode of the paper's driver) and swings by centimetres where the upper
        body moves by millimetres, so a scale chosen for it would show the head still."""
        peaks = [np.max(np.abs(self.occupant_vertical_m[:, 1:]
                               - self.seat_point_vertical_m[:, None]), initial=0.0),
                 np.max(np.abs(self.occupant_horizontal_m[:, 1:]
                               - self.seat_point_horizontal_m[:, None]), initial=0.0)]
        if self.seat_m is not None:
            peaks.append(np.max(np.abs(self.seat_m - self.seat_point_vertical_m), initial=0.0))
        return float(max(peaks))


def crossing_from_excitation(vehicle: VehicleParams, driver: DriverParams,
                             excitation: chain.RoadExcitation,
                             options: RunOptions) -> Crossing:
    """The crossing of one run from its road excitation, integrated as the stages do.

    Raises ``ValueError`` with the core's message when the half-car or the
    driver fails (diverged) on this excitation.
    """
    h = 2.0 * excitation.sample_period_s
    response = halfcar.integrate(vehicle, excitation.inputs, h, options.unilateral_tyre)
    if not response.success:
        raise ValueError(f"the half-car failed on this run: {response.message}")
    s, forces, a = response.states, response.tyre_forces_n, response.accelerations
    # The half-car stage's motion of these states, as chain.vehicle_responses forms it.
    motion = chain.VehicleMotion(h, s[:, 0], s[:, 1], a[:, 0], s[:, 2], s[:, 3], a[:, 1],
                                 forces[:, 0], forces[:, 1])
    series = chain.driver_response(vehicle, driver, motion, options.seat_dof,
                                   options.head_gravity)
    if not series.success:
        raise ValueError(f"the driver model failed on this run: {series.message}")
    points = driver_model.seat_point_motion(vehicle, s[:, 0], s[:, 1], s[:, 2], s[:, 3])
    occupant = driver_model.respond(driver, points, h, options.seat_dof, options.head_gravity,
                                    vehicle.gravity_mps2)
    q = occupant.q
    names = occupant.dof_names
    vertical = q[:, [names.index(n) for n in ("z1", "z2", "z3", "z4", "z5")]]
    horizontal = q[:, [names.index(n) for n in ("x1", "x2", "x3", "x4")]]
    seat = q[:, names.index(driver_model.SEAT_DOF_NAME)] if options.seat_dof else None
    # The road under the front wheel at half steps is the road itself at distance v t.
    front_half = excitation.inputs[0]
    distance = np.arange(front_half.size) * excitation.sample_period_s * excitation.speed_mps
    static = halfcar.static_deflections(vehicle)
    return Crossing(
        sample_period_s=h, speed_mps=float(excitation.speed_mps),
        cg_to_front_axle_m=vehicle.cg_to_front_axle_m,
        cg_to_rear_axle_m=vehicle.cg_to_rear_axle_m,
        front_static_tyre_deflection_m=static.front_tyre_m,
        rear_static_tyre_deflection_m=static.rear_tyre_m,
        seat_point_behind_cg_m=vehicle.pelvis_point_behind_cg_m,
        head_lever_m=driver.head_lever_m,
        road_distance_m=distance, road_height_m=np.array(front_half),
        front_road_m=np.array(excitation.inputs[0, ::2]),
        rear_road_m=np.array(excitation.inputs[2, ::2]),
        body_heave_m=np.array(s[:, 0]), body_pitch_rad=np.array(s[:, 2]),
        front_wheel_m=np.array(s[:, 4]), rear_wheel_m=np.array(s[:, 6]),
        front_tyre_force_n=np.array(forces[:, 0]), rear_tyre_force_n=np.array(forces[:, 1]),
        seat_point_vertical_m=np.array(points.u[:, driver_model.INPUT_NAMES.index("Z_ch")]),
        seat_point_horizontal_m=np.array(points.u[:, driver_model.INPUT_NAMES.index("Q_ch")]),
        seat_m=seat, occupant_vertical_m=vertical, occupant_horizontal_m=horizontal,
        head_pitch_rad=np.array(q[:, names.index("phi")]),
        head_vertical_acceleration_mps2=np.array(series.head_vertical_acceleration_mps2),
        head_horizontal_acceleration_mps2=np.array(series.head_horizontal_acceleration_mps2))


def crossing_of_run(design, speed_mps: float, vehicle: VehicleParams, driver: DriverParams,
                    options: RunOptions, surface=None) -> Crossing:
    """The crossing of one run from its request (``surface``: an ISO 8608 road or None)."""
    excitation = chain.road_excitation(design, speed_mps, options, vehicle.wheelbase_m, surface)
    return crossing_from_excitation(vehicle, driver, excitation, options)


# -- frames ------------------------------------------------------------------------------

@dataclass(frozen=True)
class Marker:
    """One shape of a frame, in ``SCENE_FRAME``: pose, size (m), colour (RGBA in [0, 1]).

    ``shape``: ``cube``, ``cylinder`` (axis along its local z), ``sphere``,
    ``line_strip`` (``points_m``, (k, 3), in the frame; pose identity) or
    ``text`` (``text``; ``size_m[2]`` the letters' height).
    ``orientation``: quaternion (x, y, z, w).
    """

    name: str
    shape: str
    position_m: tuple
    orientation: tuple
    size_m: tuple
    colour: tuple
    points_m: np.ndarray | None = None
    text: str = ""


@dataclass(frozen=True)
class SceneFrame:
    """The scene at one output sample of the run (``time_s`` = sample x sample period)."""

    sample: int
    time_s: float
    markers: tuple

    def marker(self, name: str) -> Marker:
        for m in self.markers:
            if m.name == name:
                return m
        raise KeyError(name)


IDENTITY = (0.0, 0.0, 0.0, 1.0)
# A cylinder's axis (its local z) turned onto y: a wheel seen from the side.
WHEEL_AXIS_ALONG_Y = (math.sqrt(0.5), 0.0, 0.0, math.sqrt(0.5))


def pitch_quaternion(pitch_rad: float) -> tuple:
    """Rotation by ``pitch_rad`` about +y: positive turns +x towards -z (nose down)."""
    return (0.0, math.sin(0.5 * pitch_rad), 0.0, math.cos(0.5 * pitch_rad))


def body_point(crossing: Crossing, geometry: SceneGeometry, sample: int, forward_m: float,
               up_m: float) -> tuple[float, float]:
    """(x, z) in the scene of a point fixed on the body at (forward_m, up_m) from the CG."""
    theta = float(crossing.body_pitch_rad[sample])
    s, c = math.sin(theta), math.cos(theta)
    return (forward_m * c + up_m * s,
            geometry.cg_height_m + float(crossing.body_heave_m[sample]) - forward_m * s
            + up_m * c)


def wheel_centre_height_m(crossing: Crossing, geometry: SceneGeometry, sample: int,
                          front: bool) -> float:
    """The wheel's centre above the road's level: at rest its circle reaches below the
    road by the static tyre deflection."""
    static = (crossing.front_static_tyre_deflection_m if front
              else crossing.rear_static_tyre_deflection_m)
    wheel = crossing.front_wheel_m if front else crossing.rear_wheel_m
    return geometry.wheel_radius_m - static + float(wheel[sample])


def automatic_occupant_scale(crossing: Crossing) -> float:
    """1, 2 or 5 x 10^k, the largest with the occupant's peak within ``OCCUPANT_DISPLAY_M``
    (never below 1: displacements are magnified, never shrunk)."""
    peak = crossing.relative_occupant_peak_m()
    if not peak > 0.0:
        return 1.0
    wanted = OCCUPANT_DISPLAY_M / peak
    if wanted <= 1.0:
        return 1.0
    decade = 10.0 ** math.floor(math.log10(wanted))
    return max(m * decade for m in (1.0, 2.0, 5.0) if m * decade <= wanted * (1 + 1e-12))


def frame_samples(crossing: Crossing, frame_rate_hz: float = DEFAULT_FRAME_RATE_HZ,
                  start_s: float = 0.0, end_s: float | None = None) -> np.ndarray:
    """The output samples nearest to the instants start, start + 1/rate, ... up to end."""
    check_range("frame_rate_hz", frame_rate_hz, 0.0, 1.0 / crossing.sample_period_s,
                low_open=True, high_open=False)
    duration = (crossing.samples - 1) * crossing.sample_period_s
    end = duration if end_s is None else end_s
    check_range("start_s", start_s, 0.0, duration, low_open=False, high_open=False)
    if not start_s <= end <= duration:
        raise ParameterError("end_s", end, f"in [{start_s:g}, {duration:g}]")
    instants = np.arange(start_s, end + 1e-12, 1.0 / frame_rate_hz)
    samples = np.rint(instants / crossing.sample_period_s).astype(int)
    return np.unique(np.clip(samples, 0, crossing.samples - 1))


def road_points(crossing: Crossing, geometry: SceneGeometry, sample: int) -> np.ndarray:
    """The road's line in the scene at ``sample`` (k, 3): behind to ahead of the car."""
    cg = float(crossing.cg_distance_m(sample))
    along = np.arange(-geometry.view_behind_m, geometry.view_ahead_m + 1e-9,
                      ROAD_POINT_SPACING_M)
    distance = cg + along
    # Before the hump (distance < 0) the road is flat; beyond the run's reach, unknown:
    # the line stops where the run's road ends.
    known = distance <= crossing.road_distance_m[-1]
    distance, along = distance[known], along[known]
    height = np.interp(distance, crossing.road_distance_m, crossing.road_height_m,
                       left=0.0)
    return np.column_stack([along, np.zeros_like(along), height])


def scene_frame(crossing: Crossing, sample: int, geometry: SceneGeometry | None = None,
                occupant_scale: float | None = None) -> SceneFrame:
    """The markers of the scene at one output sample."""
    g = geometry or SceneGeometry()
    scale = automatic_occupant_scale(crossing) if occupant_scale is None else occupant_scale
    theta = float(crossing.body_pitch_rad[sample])
    pitch = pitch_quaternion(theta)
    markers = [Marker("road", "line_strip", (0.0, 0.0, 0.0), IDENTITY, (0.03, 0.0, 0.0),
                      ROAD_COLOUR, points_m=road_points(crossing, g, sample))]

    front_end = crossing.cg_to_front_axle_m + g.front_overhang_m
    rear_end = -(crossing.cg_to_rear_axle_m + g.rear_overhang_m)
    centre_x = 0.5 * (front_end + rear_end)
    centre_z = 0.5 * (g.body_top_above_cg_m - g.body_bottom_below_cg_m)
    x, z = body_point(crossing, g, sample, centre_x, centre_z)
    markers.append(Marker("body", "cube", (x, 0.0, z), pitch,
                          (front_end - rear_end, g.body_width_m,
                           g.body_top_above_cg_m + g.body_bottom_below_cg_m), BODY_COLOUR))

    for front in (True, False):
        force = (crossing.front_tyre_force_n if front else crossing.rear_tyre_force_n)[sample]
        x_axle = crossing.cg_to_front_axle_m if front else -crossing.cg_to_rear_axle_m
        markers.append(Marker("front_wheel" if front else "rear_wheel", "cylinder",
                              (x_axle, 0.0, wheel_centre_height_m(crossing, g, sample, front)),
                              WHEEL_AXIS_ALONG_Y,
                              (2 * g.wheel_radius_m, 2 * g.wheel_radius_m, g.wheel_width_m),
                              LIFTED_COLOUR if force <= 0.0 else WHEEL_COLOUR))

    # The seat's contact point on the body, and the occupant relative to it, magnified.
    lever = crossing.seat_point_behind_cg_m
    seat_x, seat_z = body_point(crossing, g, sample, -lever, 0.0)
    point_z = float(crossing.seat_point_vertical_m[sample])
    point_x = float(crossing.seat_point_horizontal_m[sample])
    seat_dz = 0.0 if crossing.seat_m is None else scale * (float(crossing.seat_m[sample])
                                                         - point_z)
    markers.append(Marker("seat", "cube", (seat_x, 0.0, seat_z + seat_dz), pitch,
                          g.seat_size_m, SEAT_COLOUR))
    s, c = math.sin(theta), math.cos(theta)
    for i, name in enumerate(OCCUPANT_MASSES):
        forward, up = g.occupant_offsets_m[i]
        rest_x = seat_x + forward * c + up * s
        rest_z = seat_z - forward * s + up * c
        dz = scale * (float(crossing.occupant_vertical_m[sample, i]) - point_z)
        if name == "head":
            # The head's centre moves with the upper torso and its pitch (x4 + lh phi).
            horizontal = (float(crossing.occupant_horizontal_m[sample, 3])
                          + crossing.head_lever_m * float(crossing.head_pitch_rad[sample]))
            orientation = pitch_quaternion(theta + scale * float(crossing.head_pitch_rad[sample]))
            colour = HEAD_COLOUR
        else:
            horizontal = float(crossing.occupant_horizontal_m[sample, min(i, 3)])
            orientation, colour = pitch, OCCUPANT_COLOUR
        dx = scale * (horizontal - point_x)
        markers.append(Marker(name, "cube", (rest_x + dx, 0.0, rest_z + dz), orientation,
                              g.occupant_sizes_m[i], colour))

    t = sample * crossing.sample_period_s
    markers.append(Marker(
        "legend", "text", (0.0, 0.0, g.cg_height_m + g.body_top_above_cg_m + 0.45), IDENTITY,
        (0.0, 0.0, 0.14), TEXT_COLOUR,
        text=(f"t = {t:.3f} s, {unrounded_kmh(crossing.speed_mps):.1f} km/h; car, wheels and "
              f"road to scale; occupant's displacements relative to the seat x{scale:g}")))
    return SceneFrame(int(sample), t, tuple(markers))


def scene_frames(crossing: Crossing, frame_rate_hz: float = DEFAULT_FRAME_RATE_HZ,
                 geometry: SceneGeometry | None = None, occupant_scale: float | None = None,
                 start_s: float = 0.0, end_s: float | None = None) -> list[SceneFrame]:
    """The scene at ``frame_rate_hz`` frames per simulated second, one scale for the run."""
    if occupant_scale is not None:
        check_range("occupant_scale", occupant_scale, 0.0, 1e6, low_open=True, high_open=False)
    scale = automatic_occupant_scale(crossing) if occupant_scale is None else occupant_scale
    return [scene_frame(crossing, int(k), geometry, scale)
            for k in frame_samples(crossing, frame_rate_hz, start_s, end_s)]


def crossing_end_s(crossing: Crossing, settle_s: float = 1.0) -> float:
    """When the rear wheel has left the hump and ``settle_s`` more have passed (clipped to
    the run): the part of a run worth animating."""
    hump = float(crossing.road_distance_m[np.nonzero(crossing.road_height_m)[0][-1]]) \
        if np.any(crossing.road_height_m) else 0.0
    wheelbase = crossing.cg_to_front_axle_m + crossing.cg_to_rear_axle_m
    end = (hump + wheelbase) / crossing.speed_mps + settle_s
    return min(end, (crossing.samples - 1) * crossing.sample_period_s)

"""What a pipeline stage takes in is checked field by field (core.stage_inputs), ROS-free.

The arrays and scalars of one short run, computed by the core, pass; each
field made out of range (NaN, inf, negative, zero, absurdly large, the
wrong length, disagreeing with another field) raises ParameterError naming
it.  Fast: one run of 0.5 s at 1 kHz.
"""

import math

import numpy as np
import pytest

from humps_sim.core import chain, spans, stage_inputs
from humps_sim.core.params import (
    DriverParams,
    HumpDesign,
    ParameterError,
    RunOptions,
    VehicleParams,
)

OPTIONS = RunOptions(duration_s=0.5, sample_rate_hz=1000.0)
VEHICLE = VehicleParams()
EXCITATION = chain.road_excitation(HumpDesign("half_sine", 3.5, 0.05), 12.0, OPTIONS,
                                VEHICLE.wheelbase_m)
MOTION = chain.vehicle_response(VEHICLE, EXCITATION)
SERIES = chain.driver_response(VEHICLE, DriverParams(), MOTION)

ROAD_NAMES = ("front_displacement_m", "front_velocity_mps", "rear_displacement_m",
              "rear_velocity_mps")
MOTION_NAMES = ("body_heave_m", "body_heave_velocity_mps", "body_heave_acceleration_mps2",
                "body_pitch_rad", "body_pitch_rate_radps", "body_pitch_acceleration_radps2",
                "front_tyre_force_n", "rear_tyre_force_n")
SERIES_NAMES = ("head_vertical_acceleration_mps2", "head_horizontal_acceleration_mps2",
                "head_absolute_horizontal_acceleration_mps2", "seat_vertical_acceleration_mps2",
                "body_vertical_acceleration_mps2")


SPAN = {"front_first_index": spans.nonzero_span(*EXCITATION.inputs[0:2]),
        "rear_first_index": spans.nonzero_span(*EXCITATION.inputs[2:4])}
WHEEL_OF = {"front_displacement_m": "front_first_index", "front_velocity_mps": "front_first_index",
            "rear_displacement_m": "rear_first_index", "rear_velocity_mps": "rear_first_index"}


def road_fields():
    """The road message's fields: each wheel's non-zero span (as the road node sends it)."""
    arrays = {name: EXCITATION.inputs[i][slice(*SPAN[WHEEL_OF[name]])].copy()
              for i, name in enumerate(ROAD_NAMES)}
    return {"wheelbase_m": EXCITATION.wheelbase_m, "sample_period_s": EXCITATION.sample_period_s,
            "samples": EXCITATION.inputs.shape[1], "arrays": arrays,
            "first": {wheel: span[0] for wheel, span in SPAN.items()}}


def motion_fields():
    return {"sample_period_s": MOTION.sample_period_s, "min_tyre_force_n": MOTION.min_tyre_force_n,
            "lift_off": MOTION.lift_off,
            "arrays": {name: getattr(MOTION, name).copy() for name in MOTION_NAMES}}


def series_fields():
    return {"sample_period_s": SERIES.sample_period_s, "min_tyre_force_n": SERIES.min_tyre_force_n,
            "lift_off": SERIES.lift_off,
            "arrays": {name: getattr(SERIES, name).copy() for name in SERIES_NAMES}}


def check_road(fields, vehicle_wheelbase_m=VEHICLE.wheelbase_m):
    wheels = {wheel: (fields["first"][wheel],
                      {name: fields["arrays"][name] for name in ROAD_NAMES
                       if WHEEL_OF[name] == wheel})
              for wheel in ("front_first_index", "rear_first_index")}
    checked = stage_inputs.check_road_spans("road_excitation", OPTIONS, fields["wheelbase_m"],
                                            fields["sample_period_s"], fields["samples"],
                                            wheels, vehicle_wheelbase_m)
    return {name: values for _, arrays in checked.values() for name, values in arrays.items()}


def check_motion(fields, unilateral=False):
    return stage_inputs.check_vehicle_motion("vehicle_response", OPTIONS, unilateral,
                                             fields["sample_period_s"], fields["arrays"],
                                             fields["min_tyre_force_n"], fields["lift_off"])


def check_series(fields, unilateral=False):
    return stage_inputs.check_driver_series("driver_response", OPTIONS, unilateral,
                                            fields["sample_period_s"], fields["arrays"],
                                            fields["min_tyre_force_n"], fields["lift_off"])


def refused(check, fields, **kwargs) -> ParameterError:
    with pytest.raises(ParameterError) as err:
        check(fields, **kwargs)
    return err.value


def test_the_cores_own_run_passes_unchanged():
    fields = road_fields()
    arrays = check_road(fields)
    for wheel, rows in (("front_first_index", (0, 1)), ("rear_first_index", (2, 3))):
        names = [ROAD_NAMES[row] for row in rows]
        expanded = spans.expand_spans(fields["samples"], fields["first"][wheel],
                                      [arrays[name] for name in names])
        assert np.array_equal(expanded.view(np.uint64),
                              EXCITATION.inputs[list(rows)].view(np.uint64))
    # The spans are the wheels' crossings of the hump, not the whole run.
    assert all(0 < arrays[name].size < 2 * OPTIONS.samples - 1 for name in ROAD_NAMES)
    arrays = check_motion(motion_fields())
    assert all(np.array_equal(arrays[name], getattr(MOTION, name)) for name in MOTION_NAMES)
    arrays = check_series(series_fields())
    assert all(np.array_equal(arrays[name], getattr(SERIES, name)) for name in SERIES_NAMES)
    # Without a vehicle to compare with, any positive wheelbase is a wheelbase.
    check_road(road_fields(), vehicle_wheelbase_m=None)


BAD_NUMBERS = [math.nan, math.inf, -math.inf, -1.0, 0.0, 1e300]


@pytest.mark.parametrize("value", BAD_NUMBERS)
@pytest.mark.parametrize("field", ["wheelbase_m", "sample_period_s"])
def test_a_bad_road_scalar_names_its_field(field, value):
    fields = road_fields()
    fields[field] = value
    err = refused(check_road, fields)
    assert err.field == f"road_excitation.{field}"
    assert "is invalid: allowed" in str(err)


@pytest.mark.parametrize("value", [math.nan, math.inf, -2.5, 0.0])
def test_without_a_vehicle_the_wheelbase_must_still_be_positive_and_finite(value):
    fields = road_fields()
    fields["wheelbase_m"] = value
    err = refused(check_road, fields, vehicle_wheelbase_m=None)
    assert err.field == "road_excitation.wheelbase_m"


def test_the_period_names_the_rate_it_must_match():
    fields = road_fields()
    fields["sample_period_s"] = 1.0 / OPTIONS.sample_rate_hz   # the full step, not the half
    text = str(refused(check_road, fields))
    assert "road_excitation.sample_period_s = 0.001 is invalid: allowed 0.0005 s" in text
    assert "road_excitation.request.sample_rate_hz = 1000 Hz" in text


@pytest.mark.parametrize("value", BAD_NUMBERS)
@pytest.mark.parametrize("check, fields", [(check_motion, motion_fields),
                                           (check_series, series_fields)])
def test_a_bad_period_after_the_road_names_its_field(check, fields, value):
    data = fields()
    data["sample_period_s"] = value
    err = refused(check, data)
    assert err.field.endswith(".sample_period_s")


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf, 1e300, -1e300, 0.0])
def test_a_bad_min_tyre_force_of_the_half_car_names_its_field(value):
    data = motion_fields()
    data["min_tyre_force_n"] = value
    assert refused(check_motion, data).field == "vehicle_response.min_tyre_force_n"


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_a_non_finite_min_tyre_force_of_the_driver_names_its_field(value):
    data = series_fields()
    data["min_tyre_force_n"] = value
    assert refused(check_series, data).field == "driver_response.min_tyre_force_n"


def test_the_drivers_min_tyre_force_is_passed_on_as_given_when_finite():
    """No arrays to compare it with and no limit of the model's: any finite force is one."""
    data = series_fields()
    data["min_tyre_force_n"] = 1e300
    check_series(data)
    data["min_tyre_force_n"], data["lift_off"] = -1e300, True
    check_series(data)


def test_the_min_tyre_force_must_be_the_arrays_smallest():
    data = motion_fields()
    data["min_tyre_force_n"] += 1.0
    text = str(refused(check_motion, data))
    assert "vehicle_response.min_tyre_force_n" in text
    assert "smallest of front_tyre_force_n and rear_tyre_force_n" in text


@pytest.mark.parametrize("check, fields", [(check_motion, motion_fields),
                                           (check_series, series_fields)])
def test_lift_off_must_agree_with_the_min_tyre_force(check, fields):
    data = fields()
    assert data["min_tyre_force_n"] > 0 and not data["lift_off"]
    data["lift_off"] = True
    err = refused(check, data)
    assert err.field.endswith(".lift_off") and "False" in err.allowed


def test_a_unilateral_tyre_never_pulls():
    data = motion_fields()
    data["arrays"]["rear_tyre_force_n"][7] = -3.0
    data["min_tyre_force_n"] = -3.0
    data["lift_off"] = True
    check_motion(data)   # a bilateral tyre may pull
    err = refused(check_motion, data, unilateral=True)
    assert err.field == "vehicle_response.rear_tyre_force_n[7]" and err.value == -3.0
    assert "unilateral_tyre" in err.allowed
    data = series_fields()
    data["min_tyre_force_n"], data["lift_off"] = -3.0, True
    check_series(data)
    err = refused(check_series, data, unilateral=True)
    assert err.field == "driver_response.min_tyre_force_n"


def _every_array(fields_of, names):
    return [(fields_of, name) for name in names]


ALL_ARRAYS = (_every_array(road_fields, ROAD_NAMES) + _every_array(motion_fields, MOTION_NAMES)
              + _every_array(series_fields, SERIES_NAMES))
# Arrays whose length the run fixes (the road's spans have a length of their own).
RUN_LONG_ARRAYS = [(fields_of, name) for fields_of, name in ALL_ARRAYS
                   if fields_of is not road_fields and not (
                       fields_of is series_fields and name == stage_inputs.SEAT_FIELD)]
CHECKS = {road_fields: (check_road, "road_excitation"),
          motion_fields: (check_motion, "vehicle_response"),
          series_fields: (check_series, "driver_response")}


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize("fields_of, name", ALL_ARRAYS)
def test_a_non_finite_sample_names_the_array_and_index(fields_of, name, value):
    check, prefix = CHECKS[fields_of]
    data = fields_of()
    data["arrays"][name][3] = value
    data["arrays"][name][9] = value
    err = refused(check, data)
    assert err.field == f"{prefix}.{name}[3]"
    assert "2 of" in err.allowed


@pytest.mark.parametrize("change", ["short", "long", "empty"])
@pytest.mark.parametrize("fields_of, name", RUN_LONG_ARRAYS)
def test_an_array_of_the_wrong_length_names_it(fields_of, name, change):
    check, prefix = CHECKS[fields_of]
    data = fields_of()
    values = data["arrays"][name]
    data["arrays"][name] = {"short": values[:-1], "long": np.append(values, 0.0),
                            "empty": np.zeros(0)}[change]
    err = refused(check, data)
    assert err.field == f"len({prefix}.{name})"
    assert str(values.size) in err.allowed and "duration_s = 0.5 s" in err.allowed


@pytest.mark.parametrize("change", ["short", "long"])
def test_a_seat_array_of_the_wrong_length_names_it(change):
    data = series_fields()
    values = data["arrays"][stage_inputs.SEAT_FIELD]
    data["arrays"][stage_inputs.SEAT_FIELD] = {"short": values[:-1],
                                               "long": np.append(values, 0.0)}[change]
    err = refused(check_series, data)
    assert err.field == f"len(driver_response.{stage_inputs.SEAT_FIELD})"


def test_without_the_seat_dof_the_seat_travels_empty_and_is_the_body():
    data = series_fields()
    data["arrays"][stage_inputs.SEAT_FIELD] = np.zeros(0)
    arrays = check_series(data)
    assert arrays[stage_inputs.SEAT_FIELD] is arrays[stage_inputs.BODY_FIELD]


def test_without_the_seat_dof_a_seat_that_differs_from_the_body_is_refused():
    data = series_fields()
    data["arrays"][stage_inputs.SEAT_FIELD][5] += 1.0
    err = refused(check_series, data)
    assert err.field == f"driver_response.{stage_inputs.SEAT_FIELD}[5]"
    assert "seat_dof is false" in err.allowed


def test_with_the_seat_dof_an_empty_seat_is_refused():
    seat_options = RunOptions(duration_s=0.5, sample_rate_hz=1000.0, seat_dof=True)
    data = series_fields()
    data["arrays"][stage_inputs.SEAT_FIELD] = np.zeros(0)
    with pytest.raises(ParameterError) as err:
        stage_inputs.check_driver_series("driver_response", seat_options, False,
                                         data["sample_period_s"], data["arrays"],
                                         data["min_tyre_force_n"], data["lift_off"])
    assert err.value.field == f"len(driver_response.{stage_inputs.SEAT_FIELD})"


@pytest.mark.parametrize("wheel", ["front_first_index", "rear_first_index"])
@pytest.mark.parametrize("value", [-1, "past the grid", 1.5, True, None])
def test_a_road_span_off_the_grid_names_its_first_index(wheel, value):
    data = road_fields()
    if value == "past the grid":
        value = data["samples"] - len(data["arrays"][ROAD_NAMES[0]]) + 1
    data["first"][wheel] = value
    err = refused(check_road, data)
    assert err.field == f"road_excitation.{wheel}"
    assert "must lie on the grid" in err.allowed


@pytest.mark.parametrize("name", ["front_velocity_mps", "rear_velocity_mps"])
def test_a_road_wheels_arrays_of_unequal_length_are_refused(name):
    data = road_fields()
    data["arrays"][name] = data["arrays"][name][:-1]
    err = refused(check_road, data)
    assert err.field == f"len(road_excitation.{name})" and "one span per wheel" in err.allowed


@pytest.mark.parametrize("value", [0, 2 * OPTIONS.samples - 2, 2 * OPTIONS.samples, 2.0 ** 40,
                                   True, "1001"])
def test_a_road_grid_of_another_length_than_the_runs_names_samples(value):
    data = road_fields()
    data["samples"] = value
    err = refused(check_road, data)
    assert err.field == "road_excitation.samples"
    assert str(2 * OPTIONS.samples - 1) in err.allowed


def test_the_body_motion_the_driver_reads_is_checked_like_the_rest():
    body = chain.body_motion(VEHICLE, MOTION)
    names = ("body_heave_m", "body_heave_velocity_mps", "body_pitch_rad",
             "body_pitch_rate_radps", "body_vertical_acceleration_mps2")
    arrays = {name: getattr(body, name).copy() for name in names}
    checked = stage_inputs.check_body_motion("vehicle_response", OPTIONS, False,
                                             body.sample_period_s, arrays,
                                             body.min_tyre_force_n, body.lift_off)
    assert all(np.array_equal(checked[name], getattr(body, name)) for name in names)
    arrays["body_pitch_rate_radps"] = arrays["body_pitch_rate_radps"][:-2]
    with pytest.raises(ParameterError) as err:
        stage_inputs.check_body_motion("vehicle_response", OPTIONS, False,
                                       body.sample_period_s, arrays,
                                       body.min_tyre_force_n, body.lift_off)
    assert err.value.field == "len(vehicle_response.body_pitch_rate_radps)"
    with pytest.raises(ParameterError) as err:
        stage_inputs.check_body_motion("vehicle_response", OPTIONS, True,
                                       body.sample_period_s, dict(checked), -1.0, True)
    assert err.value.field == "vehicle_response.min_tyre_force_n"


@pytest.mark.parametrize("fields_of", [motion_fields, series_fields])
def test_arrays_that_agree_with_each_other_but_not_with_the_run_are_refused(fields_of):
    check, prefix = CHECKS[fields_of]
    data = fields_of()
    data["arrays"] = {name: values[:11] for name, values in data["arrays"].items()}
    err = refused(check, data)
    first = next(iter(data["arrays"]))
    assert err.field == f"len({prefix}.{first})" and err.value == 11


@pytest.mark.parametrize("value", [True, "0.0005", None])
def test_a_scalar_that_is_not_a_number_is_refused(value):
    fields = road_fields()
    fields["sample_period_s"] = value
    assert refused(check_road, fields).field == "road_excitation.sample_period_s"

"""The units of the core's parameters, from one table: the driver's paper symbols carry
none in their names, so DriverParams lists them; the nodes' descriptors show these."""

import dataclasses

import pytest

from humps_sim.core.params import (
    DIMENSIONLESS,
    UNIT_SUFFIXES,
    DriverParams,
    ParameterError,
    RunOptions,
    VehicleParams,
    field_units,
)

# What a user reads in `humps param` / `ros2 param describe` for each field, as the
# nodes showed it before the table (their pattern on the name gave these).
EXPECTED = {
    "m1": "kg", "m5": "kg", "head_inertia_kgm2": "kg m^2", "head_lever_m": "m",
    "k1v": "N/m", "k43": "N/m", "k34": "N/m", "kr": "N m/rad",
    "c1v": "N s/m", "c43": "N s/m", "cr": "N m s/rad",
    "seat_mass_kg": "kg", "seat_stiffness_npm": "N/m", "seat_damping_nspm": "N s/m",
}


def test_every_driver_field_has_its_unit():
    units = field_units(DriverParams)
    assert set(units) == {f.name for f in dataclasses.fields(DriverParams)}
    for name, unit in EXPECTED.items():
        assert units[name] == unit, name
    assert DIMENSIONLESS not in units.values()


def test_the_table_names_exactly_the_symbols_without_a_unit_in_their_name():
    without = {f.name for f in dataclasses.fields(DriverParams)
               if not any(f.name.endswith(suffix) for suffix, _ in UNIT_SUFFIXES)}
    assert set(DriverParams.SYMBOL_UNITS) == without
    assert len(without) == 35          # Table 2: 5 masses, 15 stiffnesses, 15 dampings


def test_the_other_parameters_take_their_units_from_their_names():
    vehicle = field_units(VehicleParams)
    assert vehicle["body_mass_kg"] == "kg" and vehicle["body_pitch_inertia_kgm2"] == "kg m^2"
    assert vehicle["front_damper_extension_nspm"] == "N s/m"
    assert vehicle["gravity_mps2"] == "m/s^2" and vehicle["front_tyre_exponent"] == "-"
    run = field_units(RunOptions)
    assert run == {"duration_s": "s", "sample_rate_hz": "Hz", "unilateral_tyre": "-",
                   "seat_dof": "-", "head_gravity": "-", "window_start_s": "s",
                   "window_end_s": "s"}


@pytest.mark.parametrize("name", ["c1v", "c43", "cr", "seat_damping_nspm"])
def test_a_damping_may_be_zero(name):
    assert getattr(DriverParams(**{name: 0.0}), name) == 0.0


@pytest.mark.parametrize("name", ["m1", "k43", "kr", "head_lever_m", "seat_stiffness_npm"])
def test_every_other_driver_value_must_be_positive(name):
    with pytest.raises(ParameterError, match=f"^{name} = 0.0 is invalid"):
        DriverParams(**{name: 0.0})

"""The humps_msgs interfaces: the agreed fields, constants and units, and an
exact round trip through CDR serialization with run-sized arrays."""
import array
import importlib
import re
import zlib
from pathlib import Path

import numpy as np
import pytest

N = 16001  # samples of a run: 8 s at 2 kHz, both ends included

HEADER = 'std_msgs/Header'
DESIGN = 'humps_msgs/HumpDesign'
REQUEST = 'humps_msgs/RunRequest'
PER_SPEED = 'sequence<humps_msgs/PerSpeedMetrics>'
F64S = 'sequence<double>'
TAIL = {'success': 'boolean', 'error_msg': 'string'}

# The contract with the nodes: names and types of every field, in order.
FIELDS = {
    'msg/HumpDesign': dict(shape='uint8', length_m='double', height_m='double', ramp_ratio='double'),
    'msg/RunRequest': dict(
        header=HEADER, run_id='uint64', design=DESIGN, speed_mps='double', duration_s='double',
        sample_rate_hz='double', unilateral_tyre='boolean', seat_dof='boolean',
        window_start_s='double', window_end_s='double', vehicle_name='string',
        road_class='string', road_seed='uint32'),
    'msg/RoadExcitation': dict(
        header=HEADER, run_id='uint64', request=REQUEST, wheelbase_m='double', sample_period_s='double',
        samples='uint32', front_first_index='uint32', front_displacement_m=F64S,
        front_velocity_mps=F64S, rear_first_index='uint32', rear_displacement_m=F64S,
        rear_velocity_mps=F64S, **TAIL),
    'msg/VehicleResponse': dict(
        header=HEADER, run_id='uint64', request=REQUEST, sample_period_s='double',
        body_heave_m=F64S, body_heave_velocity_mps=F64S, body_pitch_rad=F64S,
        body_pitch_rate_radps=F64S, body_vertical_acceleration_mps2=F64S,
        min_tyre_force_n='double', lift_off='boolean', **TAIL),
    'msg/VehicleSeries': dict(
        header=HEADER, run_id='uint64', request=REQUEST, sample_period_s='double',
        body_heave_m=F64S, body_heave_velocity_mps=F64S, body_heave_acceleration_mps2=F64S,
        body_pitch_rad=F64S, body_pitch_rate_radps=F64S, body_pitch_acceleration_radps2=F64S,
        front_tyre_force_n=F64S, rear_tyre_force_n=F64S, min_tyre_force_n='double',
        lift_off='boolean', **TAIL),
    'msg/DriverResponse': dict(
        header=HEADER, run_id='uint64', request=REQUEST, sample_period_s='double',
        head_vertical_acceleration_mps2=F64S, head_horizontal_acceleration_mps2=F64S,
        head_absolute_horizontal_acceleration_mps2=F64S, seat_vertical_acceleration_mps2=F64S,
        body_vertical_acceleration_mps2=F64S, min_tyre_force_n='double', lift_off='boolean', **TAIL),
    'msg/ComfortMetrics': dict(
        header=HEADER, run_id='uint64', source='uint8', design=DESIGN, speed_mps='double',
        vehicle_name='string', road_class='string', road_seed='uint32', window_start_s='double', window_end_s='double', samples='uint32',
        rms_az_head_mps2='double', rms_ax_head_mps2='double', peak_az_head_mps2='double',
        peak_ax_head_mps2='double', rms_az_body_mps2='double', rms_az_seat_mps2='double',
        min_tyre_force_n='double', lift_off='boolean',
        iso_awz_wk_mps2='double', iso_awx_wd_mps2='double', iso_awy_wd_mps2='double',
        iso_vtv_mps2='double', iso_vdv_z_mps175='double', iso_crest_factor_z='double',
        iso_mtvv_z_mps2='double', iso_band_high_hz='double', iso_comfort_reaction='string',
        bad_nan='uint32', bad_stamp='uint32', bad_backwards='uint32', bad_gap='uint32', **TAIL),
    'msg/PerSpeedMetrics': dict(
        speed_mps='double', rms_az_head_mps2='double', rms_ax_head_mps2='double',
        peak_az_head_mps2='double', rms_az_body_mps2='double', min_tyre_force_n='double',
        lift_off='boolean', run_id='uint64', iso_awz_wk_mps2='double',
        iso_vdv_z_mps175='double', vehicle_name='string'),
    'msg/HumpCrossing': dict(
        header='std_msgs/Header', stream_id='uint32', index='uint32', kind='uint8',
        start='builtin_interfaces/Time', end='builtin_interfaces/Time', speed_mps='double',
        speed_source='string', latitude_deg='double', longitude_deg='double',
        awz_wk_mps2='double', vdv_z_mps175='double', mtvv_z_mps2='double', peak_mps2='double',
        comfort_class='string', band_high_hz='double', window_start_s='double',
        window_end_s='double', confidence='double'),
    'msg/RecorderProgress': dict(
        stamp='builtin_interfaces/Time', last_metrics_stamp='builtin_interfaces/Time',
        metrics_taken='uint64', messages_taken='uint64'),
    'srv/EvaluateDesign.Request': dict(design=DESIGN, speeds_mps=F64S, timeout_s='double',
                                       vehicle_name='string', road_class='string',
                                       road_seed='uint32'),
    'srv/EvaluateDesign.Response': dict(
        success='boolean', error_code='uint16', error_msg='string', per_speed=PER_SPEED,
        objective_mps2='double', mean_rms_az_mps2='double', mean_rms_ax_mps2='double'),
    'action/OptimiseHump.Goal': dict(
        shape='uint8', length_min_m='double', length_max_m='double', height_m='double',
        optimise_height='boolean', height_min_m='double', height_max_m='double',
        ramp_ratio='double', optimise_ramp_ratio='boolean', ramp_ratio_min='double',
        ramp_ratio_max='double', speeds_mps=F64S, algorithm='string', population='uint32',
        generations='uint32', sweep_points='uint32', seed='int64', objective='string',
        metric='string', speed_limit_mps='double', tolerance_band_mps='double',
        comfort_threshold='double', discomfort_threshold='double', comfort_weight='double',
        discomfort_weight='double', baseline_length_m='double', vehicle_name='string',
        road_class='string', road_seed='uint32', fleet_vehicles='sequence<string>',
        fleet_roles='sequence<string>', fleet_comfort_thresholds=F64S),
    'action/OptimiseHump.Result': dict(
        success='boolean', error_code='uint16', error_msg='string', best_design=DESIGN,
        best_objective_mps2='double', baseline_design=DESIGN, baseline_objective_mps2='double',
        best_per_speed=PER_SPEED, baseline_per_speed=PER_SPEED, evaluations='uint32',
        runs='uint32', retries='uint32', feasible='boolean', constraint_violation='double',
        objective_note='string', on_bound='boolean', bound_note='string',
        evaluated_lengths_m=F64S, evaluated_objectives_mps2=F64S, evaluated_heights_m=F64S,
        evaluated_ramp_ratios=F64S, evaluated_mean_az_mps2=F64S, evaluated_mean_ax_mps2=F64S,
        pareto_az_mps2=F64S, pareto_ax_mps2=F64S, pareto_lengths_m=F64S, pareto_heights_m=F64S,
        pareto_objective1=F64S, pareto_objective2=F64S, goals_met='boolean',
        binding_constraint='string', vehicle_name='string', road_class='string',
        fleet_vehicles='sequence<string>', fleet_roles='sequence<string>',
        fleet_evaluated_by='sequence<string>', fleet_comfort_thresholds=F64S,
        fleet_uncomfortable_from_mps=F64S, fleet_goal_met='sequence<boolean>',
        fleet_margin=F64S, fleet_binding='sequence<string>',
        fleet_comfortable_vehicle='sequence<uint32>', fleet_comfortable_from_mps=F64S,
        fleet_comfortable_to_mps=F64S, fleet_per_speed=PER_SPEED),
    'action/OptimiseHump.Feedback': dict(
        generation='uint32', generations_total='uint32', evaluations='uint32',
        best_length_m='double', best_objective_mps2='double', runs_in_flight='uint32',
        retries='uint32'),
}

CONSTANTS = {
    'msg/HumpDesign': dict(CIRCULAR=0, SINUSOIDAL=1, HALF_SINE=2, TRAPEZOIDAL=3),
    'msg/ComfortMetrics': dict(SOURCE_SIMULATION=0, SOURCE_IMU=1),
    'msg/HumpCrossing': dict(KIND_RAISED_CROSSING=0, KIND_POTHOLE=1, KIND_OTHER=2),
    'srv/EvaluateDesign.Response': dict(NONE=0, INVALID_DESIGN=1, INVALID_SPEEDS=2,
                                        PIPELINE_TIMEOUT=3, RUN_FAILED=4),
    'action/OptimiseHump.Result': dict(NONE=0, INVALID_DESIGN=1, INVALID_SPEEDS=2,
                                       PIPELINE_TIMEOUT=3, RUN_FAILED=4, CANCELLED=5,
                                       INVALID_SETTINGS=6, INFEASIBLE=7),
}

INT_RANGES = {'uint8': (0, 2**8 - 1), 'uint16': (0, 2**16 - 1), 'uint32': (0, 2**32 - 1),
              'uint64': (0, 2**64 - 1), 'int8': (-2**7, 2**7 - 1), 'int16': (-2**15, 2**15 - 1),
              'int32': (-2**31, 2**31 - 1), 'int64': (-2**63, 2**63 - 1)}


# rosidl keeps integer sequences in array.array of these type codes.
ARRAY_CODES = {'uint8': 'B', 'uint16': 'H', 'uint32': 'I', 'uint64': 'Q', 'int8': 'b',
               'int16': 'h', 'int32': 'i', 'int64': 'q'}


def type_of(key):
    """'msg/HumpDesign' -> humps_msgs.msg.HumpDesign; 'srv/X.Request' -> X.Request."""
    kind, name = key.split('/')
    parts = name.split('.')
    obj = getattr(importlib.import_module(f'humps_msgs.{kind}'), parts[0])
    for p in parts[1:]:
        obj = getattr(obj, p)
    return obj


def message_class(namespaced):
    pkg, name = namespaced.split('/')
    return getattr(importlib.import_module(f'{pkg}.msg'), name)


def value_for(typ, rng):
    """A non-default value of a rosidl field type (arrays of N float64)."""
    if typ == F64S:
        out = array.array('d')
        out.frombytes(rng.standard_normal(N).tobytes())
        return out
    if typ.startswith('sequence<'):
        inner = typ[len('sequence<'):-1]
        if inner in ('string', 'boolean') or inner in INT_RANGES:
            values = [value_for(inner, rng) for _ in range(3)]
            return array.array(ARRAY_CODES[inner], values) if inner in ARRAY_CODES else values
        if '/' not in inner:
            raise AssertionError(f'unexpected sequence type {typ}: extend the test')
        return [fill(message_class(inner)(), rng) for _ in range(3)]
    if typ in ('double', 'float'):
        return float(rng.standard_normal() * 1e3)
    if typ in INT_RANGES:
        lo, hi = INT_RANGES[typ]
        return [lo, hi, (lo + hi) // 2 + 1][int(rng.integers(3))]
    if typ == 'boolean':
        return True
    if typ == 'string':
        return f'text ünïcødé {rng.integers(1 << 30)}'
    if '/' in typ:
        return fill(message_class(typ)(), rng)
    raise AssertionError(f'unexpected field type {typ}: extend the test')


def fill(msg, rng):
    for name, typ in msg.get_fields_and_field_types().items():
        setattr(msg, name, value_for(typ, rng))
    return msg


def float_sequences(msg, prefix=''):
    """(path, value) of every float64[] field, nested ones included."""
    for name, typ in msg.get_fields_and_field_types().items():
        value = getattr(msg, name)
        if typ == F64S:
            yield prefix + name, value
        elif typ.startswith('sequence<') and '/' in typ:
            for i, item in enumerate(value):
                yield from float_sequences(item, f'{prefix}{name}[{i}].')
        elif '/' in typ:
            yield from float_sequences(value, prefix + name + '.')


def assert_equal(a, b, path='msg'):
    """Field-by-field equality with a readable path on failure."""
    assert type(a) is type(b), path
    if hasattr(a, 'get_fields_and_field_types'):
        for name in a.get_fields_and_field_types():
            assert_equal(getattr(a, name), getattr(b, name), f'{path}.{name}')
    elif isinstance(a, (list, array.array)):
        assert len(a) == len(b), path
        if isinstance(a, array.array):
            assert a.typecode == b.typecode, path
            assert np.array_equal(np.frombuffer(a, a.typecode), np.frombuffer(b, b.typecode)), path
        else:
            for i, (x, y) in enumerate(zip(a, b)):
                assert_equal(x, y, f'{path}[{i}]')
    else:
        assert a == b, path


@pytest.mark.parametrize('key', FIELDS)
def test_fields_are_the_agreed_ones(key):
    assert type_of(key).get_fields_and_field_types() == FIELDS[key]


@pytest.mark.parametrize('key', CONSTANTS)
def test_constants(key):
    cls = type_of(key)
    assert {name: getattr(cls, name) for name in CONSTANTS[key]} == CONSTANTS[key]


@pytest.mark.parametrize('key', FIELDS)
def test_serialization_round_trip_with_run_sized_arrays(key):
    from rclpy.serialization import deserialize_message, serialize_message
    cls = type_of(key)
    msg = fill(cls(), np.random.default_rng(zlib.crc32(key.encode())))
    arrays = list(float_sequences(msg))
    assert all(len(v) == N for _, v in arrays)
    data = serialize_message(msg)
    if arrays:
        assert len(data) > 8 * N * len(arrays)
    back = deserialize_message(data, cls)
    assert_equal(msg, back)
    assert back == msg


def interface_files():
    root = Path(__file__).resolve().parents[2] / 'humps_msgs'
    return sorted(p for sub in ('msg', 'srv', 'action') for p in (root / sub).iterdir())


def test_every_interface_is_built():
    built = {f'{p.parent.name}/{p.stem}' for p in interface_files()}
    assert built == {k.split('.')[0] for k in FIELDS}


@pytest.mark.parametrize('path', interface_files(), ids=lambda p: f'{p.parent.name}/{p.name}')
def test_interface_file_documents_itself_and_every_unit(path):
    lines = path.read_text(encoding='utf-8').splitlines()
    assert lines[0].startswith(f'# {path.stem}: '), 'the file starts with a header comment naming it'
    unit = re.compile(r'^\s*[A-Za-z_][\w/]*(\[\])?\s+\w+(\s*=\s*\S+)?\s+#.*\[[^\]]+\]\s*$')
    for number, line in enumerate(lines, 1):
        code = line.split('#', 1)[0].strip()
        if not code or code == '---':
            continue
        assert unit.match(line), f'{path.name}:{number}: field without a trailing "# ... [unit]": {line}'

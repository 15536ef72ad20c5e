"""EvaluateDesign (service) and OptimiseHump (action) across processes."""
import json
import math
from pathlib import Path

HELPERS = Path(__file__).resolve().parent / 'helpers'


def test_evaluate_design_service_answers_another_process(ros_process):
    service = '/humps_test/evaluate_design'
    server = ros_process(HELPERS / 'evaluate_server.py', service)
    server.expect(r'^READY$', timeout=20)
    client = ros_process(HELPERS / 'evaluate_client.py', service, '30')
    results = [json.loads(client.expect(rf'^RESULT {i} (.*)$', timeout=30).group(1)) for i in range(3)]
    assert client.wait(10) == 0, client.output()

    two, default, invalid = results
    # Valid design at two speeds: the server's formula h * v / L per speed.
    assert two['success'] and two['error_code'] == 0 and two['error_msg'] == ''
    assert [p['speed_mps'] for p in two['per_speed']] == [5.0, 10.0]
    assert [p['rms_az_head_mps2'] for p in two['per_speed']] == [0.08 * 5 / 4, 0.08 * 10 / 4]
    assert [p['run_id'] for p in two['per_speed']] == [1, 2]
    assert math.isclose(two['objective_mps2'], 1.5 * (0.1 + 0.2) / 2)
    # No speeds: 10..60 km/h in steps of 5.
    assert [round(p['speed_mps'] * 3.6, 9) for p in default['per_speed']] == list(range(10, 61, 5))
    # Invalid design: the error code from the srv's constants, and a reason.
    assert not invalid['success'] and invalid['error_code'] == 1
    assert 'length_m' in invalid['error_msg'] and invalid['per_speed'] == []


def test_optimise_hump_action_feedback_and_cancel(ros_process):
    action = '/humps_test/optimise_hump'
    server = ros_process(HELPERS / 'optimise_server.py', action, '0.1')
    server.expect(r'^READY$', timeout=20)
    client = ros_process(HELPERS / 'optimise_client.py', action, '30')
    complete = json.loads(client.expect(r'^RESULT complete (.*)$', timeout=30).group(1))
    cancel = json.loads(client.expect(r'^RESULT cancel (.*)$', timeout=30).group(1))
    succeeded, canceled = map(int, client.expect(r'^STATUS_SUCCEEDED (\d+) STATUS_CANCELED (\d+)$').groups())
    assert client.wait(10) == 0, client.output()

    assert complete['accepted'] and complete['status'] == succeeded
    assert complete['feedback_generations'] == [1, 2, 3]
    assert complete['feedback_total'] == [3, 3, 3]
    assert complete['success'] and complete['error_code'] == 0 and complete['evaluated'] == 3

    assert cancel['accepted'] and cancel['status'] == canceled
    assert cancel['cancel_goals_canceling'] == 1
    assert not cancel['success'] and cancel['error_code'] == 5  # OptimiseHump.Result.CANCELLED
    # Cancelled between generations, long before the 1000 asked for.
    assert 2 <= cancel['evaluated'] < 20, cancel
    assert cancel['feedback_generations'][:2] == [1, 2]

"""A run-sized DriverResponse crosses DDS between two processes intact."""
import importlib.util
import json
from pathlib import Path

HELPERS = Path(__file__).resolve().parent / 'helpers'


def load_payload():
    spec = importlib.util.spec_from_file_location('foundation_payload', HELPERS / 'payload.py')
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_driver_response_crosses_processes_intact(ros_process):
    payload = load_payload()
    topic = '/humps_test/driver_response'
    run_id = 4242
    sub = ros_process(HELPERS / 'driver_sub.py', topic, '30')
    sub.expect(r'^READY$', timeout=20)
    pub = ros_process(HELPERS / 'driver_pub.py', topic, str(run_id), '30')
    pub.expect(r'^MATCHED$', timeout=20)
    got = json.loads(sub.expect(r'^RESULT (.*)$', timeout=30).group(1))
    pub.expect(r'^ACKED$', timeout=20)
    assert sub.wait(10) == 0, sub.output()
    assert pub.wait(10) == 0, pub.output()

    expected = payload.driver_summary(payload.driver_response(run_id))
    for name in payload.DRIVER_ARRAYS:
        assert got[name]['len'] == payload.RUN_SAMPLES, name
    assert got == json.loads(json.dumps(expected))

"""Call an EvaluateDesign service three times and print each response.

Usage: evaluate_client.py SERVICE [TIMEOUT_S]
Requests: 1. a valid design at two speeds; 2. the same with no speeds (the
server's default list); 3. an invalid design (length 0). Prints
RESULT <i> {json} per response, then exits 0; exits 1 on timeout.
"""
import json
import sys
import time

import rclpy
from rclpy.executors import ExternalShutdownException

from humps_msgs.msg import HumpDesign
from humps_msgs.srv import EvaluateDesign


def as_dict(resp):
    return {
        'success': resp.success, 'error_code': resp.error_code, 'error_msg': resp.error_msg,
        'objective_mps2': resp.objective_mps2, 'mean_rms_az_mps2': resp.mean_rms_az_mps2,
        'mean_rms_ax_mps2': resp.mean_rms_ax_mps2,
        'per_speed': [{'speed_mps': p.speed_mps, 'rms_az_head_mps2': p.rms_az_head_mps2,
                       'rms_ax_head_mps2': p.rms_ax_head_mps2, 'run_id': p.run_id}
                      for p in resp.per_speed],
    }


def main():
    service = sys.argv[1]
    timeout = float(sys.argv[2]) if len(sys.argv) > 2 else 20.0
    rclpy.init()
    node = rclpy.create_node('evaluate_client')
    try:
        client = node.create_client(EvaluateDesign, service)
        if not client.wait_for_service(timeout_sec=timeout):
            print('TIMEOUT waiting for the service', flush=True)
            return 1
        design = HumpDesign(shape=HumpDesign.CIRCULAR, length_m=4.0, height_m=0.08)
        requests = [
            EvaluateDesign.Request(design=design, speeds_mps=[5.0, 10.0], timeout_s=5.0),
            EvaluateDesign.Request(design=design),
            EvaluateDesign.Request(design=HumpDesign(shape=HumpDesign.CIRCULAR, length_m=0.0, height_m=0.08)),
        ]
        for i, req in enumerate(requests):
            future = client.call_async(req)
            deadline = time.monotonic() + timeout
            resend = time.monotonic() + 5.0
            while not future.done() and time.monotonic() < deadline:
                rclpy.spin_once(node, timeout_sec=0.1)
                # A reply to a client whose reader the server has not matched
                # yet is lost (a known DDS service race under load): ask again.
                if not future.done() and time.monotonic() > resend:
                    future = client.call_async(req)
                    resend = time.monotonic() + 5.0
            if not future.done():
                print(f'TIMEOUT waiting for response {i}', flush=True)
                return 1
            print(f'RESULT {i} ' + json.dumps(as_dict(future.result())), flush=True)
        return 0
    except (KeyboardInterrupt, ExternalShutdownException):
        return 1
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    sys.exit(main())

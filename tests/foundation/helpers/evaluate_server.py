"""A stand-in EvaluateDesign server: checks the request, answers with
figures computed by a simple closed formula (no physics), so that a client
in another process can verify the exchange.

Usage: evaluate_server.py SERVICE
Prints READY once the service exists; serves until SIGINT/SIGTERM.
Formula per speed v of design (L, h): rms_az = h * v / L, rms_ax = rms_az / 2,
run_id = index + 1; objective = mean rms_az + mean rms_ax.
"""
import math
import sys

import rclpy
from rclpy.executors import ExternalShutdownException

from humps_msgs.msg import PerSpeedMetrics
from humps_msgs.srv import EvaluateDesign

DEFAULT_SPEEDS_KMH = range(10, 61, 5)


def evaluate(request, response):
    speeds = list(request.speeds_mps) or [k / 3.6 for k in DEFAULT_SPEEDS_KMH]
    d = request.design
    if not (d.length_m > 0 and d.height_m > 0):
        response.success = False
        response.error_code = EvaluateDesign.Response.INVALID_DESIGN
        response.error_msg = f'length_m and height_m must be > 0 (got {d.length_m}, {d.height_m})'
        return response
    if not all(math.isfinite(v) and v > 0 for v in speeds):
        response.success = False
        response.error_code = EvaluateDesign.Response.INVALID_SPEEDS
        response.error_msg = 'every speed must be finite and > 0'
        return response
    for i, v in enumerate(speeds):
        az = d.height_m * v / d.length_m
        response.per_speed.append(PerSpeedMetrics(
            speed_mps=v, rms_az_head_mps2=az, rms_ax_head_mps2=az / 2, peak_az_head_mps2=3 * az,
            rms_az_body_mps2=1.5 * az, min_tyre_force_n=3000.0 - v, lift_off=False, run_id=i + 1))
    response.mean_rms_az_mps2 = sum(p.rms_az_head_mps2 for p in response.per_speed) / len(speeds)
    response.mean_rms_ax_mps2 = sum(p.rms_ax_head_mps2 for p in response.per_speed) / len(speeds)
    response.objective_mps2 = response.mean_rms_az_mps2 + response.mean_rms_ax_mps2
    response.success = True
    response.error_code = EvaluateDesign.Response.NONE
    return response


def main():
    rclpy.init()
    node = rclpy.create_node('evaluate_server')
    try:
        node.create_service(EvaluateDesign, sys.argv[1], evaluate)
        print('READY', flush=True)
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())

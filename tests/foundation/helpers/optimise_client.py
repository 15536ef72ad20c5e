"""Send two OptimiseHump goals and print what happened.

Usage: optimise_client.py ACTION [TIMEOUT_S]
Goal "complete": 3 generations, awaited to the end. Goal "cancel": 1000
generations, cancelled after the second feedback. Prints, per goal,
RESULT <name> {json} (status, feedback generations seen, result fields);
exits 0, or 1 on a timeout.
"""
import json
import sys
import time

import rclpy
from action_msgs.msg import GoalStatus
from rclpy.action import ActionClient
from rclpy.executors import ExternalShutdownException

from humps_msgs.action import OptimiseHump
from humps_msgs.msg import HumpDesign


class Timeout(Exception):
    pass


def spin_until(node, done, timeout):
    deadline = time.monotonic() + timeout
    while not done():
        if time.monotonic() > deadline:
            raise Timeout()
        rclpy.spin_once(node, timeout_sec=0.05)


def run_goal(node, client, generations, cancel_after, timeout):
    feedback = []
    goal = OptimiseHump.Goal(shape=HumpDesign.CIRCULAR, height_m=0.08, algorithm='ga',
                             population=4, generations=generations, seed=7, objective='paper',
                             speeds_mps=[k / 3.6 for k in range(10, 61, 5)])
    send = client.send_goal_async(goal, feedback_callback=lambda fb: feedback.append(fb.feedback))
    spin_until(node, send.done, timeout)
    handle = send.result()
    if not handle.accepted:
        return {'accepted': False}
    cancel_response = None
    if cancel_after is not None:
        spin_until(node, lambda: len(feedback) >= cancel_after, timeout)
        cancel = handle.cancel_goal_async()
        spin_until(node, cancel.done, timeout)
        cancel_response = [str(g.goal_id.uuid.tolist()) for g in cancel.result().goals_canceling]
    result_future = handle.get_result_async()
    spin_until(node, result_future.done, timeout)
    res = result_future.result()
    r = res.result
    return {
        'accepted': True, 'status': res.status,
        'feedback_generations': [f.generation for f in feedback],
        'feedback_total': [f.generations_total for f in feedback],
        'cancel_goals_canceling': None if cancel_response is None else len(cancel_response),
        'success': r.success, 'error_code': r.error_code, 'error_msg': r.error_msg,
        'best_length_m': r.best_design.length_m, 'best_objective_mps2': r.best_objective_mps2,
        'evaluated': len(r.evaluated_lengths_m),
    }


def main():
    name = sys.argv[1]
    timeout = float(sys.argv[2]) if len(sys.argv) > 2 else 20.0
    rclpy.init()
    node = rclpy.create_node('optimise_client')
    try:
        client = ActionClient(node, OptimiseHump, name)
        if not client.wait_for_server(timeout_sec=timeout):
            print('TIMEOUT waiting for the action server', flush=True)
            return 1
        out = run_goal(node, client, generations=3, cancel_after=None, timeout=timeout)
        print('RESULT complete ' + json.dumps(out), flush=True)
        out = run_goal(node, client, generations=1000, cancel_after=2, timeout=timeout)
        print('RESULT cancel ' + json.dumps(out), flush=True)
        print('STATUS_SUCCEEDED %d STATUS_CANCELED %d' % (GoalStatus.STATUS_SUCCEEDED, GoalStatus.STATUS_CANCELED),
              flush=True)
        return 0
    except Timeout:
        print('TIMEOUT', flush=True)
        return 1
    except (KeyboardInterrupt, ExternalShutdownException):
        return 1
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    sys.exit(main())

"""A stand-in OptimiseHump action server: runs the requested number of
"generations" (each one a short wait standing in for the pipeline's work),
sends feedback after each, and honours a cancel between generations.

Usage: optimise_server.py ACTION [GENERATION_PERIOD_S]
Prints READY once the action server exists; serves until SIGINT/SIGTERM.
The stand-in objective of generation g is 1 / (1 + g); the best length
walks from length_min_m towards length_max_m.
"""
import sys
import threading

import rclpy
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor

from humps_msgs.action import OptimiseHump
from humps_msgs.msg import HumpDesign


class StandInOptimiser:
    def __init__(self, node, name, period):
        self.node = node
        self.period = period
        self.server = ActionServer(
            node, OptimiseHump, name, execute_callback=self.execute,
            goal_callback=self.on_goal, cancel_callback=lambda _goal: CancelResponse.ACCEPT,
            callback_group=ReentrantCallbackGroup())

    def on_goal(self, goal):
        ok = goal.generations > 0 and goal.algorithm in ('ga', 'de', 'sweep', 'nsga2')
        return GoalResponse.ACCEPT if ok else GoalResponse.REJECT

    def execute(self, goal_handle):
        goal = goal_handle.request
        lo, hi = (goal.length_min_m, goal.length_max_m) if (goal.length_min_m or goal.length_max_m) else (3.0, 4.5)
        result = OptimiseHump.Result()
        feedback = OptimiseHump.Feedback(generations_total=goal.generations)
        best_length, best_obj = lo, float('inf')
        pause = threading.Event()  # never set: wait() stands in for a generation's work
        for g in range(1, goal.generations + 1):
            if goal_handle.is_cancel_requested:
                break
            pause.wait(self.period)
            best_length = lo + (hi - lo) * g / (g + 1)
            best_obj = 1.0 / (1.0 + g)
            result.evaluated_lengths_m.append(best_length)
            result.evaluated_objectives_mps2.append(best_obj)
            feedback.generation = g
            feedback.evaluations = g * max(goal.population, 1)
            feedback.best_length_m = best_length
            feedback.best_objective_mps2 = best_obj
            goal_handle.publish_feedback(feedback)
        result.best_design = HumpDesign(shape=goal.shape, length_m=best_length, height_m=goal.height_m)
        result.best_objective_mps2 = best_obj
        result.evaluations = len(result.evaluated_lengths_m) * max(goal.population, 1)
        if goal_handle.is_cancel_requested:
            result.success = False
            result.error_code = OptimiseHump.Result.CANCELLED
            result.error_msg = f'cancelled after {len(result.evaluated_lengths_m)} generations'
            goal_handle.canceled()
        else:
            result.success = True
            result.error_code = OptimiseHump.Result.NONE
            goal_handle.succeed()
        return result


def main():
    name = sys.argv[1]
    period = float(sys.argv[2]) if len(sys.argv) > 2 else 0.1
    rclpy.init()
    node = rclpy.create_node('optimise_server')
    executor = MultiThreadedExecutor(num_threads=2)
    try:
        StandInOptimiser(node, name, period)
        executor.add_node(node)
        print('READY', flush=True)
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())

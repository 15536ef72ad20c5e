#!/usr/bin/env python3
"""Benchmark: the scene node's cost to a pipeline nobody watches, in runs per second.

Starts ros_ws/launch.sh (no recorder, no optimiser, no scene node) and sends batches
of paper-sized runs (run.yaml: 8 s at 2 kHz) from this process, all at once, timing
each batch until its last metrics arrive: without the scene node, and with a scene
node started in the pipeline's namespace (as launch.sh --scene starts it) that
nobody subscribes to.  The cases alternate, --repeats times each; the medians are
printed, with the CPU time the scene node's process used during its batches.

    source ros_ws/env.sh; ROS_DOMAIN_ID=96 python tests/bench/bench_scene.py
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import threading
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
CONFIG = REPO / "ros_ws" / "config"


def wait(predicate, timeout_s, what):
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > deadline:
            sys.exit(f"bench_scene: timed out waiting for {what}")
        time.sleep(0.02)


def cpu_s(pid: int) -> float:
    """User + system CPU time of a process so far (s)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=48, help="runs per batch (default 48)")
    parser.add_argument("--repeats", type=int, default=3, help="batches per case (default 3)")
    args = parser.parse_args()

    import rclpy
    from rclpy.executors import MultiThreadedExecutor
    from rclpy.node import Node

    from humps_msgs.msg import RunRequest
    from humps_sim.core.params import HumpDesign
    from humps_sim.ros import conversions
    from humps_sim.ros.pipeline_client import PipelineClient

    namespace = f"/humps_bench_scene_{os.getpid()}"
    launch = subprocess.Popen([str(REPO / "ros_ws" / "launch.sh"), "--namespace", namespace,
                               "--no-record", "--without", "optimiser", "--no-scene"],
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    scene_node = None
    try:
        for line in launch.stdout:
            if "humps pipeline ready" in line:
                print(line.strip())
                break
        else:
            sys.exit("bench_scene: the pipeline did not start")
        rclpy.init()
        node = Node("bench_scene", namespace=namespace)
        executor = MultiThreadedExecutor(num_threads=2)
        executor.add_node(node)
        threading.Thread(target=executor.spin, daemon=True).start()
        client = PipelineClient(node)
        wait(client.connected, 60, "the pipeline")

        def batch(runs):
            started = time.monotonic()
            pending = [client.submit(RunRequest(
                design=conversions.design_to_msg(HumpDesign("half_sine", 3.0 + 0.02 * i)),
                speed_mps=(20 + i % 40) / 3.6)) for i in range(runs)]
            wait(lambda: all(p.done.is_set() for p in pending), 600, "a batch")
            return runs / (time.monotonic() - started)

        def scene_up():
            return bool(node.get_publishers_info_by_topic(f"{namespace}/scene"))

        def start_scene():
            proc = subprocess.Popen(
                ["scene_node", "--ros-args", "-r", f"__ns:={namespace}", "-r", "__node:=scene",
                 "--params-file", str(CONFIG / "vehicle.yaml"),
                 "--params-file", str(CONFIG / "driver.yaml"),
                 "--params-file", str(CONFIG / "run.yaml")],
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            wait(scene_up, 60, "the scene node")
            time.sleep(1.0)                      # its start-up's CPU is not the batch's
            return proc

        def stop_scene(proc):
            proc.terminate()
            proc.wait(20)
            wait(lambda: not scene_up(), 60, "the scene node to leave the graph")

        batch(8)  # warm-up
        without, with_scene, scene_cpu = [], [], []
        for _ in range(args.repeats):
            without.append(batch(args.runs))
            scene_node = start_scene()
            cpu0, t0 = cpu_s(scene_node.pid), time.monotonic()
            with_scene.append(batch(args.runs))
            scene_cpu.append((cpu_s(scene_node.pid) - cpu0) / (time.monotonic() - t0))
            stop_scene(scene_node)
            scene_node = None
        print(f"{args.runs} paper-sized runs a batch, {args.repeats} batches per case, "
              "median (all) runs per second:")
        print(f"  {'without the scene node':40s} {statistics.median(without):6.2f}  "
              f"({', '.join(f'{r:.2f}' for r in without)})")
        print(f"  {'with the scene node, nobody subscribed':40s} "
              f"{statistics.median(with_scene):6.2f}  "
              f"({', '.join(f'{r:.2f}' for r in with_scene)})")
        print(f"  the scene node's CPU during its batches: "
              f"{100 * statistics.median(scene_cpu):.2f} % of a core (median; "
              f"{', '.join(f'{100 * c:.2f}' for c in scene_cpu)})")
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    finally:
        if scene_node is not None and scene_node.poll() is None:
            scene_node.kill()
        launch.terminate()
        launch.wait(60)
    return 0


if __name__ == "__main__":
    sys.exit(main())

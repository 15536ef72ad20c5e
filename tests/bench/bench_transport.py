#!/usr/bin/env python3
"""Benchmark: what one run's messages cost to move between two node processes, in one run.

The pipeline moves three run-sized messages per run (the road excitation,
4 x (2 n - 1) float64; the vehicle response, 8 x n; the driver response,
5 x n; n = 16001 for the paper's 8 s at 0.5 ms).  This starts a subscriber
process and a publisher process per message type, on the project's QoS
(``qos.PIPELINE``) and Fast DDS profile, publishes ``--messages`` of them
at a steady pace (one every ``--period-ms``, so that no queue builds up),
and prints the CPU time each side spent per message: building and
publishing it, taking and deserialising it in a callback of a
single-threaded executor (what a stage node does before and after its own
computation), and the same for a small message (a run request, no arrays),
what any message costs.  Against it, the core's time per run on one thread, measured
in the same run: the transport's floor for the pipeline, compared with the
computation it carries.

    source ros_ws/env.sh; python tests/bench/bench_transport.py [--messages 300]
        [--executor single|events]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from processes import cpu_seconds  # noqa: E402

SAMPLES = 16001     # the paper's run: 8 s at 0.5 ms
# Message type -> samples in each of its float64[] fields (the road is sampled at h / 2);
# the fields themselves are read from the type.
MESSAGES = {"RoadExcitation": 2 * SAMPLES - 1, "VehicleResponse": SAMPLES,
            "DriverResponse": SAMPLES,
            "RunRequest": 0}    # a small one (no arrays): what a message costs whatever its size
RUN_SIZED = ("RoadExcitation", "VehicleResponse", "DriverResponse")


def array_fields(message_type) -> list[str]:
    """The float64[] fields of a message type, as its generated code declares them."""
    return [name for name, kind in message_type.get_fields_and_field_types().items()
            if kind == "sequence<double>"]


def role_main(role: str, type_name: str, topic: str, count: int, period_s: float,
              executor_name: str, runs_per_message: int) -> int:
    """One side of one message type: prints 'cpu_per_message_ms <x>' (and 'received <k>')."""
    import array

    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node

    import humps_msgs.msg as msgs
    from humps_sim.ros import qos

    message_type = getattr(msgs, type_name)
    fields, length = array_fields(message_type), MESSAGES[type_name] * runs_per_message
    rclpy.init(args=[])
    node = Node(f"bench_transport_{role}")
    try:
        if role == "pub":
            publisher = node.create_publisher(message_type, topic, qos.PIPELINE)
            deadline = time.monotonic() + 30
            while publisher.get_subscription_count() == 0:
                if time.monotonic() > deadline:
                    print("no subscriber matched within 30 s", file=sys.stderr)
                    return 1
                time.sleep(0.01)
            time.sleep(1.0)         # the other side's match settles too
            values = array.array("d", bytes(8 * length))
            start = cpu_seconds(os.getpid())
            for run_id in range(1, count + 1):
                msg = message_type(run_id=run_id)
                for name in fields:
                    setattr(msg, name, values)
                publisher.publish(msg)
                time.sleep(period_s)
            spent = cpu_seconds(os.getpid()) - start
            print(f"cpu_per_message_ms {spent / count * 1e3:.4f}", flush=True)
            time.sleep(2.0)         # the last ones are delivered before this side goes
        else:
            received = []
            started = {}

            def on_message(msg):
                if not received:
                    started["cpu"] = cpu_seconds(os.getpid())
                received.append(msg.run_id)

            node.create_subscription(message_type, topic, on_message, qos.PIPELINE)
            if executor_name == "events":
                from rclpy.experimental import EventsExecutor
                executor = EventsExecutor()
            else:
                executor = SingleThreadedExecutor()
            executor.add_node(node)
            deadline = time.monotonic() + 60 + count * period_s * 3
            while len(received) < count and time.monotonic() < deadline:
                executor.spin_once(timeout_sec=0.1)
            if len(received) < 2:
                print(f"received {len(received)}", flush=True)
                return 1
            spent = cpu_seconds(os.getpid()) - started["cpu"]
            print(f"received {len(received)}", flush=True)
            print(f"cpu_per_message_ms {spent / (len(received) - 1) * 1e3:.4f}", flush=True)
            # Before the context goes: an executor collected after it prints a traceback.
            executor.shutdown()
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def _value(output: str, key: str) -> float:
    for line in output.splitlines():
        if line.startswith(key + " "):
            return float(line.split()[1])
    raise RuntimeError(f"no {key!r} in {output!r}")


def measure(type_name: str, count: int, period_s: float, executor: str,
            runs_per_message: int) -> tuple[float, float, int]:
    """(publisher, subscriber) CPU ms per message and the messages received."""
    topic = f"/bench_transport_{os.getpid()}/{type_name.lower()}"
    common = [sys.executable, __file__, "--role"]
    tail = ["--type", type_name, "--topic", topic, "--messages", str(count),
            "--period-ms", str(period_s * 1e3), "--executor", executor,
            "--runs-per-message", str(runs_per_message)]
    sub = subprocess.Popen(common + ["sub"] + tail, stdout=subprocess.PIPE, text=True)
    pub = subprocess.Popen(common + ["pub"] + tail, stdout=subprocess.PIPE, text=True)
    pub_out, _ = pub.communicate(timeout=300)
    sub_out, _ = sub.communicate(timeout=300)
    if pub.returncode or sub.returncode:
        raise RuntimeError(f"{type_name}: publisher exit {pub.returncode}, subscriber exit "
                           f"{sub.returncode}: {pub_out!r} {sub_out!r}")
    return (_value(pub_out, "cpu_per_message_ms"), _value(sub_out, "cpu_per_message_ms"),
            int(_value(sub_out, "received")))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--messages", type=int, default=300, help="messages per type")
    parser.add_argument("--period-ms", type=float, default=5.0, help="pause between messages")
    parser.add_argument("--repeats", type=int, default=3, help="rounds over the three types")
    parser.add_argument("--executor", choices=("single", "events"), default="single",
                        help="the subscriber's executor: rclpy's single-threaded one (what the "
                             "stage nodes spin) or its experimental EventsExecutor")
    parser.add_argument("--runs-per-message", type=int, default=1,
                        help="runs each run-sized message carries (arrays K runs long)")
    parser.add_argument("--role", choices=("pub", "sub"), help=argparse.SUPPRESS)
    parser.add_argument("--type", choices=tuple(MESSAGES), help=argparse.SUPPRESS)
    parser.add_argument("--topic", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.messages < 2 or args.period_ms < 0 or args.repeats < 1:
        parser.error("--messages must be >= 2, --period-ms >= 0, --repeats >= 1")
    if not 1 <= args.runs_per_message <= 64:
        parser.error(f"--runs-per-message = {args.runs_per_message} is invalid: allowed 1..64")
    period_s = args.period_ms / 1e3
    if args.role:
        return role_main(args.role, args.type, args.topic, args.messages, period_s,
                         args.executor, args.runs_per_message)
    runs = args.runs_per_message
    # The same load per run whatever the batch: K runs' bytes every K periods.
    message_period_s = period_s * runs

    import numpy as np

    from humps_sim.core import chain
    from humps_sim.core.params import PAPER_SPEEDS_KMH, HumpDesign

    print(f"load average at start: {os.getloadavg()[0]:.2f} (2 cores)   {time.strftime('%H:%M')}")
    speeds = [v / 3.6 for v in PAPER_SPEEDS_KMH]
    designs = [HumpDesign("half_sine", length) for length in np.linspace(3.0, 4.5, 20)]
    chain.simulate_batch(designs[:2], speeds)
    results = {name: [] for name in MESSAGES}
    core = []
    for _ in range(args.repeats):
        for name in MESSAGES:
            results[name].append(measure(name, args.messages,
                                         message_period_s if name in RUN_SIZED else period_s,
                                         args.executor, runs if name in RUN_SIZED else 1))
        start = time.perf_counter()
        chain.simulate_batch(designs, speeds, workers=1)
        core.append((time.perf_counter() - start) / (len(designs) * len(speeds)))
    floor = 0.0
    print(f"{args.messages} messages per type, subscriber on the {args.executor} executor, "
          f"{runs} run(s) per run-sized message (one every {message_period_s * 1e3:g} ms; "
          f"requests one every {args.period_ms:g} ms); CPU per message, medians of "
          f"{args.repeats} rounds")
    import humps_msgs.msg as msgs

    for name, length in MESSAGES.items():
        fields = array_fields(getattr(msgs, name))
        batch = runs if name in RUN_SIZED else 1
        pub = statistics.median(r[0] for r in results[name])
        sub = statistics.median(r[1] for r in results[name])
        lost = [args.messages - r[2] for r in results[name]]
        megabytes = 8 * len(fields) * length * batch / 1e6
        if name in RUN_SIZED:
            floor += (pub + sub) / batch
        per_mb = f"{(pub + sub) / megabytes:.2f} ms per MB; " if megabytes else ""
        per_run = f", {(pub + sub) / batch:.2f} ms per run" if batch > 1 else ""
        print(f"  {name:16s} {megabytes:5.2f} MB: publisher {pub:.2f} ms, subscriber {sub:.2f} ms"
              f"{per_run} ({per_mb}not received: {max(lost)})")
    core_ms = statistics.median(core) * 1e3
    print(f"one run's three messages: {floor:.2f} ms of CPU; the core computes a run in "
          f"{core_ms:.2f} ms (1 thread, a population): transport alone {floor / core_ms:.1f}x "
          f"the computation it carries")
    # Two cores, every stage busy all the time, the request and the answer free:
    # the least wall time per run a pipeline moving these messages can take.
    print(f"so a pipeline on 2 cores takes at least ({floor:.2f} + {core_ms:.2f}) / 2 = "
          f"{(floor + core_ms) / 2:.2f} ms per run: {(floor + core_ms) / 2 / core_ms:.2f}x the "
          f"core on 1 thread, at best")
    print(f"load average at end: {os.getloadavg()[0]:.2f}   {time.strftime('%H:%M')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""What every pipeline node shares: parameters from the core's dataclasses,
readiness reporting for the launcher, and the process's main()."""

from __future__ import annotations

import contextlib
import dataclasses
import os
import re
import signal
import sys
import threading
import time
from pathlib import Path

import rclpy
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node

from humps_sim.core import compiled
from humps_sim.core.params import ParameterError, field_units

# ReadyReporter polls the graph this often at first, then, once a launcher
# would have given up, at the slow period.
FAST_CHECK_FOR_S = 10.0
SLOW_CHECK_PERIOD_S = 1.0
# A signal reaches a spinning executor as a wake-up (rclpy's signal guard
# condition) plus the context's shutdown, both from rclpy's signal thread; the
# executor stops only if it finds the context shut down when it wakes.  A
# clean-clone run once had the half-car node, spinning with nothing else to wait
# for (its readiness timer gone), ignore the launcher's SIGTERM for 10 s until
# it was killed: consistent with a wake-up consumed before the shutdown
# (suspected, not reproduced in 240 signalled nodes).  run_node's executor
# therefore also wakes every STOP_CHECK_PERIOD_S, which bounds such a miss to
# that long; an idle node pays one empty timer callback a second.
STOP_CHECK_PERIOD_S = 1.0


class DataclassParameters:
    """Declare one ROS parameter per field of a frozen core dataclass.

    Parameters are named ``<section>.<field>`` (the layout of the YAML files
    in ros_ws/config), declared with a descriptor giving the unit and the
    range (the unit from the core's ``field_units``), and validated on set by
    building the dataclass: a value the core would reject is refused with the
    core's message.  ``snapshot()`` returns
    the current, validated dataclass; a node takes one snapshot per run, so
    a change applies to the next run, never to one it is computing.

    The check is an on-set callback, the update a post-set one (as rclpy's
    demos do): a node's on-set callbacks are asked in turn and any of them
    may refuse the whole set (another section's, in an atomic set of
    several), so the state changes only once rclpy has accepted and stored
    the set.
    """

    def __init__(self, node: Node, section: str, cls, descriptions: dict | None = None):
        self._node = node
        self._section = section
        self._cls = cls
        self._lock = threading.Lock()
        defaults = cls()
        descriptions = descriptions or {}
        units = field_units(cls)
        for f in dataclasses.fields(cls):
            value = getattr(defaults, f.name)
            unit = units[f.name]
            text = descriptions.get(f.name, f.name.replace("_", " "))
            descriptor = ParameterDescriptor(description=f"{text} [{unit}]")
            if isinstance(value, bool):
                descriptor.type = ParameterType.PARAMETER_BOOL
            else:
                descriptor.type = ParameterType.PARAMETER_DOUBLE
                # The core checks strict bounds (> 0 etc.); the descriptor
                # shows tools the broad range.
                descriptor.floating_point_range = [FloatingPointRange(
                    from_value=-1e12 if f.name.endswith("_s") and "window" in f.name else 0.0,
                    to_value=1e12, step=0.0)]
            node.declare_parameter(f"{section}.{f.name}", value, descriptor)
        self._current = self._build({})
        node.add_on_set_parameters_callback(self._on_set)
        node.add_post_set_parameters_callback(self._after_set)

    def _build(self, overrides: dict):
        values = {}
        for f in dataclasses.fields(self._cls):
            name = f"{self._section}.{f.name}"
            values[f.name] = overrides.get(name, self._node.get_parameter(name).value)
        return self._cls(**values)

    def _mine(self, parameters) -> dict:
        return {p.name: p.value for p in parameters if p.name.startswith(self._section + ".")}

    def _on_set(self, parameters) -> SetParametersResult:
        """Refuse a set the core would refuse; change nothing (``_after_set`` does)."""
        mine = self._mine(parameters)
        if not mine:
            return SetParametersResult(successful=True)
        try:
            self._build(mine)
        except ParameterError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        except TypeError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _after_set(self, parameters) -> None:
        """The set was accepted and the node's parameters hold it: the new state."""
        mine = self._mine(parameters)
        if not mine:
            return
        candidate = self._build({})
        with self._lock:
            self._current = candidate
        self._node.get_logger().info(
            f"{self._section} parameters changed ({', '.join(sorted(mine))}); "
            "they apply from the next run")

    def snapshot(self):
        with self._lock:
            return self._current


def declare_vehicle_name(node: Node) -> str:
    """Declare the read-only ``vehicle_name`` parameter (vehicle.yaml) and return it.

    It names the node's ``vehicle.*`` parameter set: echoed in every run and
    compared with a request's vehicle_name (``conversions.check_vehicle_name``).
    """
    descriptor = ParameterDescriptor(
        description="name of the vehicle.* parameter set (ros_ws/launch.sh --vehicle) [-]",
        type=ParameterType.PARAMETER_STRING, read_only=True)
    return str(node.declare_parameter("vehicle_name", "paper", descriptor).value)


class ReadyReporter:
    """Tell the launcher when this node's pipeline links have matched.

    The launcher sets HUMPS_READY_DIR; the node writes ``<dir>/<name>`` once
    every listed publisher has a subscriber and every listed subscription a
    publisher, so the launcher's "ready" means no first message is lost.

    ``publishers`` feed a node of the pipeline (one internal subscriber
    each); ``outputs`` are publishers whose subscribers are clients that may
    come later.  When the launcher also starts the recorder it sets
    HUMPS_RECORDER=1, and then every publisher of either kind must also have
    matched the recorder's subscription (one subscriber more), so that the
    recording holds the first message too, except on the topics listed in
    HUMPS_RECORDER_EXCLUDE (the recorder leaves those out).  ``condition``, if given, is one
    more callable that must return True (the recorder waits on it for its
    expected topics).
    """

    def __init__(self, node: Node, publishers=(), subscriptions=(), period_s: float = 0.05,
                 outputs=(), condition=None):
        self._node = node
        self._publishers = list(publishers)
        self._outputs = list(outputs)
        self._subscriptions = list(subscriptions)
        self._condition = condition
        self._recorder = 1 if os.environ.get("HUMPS_RECORDER") == "1" else 0
        # Topics the launcher told the recorder to leave out (absolute names).
        self._not_recorded = {t for t in os.environ.get("HUMPS_RECORDER_EXCLUDE", "").split(",")
                              if t}
        directory = os.environ.get("HUMPS_READY_DIR")
        self._path = Path(directory) / node.get_name() if directory else None
        self.ready = False
        self._started = time.monotonic()
        self._timer = node.create_timer(period_s, self._check)

    def watch(self, subscription) -> None:
        """One more subscription that must have matched a publisher before the node is ready."""
        self._subscriptions.append(subscription)

    def watch_output(self, publisher) -> None:
        """One more output (subscribers may come later; the recorder's, if it records the
        topic, must have matched before the node is ready)."""
        self._outputs.append(publisher)

    def _recorded(self, publisher) -> int:
        """1 if the recorder subscribes to this publisher's topic, else 0."""
        return 0 if publisher.topic_name in self._not_recorded else self._recorder

    def _matched(self) -> bool:
        return (all(p.get_subscription_count() >= 1 + self._recorded(p) for p in self._publishers)
                and all(p.get_subscription_count() >= self._recorded(p) for p in self._outputs)
                and all(s.get_publisher_count() > 0 for s in self._subscriptions)
                and (self._condition is None or bool(self._condition())))

    def _check(self):
        if not self._matched():
            if (self._timer.timer_period_ns < SLOW_CHECK_PERIOD_S * 1e9
                    and time.monotonic() - self._started > FAST_CHECK_FOR_S):
                # Not started by launch.sh with its peers (a comfort node alone
                # for IMU data, say): polling the graph 20 times a second for
                # ever cost it 4 % of a core.  A launcher still waiting after
                # this long loses nothing to a check a second.
                self._node.destroy_timer(self._timer)
                self._timer = self._node.create_timer(SLOW_CHECK_PERIOD_S, self._check)
            return
        self.ready = True
        self._timer.cancel()
        self._node.destroy_timer(self._timer)
        if self._path is not None:
            self._path.write_text(f"{os.getpid()}\n")
        with_recorder = self._recorder and (self._publishers or self._outputs)
        self._node.get_logger().info(
            "ready: pipeline links matched" + (" (the recorder's too)" if with_recorder
                                               else ""))


def declare_count(node: Node, name: str, default: int, low: int, high: int,
                  description: str) -> int:
    """A read-only integer parameter in [low, high] [1]; its value.

    A value from a parameter file outside the range, or not an integer, is a
    ParameterError naming the parameter and the range (rclpy's own refusal
    is a traceback).
    """
    try:
        return node.declare_parameter(name, default, ParameterDescriptor(
            description=description,
            integer_range=[IntegerRange(from_value=low, to_value=high, step=1)],
            read_only=True)).value
    except (InvalidParameterValueException, InvalidParameterTypeException) as exc:
        # rclpy's exceptions carry the value in their text only.
        found = re.search(r"value \((.*)\) for parameter|to '(.*)' of type", str(exc))
        given = next((g for g in found.groups() if g is not None), "?") if found else "?"
        value = given
        for kind in (int, float):
            try:
                value = kind(given)
                break
            except ValueError:
                pass
        raise ParameterError(name, value, f"an integer in [{low}, {high}]") from None


@contextlib.contextmanager
def start_up_signals_held():
    """Hold SIGINT and SIGTERM while rcl starts and the node is built.

    They are delivered when the block ends, to the handlers then in place.
    rclpy's handler shuts the context down from another thread; landing
    inside rcl_init or a node's construction it gave an RCLError traceback
    ("the given context is not valid", measured by signalling a starting node
    at random moments).  A launcher stopping a half-started pipeline sends
    exactly that.  DDS's threads, started meanwhile, keep the signals held,
    so that they reach the main thread.
    """
    held = {signal.SIGINT, signal.SIGTERM}
    signal.pthread_sigmask(signal.SIG_BLOCK, held)
    hold = _SignalsHeld()
    try:
        yield hold
    finally:
        if not hold.to_exit:
            signal.pthread_sigmask(signal.SIG_UNBLOCK, held)


class _SignalsHeld:
    """``keep_to_exit()``: a process that is about to exit keeps the signals held.

    A node that refused its parameters shuts rcl down and exits; a SIGTERM that
    arrived meanwhile (the launcher stopping the pipeline because another node
    refused too), delivered as the block ended, raced rcl's shutdown between
    rclpy's signal thread and the main thread: a clean-clone run once had such a
    node hang until the launcher killed it 10 s later.  Held to the end, the
    signal is simply discarded with the process.
    """

    def __init__(self):
        self.to_exit = False

    def keep_to_exit(self) -> None:
        self.to_exit = True


def context_shut_down_by_a_signal() -> bool:
    """Whether rclpy's signal thread has shut the default context down.

    It does so from its own thread, so the executor can find the context gone
    between its check and its next wait set: an RCLError ("the given context
    is not valid") that means only that the node was told to stop.
    """
    return not rclpy.ok()


def try_shutdown() -> None:
    """rclpy.try_shutdown(), quiet when a signal already shut the context down.

    rclpy's signal thread can shut it down between try_shutdown's check and
    its call ("rcl_shutdown already called", an RCLError traceback otherwise).
    """
    try:
        rclpy.try_shutdown()
    except _rclpy.RCLError:
        if not context_shut_down_by_a_signal():
            raise


@contextlib.contextmanager
def stopped_quietly():
    """Around a node's start-up and spin: Ctrl-C, SIGTERM and rclpy's shutdown on a signal
    end it quietly; the RCLError a signal's shutdown can raise in the executor is a stop too
    (``context_shut_down_by_a_signal``), any other RCLError is raised."""
    try:
        yield
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except _rclpy.RCLError:
        if not context_shut_down_by_a_signal():
            raise


def run_node(node_class, args=None, executor_factory=None) -> int:
    """Own the process with Jazzy's idiom; exit 0 on Ctrl-C or SIGTERM.

    ``executor_factory()`` gives the executor to spin (default: rclpy's
    single-threaded one); the optimiser needs a multi-threaded one.  A
    parameter the node refuses at start-up (a bad value in a parameter file)
    is one line, "<executable>: error: <parameter> = <value> is invalid:
    allowed ...", and exit status 2.  A signal during start-up stops the node
    once it is built (start_up_signals_held).
    """
    node = None
    try:
        with stopped_quietly():
            with start_up_signals_held() as signals:
                rclpy.init(args=args)
                try:
                    compiled.check_environment()
                    node = node_class()
                except (ParameterError, InvalidParameterValueException,
                        InvalidParameterTypeException) as exc:
                    print(f"{Path(sys.argv[0]).name}: error: {exc}", file=sys.stderr)
                    signals.keep_to_exit()
                    try_shutdown()
                    return 2
                # Built while the signals are held too: on a context a signal has
                # shut down, building an executor is an RCLError, spinning one
                # returns at once.
                executor = (SingleThreadedExecutor if executor_factory is None
                            else executor_factory)()
                node.create_timer(STOP_CHECK_PERIOD_S, _stop_check)
                executor.add_node(node)
            executor.spin()
    finally:
        if node is not None:
            node.destroy_node()
        try_shutdown()
    return 0


def _stop_check() -> None:
    """Nothing: the timer's wake-up is the check (the executor looks at the context)."""


def main_for(node_class, executor_factory=None):
    def main(args=None):
        sys.exit(run_node(node_class, args, executor_factory))
    return main

"""A node's process: its main(), the executor it spins, and what Ctrl-C and SIGTERM do to it.

``main_for(NodeClass)`` is the console script of a node: ``run_node`` owns the
process with Jazzy's idiom, holds the signals while rcl starts and the node
is built (``start_up_signals_held``), ends quietly on a signal, and turns a
parameter the node refuses at start-up into one line and exit status 2.
"""

from __future__ import annotations

import contextlib
import signal
import sys
from pathlib import Path

import rclpy
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

from humps_sim.core import compiled
from humps_sim.core.params import ParameterError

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
    except BaseException:
        if not hold.to_exit:
            signal.pthread_sigmask(signal.SIG_UNBLOCK, held)
        raise
    if hold.to_exit:
        return
    if any(signal.getsignal(s) is not signal.SIG_IGN for s in held & signal.sigpending()):
        # Told to stop while starting (the launcher stopping a half-started pipeline): the
        # node stops here, the signals kept held, rather than rely on rclpy's handler
        # shutting the context down from its thread after the unblock; once in a clean-clone
        # run the half-car so signalled spun on until the launcher killed it 10 s later.
        raise StoppedWhileStarting
    signal.pthread_sigmask(signal.SIG_UNBLOCK, held)


class StoppedWhileStarting(KeyboardInterrupt):
    """SIGINT or SIGTERM came while the node started: it ends as on Ctrl-C (exit 0)."""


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

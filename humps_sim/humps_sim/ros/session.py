"""One way to open a ROS client: context, node and executor for a command or tool.

Every command-line client (``humps request``, ``optimise``, ``study``,
``imu-play``, ``replay``) and every tool that talks to the pipeline opens its
node here, so that they share one idiom: the context is created only when
none is running (a test or an application may already hold one), the node
lives in the namespace given, and closing undoes exactly what was opened.
"""

from __future__ import annotations

import signal
import threading
import time

from humps_sim.core.errors import HumpsError

EXIT_FAILED, EXIT_NO_SERVER = 1, 3
EXIT_INTERRUPTED, EXIT_TERMINATED = 130, 143
"""Exit codes a command gives for a :class:`ClientError` (3: nobody answered)."""


class ClientError(HumpsError):
    """A client's request failed in a way to report as one line (never a traceback).

    ``code`` (its ``exit_code``) is the exit status a command should end with:
    1 when the other side answered with a failure or went away, 3 when no
    server answered.
    """

    def __init__(self, message: str, code: int = EXIT_FAILED):
        super().__init__(message)
        self.code = self.exit_code = code


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised like Ctrl-C so the same cleanup runs; ``exit_code`` 143."""

    exit_code = EXIT_TERMINATED


def raise_terminated(signum, frame):
    """A SIGTERM handler: raise :class:`Terminated` in the main thread."""
    raise Terminated()


class RosSession:
    """An rclpy node with its own single-threaded executor.

    Parameters
    ----------
    name:
        Node name.
    namespace:
        Namespace of the node (``/humps``); ``None`` leaves it in ``/``.

    Use as a context manager, or call :meth:`close`.
    """

    def __init__(self, name: str, namespace: str | None = None):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node

        self.rclpy = rclpy
        # Only a context this session created is shut down by it.
        self.owns_context = not rclpy.ok()
        if self.owns_context:
            from rclpy.signals import SignalHandlerOptions

            # Not sys.argv: the command's own options are not ROS arguments. Our own
            # signal handling, not rclpy's: rclpy's would shut the context down on
            # Ctrl-C, and a cancel could then no longer be sent (RCLError tracebacks).
            # Ctrl-C raises KeyboardInterrupt as in any Python program, SIGTERM
            # raises Terminated; the command cancels what it asked for, then exits.
            rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)
            if threading.current_thread() is threading.main_thread():
                signal.signal(signal.SIGINT, signal.default_int_handler)
                signal.signal(signal.SIGTERM, raise_terminated)
        try:
            self.node = Node(name, namespace=namespace or "")
        except Exception:
            if self.owns_context:
                rclpy.try_shutdown()
            raise
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)

    def spin_once(self, timeout_s: float = 0.05) -> None:
        self.executor.spin_once(timeout_sec=timeout_s)

    def spin_until(self, predicate, timeout_s: float) -> bool:
        """Spin until ``predicate()`` is true (True) or ``timeout_s`` passed (False)."""
        deadline = time.monotonic() + timeout_s
        while not predicate():
            if time.monotonic() > deadline:
                return False
            self.executor.spin_once(timeout_sec=0.05)
        return True

    def elsewhere(self, name: str, service: bool = False, settle_s: float = 0.5) -> str:
        """Where else ``name`` (a relative topic or service) is served, as advice:
        '; found a pipeline in /nc: add --namespace /nc', or '' when it is nowhere else.

        A command that waited in vain in its own namespace looks at the graph once
        (discovery has had the wait to fill it), so a pipeline started with another
        --namespace is named instead of leaving the user to guess.
        """
        own = (self.node.resolve_service_name(name) if service
               else self.node.resolve_topic_name(name))
        self.spin_until(lambda: False, settle_s)
        if service:
            names = [n for n, _ in self.node.get_service_names_and_types()
                     if self.node.count_services(n) > 0]
        else:
            names = [n for n, _ in self.node.get_topic_names_and_types()
                     if self.node.count_subscribers(n) > 0]
        found = sorted({n[:-len(name) - 1] or "/" for n in names
                        if n.endswith("/" + name) and n != own})
        if not found:
            return ""
        what = "an optimiser" if service else "a pipeline"
        return (f"; found {what} in {', '.join(found)}: add --namespace {found[0]}")

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        if self.owns_context:
            self.rclpy.try_shutdown()

    def __enter__(self) -> "RosSession":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

"""Shared fixtures of the humps test suite.

Run the suite with ``ros_ws/test.sh``: it builds the workspace, sources
``ros_ws/env.sh`` and picks a ROS_DOMAIN_ID for the session. Fixtures here:

``repo_root``
    the repository's top directory (a ``pathlib.Path``).
``ros_domain_id``
    the session's ROS_DOMAIN_ID (from the environment, else a random one).
``ros_env``
    an environment dict for ROS subprocesses: the sourced workspace, the
    session's domain, discovery on localhost, unbuffered Python output.
``ros_process``
    a factory that starts a Python script (or any command) as a separate
    process with ``ros_env`` and reads its output line by line; every process
    it started is stopped at teardown. Wait on output with ``expect``.

No fixture imports rclpy: tests of the ROS-free core must stay ROS-free.

ros_ws/test.sh runs the suite on two pytest-xdist workers.  Each worker has
a ROS domain of its own (``_WORKER_DOMAIN``), so that the pipelines of one
never see the other's; and each test file runs whole on one worker
(``--dist loadfile``), so that a module's shared pipeline is started once,
the longest files first by their stored durations (``longest_files_first``).  The two
workers may each run ``run.sh --quick`` once (``quick_study_run``), and
tests/foxglove's ``npm ci`` is guarded by a file lock.
"""
import contextlib
import itertools
import os
import random
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import file_order
import pytest

REPO_ROOT = Path(__file__).resolve().parents[1]


def _worker_domain(base: int, worker: str) -> int:
    """Worker ``gwN``'s ROS domain: test.sh's (1..100) for gw0, 101 further on for gw1, ...
    (valid domains on Linux: 0..232)."""
    index = int(worker[2:]) if worker.startswith('gw') and worker[2:].isdigit() else 0
    return (base - 1 + 101 * index) % 232 + 1


_WORKER = os.environ.get('PYTEST_XDIST_WORKER', '')
if _WORKER and os.environ.get('ROS_DOMAIN_ID', '').strip():
    # Before any test: rclpy in this process and every child read it from the environment.
    os.environ['ROS_DOMAIN_ID'] = str(_worker_domain(int(os.environ['ROS_DOMAIN_ID']), _WORKER))


def pytest_addoption(parser):
    parser.addoption('--store-durations', action='store_true',
                     help="write each test's duration into tests/durations.json (merged with the "
                          "stored ones), which orders the test files of later runs")


@pytest.hookimpl(trylast=True)
def pytest_collection_modifyitems(config, items):
    """After deselection (``-m``), so that a file's cost is that of the tests that run.
    test.sh's ``--dist loadfile --no-loadscope-reorder`` sends each file whole to one
    worker, in this order (xdist's own reorder would sort the files by their test count)."""
    try:
        seconds = file_order.read_durations()
    except file_order.DurationsError as e:
        raise pytest.UsageError(str(e)) from None
    items[:] = file_order.longest_files_first(items, seconds)


def pytest_runtest_logreport(report):
    if report.when in ('setup', 'call', 'teardown'):
        file_order.MEASURED[report.nodeid] = (file_order.MEASURED.get(report.nodeid, 0.0)
                                              + report.duration)


def pytest_sessionfinish(session):
    config = session.config
    if config.getoption('--store-durations') and not hasattr(config, 'workerinput'):
        # The controller (or the only process) writes, from every worker's reports.
        try:
            file_order.store_durations(Path(str(config.rootpath)))
        except file_order.DurationsError as e:
            sys.stderr.write(f"ERROR: {e}\n")
            session.exitstatus = pytest.ExitCode.USAGE_ERROR


@pytest.fixture(scope='session')
def repo_root():
    """The repository's top directory."""
    return REPO_ROOT


@pytest.fixture(scope='session')
def ros_domain_id():
    """The session's ROS_DOMAIN_ID: the exported one, else a random 1..100."""
    value = os.environ.get('ROS_DOMAIN_ID', '')
    return int(value) if value.strip() else random.SystemRandom().randint(1, 100)


@pytest.fixture(scope='session')
def ros_env(ros_domain_id):
    """Environment for ROS subprocesses (copy it before changing it)."""
    if not os.environ.get('AMENT_PREFIX_PATH'):
        pytest.fail('the ROS environment is not set: run the tests with ros_ws/test.sh '
                    '(or source ros_ws/env.sh first)', pytrace=False)
    env = dict(os.environ)
    env['ROS_DOMAIN_ID'] = str(ros_domain_id)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env.pop('ROS_LOCALHOST_ONLY', None)
    env['PYTHONUNBUFFERED'] = '1'
    return env


@pytest.fixture(scope='session')
def quick_study_run(repo_root, ros_env, tmp_path_factory):
    """``ros_ws/run.sh --quick`` once per session: (results folder, completed process).

    The end-to-end test and the report's tests read the same run."""
    import subprocess

    out = tmp_path_factory.mktemp('quick_study') / 'results'
    proc = subprocess.run([str(repo_root / 'ros_ws' / 'run.sh'), '--quick', '--out', str(out)],
                          env=ros_env, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return out, proc


class RosProcess:
    """A child process whose stdout and stderr are collected by threads.

    ``expect(pattern, timeout, count)`` waits until ``count`` stdout lines
    have matched the regex and returns the last match; it fails the test with
    the process's output when they do not come in time or the process ends
    first. ``lines`` holds stdout so far, ``stderr`` the stderr text.
    """

    def __init__(self, args, env, name, cwd=None):
        self.name = name
        self.args = [str(a) for a in args]
        self.proc = subprocess.Popen(
            self.args, env=env, cwd=cwd, stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, bufsize=1)
        self.lines = []
        self._stderr = []
        self._cond = threading.Condition(threading.RLock())
        self._readers = [
            threading.Thread(target=self._read, args=(self.proc.stdout, self.lines), daemon=True),
            threading.Thread(target=self._read, args=(self.proc.stderr, self._stderr), daemon=True),
        ]
        for t in self._readers:
            t.start()

    def _read(self, stream, sink):
        for line in stream:
            with self._cond:
                sink.append(line.rstrip('\n'))
                self._cond.notify_all()
        with self._cond:
            self._cond.notify_all()

    @property
    def stderr(self):
        """The stderr text so far."""
        with self._cond:
            return '\n'.join(self._stderr)

    def output(self):
        """Both streams so far, for failure messages."""
        with self._cond:
            return (f'--- {self.name} stdout ---\n' + '\n'.join(self.lines)
                    + f'\n--- {self.name} stderr ---\n' + '\n'.join(self._stderr))

    def expect(self, pattern, timeout=20.0, count=1):
        """Wait until ``count`` stdout lines have matched ``pattern``; return the last match."""
        regex = re.compile(pattern)
        deadline = time.monotonic() + timeout
        seen = matched = 0
        with self._cond:
            while True:
                while seen < len(self.lines):
                    m = regex.search(self.lines[seen])
                    seen += 1
                    if m:
                        matched += 1
                        if matched >= count:
                            return m
                if self.proc.poll() is not None and not self._readers[0].is_alive():
                    pytest.fail(f'{self.name} exited with {self.proc.returncode} before printing '
                                f'/{pattern}/ ({matched} of {count} seen)\n{self.output()}', pytrace=False)
                left = deadline - time.monotonic()
                if left <= 0:
                    pytest.fail(f'{self.name}: {matched} of {count} lines /{pattern}/ within {timeout} s\n'
                                f'{self.output()}', pytrace=False)
                self._cond.wait(min(left, 0.5))

    def wait(self, timeout=20.0):
        """Wait for the process to end and its output to be read; return its exit code."""
        try:
            rc = self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            pytest.fail(f'{self.name} still running after {timeout} s\n{self.output()}', pytrace=False)
        for t in self._readers:
            t.join(5)
        return rc

    def stop(self, timeout=5.0):
        """Ask the process to stop (SIGINT, then SIGTERM, then SIGKILL); return its exit code."""
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
            if self.proc.poll() is not None:
                break
            self.proc.send_signal(sig)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                continue
        for t in self._readers:
            t.join(5)
        return self.proc.returncode


@pytest.fixture
def ros_process(ros_env):
    """Factory: ``ros_process(script, *args, env=None, name=None)`` -> RosProcess.

    A ``.py`` script runs with this interpreter (the venv's); anything else
    runs as given. Processes still running at teardown are stopped.
    """
    started = []

    def start(script, *args, env=None, name=None, cwd=None):
        script = str(script)
        argv = [sys.executable, script, *args] if script.endswith('.py') else [script, *args]
        p = RosProcess(argv, env if env is not None else ros_env,
                       name or Path(script).stem, cwd=cwd)
        started.append(p)
        return p

    yield start
    for p in reversed(started):
        p.stop()


# --- the running pipeline ----------------------------------------------------

def _launch(ros_env, namespace, *extra, log_dir=None, timeout=150.0):
    """Start ros_ws/launch.sh under ``namespace`` and wait for its ready line."""
    args = [str(REPO_ROOT / 'ros_ws' / 'launch.sh'), '--namespace', namespace,
            '--ready-timeout', str(int(timeout) - 5), *extra]
    if log_dir is not None:
        args += ['--log-dir', str(log_dir)]
    process = RosProcess(args, ros_env, f'launch.sh {namespace}')
    process.expect(r'humps pipeline ready', timeout=timeout)
    return process


# Numbers pipelines across modules, so no two ever share a namespace.
_PIPELINE_NUMBERS = itertools.count()


@pytest.fixture(scope='module')
def launch_pipeline(ros_env, tmp_path_factory):
    """Factory: ``launch_pipeline(*extra_args) -> (RosProcess, namespace)``.

    Each call starts a fresh pipeline in its own namespace, so tests that
    kill nodes do not disturb the others; all are stopped at the end of the
    module (not the session: a whole suite's pipelines alive at once load two
    cores enough to delay discovery past the launcher's ready timeout).
    """
    started = []

    def start(*extra):
        namespace = f'/humps_test_{os.getpid()}_{next(_PIPELINE_NUMBERS)}'
        log_dir = tmp_path_factory.mktemp('launch')
        process = _launch(ros_env, namespace, *extra, log_dir=log_dir)
        process.log_dir = log_dir
        started.append(process)
        return process, namespace

    yield start
    for p in reversed(started):
        p.stop(timeout=15)


@pytest.fixture(scope='session')
def ros_client(ros_env):
    """An rclpy node in the test process, spun by a background executor.

    ``ros_client.node`` creates entities; ``ros_client.executor`` spins
    them.  Use it for clients of the pipeline only (the core's tests stay
    ROS-free).
    """
    os.environ['ROS_DOMAIN_ID'] = ros_env['ROS_DOMAIN_ID']
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    import rclpy
    from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor, ShutdownException
    from rclpy.impl.implementation_singleton import rclpy_implementation
    from rclpy.node import Node

    rclpy.init()
    node = Node(f'test_client_{os.getpid()}')
    executor = MultiThreadedExecutor(num_threads=2)
    executor.add_node(node)

    def spin():
        # A test that removes its node and destroys it can race the executor,
        # which may still be adding that node's entities to its wait set: one
        # InvalidHandle, after which the node is gone. executor.spin() would
        # die of it and leave every later test of the session without
        # answers (a clean clone once lost 15 tests that way), so go on.
        while rclpy.ok():
            try:
                executor.spin_once(timeout_sec=0.2)
            except rclpy_implementation.InvalidHandle:
                continue
            except (ShutdownException, ExternalShutdownException):
                return

    thread = threading.Thread(target=spin, daemon=True)
    thread.start()

    class Client:
        @contextlib.contextmanager
        def pipeline_client(self, namespace, label):
            """A PipelineClient on its own node in ``namespace``, matched to the pipeline;
            its node is removed on leaving."""
            from waiting import wait_until

            from humps_sim.ros.pipeline_client import PipelineClient

            own = Node(f'{label}_{os.getpid()}', namespace=namespace)
            executor.add_node(own)
            try:
                client = PipelineClient(own)
                wait_until(client.connected, 30, 'the pipeline to match the client')
                yield client
            finally:
                executor.remove_node(own)
                own.destroy_node()

    client = Client()
    client.node = node
    client.executor = executor
    yield client
    executor.shutdown()
    node.destroy_node()
    rclpy.try_shutdown()


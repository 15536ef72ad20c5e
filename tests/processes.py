"""The processes of a pipeline's namespace as the tests find them, and commands run side by side."""

import os
import subprocess
import time


def processes_in(namespace: str) -> list[int]:
    """PIDs of the processes started with ``__ns:=<namespace>`` (exactly that namespace,
    not one it is a prefix of)."""
    out = subprocess.run(["pgrep", "-f", f"__ns:={namespace}( |$)"], capture_output=True,
                         text=True).stdout
    return [int(pid) for pid in out.split()]


def node_processes(namespace: str) -> dict[str, int]:
    """Executable name (``road_node`` ...) -> PID of the node processes in ``namespace``."""
    found = {}
    for pid in processes_in(namespace):
        try:
            words = open(f"/proc/{pid}/cmdline", "rb").read().split(b"\0")
        except OSError:
            continue    # ended meanwhile
        for word in words:
            name = os.path.basename(word.decode(errors="replace"))
            if name.endswith("_node"):
                found[name] = pid
    return found


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process so far (s), from /proc; 0 when it is gone."""
    try:
        fields = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()
    except OSError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def run_together(commands: list, env: dict, timeout_s: float = 120.0) -> list:
    """Each command run as ``subprocess.run(..., capture_output=True, text=True)`` would, all
    at the same time: a ROS client's start (imports, discovery) is mostly waiting, so a test
    that needs several waits once.  All within ``timeout_s``: past it, subprocess.TimeoutExpired
    and every command still running killed."""
    started = [subprocess.Popen(c, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                text=True) for c in commands]
    deadline = time.monotonic() + timeout_s
    done = []
    try:
        for command, process in zip(commands, started):
            out, err = process.communicate(timeout=max(deadline - time.monotonic(), 0.0))
            done.append(subprocess.CompletedProcess(command, process.returncode, out, err))
    finally:
        # One that overran (subprocess.TimeoutExpired) or a test stopped meanwhile: none of
        # the others is left running beyond the call.
        for process in started:
            if process.poll() is None:
                process.kill()
                process.communicate()
    return done

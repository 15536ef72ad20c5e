"""Hosts emulated with network namespaces: a Dask scheduler host and worker hosts.

Each host is a network namespace with a veth pair to a bridge in the root
namespace; the root namespace also has an address on the bridge and is the
"client host" (where the optimiser and the pipeline run).  The addresses
are from a private /24 that nothing on this machine uses (checked against
the root namespace's addresses and routes); the namespaces have no default
route and the bridge has no physical port, so no packet leaves them.

Everything made here carries this process's pid in its name (namespaces
``humps_sched_<pid>``, ``humps_w1_<pid>``, ...; bridge ``hbr<pid>``; veths
``hv<pid><tag>``) and ``teardown()`` removes all of it and kills every
process it started: call it in a ``finally``; it is also registered with
``atexit``.  Leftovers of a run that was SIGKILLed (its pid dead) are
removed by ``remove_stale()``.

Needs root (CAP_NET_ADMIN and CAP_SYS_ADMIN for ``ip netns``); when a
namespace cannot be made, ``create()`` raises ``HostsUnavailable`` with the
reason (the tests skip with it).

Used by tests/cluster/conftest.py and tests/bench/bench_cluster.py.
"""

from __future__ import annotations

import atexit
import ipaddress
import os
import re
import signal
import subprocess
import time
from pathlib import Path

SUBNET_CANDIDATES = [f"10.213.{n}.0/24" for n in range(77, 100)]
SCHEDULER_PORT = 8786


class HostsUnavailable(RuntimeError):
    """Namespaces or the bridge could not be made here (not root, no ip netns...)."""


def _ip(*args, check=True, ns=None):
    argv = (["ip", "netns", "exec", ns, "ip"] if ns else ["ip"]) + [str(a) for a in args]
    proc = subprocess.run(argv, capture_output=True, text=True, timeout=20)
    if check and proc.returncode != 0:
        raise RuntimeError(f"{' '.join(argv)}: {proc.stderr.strip() or proc.returncode}")
    return proc


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def remove_stale() -> list[str]:
    """Remove namespaces and links of earlier runs whose process is gone."""
    removed = []
    names = _ip("netns", "list", check=False).stdout.split("\n")
    for line in names:
        name = line.split(" ")[0].strip()
        m = re.fullmatch(r"humps_(?:sched|w\d+)_(\d+)", name)
        if m and not _pid_alive(int(m.group(1))):
            for pid in _ip("netns", "pids", name, check=False).stdout.split():
                try:
                    os.kill(int(pid), signal.SIGKILL)
                except (ProcessLookupError, ValueError):
                    pass
            _ip("netns", "del", name, check=False)
            removed.append(name)
    for line in _ip("-o", "link", "show", check=False).stdout.splitlines():
        m = re.match(r"\d+: (h(?:br|v)(\d+)[a-z]?)[@:]", line)
        if m and not _pid_alive(int(m.group(2))):
            _ip("link", "del", m.group(1), check=False)
            removed.append(m.group(1))
    return removed


def free_subnet() -> ipaddress.IPv4Network:
    """The first candidate /24 that no address or route of this namespace touches."""
    used = []
    for line in _ip("-4", "-o", "addr", "show").stdout.splitlines():
        m = re.search(r"inet (\S+)", line)
        if m:
            used.append(ipaddress.ip_interface(m.group(1)).network)
    for line in _ip("-4", "route", "show", "table", "all", check=False).stdout.splitlines():
        words = line.split()
        if not words or words[0] == "default":
            continue
        if words[0] in ("broadcast", "local", "unicast", "unreachable", "prohibit", "blackhole",
                        "multicast", "anycast") and len(words) > 1:
            words = words[1:]
        try:
            used.append(ipaddress.ip_network(words[0], strict=False))
        except ValueError:
            continue
    for text in SUBNET_CANDIDATES:
        candidate = ipaddress.ip_network(text)
        if not any(candidate.overlaps(net) for net in used):
            return candidate
    raise HostsUnavailable("every candidate subnet 10.213.77-99.0/24 is in use here")


class Host:
    """One emulated host: a namespace, its address, the processes started in it."""

    def __init__(self, name: str, namespace: str, address: str, veth: str):
        self.name = name
        self.namespace = namespace
        self.address = address
        self.veth = veth
        self.processes: list[subprocess.Popen] = []

    def pids(self) -> list[int]:
        out = _ip("netns", "pids", self.namespace, check=False).stdout.split()
        return [int(p) for p in out if p.isdigit()]


class EmulatedHosts:
    """A scheduler host and ``workers`` worker hosts on a private bridge.

    ``env``: environment of the processes started in the hosts (the sourced
    workspace); ``log_dir``: where each process writes its output.
    """

    def __init__(self, workers=("w1", "w2"), env=None, log_dir=None):
        self.tag = os.getpid()
        self.env = dict(env if env is not None else os.environ)
        self.log_dir = Path(log_dir or f"/tmp/humps-hosts-{self.tag}")
        self.worker_names = list(workers)
        self.hosts: dict[str, Host] = {}
        self.bridge = f"hbr{self.tag}"
        self.subnet = None
        self.client_address = None
        self._bridge_made = False
        self._torn_down = False
        atexit.register(self.teardown)

    # -- network -----------------------------------------------------------------
    def create(self) -> "EmulatedHosts":
        probe = f"humps_probe_{self.tag}"
        made = _ip("netns", "add", probe, check=False)
        if made.returncode != 0:
            raise HostsUnavailable(
                f"cannot create a network namespace (`ip netns add` said: "
                f"{made.stderr.strip() or made.returncode}); the cluster tests need root "
                "(CAP_NET_ADMIN, CAP_SYS_ADMIN), as in CI")
        _ip("netns", "del", probe, check=False)
        remove_stale()
        try:
            self.subnet = free_subnet()
            hosts = list(self.subnet.hosts())
            self.client_address = str(hosts[-1])                      # .254
            _ip("link", "add", self.bridge, "type", "bridge")
            self._bridge_made = True
            _ip("addr", "add", f"{self.client_address}/24", "dev", self.bridge)
            _ip("link", "set", self.bridge, "up")
            plan = [("sched", str(hosts[0]))] + [
                (name, str(hosts[10 + i])) for i, name in enumerate(self.worker_names)]
            for index, (name, address) in enumerate(plan):
                namespace = f"humps_{name}_{self.tag}"
                veth = f"hv{self.tag}{'s' if name == 'sched' else chr(ord('a') + index - 1)}"
                host = Host(name, namespace, address, veth)
                self.hosts[name] = host
                _ip("netns", "add", namespace)
                _ip("link", "add", veth, "type", "veth", "peer", "name", veth + "p")
                _ip("link", "set", veth + "p", "netns", namespace)
                _ip("link", "set", veth, "master", self.bridge)
                _ip("link", "set", veth, "up")
                _ip("link", "set", "lo", "up", ns=namespace)
                _ip("link", "set", veth + "p", "name", "eth0", ns=namespace)
                _ip("addr", "add", f"{address}/24", "dev", "eth0", ns=namespace)
                _ip("link", "set", "eth0", "up", ns=namespace)
        except HostsUnavailable:
            self.teardown()
            raise
        except Exception as exc:
            self.teardown()
            raise HostsUnavailable(f"could not build the emulated network: {exc}") from exc
        return self

    @property
    def scheduler(self) -> Host:
        return self.hosts["sched"]

    @property
    def scheduler_address(self) -> str:
        return f"tcp://{self.scheduler.address}:{SCHEDULER_PORT}"

    def cut_link(self, name: str, up: bool = False) -> None:
        """Take a host's cable out (or put it back): its veth on the bridge down/up."""
        _ip("link", "set", self.hosts[name].veth, "up" if up else "down")

    # -- processes ---------------------------------------------------------------
    def start(self, name: str, argv, env=None, label=None) -> subprocess.Popen:
        """Start ``argv`` in host ``name``, in a session of its own, output to a log file."""
        host = self.hosts[name]
        self.log_dir.mkdir(parents=True, exist_ok=True)
        log = open(self.log_dir / f"{label or name}.log", "ab")
        proc = subprocess.Popen(["ip", "netns", "exec", host.namespace, *map(str, argv)],
                                env=env or self.env, stdin=subprocess.DEVNULL, stdout=log,
                                stderr=subprocess.STDOUT, start_new_session=True,
                                cwd=self.log_dir)
        log.close()
        host.processes.append(proc)
        return proc

    def start_scheduler(self, extra=()) -> subprocess.Popen:
        return self.start("sched", ["dask", "scheduler", "--host", self.scheduler.address,
                                    "--port", SCHEDULER_PORT, "--no-dashboard", *extra],
                          label="scheduler")

    def start_worker(self, name: str, extra=()) -> subprocess.Popen:
        host = self.hosts[name]
        return self.start(name, ["dask", "worker", self.scheduler_address, "--host", host.address,
                                 "--nthreads", "1", "--nworkers", "1", "--no-dashboard",
                                 "--name", name, "--local-directory",
                                 self.log_dir / f"dask-{name}", *extra], label=f"worker-{name}")

    def kill_host(self, name: str) -> float:
        """SIGKILL every process of a host (its process groups and anything left in its
        namespace), as a host losing power would; returns the time of the kill."""
        host = self.hosts[name]
        when = time.monotonic()
        for proc in host.processes:
            try:
                os.killpg(proc.pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass
        for pid in host.pids():
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        for proc in host.processes:
            try:
                proc.wait(10)
            except subprocess.TimeoutExpired:
                pass
        host.processes = [p for p in host.processes if p.poll() is None]
        return when

    def teardown(self) -> None:
        """Kill every process started here; remove the namespaces, veths and bridge."""
        if self._torn_down:
            return
        self._torn_down = True
        for host in self.hosts.values():
            for proc in host.processes:
                try:
                    os.killpg(proc.pid, signal.SIGTERM)
                except (ProcessLookupError, PermissionError):
                    pass
        deadline = time.monotonic() + 5
        for host in self.hosts.values():
            for proc in host.processes:
                try:
                    proc.wait(max(0.1, deadline - time.monotonic()))
                except subprocess.TimeoutExpired:
                    pass
        for host in self.hosts.values():
            self.kill_host(host.name)
            _ip("netns", "del", host.namespace, check=False)
            _ip("link", "del", host.veth, check=False)
        if self._bridge_made:
            _ip("link", "del", self.bridge, check=False)

    def leftovers(self) -> list[str]:
        """Namespaces and links of this run still present (empty after teardown)."""
        namespaces = [line.split(" ")[0] for line in
                      _ip("netns", "list", check=False).stdout.splitlines()]
        links = _ip("-o", "link", "show", check=False).stdout
        left = [n for n in namespaces if n.endswith(f"_{self.tag}") and n.startswith("humps_")]
        left += [name for name in [self.bridge] + [h.veth for h in self.hosts.values()]
                 if re.search(rf"\d+: {name}[@:]", links)]
        return left

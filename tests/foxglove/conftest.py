"""Fixtures of the Foxglove tests: Foxglove's own client (Node.js), installed from npm."""

import fcntl
import json
import shutil
import subprocess
import threading
import time
from pathlib import Path

import pytest

JS_DIR = Path(__file__).resolve().parent / "js"


@pytest.fixture(scope="session")
def foxglove_js():
    """tests/foxglove/js with its pinned packages installed (npm ci, from package-lock.json)."""
    npm, node = shutil.which("npm"), shutil.which("node")
    if npm is None or node is None:
        pytest.skip("npm/node not found: the bridge is tested with Foxglove's own Node.js "
                    "client (@foxglove/ws-protocol); install Node.js to run these tests")
    lock = JS_DIR / "package-lock.json"
    stamp = JS_DIR / "node_modules" / ".package-lock.json"
    # Both test workers may get here at once: one installs while the other waits.
    with open(JS_DIR / ".npm-ci.lock", "w") as guard:
        fcntl.flock(guard, fcntl.LOCK_EX)
        # npm writes node_modules/.package-lock.json; a copy newer than the lock is installed.
        if not stamp.is_file() or stamp.stat().st_mtime < lock.stat().st_mtime:
            done = subprocess.run([npm, "ci", "--no-audit", "--no-fund", "--loglevel=error"],
                                  cwd=JS_DIR, capture_output=True, text=True, timeout=600)
            if done.returncode != 0:
                pytest.fail(f"npm ci in {JS_DIR} failed:\n{done.stdout}\n{done.stderr}",
                            pytrace=False)
    return JS_DIR


class JsClient:
    """One run of client.js (or another script of js/); its JSON lines collected by a thread."""

    def __init__(self, js_dir, *args, script="client.js"):
        self.proc = subprocess.Popen(["node", str(js_dir / script), *args],
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                     cwd=js_dir)
        self.events = []
        self._cond = threading.Condition()
        self._thread = threading.Thread(target=self._read, daemon=True)
        self._thread.start()

    def _read(self):
        for line in self.proc.stdout:
            try:
                event = json.loads(line)
            except ValueError:
                event = {"event": "text", "text": line}
            with self._cond:
                self.events.append(event)
                self._cond.notify_all()
        with self._cond:
            self._cond.notify_all()

    def of(self, kind):
        with self._cond:
            return [e for e in self.events if e.get("event") == kind]

    def wait_for(self, predicate, timeout, what):
        deadline = time.monotonic() + timeout
        with self._cond:
            while not predicate():
                left = deadline - time.monotonic()
                if left <= 0:
                    pytest.fail(f"timed out after {timeout} s waiting for {what}; client "
                                f"events: {[e.get('event') for e in self.events][-20:]}\n"
                                f"stderr: {self.stderr()}", pytrace=False)
                self._cond.wait(min(left, 0.5))

    def stderr(self):
        if self.proc.poll() is None:
            return "(running)"
        return self.proc.stderr.read()

    def stop(self):
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(10)
        self._thread.join(5)


@pytest.fixture
def js_client(foxglove_js):
    """Factory: ``js_client(*args, script="client.js") -> JsClient``; every client is
    stopped at teardown."""
    started = []

    def start(*args, script="client.js"):
        client = JsClient(foxglove_js, *args, script=script)
        started.append(client)
        return client

    yield start
    for c in started:
        c.stop()

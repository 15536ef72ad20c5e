"""ros_ws/tools/clean_stale_shm.py removes only Fast DDS files nobody uses.

test.sh runs it before every suite (so does CI, on the machine the day's runs
left their files on); deleting a file a live participant maps would break that
participant, so the promise tested is as much what it keeps as what it removes.
"""

import mmap
import os
import subprocess
import sys
import time
from pathlib import Path

TOOL = Path(__file__).resolve().parents[2] / "ros_ws" / "tools" / "clean_stale_shm.py"
HOUR_AGO = time.time() - 3600


def _file(directory: Path, name: str, old: bool = True) -> Path:
    path = directory / name
    path.write_bytes(b"\0" * 4096)
    if old:
        os.utime(path, (HOUR_AGO, HOUR_AGO))
    return path


def test_removes_orphans_and_keeps_mapped_locked_recent_and_foreign_files(tmp_path):
    orphan_port = _file(tmp_path, "fastrtps_port65001")
    orphan_mutex = _file(tmp_path, "sem.fastrtps_port65001_mutex")
    orphan_segment = _file(tmp_path, "fastrtps_0123456789abcdef")
    mapped = _file(tmp_path, "fastrtps_port65003")
    locked_port = _file(tmp_path, "fastrtps_port65005")
    locked_mutex = _file(tmp_path, "sem.fastrtps_port65005_mutex")
    lock = _file(tmp_path, "fastrtps_port65005_el")
    recent = _file(tmp_path, "fastrtps_port65007", old=False)
    foreign = _file(tmp_path, "sem.mp-abcdefgh")

    # A live process maps one port, as a participant maps its open ports.
    holder = subprocess.Popen(
        [sys.executable, "-c",
         "import mmap, sys; f = open(sys.argv[1], 'r+b'); m = mmap.mmap(f.fileno(), 4096); "
         "print('mapped', flush=True); sys.stdin.read()", str(mapped)],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "mapped"
        done = subprocess.run([sys.executable, str(TOOL), "--dir", str(tmp_path)],
                              capture_output=True, text=True, timeout=60)
    finally:
        holder.stdin.close()
        holder.wait(timeout=10)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == (f"clean_stale_shm: removed 3 unused Fast DDS files from "
                                   f"{tmp_path}, kept 5")
    for gone in (orphan_port, orphan_mutex, orphan_segment):
        assert not gone.exists(), gone.name
    for kept in (mapped, locked_port, locked_mutex, lock, recent, foreign):
        assert kept.exists(), kept.name


def test_a_missing_directory_and_a_negative_age(tmp_path):
    missing = subprocess.run([sys.executable, str(TOOL), "--dir", str(tmp_path / "none")],
                             capture_output=True, text=True, timeout=60)
    assert missing.returncode == 0 and "removed 0" in missing.stdout
    bad = subprocess.run([sys.executable, str(TOOL), "--min-age", "-1"],
                         capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2
    assert "--min-age must be at least 0 s, got -1" in bad.stderr
    assert "Traceback" not in bad.stderr


def test_mmap_is_what_the_tool_reads():
    """The mapping check reads /proc/PID/maps: a file this process maps is listed there."""
    sys.path.insert(0, str(TOOL.parent))
    try:
        import clean_stale_shm
    finally:
        sys.path.pop(0)
    path = Path("/dev/shm") / f"humps_test_map_{os.getpid()}"
    path.write_bytes(b"\0" * 4096)
    try:
        with open(path, "r+b") as f, mmap.mmap(f.fileno(), 4096):
            assert str(path) in clean_stale_shm.mapped_paths()
    finally:
        path.unlink()

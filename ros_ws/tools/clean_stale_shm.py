#!/usr/bin/env python3
"""Remove Fast DDS shared-memory files that no live process uses.

`fastdds shm clean` removes a port or segment only through its lock file
(``_el``/``_sl``): a port file left without one (a participant killed at the
wrong moment, SIGKILL in the hostile tests) stays in /dev/shm for good, with
its ``sem.fastrtps_portN_mutex``. On this machine a day of test runs left
988 such ports. A participant that later opens one of those port numbers can
wait on the dead mutex and print "[RTPS_TRANSPORT_SHM Error] Failed init_port
..." on the stderr of a command that promised one line.

A file is removed when all of these hold:
  - its name is Fast DDS's (``fastrtps_*`` or ``sem.fastrtps_*``);
  - no process maps it (``/proc/*/maps``: an open port, segment or named
    semaphore is always mapped by its users);
  - it has no lock file beside it (those are `fastdds shm clean`'s to judge);
  - it was last modified more than ``--min-age`` seconds ago (a participant
    starting now may have made it and not mapped it yet).

    python ros_ws/tools/clean_stale_shm.py [--dir /dev/shm] [--min-age 60]

Prints one line: how many files it removed and how many it kept.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

LOCK_SUFFIXES = ("_el", "_sl")


def mapped_paths(proc: Path = Path("/proc")) -> set[str]:
    """Every file some process maps now (processes that vanish meanwhile are skipped)."""
    paths: set[str] = set()
    for entry in proc.iterdir():
        if not entry.name.isdigit():
            continue
        try:
            with open(entry / "maps", encoding="utf-8", errors="replace") as maps:
                for line in maps:
                    fields = line.split(maxsplit=5)
                    if len(fields) == 6:
                        paths.add(fields[5].rstrip("\n").removesuffix(" (deleted)"))
        except OSError:
            continue
    return paths


def is_fast_dds_file(name: str) -> bool:
    return name.startswith("fastrtps_") or name.startswith("sem.fastrtps_")


def has_lock_file(directory: Path, name: str) -> bool:
    """A port or segment file with a lock file beside it, or a lock file itself."""
    if name.endswith(LOCK_SUFFIXES):
        return True
    base = name.removeprefix("sem.").removesuffix("_mutex")
    return any((directory / (base + suffix)).exists() for suffix in LOCK_SUFFIXES)


def stale_files(directory: Path, min_age_s: float, now: float | None = None,
                in_use: set[str] | None = None) -> tuple[list[Path], int]:
    """The files to remove and the count of Fast DDS files kept."""
    now = time.time() if now is None else now
    in_use = mapped_paths() if in_use is None else in_use
    stale, kept = [], 0
    try:
        names = sorted(os.listdir(directory))
    except FileNotFoundError:
        return [], 0
    for name in names:
        if not is_fast_dds_file(name):
            continue
        path = directory / name
        try:
            age = now - path.stat().st_mtime
        except FileNotFoundError:
            continue
        if str(path) in in_use or has_lock_file(directory, name) or age < min_age_s:
            kept += 1
        else:
            stale.append(path)
    return stale, kept


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--dir", type=Path, default=Path("/dev/shm"),
                        help="the shared-memory directory (default /dev/shm)")
    parser.add_argument("--min-age", type=float, default=60.0, metavar="S",
                        help="keep files modified within the last S seconds (default 60)")
    args = parser.parse_args(argv)
    if not args.min_age >= 0:
        parser.error(f"--min-age must be at least 0 s, got {args.min_age:g}")
    stale, kept = stale_files(args.dir, args.min_age)
    removed = 0
    for path in stale:
        try:
            path.unlink()
            removed += 1
        except FileNotFoundError:
            pass
        except OSError as exc:
            print(f"clean_stale_shm: could not remove {path}: {exc.strerror}", file=sys.stderr)
            kept += 1
    print(f"clean_stale_shm: removed {removed} unused Fast DDS files from {args.dir}, "
          f"kept {kept}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

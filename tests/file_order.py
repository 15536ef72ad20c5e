"""The order of the suite's test files, from each test's stored duration (tests/durations.json).

test.sh gives each file whole to one of two workers, one file at a time; started longest
first, the last file to start is a short one, and the two workers finish close together
(longest-processing-time-first scheduling)."""

import json
import os
import statistics
from pathlib import Path

# Each test's measured duration (setup, call and teardown, seconds), regenerated with
# ``ros_ws/test.sh --store-durations``.
DURATIONS_FILE = Path(__file__).resolve().parent / "durations.json"

# This session's durations, by test id (filled by conftest's report hook).
MEASURED: dict = {}


class DurationsError(ValueError):
    """The stored durations cannot be read; the message names the file and what is wrong."""


def read_durations(path: Path = DURATIONS_FILE) -> dict:
    """Test id -> seconds, from the stored file ({} if there is none)."""
    try:
        seconds = json.loads(path.read_text())["seconds"]
    except FileNotFoundError:
        return {}
    except (ValueError, KeyError, TypeError) as e:
        raise DurationsError(f"{path}: not a durations file ({type(e).__name__}: {e}); "
                             "regenerate it with `ros_ws/test.sh --store-durations` or "
                             "remove it") from None
    if not isinstance(seconds, dict) or not all(
            isinstance(v, (int, float)) and v >= 0 for v in seconds.values()):
        raise DurationsError(f"{path}: 'seconds' must map each test id to a duration >= 0 s; "
                             "regenerate it with `ros_ws/test.sh --store-durations`")
    return dict(seconds)


def longest_files_first(items: list, seconds: dict) -> list:
    """The items grouped by file, the files in decreasing order of their selected tests'
    stored durations (a test not stored counts as the median one); the order within a file
    is kept, and files of equal cost keep theirs."""
    default = statistics.median(seconds.values()) if seconds else 1.0
    files: dict = {}
    for item in items:
        files.setdefault(item.nodeid.split("::", 1)[0], []).append(item)
    cost = {name: sum(seconds.get(i.nodeid, default) for i in group)
            for name, group in files.items()}
    ordered = sorted(files, key=lambda name: -cost[name])
    return [item for name in ordered for item in files[name]]


def store_durations(root: Path, path: Path = DURATIONS_FILE) -> None:
    """This session's durations merged into the stored ones; a removed file's tests dropped."""
    stored = {nodeid: s for nodeid, s in read_durations(path).items()
              if (root / nodeid.split("::", 1)[0]).is_file()}
    stored.update({nodeid: round(s, 3) for nodeid, s in MEASURED.items()})
    text = json.dumps({
        "about": "Each test's duration in seconds (setup, call and teardown) as last measured; "
                 "tests/file_order.py orders the test files by them, longest first. Regenerate "
                 "with `ros_ws/test.sh --store-durations` on a quiet machine (a selection, "
                 "such as -m 'not slow', updates only its tests).",
        "seconds": dict(sorted(stored.items()))}, indent=1) + "\n"
    # Whole or not at all: an interrupted write must not leave a file the next run refuses.
    partial = path.with_name(path.name + ".partial")
    try:
        partial.write_text(text)
        os.replace(partial, path)
    except OSError as e:
        partial.unlink(missing_ok=True)
        raise DurationsError(f"{path}: cannot store the durations ({e.strerror}); the stored "
                             "file is unchanged") from None

"""Opening the files a user names without ever blocking on one that is not a file.

``open()`` on a FIFO waits for a writer (or a reader) forever, and a
directory, a device or a socket given as a log, a CSV or an output is never
what was meant.  ``regular_file_problem`` names what the path is instead;
``open_regular`` opens without blocking (``O_NONBLOCK``, so a FIFO that
appears between the check and the open cannot hang either), checks the
opened descriptor and only then hands back an ordinary blocking file.
"""

from __future__ import annotations

import errno
import os
import stat
from pathlib import Path

from humps_sim.core.errors import HumpsError


class NotRegularFile(HumpsError, OSError):
    """The path is a FIFO, a directory, a device or a socket; str() is one line."""

    def __str__(self) -> str:
        return f"{self.filename}: {self.strerror}"


def _kind(mode: int) -> str | None:
    if stat.S_ISREG(mode):
        return None
    if stat.S_ISFIFO(mode):
        return "a FIFO (named pipe)"
    if stat.S_ISDIR(mode):
        return "a directory"
    if stat.S_ISCHR(mode):
        return "a character device"
    if stat.S_ISBLK(mode):
        return "a block device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def regular_file_problem(path, what: str = "file") -> str | None:
    """'is a FIFO (named pipe), not a regular file' or None (regular, or absent)."""
    try:
        mode = os.stat(path).st_mode
    except OSError:
        return None
    kind = _kind(mode)
    return None if kind is None else f"is {kind}, not a regular {what}"


def check_regular(path, what: str = "file") -> None:
    """NotRegularFile if ``path`` exists and is not a regular file (absent is fine)."""
    problem = regular_file_problem(path, what)
    if problem:
        raise NotRegularFile(errno.EINVAL, problem, str(path))


def open_regular(path, mode: str = "rb", what: str = "file", **kwargs):
    """``open(path, mode)`` for reading a regular file; NotRegularFile for anything else."""
    if any(c in mode for c in "wax+"):
        raise ValueError("open_regular reads; check outputs with check_regular")
    check_regular(path, what)
    fd = os.open(Path(path), os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    try:
        kind = _kind(os.fstat(fd).st_mode)
        if kind is not None:
            raise NotRegularFile(errno.EINVAL, f"is {kind}, not a regular {what}", str(path))
        os.set_blocking(fd, True)
        return open(fd, mode, **kwargs)
    except BaseException:
        os.close(fd)
        raise

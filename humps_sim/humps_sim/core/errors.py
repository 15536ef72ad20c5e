"""The project's error vocabulary: one base, and the exit status each error means.

Every error the two packages raise for a user to read derives from
:class:`HumpsError`; its message is one line saying what is wrong and where.
``exit_code`` is the status a command or a node ends with when the error
reaches it: ``WORK_FAILED`` (1) when the work itself failed (a log that cannot
be read, a run that diverged, no server), ``INPUT_WRONG`` (2) when what the
user gave is wrong (a parameter out of range, a malformed CSV).  A class sets
it once for all its instances; an error whose status depends on the case (a
client's failure: 1, or 3 when nobody answered) sets it per instance.  So the
command line needs one rule, in ``cli.common.one_line_errors`` and
``cli.main.main``: a HumpsError is its message on one line and its exit_code.

Signals that end a process on purpose (Ctrl-C, SIGTERM, a cancelled search)
are not errors and do not derive from it.  Standard library only: every
command's parser imports this.
"""

from __future__ import annotations

WORK_FAILED = 1
"""Exit status: the work could not be done (the input was acceptable)."""
INPUT_WRONG = 2
"""Exit status: the input (an option, a parameter, a file's content) is wrong."""


class HumpsError(Exception):
    """An error of the humps packages, to report as one line; ``exit_code`` its exit status."""

    exit_code: int = WORK_FAILED


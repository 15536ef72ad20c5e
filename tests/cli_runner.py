"""``humps`` run in the test's own process: (exit code, stdout, stderr)."""

import contextlib
import io


def run_humps(args) -> tuple[int, str, str]:
    """``humps ARGS...`` through its main(), the output captured (no subprocess start-up)."""
    from humps_sim.cli.main import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main([str(a) for a in args])
    return code, out.getvalue(), err.getvalue()

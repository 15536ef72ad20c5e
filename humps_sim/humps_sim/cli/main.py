"""The ``humps`` command: one parser, its subcommands found through entry points.

Every package that adds subcommands declares them in its setup.py under the
entry-point group ``humps.commands`` (``name = module:add_commands``), as
ros2cli finds its verbs; this module loads whatever is installed, so the
lower package never names a higher one, and a missing package only means
fewer subcommands. ``add_commands(subparsers)`` may add several related
subcommands; a module is imported once even when several entries name it.
Subcommand modules import their heavy dependencies (numba, rclpy,
matplotlib) inside the functions that run, so ``humps --help`` stays cheap.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from humps_sim.cli.common import forget_noted_files
from humps_sim.core.errors import HumpsError

COMMAND_GROUP = "humps.commands"

# The order subcommands are listed in `humps --help`: the in-process core
# first, then the pipeline's clients, the log tools, the optimiser's.
# Modules not named here follow in name order.
LISTING_ORDER = ("humps_sim.cli.sim", "humps_sim.cli.vehicles", "humps_sim.cli.request",
                 "humps_sim.cli.mcap", "humps_sim.cli.scene", "humps_sim.cli.imu",
                 "humps_sim.cli.calibrate", "humps_sim.cli.survey",
                 "humps_sim.cli.report", "humps_sim.cli.topics", "humps_sim.cli.param",
                 "humps_optimiser.cli.compare", "humps_optimiser.cli.optimise",
                 "humps_optimiser.cli.study")


# humps_sim's own commands and the module registering each, so that
# `humps <command>` imports that module only: a fresh `humps evaluate` does
# not pay for the report's plotting stack, rclpy or importlib.metadata's scan
# of the venv (together a large share of a first call, which
# tests/bench/bench_core.py times; figures in doc/performance.md).  A test keeps this
# table equal to what the modules register.  Commands of other packages (the
# optimiser's) are found through the entry points.
OWN_COMMANDS = {
    "simulate": "humps_sim.cli.sim", "evaluate": "humps_sim.cli.sim",
    "presets": "humps_sim.cli.sim",
    "vehicles": "humps_sim.cli.vehicles", "road": "humps_sim.cli.vehicles",
    "request": "humps_sim.cli.request",
    "info": "humps_sim.cli.mcap", "analyze": "humps_sim.cli.mcap",
    "replay": "humps_sim.cli.mcap", "mcap-recover": "humps_sim.cli.mcap",
    "scene": "humps_sim.cli.scene",
    "imu-import": "humps_sim.cli.imu", "imu-play": "humps_sim.cli.imu",
    "imu-analyze": "humps_sim.cli.imu",
    "calibrate": "humps_sim.cli.calibrate",
    "simulate-drive": "humps_sim.cli.survey", "survey": "humps_sim.cli.survey",
    "report": "humps_sim.cli.report",
    "topics": "humps_sim.cli.topics",
    "param": "humps_sim.cli.param",
}


def command_modules() -> list[str]:
    """Modules registered under ``humps.commands``, in listing order, each once."""
    from importlib.metadata import entry_points

    modules = {ep.value.split(":")[0] for ep in entry_points(group=COMMAND_GROUP)}

    def rank(name):
        return (LISTING_ORDER.index(name) if name in LISTING_ORDER else len(LISTING_ORDER),
                name)

    return sorted(modules, key=rank)


class OneLineErrorParser(argparse.ArgumentParser):
    """argparse, but a usage error is one line (the usage block is on --help)."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser of every command, or only of the module registering ``command``
    when it is one of ``OWN_COMMANDS``."""
    parser = OneLineErrorParser(
        prog="humps",
        description="Speed-hump driver comfort: simulate designs, talk to the ROS 2 pipeline, "
                    "optimise hump geometry. SI units unless an option says otherwise.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    own = OWN_COMMANDS.get(command) if command else None
    for module_name in [own] if own else command_modules():
        importlib.import_module(module_name).add_commands(sub)
    return parser


def main(argv=None) -> int:
    import signal

    from humps_sim.ros.session import raise_terminated

    # SIGTERM raises like Ctrl-C from the first moment (imports included), so
    # either ends in one line and 130 / 143, never a traceback.
    signal.signal(signal.SIGTERM, raise_terminated)
    command = "(starting)"
    forget_noted_files()    # each command says its notes once (also when called in-process)
    try:
        words = sys.argv[1:] if argv is None else list(argv)
        parser = build_parser(words[0] if words else None)
        args = parser.parse_args(words)
        command = args.command
        code = int(args.func(args) or 0)
        sys.stdout.flush()  # here, where a closed pipe is caught, not at the interpreter's exit
        return code
    except HumpsError as exc:
        # The one mapping from the project's errors to the command line: the
        # message on one line, the exit status the error names.
        print(f"humps {command}: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt as exc:
        code = getattr(exc, "exit_code", 130)
        what = "terminated (SIGTERM)" if code == 143 else "interrupted"
        print(f"humps {command}: {what}", file=sys.stderr)
        return code
    except BrokenPipeError:
        # The reader went away (`humps evaluate | head -1`): what it wanted it has, so
        # end quietly with 0, as `ls | head` does.  Point stdout at /dev/null first, so
        # that the interpreter's last flush of the unread rest fails no more.
        return stdout_closed()


def stdout_closed() -> int:
    import os

    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError):
        pass
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""`humps <command>` imports only the module that registers it (the first-call cost)."""

import argparse
import importlib
import json
import subprocess
import sys

import pytest

from humps_sim.cli import main as cli_main


def registered(module_name: str) -> set:
    parser = argparse.ArgumentParser()
    sub = parser.add_subparsers()
    importlib.import_module(module_name).add_commands(sub)
    return set(sub.choices)


def test_the_own_command_table_is_what_the_modules_register():
    own_modules = [m for m in cli_main.command_modules() if m.startswith("humps_sim.")]
    expected = {name: module for module in own_modules for name in registered(module)}
    assert cli_main.OWN_COMMANDS == expected


def test_every_command_of_every_package_is_still_listed():
    listed = set(cli_main.build_parser()._subparsers._group_actions[0].choices)
    assert set(cli_main.OWN_COMMANDS) <= listed
    assert {"optimise", "study", "evaluate-remote", "compare"} <= listed


def test_every_command_module_has_its_listing_place():
    """A package's new command module (compare) is placed in `humps --help`'s order, not
    left to follow in name order."""
    assert set(cli_main.command_modules()) <= set(cli_main.LISTING_ORDER)


def in_fresh_python(code: str) -> list:
    """Run ``code`` in a new interpreter; its last stdout line, as JSON."""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, timeout=120).stdout
    return json.loads(out.strip().splitlines()[-1])


def test_evaluate_imports_neither_ros_nor_the_report_nor_the_optimiser():
    code = ("import sys, json\n"
            "from humps_sim.cli.main import main\n"
            "code = main(['evaluate', '--shape', 'half_sine', '--length', '3.5', "
            "'--speeds-kmh', '30', '--json'])\n"
            "heavy = ('rclpy', 'humps_sim.apps.report', 'matplotlib', 'humps_optimiser')\n"
            "print(json.dumps([code, sorted(m for m in sys.modules "
            "if any(m == h or m.startswith(h + '.') for h in heavy))]))\n")
    code, heavy = in_fresh_python(code)
    assert code == 0
    assert heavy == []


def test_help_lists_every_command_without_numba_scipy_or_ros():
    """`humps --help` builds every command's parser: none may load the numerics (numba
    and scipy cost 0.4 s before the list prints) or rclpy."""
    code = ("import sys, json, contextlib, io\n"
            "from humps_sim.cli.main import main\n"
            "out = io.StringIO()\n"
            "with contextlib.redirect_stdout(out):\n"
            "    try:\n"
            "        main(['--help'])\n"
            "    except SystemExit as done:\n"
            "        code = done.code\n"
            "heavy = ('numba', 'scipy', 'rclpy', 'matplotlib')\n"
            "print(json.dumps([code, 'optimise' in out.getvalue(), sorted(m for m in "
            "sys.modules if m.split('.')[0] in heavy)]))\n")
    code, listed, heavy = in_fresh_python(code)
    assert code == 0 and listed
    assert heavy == []


@pytest.mark.parametrize("argv, needle", [
    (["evaluat"], "invalid choice: 'evaluat'"),          # a typo: the full parser names it
    (["--bogus"], "the following arguments are required"),
    ([""], "invalid choice: ''"),
    (["evaluate", "--bogus"], "unrecognized arguments: --bogus"),
    (["evaluate"], "shape"),                              # the one module's own checks
    (["optimise", "--shape", "half_sine", "--population", "0"], "--population"),  # another package
])
def test_a_bad_first_word_or_option_is_one_line_and_exit_2(argv, needle, ros_env):
    """Whatever the first word, the routing to one module never changes the promise:
    one line on stderr naming what is wrong, exit 2, no traceback."""
    proc = subprocess.run(["humps", *argv], capture_output=True, text=True, timeout=120,
                          env=ros_env)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], proc.stderr
    assert "Traceback" not in proc.stderr


def test_help_of_one_command_is_its_own(ros_env):
    proc = subprocess.run(["humps", "evaluate", "--help"], capture_output=True, text=True,
                          timeout=120, env=ros_env)
    assert proc.returncode == 0 and proc.stdout.startswith("usage: humps evaluate")


@pytest.mark.parametrize("option, value", [
    ("--population", "0"), ("--population", "3"), ("--population", "10001"),
    ("--population", "x"), ("--generations", "0"), ("--generations", "-2"),
    ("--sweep-points", "1")])
def test_optimise_refuses_a_count_out_of_range_before_sending(option, value, ros_env):
    """The action's 0 means the server's default: a count out of range must be refused by
    the command, naming the option and range, not sent (and no server is needed to say so)."""
    proc = subprocess.run(["humps", "optimise", "--shape", "half_sine", option, value],
                          capture_output=True, text=True, timeout=60, env=ros_env)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and option in lines[0], proc.stderr
    assert "no optimiser answered" not in proc.stderr

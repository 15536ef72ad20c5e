"""`humps <command>` imports only the module that registers it (the first-call cost)."""

import argparse
import json
import subprocess
import sys

import pytest

from humps_sim.cli import main as cli_main


def test_each_entry_point_adds_exactly_its_own_command():
    """One entry point per command: the function it names adds that command's parser and
    no other, so `humps <command>` built from its entry point alone is the whole command."""
    entries = cli_main.command_entry_points()
    assert entries, "no humps.commands entry point is installed"
    for entry in entries:
        parser = argparse.ArgumentParser()
        sub = parser.add_subparsers()
        entry.load()(sub)
        assert set(sub.choices) == {entry.name}, entry


def test_every_command_of_every_package_is_listed_once_home_first():
    listed = list(cli_main.build_parser()._subparsers._group_actions[0].choices)
    assert len(listed) == len(set(listed))
    assert {"evaluate", "survey", "mcap-recover", "param"} <= set(listed)
    assert {"optimise", "study", "evaluate-remote", "compare"} <= set(listed)
    # humps_sim's commands come before the optimiser's, each package in name order.
    optimiser = [name for name in listed if name in ("compare", "evaluate-remote",
                                                     "optimise", "study")]
    assert listed[-len(optimiser):] == optimiser == sorted(optimiser)
    home = listed[:-len(optimiser)]
    assert home == sorted(home)


def test_a_home_command_is_found_in_its_own_metadata():
    """humps_sim's commands are looked up without scanning every installed package."""
    assert cli_main.home_command("evaluate").value == "humps_sim.cli.sim:add_evaluate_command"
    assert cli_main.home_command("optimise") is None          # another package's
    assert cli_main.home_command("evaluat") is None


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
    ("--sweep-points", "1"), ("--cluster", "nowhere:8786")])
def test_optimise_refuses_a_count_out_of_range_before_sending(option, value, ros_env):
    """The action's 0 means the server's default: a count out of range must be refused by
    the command, naming the option and range, not sent (and no server is needed to say so).
    A cluster address that is not one is refused the same way, before the command joins DDS."""
    proc = subprocess.run(["humps", "optimise", "--shape", "half_sine", option, value],
                          capture_output=True, text=True, timeout=60, env=ros_env)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and option in lines[0], proc.stderr
    assert "no optimiser answered" not in proc.stderr


def test_the_pipeline_nodes_that_do_not_discretise_the_driver_load_no_scipy():
    """scipy takes 0.2 s of CPU to import; the road, half-car, comfort and recorder nodes
    never call it (only the driver's discretisation does), and every pipeline starts them."""
    code = ("import sys, json\n"
            "import humps_sim.nodes.road_node, humps_sim.nodes.halfcar_node\n"
            "import humps_sim.nodes.comfort_node, humps_sim.nodes.recorder_node\n"
            "print(json.dumps(sorted(m for m in sys.modules if m.split('.')[0] == 'scipy')))\n")
    assert in_fresh_python(code) == []

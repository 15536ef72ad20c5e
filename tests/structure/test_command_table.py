"""`humps <command>` imports only the module that registers it (the first-call cost)."""

import argparse
import importlib
import json
import subprocess
import sys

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
    assert {"optimise", "study", "evaluate-remote"} <= listed


def test_evaluate_imports_neither_ros_nor_the_report_nor_the_optimiser():
    code = ("import sys, json\n"
            "from humps_sim.cli.main import main\n"
            "code = main(['evaluate', '--shape', 'half_sine', '--length', '3.5', "
            "'--speeds-kmh', '30', '--json'])\n"
            "heavy = ('rclpy', 'humps_sim.apps.report', 'matplotlib', 'humps_optimiser')\n"
            "print(json.dumps([code, sorted(m for m in sys.modules "
            "if any(m == h or m.startswith(h + '.') for h in heavy))]))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, timeout=120).stdout
    code, heavy = json.loads(out.strip().splitlines()[-1])
    assert code == 0
    assert heavy == []

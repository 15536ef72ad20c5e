"""One error vocabulary: every exception class of the packages derives from HumpsError,
and each says the exit status it means, the one the commands gave before the base existed."""

import ast
import importlib
import subprocess
import sys
from pathlib import Path

import pytest

from humps_sim.core.errors import INPUT_WRONG, WORK_FAILED, HumpsError

REPO = Path(__file__).resolve().parents[2]
PACKAGES = (REPO / "humps_sim" / "humps_sim", REPO / "humps_optimiser" / "humps_optimiser")

# Signals that end work on purpose, not errors: an `except Exception` (or a
# HumpsError handler) must never catch Ctrl-C, SIGTERM or a cancelled search.
SIGNALS = {"Terminated", "OptimisationInterrupted", "SearchCancelled", "StoppedWhileStarting"}
ROOTS = {"BaseException", "Exception", "ValueError", "RuntimeError", "OSError",
         "KeyboardInterrupt", "HumpsError"}


def _classes():
    """{class name: (module path, base names)} of every class in the two packages."""
    found = {}
    for package in PACKAGES:
        for path in package.rglob("*.py"):
            for node in ast.walk(ast.parse(path.read_text())):
                if isinstance(node, ast.ClassDef):
                    bases = [b.id if isinstance(b, ast.Name) else getattr(b, "attr", "")
                             for b in node.bases]
                    found.setdefault(node.name, (path.relative_to(REPO), bases))
    return found


def _reaches(name, target, classes, seen=()):
    if name == target:
        return True
    if name in seen or name not in classes:
        return False
    return any(_reaches(b, target, classes, seen + (name,)) for b in classes[name][1])


def _is_exception(name, classes):
    return any(_reaches(name, root, classes) for root in ROOTS)


def test_every_exception_class_but_the_signals_derives_from_humps_error():
    classes = _classes()
    exceptions = {n for n in classes if _is_exception(n, classes)} - {"HumpsError"}
    assert len(exceptions) >= 25        # the walk finds them (a broken walk finds none)
    outside = sorted(f"{n} ({classes[n][0]})" for n in exceptions - SIGNALS
                     if not _reaches(n, "HumpsError", classes))
    assert outside == [], "exception classes not derived from HumpsError: " + ", ".join(outside)
    signals = sorted(n for n in SIGNALS if _reaches(n, "HumpsError", classes))
    assert signals == [], "signals must not be errors: " + ", ".join(signals)


# The exit status each error gave on the command line (the per-command tables,
# cli/main.py's ParameterError, the nodes' mains) before the one mapping.
EXIT_CODES = [
    ("humps_sim.core.params", "ParameterError", INPUT_WRONG),
    ("humps_sim.core.compiled", "KernelBuildError", INPUT_WRONG),
    ("humps_sim.io.imu_csv", "CsvError", INPUT_WRONG),
    ("humps_sim.core.drive_sim", "RouteError", INPUT_WRONG),
    ("humps_sim.io.imu_mcap", "ImuLogError", WORK_FAILED),
    ("humps_sim.io.mcap_reader", "LogError", WORK_FAILED),
    ("humps_sim.core.calibration", "CalibrationError", WORK_FAILED),
    ("humps_sim.core.survey", "SurveyError", WORK_FAILED),
    ("humps_sim.io.gnss", "GnssError", WORK_FAILED),
    ("humps_sim.apps.report.sources", "SourceError", WORK_FAILED),
    ("humps_sim.apps.report.build", "ReportError", WORK_FAILED),
    ("humps_sim.apps.survey_report", "SurveyReportError", WORK_FAILED),
    ("humps_sim.io.files", "NotRegularFile", WORK_FAILED),
    ("humps_sim.nodes.recorder_node", "RecorderError", INPUT_WRONG),
    ("humps_sim.nodes.foxglove_bridge", "BridgeError", WORK_FAILED),
]


@pytest.mark.parametrize("module, name, code", EXIT_CODES)
def test_each_error_keeps_its_exit_status(module, name, code):
    kind = getattr(importlib.import_module(module), name)
    assert issubclass(kind, HumpsError) and kind.exit_code == code


def test_an_error_that_was_a_value_error_still_is_one():
    """Callers catch them as ValueError (the core's checks, a CSV's parser)."""
    from humps_sim.core.calibration import CalibrationError
    from humps_sim.core.params import ParameterError
    from humps_sim.io.imu_csv import CsvError

    for kind in (ParameterError, CsvError, CalibrationError):
        assert issubclass(kind, ValueError)


def test_command_and_client_errors_carry_their_own_exit_status():
    from humps_sim.cli.common import CommandError
    from humps_sim.ros.session import EXIT_NO_SERVER, ClientError

    assert CommandError("x").exit_code == 1 and CommandError("x", 2).exit_code == 2
    nobody = ClientError("no server", EXIT_NO_SERVER)
    assert nobody.exit_code == nobody.code == 3


def test_a_project_error_is_one_line_and_its_exit_status_through_the_one_mapping(tmp_path):
    """`humps report` on a survey file that is not one: the report's error, one line, its
    exit status (the command has no handler of its own)."""
    bad = tmp_path / "survey.json"
    bad.write_text('{"kind": "humps survey", "version": 999}')
    proc = subprocess.run([sys.executable, "-m", "humps_sim.cli", "report", str(bad)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == WORK_FAILED, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("humps report: error: "), proc.stderr
    assert "Traceback" not in proc.stderr and "(a bug" not in proc.stderr

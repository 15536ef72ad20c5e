"""An installed humps_sim finds its config through its share directory.

The package is built with colcon into a temporary install space (a copy,
not --symlink-install), the source copy it was built from is deleted, and
the installed vehicle.yaml is edited: ``humps evaluate`` run from there must
use the edited installed file (not the checkout's ros_ws/config and not the
built-in defaults), and the node executables must be in lib/humps_sim where
``ros2 run humps_sim road_node`` looks.
"""

import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def installed():
    # Outside the checkout (ros_ws/test.sh puts pytest's own temporary folders
    # inside it): walking up from an installed module must not find ros_ws/config.
    root = Path(tempfile.mkdtemp(prefix="humps-installed-"))
    try:
        yield _build(root)
    finally:
        shutil.rmtree(root, ignore_errors=True)


def _build(root: Path) -> Path:
    source = root / "src"
    shutil.copytree(REPO / "humps_sim", source / "humps_sim",
                    ignore=shutil.ignore_patterns("__pycache__", "test"))
    shutil.copytree(REPO / "ros_ws" / "config", source / "ros_ws" / "config")
    colcon = shutil.which("colcon") or str(Path(sys.executable).with_name("colcon"))
    build = subprocess.run(
        [colcon, "--log-base", str(root / "log"), "build", "--base-paths", str(source / "humps_sim"),
         "--build-base", str(root / "build"), "--install-base", str(root / "install"),
         "--event-handlers", "console_cohesion-", "status-"],
        cwd=root, capture_output=True, text=True, timeout=300)
    assert build.returncode == 0, build.stdout + build.stderr
    shutil.rmtree(source)
    shutil.rmtree(root / "build")
    prefix = root / "install" / "humps_sim"
    # The kernels' ahead-of-time build is made for this machine by setup.sh and is no part
    # of the package (setup.py installs none), so the installed copy would compile every
    # kernel just in time (about 50 s), which is not what this test is about: the build
    # is copied beside the installed kernels.py, whose stamp (the source's SHA-256) then
    # holds it current.
    core = next(prefix.glob("lib/python3*/site-packages/humps_sim/core"))
    built = sorted((REPO / "humps_sim" / "humps_sim" / "core").glob("_kernels_aot*"))
    assert built, "no ahead-of-time build in the checkout (run ros_ws/setup.sh)"
    for path in built:
        shutil.copy2(path, core / path.name)
    return prefix


def run_installed(prefix: Path, cwd: Path, *args):
    env = dict(os.environ)
    site = next(prefix.glob("lib/python3*/site-packages"))
    env["PYTHONPATH"] = os.pathsep.join([str(site)] + [
        p for p in env.get("PYTHONPATH", "").split(os.pathsep)
        if p and "/humps_sim/" not in p and not p.endswith("/humps_sim")])
    env["AMENT_PREFIX_PATH"] = os.pathsep.join([str(prefix)] + [
        p for p in env.get("AMENT_PREFIX_PATH", "").split(os.pathsep)
        if p and not p.endswith("/humps_sim")])
    return subprocess.run([sys.executable, "-c", "import sys; from humps_sim.cli.main import "
                           "main; sys.exit(main())", *args],
                          cwd=cwd, env=env, capture_output=True, text=True, timeout=300)


def test_config_and_docs_are_installed(installed):
    share = installed / "share" / "humps_sim"
    for name in ("vehicle.yaml", "driver.yaml", "run.yaml", "imu.yaml"):
        assert (share / "config" / name).is_file(), name
    assert (share / "doc" / "model.md").is_file()
    for exe in ("humps", "road_node", "halfcar_node", "driver_node", "comfort_node",
                "recorder_node"):
        assert (installed / "lib" / "humps_sim" / exe).is_file(), exe


def test_the_installed_copy_computes_with_the_copied_build(installed, tmp_path):
    code = ("import sys; from humps_sim.core import kernels; "
            "print(kernels.run_metrics.uses_build, kernels.__file__)")
    env = dict(os.environ, PYTHONPATH=str(next(installed.glob("lib/python3*/site-packages"))))
    probe = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                           text=True, timeout=60, cwd=tmp_path)
    assert probe.stdout.split()[0] == "True", probe.stdout + probe.stderr
    assert str(installed) in probe.stdout


def test_evaluate_reads_the_installed_config(installed, tmp_path):
    vehicle_file = installed / "share" / "humps_sim" / "config" / "vehicle.yaml"
    document = yaml.safe_load(vehicle_file.read_text())
    document["/**"]["ros__parameters"]["vehicle"]["body_mass_kg"] = 1432.5
    vehicle_file.write_text(yaml.safe_dump(document))
    result = run_installed(installed, tmp_path, "evaluate", "--shape", "half_sine",
                           "--length", "3.5", "--speeds-kmh", "20,40", "--json")
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    assert data["vehicle"]["body_mass_kg"] == 1432.5
    assert "note:" not in result.stderr


def test_without_any_config_the_fallback_is_said(installed, tmp_path):
    config = installed / "share" / "humps_sim" / "config"
    moved = tmp_path / "moved"
    shutil.move(str(config), str(moved))
    try:
        result = run_installed(installed, tmp_path, "evaluate", "--shape", "half_sine",
                               "--length", "3.5", "--speeds-kmh", "20,40", "--json")
    finally:
        shutil.move(str(moved), str(config))
    assert result.returncode == 0, result.stderr
    assert "using the paper's built-in values" in result.stderr
    assert json.loads(result.stdout)["vehicle"]["body_mass_kg"] == 1180.0

"""Every third-party and ROS import of a package is declared in its package.xml.

The imports are parsed from the sources (every module, lazy imports
included); each top-level name maps to its rosdep key through the table
below, which is the one place a new dependency is named.
"""

import ast
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]

# Python import name -> rosdep key (rosdistro's where it has one; a "-pip" key otherwise).
ROSDEP_KEYS = {
    "numpy": "python3-numpy", "scipy": "python3-scipy", "yaml": "python3-yaml",
    "numba": "python3-numba", "matplotlib": "python3-matplotlib", "mcap": "python3-mcap-pip",
    "mcap_ros2": "python3-mcap-ros2-support-pip",
    "zstandard": "python3-zstandard", "lz4": "python3-lz4", "pymoo": "python3-pymoo-pip",
    "dask": "python3-dask", "distributed": "python3-distributed",
    "foxglove": "python3-foxglove-sdk-pip", "PIL": "python3-pil",
}
# ROS packages are declared under their own names.
ROS_PACKAGES = {"rclpy", "humps_msgs", "humps_sim", "std_msgs", "sensor_msgs",
                "builtin_interfaces", "rcl_interfaces", "rosgraph_msgs", "action_msgs",
                "unique_identifier_msgs", "ament_index_python", "geometry_msgs",
                "visualization_msgs"}


def imported_top_names(package_dir: Path) -> set[str]:
    names = set()
    for path in package_dir.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                names |= {alias.name.split(".")[0] for alias in node.names}
            elif isinstance(node, ast.ImportFrom) and not node.level and node.module:
                names.add(node.module.split(".")[0])
    return names - set(sys.stdlib_module_names)


def declared(package_xml: Path) -> set[str]:
    root = ET.parse(package_xml).getroot()
    return {e.text.strip() for tag in ("depend", "exec_depend") for e in root.iter(tag)}


@pytest.mark.parametrize("package", ["humps_sim", "humps_optimiser"])
def test_every_import_is_declared(package):
    names = imported_top_names(REPO / package / package) - {package}
    unknown = sorted(n for n in names if n not in ROSDEP_KEYS and n not in ROS_PACKAGES)
    assert not unknown, f"{package} imports {unknown}: add their rosdep keys to the table"
    wanted = {ROSDEP_KEYS.get(n, n) for n in names}
    missing = sorted(wanted - declared(REPO / package / "package.xml"))
    assert not missing, f"{package}/package.xml lacks <exec_depend> for {missing}"


@pytest.mark.parametrize("package", ["humps_sim", "humps_optimiser"])
def test_nothing_is_declared_that_is_never_imported(package):
    names = imported_top_names(REPO / package / package) - {package}
    wanted = {ROSDEP_KEYS.get(n, n) for n in names}
    extra = sorted(declared(REPO / package / "package.xml") - wanted)
    assert not extra, f"{package}/package.xml declares {extra}, which it never imports"


def test_the_table_catches_an_undeclared_import(tmp_path):
    (tmp_path / "mod.py").write_text("import numpy\nfrom rclpy.node import Node\nimport json\n")
    assert imported_top_names(tmp_path) == {"numpy", "rclpy"}

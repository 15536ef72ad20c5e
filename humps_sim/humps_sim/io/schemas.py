"""ros2msg schema text and type hashes, as rosbag2 writes them.

rosbag2 (rosbag2_cpp's LocalMessageDefinitionSource) stores, for each
type, the text of its installed ``.msg`` file followed by the text of every
type it depends on, depth first and each once; a dependency is introduced
by a newline, a line of 80 ``=`` and a line ``MSG: pkg/Type``.  The
dependencies of one file are visited in sorted order (rosbag2 keeps them in
a ``std::set``).  Reproducing that byte for byte matters: readers such as
Foxglove and rosbags build their decoders from this text alone.

The ``.msg`` files are found through the ament index (the share directory
of each package), exactly where rosbag2 looks.
"""

from __future__ import annotations

import json
import re
from functools import lru_cache
from pathlib import Path

from humps_sim.core.errors import HumpsError

SEPARATOR = "=" * 80

# The field-type pattern of rosbag2: the first word of a line, optionally
# followed by an array suffix.  Comment lines start with '#', which the
# class does not contain, so they never match.
_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
PRIMITIVE_TYPES = frozenset({
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
    "int32", "uint32", "int64", "uint64", "string", "wstring",
})
_NAME = r"[a-zA-Z][a-zA-Z0-9_]*"
_TYPE_NAME = re.compile(rf"^({_NAME})/(?:({_NAME})/)?({_NAME})$")
MAX_DEPTH = 50


class SchemaError(HumpsError):
    """A type whose definition cannot be found or understood."""


def split_type(type_name: str) -> tuple[str, str, str]:
    """'pkg/msg/Type' or 'pkg/Type' -> (pkg, 'msg', Type)."""
    match = _TYPE_NAME.match(type_name)
    if not match:
        raise SchemaError(f"type name {type_name!r} is not 'package/msg/Type'")
    package, namespace, name = match.groups()
    return package, namespace or "msg", name


def share_directory(package: str) -> Path:
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

    try:
        return Path(get_package_share_directory(package))
    except (PackageNotFoundError, ValueError, LookupError):
        raise SchemaError(f"package {package!r} is not installed (not in the ament index; "
                          "is ros_ws/env.sh sourced?)") from None


@lru_cache(maxsize=None)
def _definition_file(type_name: str, extension: str) -> Path:
    package, namespace, name = split_type(type_name)
    path = share_directory(package) / namespace / f"{name}{extension}"
    if not path.is_file():
        raise SchemaError(f"no definition of {type_name} ({path} does not exist)")
    return path


@lru_cache(maxsize=None)
def _msg_text(type_name: str) -> str:
    return _definition_file(type_name, ".msg").read_text()


def dependencies(text: str, package: str) -> list[str]:
    """The non-primitive field types of a .msg text, as rosbag2 names them, sorted.

    Unqualified names resolve within ``package``; ``Header`` resolves to
    std_msgs/Header when the package has no Header of its own (the rule of
    rosidl's .msg parser).
    """
    found = set()
    for match in _FIELD_TYPE.finditer(text):
        name = match.group(1)
        if name in PRIMITIVE_TYPES:
            continue
        if "/" not in name:
            if name == "Header" and not _has_type(package, "Header"):
                name = "std_msgs/Header"
            else:
                name = f"{package}/{name}"
        found.add(name)
    return sorted(found)


def _has_type(package: str, name: str) -> bool:
    try:
        return (share_directory(package) / "msg" / f"{name}.msg").is_file()
    except SchemaError:
        return False


@lru_cache(maxsize=None)
def message_definition(type_name: str) -> str:
    """The complete ros2msg text of ``type_name`` ('pkg/msg/Type')."""
    seen: set[str] = set()

    def append(name: str, depth: int) -> str:
        if depth <= 0:
            raise SchemaError(f"definition of {type_name} nests deeper than {MAX_DEPTH} levels")
        text = _msg_text(name)
        package = split_type(name)[0]
        out = text
        for dep in dependencies(text, package):
            if dep not in seen:
                seen.add(dep)
                out += f"\n{SEPARATOR}\nMSG: {dep}\n" + append(dep, depth - 1)
        return out

    return append(type_name, MAX_DEPTH)


@lru_cache(maxsize=None)
def type_hash(type_name: str) -> str:
    """The RIHS01 type hash of ``type_name`` from its installed .json description.

    The recorder prefers the hash the publishers announce; this is the
    fallback when none has been discovered yet.
    """
    try:
        data = json.loads(_definition_file(type_name, ".json").read_text())
    except (SchemaError, ValueError, OSError):
        return ""
    package, namespace, name = split_type(type_name)
    full = f"{package}/{namespace}/{name}"
    for entry in data.get("type_hashes", []):
        if entry.get("type_name") == full:
            return str(entry.get("hash_string", ""))
    return ""


def import_type(type_name: str):
    """The Python class of 'pkg/msg/Type'; SchemaError when it cannot be imported."""
    import importlib

    package, namespace, name = split_type(type_name)
    try:
        module = importlib.import_module(f"{package}.{namespace}")
        return getattr(module, name)
    except (ImportError, AttributeError):
        raise SchemaError(f"type {package}/{namespace}/{name} is not installed in this "
                          "workspace") from None

"""ROS 2 message definitions for recordings: a type's ros2msg schema text with its dependencies, as
rosbag2 stores it, the stamp a message starts with, and the constants of its .msg text. No rclpy:
the .msg files are read from the packages' share directories."""

import importlib.util
import os
import re
import struct
import sys
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

from taem_sim.stamps import joined

SCHEMA_ENCODING = "ros2msg"
DEFINITION_SEPARATOR = "=" * 80
PRIMITIVE_TYPES = frozenset({
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32", "uint32",
    "int64", "uint64", "string", "wstring",
})
# Types whose first field is a stamp that serves as the message's publish time.
STAMP_TYPES = frozenset({"std_msgs/Header", "builtin_interfaces/Time"})
_CDR_LITTLE_ENDIAN = {0: False, 1: True}  # second byte of the CDR encapsulation header


class RecordingError(Exception):
    """A recording that cannot be read or written as asked; the message says which file and why."""


@dataclass(frozen=True)
class MessageType:
    """A ROS 2 message type: package and name (``std_msgs``, ``Header``)."""

    package: str
    name: str

    @classmethod
    def parse(cls, text: str, package_context: str = "") -> "MessageType":
        """``pkg/msg/Type``, ``pkg/Type``, or ``Type`` relative to ``package_context``."""
        parts = text.split("/")
        if len(parts) == 3 and parts[1] == "msg":
            parts = [parts[0], parts[2]]
        if len(parts) == 1 and package_context:
            parts = [package_context, parts[0]]
        if len(parts) != 2 or not all(part.isidentifier() for part in parts):
            raise RecordingError(f"message type {text!r} is not of the form pkg/msg/Type")
        return cls(*parts)

    @property
    def resource_name(self) -> str:
        """``pkg/msg/Type``: the schema name and the type as the ROS graph reports it."""
        return f"{self.package}/msg/{self.name}"

    @property
    def short_name(self) -> str:
        """``pkg/Type``: the name after ``MSG:`` in a ros2msg dependency section."""
        return f"{self.package}/{self.name}"


def _definition_lines(text: str) -> Iterator[tuple[str, str]]:
    """(type, rest) of each field or constant line of a .msg text, comments removed."""
    for line in text.splitlines():
        content = line.split("#", 1)[0].strip()
        if content:
            field_type, _, rest = content.partition(" ")
            yield field_type, rest.strip()


def _base_type(field_type: str) -> str:
    """The element type of a field type: ``float64[]`` -> ``float64``, ``string<=8`` -> ``string``."""
    return field_type.split("[", 1)[0].split("<=", 1)[0]


def field_types(definition: str, package_context: str) -> list[MessageType]:
    """Message types of the (non-constant) fields of one .msg text, in order, primitives left out."""
    types = []
    for field_type, rest in _definition_lines(definition):
        base = _base_type(field_type)
        if base not in PRIMITIVE_TYPES and "=" not in rest:
            types.append(MessageType.parse(base, package_context))
    return types


_CONSTANT = re.compile(r"^\s*(\S+)\s+([A-Za-z]\w*)\s*=(.*)$")


def message_constants(definition: str) -> dict[str, int | float | str]:
    """Constants (``uint8 SOURCE_MAX_LD=1``) of the first (root) section of a ros2msg text."""
    root = definition.split(DEFINITION_SEPARATOR, 1)[0]
    constants: dict[str, int | float | str] = {}
    for line in root.splitlines():
        match = _CONSTANT.match(line)
        if match is None or match[1].startswith("#"):
            continue
        field_type, name, value = match[1], match[2], match[3].strip()
        if field_type in ("string", "wstring"):
            constants[name] = value.strip("'\"")  # a string constant runs to the end of the line
            continue
        value = value.split("#", 1)[0].strip()
        if field_type in ("float32", "float64"):
            constants[name] = float(value)
        elif field_type == "bool":
            constants[name] = int(value.lower() in ("true", "1"))
        else:
            constants[name] = int(value, 0)
    return constants


def package_share_directory(package: str) -> Path:
    """Share directory of an installed ROS package, the one holding its ``msg/*.msg`` files.

    Looked up like ament_index does (``$AMENT_PREFIX_PATH/share/<pkg>``) and, because the venv is
    used without sourcing a setup script, next to the package's Python module (a rosidl package
    installs its module under ``<prefix>/lib/pythonX.Y/site-packages`` and its .msg files under
    ``<prefix>/share/<pkg>``) and in this interpreter's prefix.
    """
    candidates = [Path(prefix) / "share" / package
                  for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if prefix]
    spec = importlib.util.find_spec(package)
    if spec is not None and spec.submodule_search_locations:
        module_dir = Path(next(iter(spec.submodule_search_locations)))
        if len(module_dir.parents) > 3:
            candidates.append(module_dir.parents[3] / "share" / package)
    candidates.append(Path(sys.prefix) / "share" / package)
    for candidate in candidates:
        if (candidate / "msg").is_dir():
            return candidate
    raise RecordingError(f"no message definitions of package {package!r} found (looked in "
                         f"{', '.join(str(c) for c in candidates)}); is it installed (make build)?")


def full_message_definition(type_name: str,
                            share_directory: Callable[[str], Path] = package_share_directory) -> str:
    """The ros2msg schema text of ``type_name`` (``pkg/msg/Type``) with all its dependencies.

    ``share_directory(package)`` gives the directory holding ``msg/<Type>.msg``.
    """
    seen: set[MessageType] = set()

    def text_of(message_type: MessageType) -> str:
        path = share_directory(message_type.package) / "msg" / f"{message_type.name}.msg"
        try:
            return path.read_text()
        except OSError as error:
            raise RecordingError(f"no definition of {message_type.resource_name}: cannot read {path} "
                                 f"({error.strerror})") from None

    def with_dependencies(message_type: MessageType) -> str:
        text = text_of(message_type)
        for dependency in sorted(set(field_types(text, message_type.package)), key=lambda t: t.short_name):
            if dependency not in seen:
                seen.add(dependency)
                text += f"\n{DEFINITION_SEPARATOR}\nMSG: {dependency.short_name}\n{with_dependencies(dependency)}"
        return text

    return with_dependencies(MessageType.parse(type_name))


def starts_with_stamp(type_name: str, definition: str) -> bool:
    """Whether the type's first field is a std_msgs/Header or a builtin_interfaces/Time."""
    root_type = MessageType.parse(type_name)
    root = definition.split(DEFINITION_SEPARATOR, 1)[0]
    for field_type, rest in _definition_lines(root):
        if "=" in rest:
            continue  # a constant, not a field
        base = _base_type(field_type)
        return (base not in PRIMITIVE_TYPES and field_type == base
                and MessageType.parse(base, root_type.package).short_name in STAMP_TYPES)
    return False


def leading_stamp_ns(cdr: bytes) -> int | None:
    """The stamp (ns) a CDR message starts with (a Header or a Time as first field), None if unreadable.

    CDR: a 4-byte encapsulation header (its second byte says the byte order), then the Time's
    int32 sec and uint32 nanosec.
    """
    if len(cdr) < 12 or cdr[1] not in _CDR_LITTLE_ENDIAN:
        return None
    return joined(*struct.unpack_from("<iI" if _CDR_LITTLE_ENDIAN[cdr[1]] else ">iI", cdr, 4))

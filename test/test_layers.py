"""The layers of the tree: the numerical core imports no ROS.

Core modules are every module of ``taem_sim`` and ``taem_guidance`` outside the ``ros`` and
``cli`` subpackages (``cli`` launches nodes and reads live topics). Imports are read from the
source (every ``import`` statement, also inside functions), so a lazy import is caught too.
"""

import ast

import pytest

from conftest import REPO

ROS_MODULES = ("rclpy", "taem_msgs", "rcl_interfaces", "builtin_interfaces", "rosgraph_msgs", "std_msgs",
               "lifecycle_msgs", "diagnostic_msgs")
TOP_LEVEL_ONLY = {"ros", "cli"}


def _core_modules():
    for package in ("taem_sim", "taem_guidance"):
        for path in sorted((REPO / package).rglob("*.py")):
            parts = path.relative_to(REPO / package).parts
            if parts[0] not in TOP_LEVEL_ONLY:
                yield path


def _imported(path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
    return names


@pytest.mark.parametrize("path", list(_core_modules()), ids=lambda p: str(p.relative_to(REPO)))
def test_core_module_imports_no_ros(path):
    ros = sorted(name for name in _imported(path) if name.split(".")[0] in ROS_MODULES)
    assert not ros, f"{path.relative_to(REPO)} is core and imports {ros}; move the ROS part to a ros/ subpackage"


def test_core_modules_found():
    names = {path.name for path in _core_modules()}
    assert {"dynamics.py", "truth.py", "guidance.py", "optimize.py", "mcap_io.py"} <= names


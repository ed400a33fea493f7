"""The layers of the tree: the numerical core imports no ROS, and nothing of the layers above it.

Core modules are every module of ``taem_sim`` and ``taem_guidance`` outside the ``ros`` and
``cli`` subpackages (``cli`` launches nodes and reads live topics). Imports are read from the
source (every ``import`` statement, also inside functions), so a lazy import is caught too.

Above the ROS-free layer there are the tools: ``campaign/`` (Monte Carlo campaigns) and
``recording/`` (MCAP files and reports) import no ROS either, but the flight software itself (the
vehicle of ``taem_sim`` and the guidance's ``prediction``, ``estimation``, ``laws`` and
``guidance`` packages) imports none of them, nor ``ros`` or ``cli``: what a node flies is what a
campaign flies, and data flows one way.
"""

import ast

import pytest

from conftest import REPO

ROS_MODULES = ("rclpy", "taem_msgs", "rcl_interfaces", "builtin_interfaces", "rosgraph_msgs", "std_msgs",
               "lifecycle_msgs", "diagnostic_msgs")
TOP_LEVEL_ONLY = {"ros", "cli"}
FLIGHT_PACKAGES = ("prediction", "estimation", "laws", "guidance")
TOOL_PACKAGES = tuple(f"taem_guidance.{name}" for name in ("campaign", "recording", "cli", "ros")) + ("taem_sim.ros",)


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


def _flight_modules():
    yield from sorted(path for path in (REPO / "taem_sim").glob("*.py"))
    for package in FLIGHT_PACKAGES:
        yield from sorted((REPO / "taem_guidance" / package).rglob("*.py"))


@pytest.mark.parametrize("path", list(_flight_modules()), ids=lambda p: str(p.relative_to(REPO)))
def test_flight_software_imports_no_tool(path):
    tools = sorted(name for name in _imported(path) if name.startswith(TOOL_PACKAGES))
    assert not tools, f"{path.relative_to(REPO)} is flight software and imports the tools {tools}"


@pytest.mark.parametrize("path", sorted((REPO / "taem_sim").rglob("*.py")), ids=lambda p: str(p.relative_to(REPO)))
def test_the_vehicle_and_its_world_import_no_guidance_core(path):
    # taem_sim is what the guidance flies against; only its ros/ helpers may name the guidance's
    # types (the one place messages are converted), never the simulator's core.
    if "ros" in path.relative_to(REPO / "taem_sim").parts:
        return
    guidance = sorted(name for name in _imported(path) if name.startswith("taem_guidance"))
    assert not guidance, f"{path.relative_to(REPO)} is the simulator's core and imports {guidance}"


def test_core_modules_found():
    names = {path.relative_to(REPO).as_posix() for path in _core_modules()}
    assert {"taem_sim/dynamics.py", "taem_sim/truth.py", "taem_guidance/guidance/core.py",
            "taem_guidance/prediction/optimize.py", "taem_guidance/recording/mcap_io.py"} <= names
    assert len(list(_flight_modules())) > 30


@pytest.mark.parametrize("path", [p for package in ("taem_sim", "taem_guidance") for p in (REPO / package).rglob("*.py")],
                         ids=lambda p: str(p.relative_to(REPO)))
def test_no_module_is_over_700_lines(path):
    # One concept a module: a longer one holds several, and is split by concept.
    assert len(path.read_text().splitlines()) <= 700


"""The compile report of ``taem_sim.kernels``: a node that compiles numba kernels says so.

Real numba compiles here (a kernel defined in this file, never cached), so the report cannot pass
without the compile events it reads.
"""

import numpy as np
from numba import njit

from taem_sim.kernels import REPORT_PREFIX, CompileReport


@njit
def _outer(x):
    return _inner(x) + 1.0


@njit
def _inner(x):
    return np.sqrt(x)


def test_a_compile_is_reported_kernel_by_kernel_with_its_total():
    lines: list[str] = []
    with CompileReport(lines.append) as report:
        assert _outer(4.0) == 3.0
    assert all(line.startswith(REPORT_PREFIX) for line in lines)
    # The outermost kernel only: its callee compiles inside it.
    assert report.kernels == [f"{__name__}._outer"]
    assert "compiling the kernels that have no cached build" in lines[0]
    assert lines[1] == f"{REPORT_PREFIX}compiling {__name__}._outer"
    assert lines[-1].startswith(f"{REPORT_PREFIX}compiled 1 kernels in ")


def test_a_kernel_already_compiled_costs_no_line():
    _outer(1.0)
    lines: list[str] = []
    with CompileReport(lines.append) as report:
        _outer(9.0)
    assert lines == [] and report.kernels == []


def test_a_new_specialization_is_a_compile_too():
    _outer(1.0)
    lines: list[str] = []
    with CompileReport(lines.append):
        _outer(np.float32(2.0))  # another signature: numba compiles it anew
    assert any("compiling" in line and "_outer" in line for line in lines)

"""The trained fallback law in guidance_node (real processes): bad law files refused at start-up, and
a lockstep flight whose every solve fails still gains over max L/D on the shipped law alone."""

import subprocess

import pytest
from taem_msgs.msg import AlphaCommand, FlightSummary

from guidance_probe import start_guidance, start_sim, stop, unsafe_commands
from taem_sim.case import FlightCase
from taem_sim.constants import FT_TO_M
from taem_sim.truth import TruthVehicle, fly

pytestmark = pytest.mark.ros


@pytest.mark.parametrize("file_text, says", [
    (None, "cannot read it"),
    ('{"format": "taem-trained-law", "version": 1, "form": "polynomial"', "is not valid JSON"),
    ('{"format": "taem-trained-law", "version": 1, "form": "spline"}', "form 'spline' is not one of"),
])
def test_bad_law_file_exits_2_with_one_line_at_start_up(ros_env, tmp_path, file_text, says):
    path = tmp_path / "law.json"
    if file_text is not None:
        path.write_text(file_text)
    done = subprocess.run([ros_env.bin("guidance_node"), "--ros-args", "-p", "fallback_law:=trained",
                           "-p", f"trained_law_file:={path}"], env=ros_env, capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 2
    assert "Traceback" not in done.stderr
    error_lines = [line for line in done.stderr.splitlines() if line.startswith("guidance_node: error:")]
    assert len(error_lines) == 1 and says in error_lines[0] and str(path) in error_lines[0], done.stderr


@pytest.mark.slow
@pytest.mark.timeout(400)
def test_with_every_solve_failing_the_trained_fallback_still_gains_over_max_ld(ros_env, probe, tmp_path):
    # No trained_law_file: the node finds the shipped law where the package installed it.
    guidance = start_guidance(ros_env, tmp_path, "solver_fault:=raise", "fallback_law:=trained")
    assert probe.wait_for_guidance(timeout_s=120.0), "guidance_node did not come up"  # room for a cold numba compile
    sim = start_sim(ros_env, tmp_path)
    summary = probe.wait_for_summary()
    stop(sim)
    assert summary.end_reason == FlightSummary.END_INTERFACE_ENERGY
    assert unsafe_commands(probe.commands) == []
    assert not probe.plans and {c.source for c in probe.commands} == {AlphaCommand.SOURCE_TRAINED}
    assert probe.status_where(lambda s: s.solve_exceptions >= 1) is not None
    max_ld_m = fly(TruthVehicle(FlightCase())).range_ft * FT_TO_M
    # The shipped law keeps about 2.9 of the optimum's 3.1 % (bench/trained_law.py); 2 % is a clear gain.
    assert summary.range >= 1.02 * max_ld_m
    stop(guidance)

"""Max-L/D and quasi-equilibrium-glide laws (taem_guidance.laws.qeg) and their offline flights (thesis Sec. 4.4)."""

import json

import numpy as np
import pytest

from taem_guidance.cli.main import main
from taem_guidance.laws.qeg import (
    NO_SOLUTION_ALPHA_DEG, QegMode, qeg_alpha_command_deg, qeg_initial_case, solve_qeg,
)
from taem_guidance.prediction.predict import QEG_MAX_STEP_FT, ControlLaw, integrate, qeg_shared_params
from taem_sim.aero import POLAR_CL1_PER_DEG
from taem_sim.case import FlightCase
from taem_sim.constants import ALPHA_MAX_DEG, ALPHA_MIN_DEG, GRAVITY_FPS2, MASS_SLUG, RAD_TO_DEG, WING_AREA_FT2
from taem_sim.dynamics import aerodynamic_forces, flight_condition, time_rates

CASE = FlightCase()
# States across the QEG region of the drag valley (Figs. 4.1, 4.5), every one solved by both modes.
VELOCITIES_FPS = np.array([400.0, 600.0, 800.0, 1000.0, 1200.0, 1500.0, 1500.0])
ALTITUDES_FT = np.array([12000.0, 25000.0, 40000.0, 55000.0, 65000.0, 70000.0, 78000.0])
# Slow and high, fast and low: neither QEG has a solution there (the blank regions of Figs. 4.1, 4.5).
NO_SOLUTION_VELOCITIES_FPS = np.array([300.0, 1600.0])
NO_SOLUTION_ALTITUDES_FT = np.array([80000.0, 10000.0])


def qeg_flight(law: ControlLaw, lambda_cl_per_s: float, feedback: bool, max_step_ft: float = QEG_MAX_STEP_FT) -> dict:
    """Final state of a QEG flight of the nominal case from its own QEG initial flight-path angle (RangeSim.m)."""
    gamma0 = float(solve_qeg(QegMode(int(law)), CASE.velocity_fps, CASE.altitude_ft).flight_path_angle_rad)
    state = np.array([[CASE.velocity_fps, gamma0, 0.0, 0.0]])
    return integrate(law, CASE.initial_energy_ft, CASE.final_energy_ft, state, np.zeros((1, 0)),
                     qeg_shared_params(lambda_cl_per_s, feedback), max_step_ft=max_step_ft).final()


@pytest.mark.parametrize("mode, gamma0_deg", [(QegMode.CDPQEG, -7.5588), (QegMode.CVQEG, -20.3272)])
def test_qeg_initial_flight_path_angle_matches_thesis(mode, gamma0_deg):
    # Table 4.2: about -7.56 and -20.3 deg; the independent port: -7.559 and -20.33 deg.
    solution = solve_qeg(mode, CASE.velocity_fps, CASE.altitude_ft)
    assert solution.converged
    assert solution.flight_path_angle_rad * RAD_TO_DEG == pytest.approx(gamma0_deg, abs=1e-3)


@pytest.mark.parametrize("mode, gamma0_deg", [(QegMode.CDPQEG, -7.5588), (QegMode.CVQEG, -20.3272)])
def test_qeg_initial_case_starts_at_the_qeg_flight_path_angle(mode, gamma0_deg):
    case = qeg_initial_case(CASE, mode)
    assert case.flight_path_angle_deg == pytest.approx(gamma0_deg, abs=1e-3)
    assert (case.velocity_fps, case.altitude_ft, case.final_energy_ft) == (CASE.velocity_fps, CASE.altitude_ft,
                                                                          CASE.final_energy_ft)
    with pytest.raises(ValueError, match="conditions have no solution at V0 = 300 ft/s"):
        qeg_initial_case(FlightCase(velocity_fps=300.0, altitude_ft=80000.0), mode)


@pytest.mark.parametrize("mode", list(QegMode))
def test_qeg_solution_is_an_equilibrium_of_the_equations_of_motion(mode):
    solution = solve_qeg(mode, VELOCITIES_FPS, ALTITUDES_FT)
    assert solution.converged.all()
    assert np.all((solution.alpha_deg >= ALPHA_MIN_DEG) & (solution.alpha_deg <= ALPHA_MAX_DEG))
    # Checked with the simulator's own equations of motion, not the solver's residuals.
    velocity_rate, gamma_rate, _, _ = time_rates(VELOCITIES_FPS, solution.flight_path_angle_rad, ALTITUDES_FT,
                                                 solution.alpha_deg)
    _, dynamic_pressure, density, density_gradient = flight_condition(VELOCITIES_FPS, ALTITUDES_FT)
    pressure_rate = (0.5 * density_gradient * VELOCITIES_FPS**3 * np.sin(solution.flight_path_angle_rad)
                     + density * VELOCITIES_FPS * velocity_rate)
    assert np.abs(gamma_rate).max() < 1e-9  # rad/s
    if mode == QegMode.CVQEG:
        assert np.abs(velocity_rate).max() < 1e-6  # ft/s^2
    else:
        assert np.abs(pressure_rate).max() < 1e-6  # psf/s
        assert np.abs(velocity_rate).max() > 1e-2  # a different equilibrium from CVQEG's
    np.testing.assert_allclose(solution.dynamic_pressure_psf, dynamic_pressure)


def test_qeg_solution_drag_is_that_of_the_aerodynamic_model():
    solution = solve_qeg(QegMode.CDPQEG, VELOCITIES_FPS, ALTITUDES_FT)
    _, drag = aerodynamic_forces(VELOCITIES_FPS, ALTITUDES_FT, solution.alpha_deg)
    np.testing.assert_allclose(solution.drag_lbf, drag, rtol=1e-12)


def test_qeg_solve_broadcasts_velocity_against_altitude():
    solution = solve_qeg(QegMode.CDPQEG, VELOCITIES_FPS[None, :3], ALTITUDES_FT[:2, None])
    assert solution.alpha_deg.shape == solution.converged.shape == (2, 3)
    single = solve_qeg(QegMode.CDPQEG, VELOCITIES_FPS[2], ALTITUDES_FT[1])
    assert single.flight_path_angle_rad == solution.flight_path_angle_rad[1, 2]


@pytest.mark.parametrize("mode", list(QegMode))
def test_no_qeg_solution_gives_nan_and_a_zero_command(mode):
    solution = solve_qeg(mode, NO_SOLUTION_VELOCITIES_FPS, NO_SOLUTION_ALTITUDES_FT)
    assert not solution.converged.any()
    for values in (solution.alpha_deg, solution.flight_path_angle_rad, solution.drag_lbf,
                   solution.dynamic_pressure_psf):
        assert np.isnan(values).all()
    for feedback in (True, False):
        command = qeg_alpha_command_deg(mode, NO_SOLUTION_VELOCITIES_FPS, -0.1, NO_SOLUTION_ALTITUDES_FT,
                                        feedback=feedback)
        np.testing.assert_array_equal(command, NO_SOLUTION_ALPHA_DEG)
    assert NO_SOLUTION_ALPHA_DEG == 0.0


@pytest.mark.parametrize("mode", list(QegMode))
def test_open_loop_command_is_the_qeg_reference(mode):
    solution = solve_qeg(mode, VELOCITIES_FPS, ALTITUDES_FT)
    command = qeg_alpha_command_deg(mode, VELOCITIES_FPS, solution.flight_path_angle_rad + 0.2, ALTITUDES_FT,
                                    feedback=False)
    np.testing.assert_array_equal(command, solution.alpha_deg)


def test_feedback_gain_is_placed_as_in_eom_m():
    # EOM.m by hand: K = (g/V sin(gamma_ref) - lambda) / (rho V S CL1 / (2 m)) (deg/rad), then
    # alpha = (alpha_ref*d2r - K*(gamma - gamma_ref))*r2d.
    velocity, altitude, lambda_cl = 1200.0, 65000.0, -0.02
    reference = solve_qeg(QegMode.CDPQEG, velocity, altitude)
    _, _, density, _ = flight_condition(velocity, altitude)
    gain = ((GRAVITY_FPS2 / velocity * np.sin(reference.flight_path_angle_rad) - lambda_cl)
            / (density * velocity * WING_AREA_FT2 * POLAR_CL1_PER_DEG / (2.0 * MASS_SLUG)))
    error_rad = 1e-3
    expected = (reference.alpha_deg / RAD_TO_DEG - gain * error_rad) * RAD_TO_DEG
    assert ALPHA_MIN_DEG < expected < ALPHA_MAX_DEG
    command = qeg_alpha_command_deg(QegMode.CDPQEG, velocity, reference.flight_path_angle_rad + error_rad, altitude,
                                    lambda_cl_per_s=lambda_cl)
    assert command == pytest.approx(expected, rel=1e-12)
    # Above the reference the vehicle is pitched down, below it up (Sec. 4.4 sign convention).
    assert command < reference.alpha_deg
    assert qeg_alpha_command_deg(QegMode.CDPQEG, velocity, reference.flight_path_angle_rad - error_rad, altitude,
                                 lambda_cl_per_s=lambda_cl) > reference.alpha_deg


@pytest.mark.parametrize("mode", list(QegMode))
@pytest.mark.parametrize("feedback", [True, False])
def test_command_is_finite_and_within_limits_far_outside_the_envelope(mode, feedback):
    rng = np.random.default_rng(7)
    count = 4000
    velocity = np.concatenate([rng.uniform(1.0, 30000.0, count), [1e-6, 1e5, 539.0]])
    altitude = np.concatenate([rng.uniform(-50000.0, 500000.0, count), [10000.0, 0.0, 1e6]])
    gamma = np.concatenate([rng.uniform(-np.pi, np.pi, count), [0.0, -1.5, 3.0]])
    for lambda_cl in (-1.0, -0.05, -1e-4):
        command = qeg_alpha_command_deg(mode, velocity, gamma, altitude, lambda_cl_per_s=lambda_cl, feedback=feedback)
        assert np.isfinite(command).all()
        assert command.min() >= ALPHA_MIN_DEG and command.max() <= ALPHA_MAX_DEG
    # Inside the valley the command is bounded too, with large flight-path-angle errors.
    command = qeg_alpha_command_deg(mode, VELOCITIES_FPS, np.full(VELOCITIES_FPS.shape, 1.0), ALTITUDES_FT)
    np.testing.assert_array_equal(command, ALPHA_MIN_DEG)


def test_command_rejects_a_non_finite_eigenvalue_and_an_unknown_mode():
    with pytest.raises(ValueError, match="lambda_cl_per_s"):
        qeg_alpha_command_deg(QegMode.CDPQEG, 1500.0, -0.1, 70000.0, lambda_cl_per_s=float("nan"))
    with pytest.raises(ValueError):
        solve_qeg(3, 1500.0, 70000.0)


def test_closed_loop_cdpqeg_range_matches_thesis():
    # Fig. 4.25 / Sec. 4.4: the best QEG trial, lambda_CL = -0.02 1/s, 471,793.2 ft (independent
    # port: 471,790 ft). Measured 471,796 ft; pinned to 0.1 % (the brief asks for 1 %).
    final = qeg_flight(ControlLaw.CDPQEG, -0.02, True)
    assert final["range_ft"] == pytest.approx(471793.2, rel=1e-3)


@pytest.mark.parametrize("law, time_s", [(ControlLaw.CDPQEG, 619.1), (ControlLaw.CVQEG, 118.5)])
def test_open_loop_qeg_flight_time_matches_thesis(law, time_s):
    # Sec. 4.4 (Figs. 4.9-4.16, K_gamma = 0): CVQEG 118.5 s, CDPQEG 619.1 s. Measured 118.52 and
    # 619.08 s; pinned to 0.1 %.
    final = qeg_flight(law, -0.05, False)
    assert final["time_s"] == pytest.approx(time_s, rel=1e-3)


def test_closed_loop_range_is_insensitive_to_the_eigenvalue_as_in_fig_4_25():
    # Fig. 4.25: the closed-loop CDPQEG range stays nearly constant for lambda_CL in [-0.06, -0.01]
    # and above the open loop's; both stay below max L/D (508,991 ft).
    ranges = [qeg_flight(ControlLaw.CDPQEG, lambda_cl, True)["range_ft"] for lambda_cl in (-0.06, -0.01)]
    open_loop = qeg_flight(ControlLaw.CDPQEG, -0.05, False)["range_ft"]
    assert max(ranges) - min(ranges) < 0.002 * max(ranges)
    assert open_loop < min(ranges) < max(ranges) < 508991.2


def test_qeg_step_is_converged():
    # The EOM.m gain makes the closed loop stiff; QEG_MAX_STEP_FT must resolve it for the
    # steepest eigenvalue of Fig. 4.25. Halving the step moves the range by under 0.01 %.
    coarse = qeg_flight(ControlLaw.CDPQEG, -0.06, True)["range_ft"]
    fine = qeg_flight(ControlLaw.CDPQEG, -0.06, True, QEG_MAX_STEP_FT / 2.0)["range_ft"]
    assert coarse == pytest.approx(fine, rel=1e-4)


def run_cli(capsys, *args: str) -> tuple[int, str, str]:
    status = main(["simulate", *args])
    out, err = capsys.readouterr()
    return status, out, err


def test_simulate_cdpqeg_starts_from_its_qeg_flight_path_angle(capsys):
    status, out, _ = run_cli(capsys, "--controller", "cdpqeg", "--lambda-cl", "-0.02", "--json")
    result = json.loads(out)
    assert status == 0
    assert result["initial"]["flight_path_angle_deg"] == pytest.approx(-7.5588, abs=1e-3)
    assert result["range_ft"] == pytest.approx(471793.2, rel=1e-3)


def test_simulate_open_loop_and_explicit_initial_flight_path_angle(capsys):
    status, out, _ = run_cli(capsys, "--controller", "cvqeg", "--open-loop", "--json")
    assert status == 0 and json.loads(out)["time_s"] == pytest.approx(118.5, rel=1e-3)
    status, out, _ = run_cli(capsys, "--controller", "cdpqeg", "--gamma0-deg", "-3", "--json")
    assert status == 0 and json.loads(out)["initial"]["flight_path_angle_deg"] == -3.0
    status, out, _ = run_cli(capsys, "--json")
    assert status == 0 and json.loads(out)["initial"]["flight_path_angle_deg"] == CASE.flight_path_angle_deg


@pytest.mark.parametrize("args, message", [
    (["--controller", "cdpqeg", "--lambda-cl", "0"], "negative"),
    (["--controller", "cdpqeg", "--lambda-cl", "nan"], "negative"),
    (["--controller", "cdpqeg", "--lambda-cl", "-0.02", "--open-loop"], "give one"),
    (["--controller", "max-ld", "--open-loop"], "apply to cvqeg and cdpqeg only"),
    (["--controller", "cdpqeg", "--v0-fps", "300", "--h0-ft", "80000"], "no solution"),
])
def test_simulate_rejects_bad_qeg_flags_in_one_line(capsys, args, message):
    status, out, err = run_cli(capsys, *args)
    assert status == 2 and out == ""
    assert message in err and len(err.strip().splitlines()) == 1

"""taem_guidance.prediction.predict: the fixed-step RK4 in energy height against scipy's solve_ivp on the same
equations, its order of convergence, batched integration against one-at-a-time, and where a
prediction stops being a glide (``Trajectory.breakdown``)."""

import dataclasses

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from taem_guidance.prediction.predict import (
    DEFAULT_MAX_STEP_FT, BreakdownReason, ControlLaw, PredictionModel, integrate, predict_profile,
    predict_sensitivities,
)
from taem_guidance.prediction import model_air
from taem_guidance.prediction.profile import node_energies_ft
from taem_sim.air_profile import Atmosphere
from taem_sim.aero import alpha_star_deg
from taem_sim.case import FlightCase
from taem_sim.dispersions import Dispersions
from taem_sim.dynamics import altitude_from_energy_ft, energy_height_ft, energy_rates, flight_condition
from taem_sim.truth import TruthVehicle, fly

CASE = FlightCase()
INITIAL_STATE = np.array([CASE.velocity_fps, CASE.flight_path_angle_rad, 0.0, 0.0])
NODES_17 = node_energies_ft(CASE.initial_energy_ft, CASE.final_energy_ft, 17)
# A profile that exercises every node: up to +-1.5 deg of deviation from max L/D, 1.5 periods.
DEVIATIONS_17_DEG = 1.5 * np.sin(np.linspace(0.0, 3.0 * np.pi, 17))


def _reference_final_state(initial_energy_ft, final_energy_ft, node_energies, deviations_deg, rtol=1e-10):
    """(V, gamma, R, t) at e_f by DOP853 on taem_sim.dynamics.energy_rates, alpha = alpha* + dalpha(e).

    The deviation is interpolated with np.interp (held beyond the end nodes, as lininterp.m), not
    with the predictor's own code. At rtol 1e-10 DOP853 and RK45 agree to 0.005 ft in range.
    """
    def rates(energy_ft, state):
        velocity, gamma = state[0:1], state[1:2]
        mach, _, _, _ = flight_condition(velocity, altitude_from_energy_ft(energy_ft, velocity))
        alpha_deg = alpha_star_deg(mach) + np.interp(energy_ft, node_energies, deviations_deg)
        return np.concatenate(energy_rates(energy_ft, velocity, gamma, alpha_deg))

    solution = solve_ivp(rates, (initial_energy_ft, final_energy_ft), INITIAL_STATE, method="DOP853", rtol=rtol,
                         atol=1e-9)
    assert solution.success
    return solution.y[:, -1]


def _rk4_final_state(final_energy_ft, node_energies, deviations_deg, max_step_ft=DEFAULT_MAX_STEP_FT):
    trajectory = predict_profile(CASE.initial_energy_ft, final_energy_ft, INITIAL_STATE, node_energies,
                                 deviations_deg, max_step_ft)
    return np.array([trajectory.velocity_fps[-1, 0], trajectory.flight_path_angle_rad[-1, 0],
                     trajectory.range_ft[-1, 0], trajectory.time_s[-1, 0]])


# (node energies, deviations): max L/D on the grid of `taem simulate` (nodes at e_f and e_0 only) and
# on the 17-node grid of the optimizer, and a 17-node profile with non-zero deviations.
PROFILES = {
    "max-ld": (np.array([CASE.final_energy_ft, CASE.initial_energy_ft]), np.zeros(2)),
    "max-ld, 17 nodes": (NODES_17, np.zeros(17)),
    "17-node profile": (NODES_17, DEVIATIONS_17_DEG),
}


@pytest.fixture(scope="module")
def references():
    return {name: _reference_final_state(CASE.initial_energy_ft, CASE.final_energy_ft, *profile)
            for name, profile in PROFILES.items()}


@pytest.mark.parametrize("profile", PROFILES)
def test_rk4_with_default_step_agrees_with_solve_ivp(references, profile):
    """500-ft steps vs DOP853 at rtol 1e-10. Measured differences in range: -0.91 ft (max L/D as
    `taem simulate` flies it), +0.24 ft (max L/D on 17 nodes), +1.01 ft (17-node profile); time
    at most 0.0022 s, velocity 0.018 ft/s, gamma 3.0e-5 rad. Tolerances: 1.5 ft, 0.005 s,
    0.05 ft/s, 1e-4 rad."""
    reference = references[profile]
    velocity, gamma, range_ft, time_s = _rk4_final_state(CASE.final_energy_ft, *PROFILES[profile])
    print(f"\n{profile}: range {range_ft:.3f} ft, reference {reference[2]:.3f} ft, difference "
          f"{range_ft - reference[2]:+.3f} ft, time {time_s - reference[3]:+.2e} s, velocity "
          f"{velocity - reference[0]:+.2e} ft/s, gamma {gamma - reference[1]:+.2e} rad")
    assert range_ft == pytest.approx(reference[2], abs=1.5)
    assert time_s == pytest.approx(reference[3], abs=0.005)
    assert velocity == pytest.approx(reference[0], abs=0.05)
    assert gamma == pytest.approx(reference[1], abs=1e-4)


@pytest.mark.parametrize("profile", PROFILES)
def test_rk4_range_error_shrinks_as_step_squared_across_mach_kinks(references, profile):
    """Over the whole flight the error is not fourth order: alpha*(Mach) and the Mach blend of the
    aerodynamics have kinks at the 14 Mach nodes, with which no energy grid can align,
    so each crossing leaves an O(h^2) error of either sign. Measured |range error| / h^2 at
    h = 500, 250, 125, 62.5 ft: at most 7.6e-6 ft^-1, the sign changing between halvings (max
    L/D: -0.91, +0.06, +0.11, -0.013 ft); pinned at 1e-5 h^2 (2.5 ft at 500 ft, 0.04 ft at 62.5)."""
    for step_ft in (500.0, 250.0, 125.0, 62.5):
        _, _, range_ft, _ = _rk4_final_state(CASE.final_energy_ft, *PROFILES[profile], step_ft)
        assert abs(range_ft - references[profile][2]) <= 1e-5 * step_ft**2, step_ft


def test_rk4_is_fourth_order_inside_one_mach_interval():
    """From TAEM start down 4,000 ft of energy the Mach number stays in [1.47, 1.55], inside one
    interval of the model: no kink, and halving the step divides the range and time errors by
    16.0 (measured 16.00-16.05 at 1000 -> 500 -> 250 -> 125 ft). Richardson ratios of successive
    differences, tolerance [15, 17]."""
    final_energy_ft = CASE.initial_energy_ft - 4000.0
    nodes = np.array([final_energy_ft, CASE.initial_energy_ft])
    finals = np.array([_rk4_final_state(final_energy_ft, nodes, np.zeros(2), step_ft)
                       for step_ft in (1000.0, 500.0, 250.0, 125.0)])
    differences = np.diff(finals, axis=0)
    ratios = differences[:-1] / differences[1:]
    for column in (2, 3):  # range, time
        assert np.all((15.0 <= ratios[:, column]) & (ratios[:, column] <= 17.0)), ratios[:, column]


def test_batched_profiles_equal_profiles_integrated_alone():
    """The optimizer's finite-difference gradient integrates all perturbations as one batch: each
    row must be exactly the trajectory it would be alone (bit-identical: measured 0 difference;
    numba compiles without fastmath, and no operation mixes rows)."""
    deviations = np.random.default_rng(7).uniform(-2.0, 2.0, (18, 17))
    deviations[0] = 0.0
    batch = predict_profile(CASE.initial_energy_ft, CASE.final_energy_ft, INITIAL_STATE, NODES_17, deviations)
    for i, row in enumerate(deviations):
        alone = predict_profile(CASE.initial_energy_ft, CASE.final_energy_ft, INITIAL_STATE, NODES_17, row)
        np.testing.assert_array_equal(batch.velocity_fps[:, i], alone.velocity_fps[:, 0])
        np.testing.assert_array_equal(batch.flight_path_angle_rad[:, i], alone.flight_path_angle_rad[:, 0])
        np.testing.assert_array_equal(batch.range_ft[:, i], alone.range_ft[:, 0])
        np.testing.assert_array_equal(batch.time_s[:, i], alone.time_s[:, 0])
    assert np.ptp(batch.range_ft[-1]) > 1e4  # the rows really are different trajectories


def _max_ld(states: np.ndarray, final_energy_ft: float = CASE.final_energy_ft,
            model: PredictionModel = PredictionModel()):
    """Max L/D (zero deviations) from each row of ``states`` at the nominal initial energy."""
    nodes = np.array([final_energy_ft, CASE.initial_energy_ft])
    return integrate(ControlLaw.PROFILE, CASE.initial_energy_ft, final_energy_ft, np.atleast_2d(states),
                     np.zeros((np.atleast_2d(states).shape[0], 2)), nodes, nodes, model=model)


def test_glide_to_the_interface_has_no_breakdown():
    assert _max_ld(INITIAL_STATE).breakdown() is None


_STEP = 5


@pytest.mark.parametrize("field, corrupt", [
    ("velocity_fps", lambda v, k: -1.0),
    ("velocity_fps", lambda v, k: np.nan),
    ("velocity_fps", lambda v, k: 1.6 * v[k - 1]),   # a 60 % jump in one energy step
    ("flight_path_angle_rad", lambda g, k: 1.6),     # above 90 deg
    ("flight_path_angle_rad", lambda g, k: g[k - 1] - 1.2),  # a 1.2 rad jump in one step
    ("time_s", lambda t, k: t[k - 1]),               # time does not advance
    ("range_ft", lambda r, k: np.inf),
], ids=["negative V", "NaN V", "V jump", "gamma 90 deg", "gamma jump", "time stalls", "infinite range"])
def test_breakdown_is_the_first_point_that_is_not_a_glide(field, corrupt):
    glide = _max_ld(np.vstack([INITIAL_STATE, INITIAL_STATE]))
    values = getattr(glide, field).copy()
    values[_STEP, 1] = corrupt(values[:, 1], _STEP)
    values[_STEP + 1:, 1] = values[_STEP, 1]
    breakdown = dataclasses.replace(glide, **{field: values}).breakdown()
    assert breakdown is not None
    assert (breakdown.reason, breakdown.trajectory_index, breakdown.step_index) == (BreakdownReason.INTEGRATION, 1,
                                                                                      _STEP)
    assert breakdown.last_valid_energy_height_ft == glide.energy_height_ft[_STEP - 1]
    assert str(breakdown).startswith(f"the energy-height integration breaks down below energy height "
                                     f"{glide.energy_height_ft[_STEP - 1]:.1f} ft, where the dynamic pressure is")


def test_breakdown_reports_ground_contact_where_the_glide_goes_below_the_ground():
    # Max L/D towards e_f = 155 ft (100 ft/s at the ground): the glide reaches h = 0 first.
    final_energy_ft = float(energy_height_ft(100.0, 0.0))
    glide = _max_ld(INITIAL_STATE, final_energy_ft)
    breakdown = glide.breakdown()
    assert breakdown is not None and breakdown.reason == BreakdownReason.GROUND_CONTACT
    k = breakdown.step_index
    altitude = glide.altitude_ft[:, 0]
    assert altitude[k] < 0.0 <= altitude[:k].min()
    assert breakdown.altitude_ft == altitude[k] and breakdown.time_s == glide.time_s[k, 0]
    assert str(breakdown).startswith(f"the vehicle reaches the ground (altitude {altitude[k]:.0f} ft at energy height "
                                     f"{glide.energy_height_ft[k]:.1f} ft")


def test_breakdown_of_a_slow_start_names_its_batch_column_and_low_dynamic_pressure():
    # 150 ft/s at ~104,600 ft (0.3 psf): one energy step jumps to a non-physical state.
    states = np.array([INITIAL_STATE, [150.0, 0.0, 0.0, 0.0]])
    breakdown = _max_ld(states).breakdown()
    assert breakdown is not None
    assert (breakdown.reason, breakdown.trajectory_index) == (BreakdownReason.INTEGRATION, 1)
    assert breakdown.last_valid_dynamic_pressure_psf < 1.0


# Lift, drag, density and a sheared headwind: the robust guidance's estimates, or the truth's own values.
DISPERSED = dict(lift_scale=0.95, drag_scale=1.05, density_scale=0.9, tailwind_fps=-50.0, tailwind_shear_per_s=-0.001)


@pytest.mark.parametrize("model", [{}, {"tailwind_shear_per_s": 0.0015, "tailwind_fps": 30.0}, DISPERSED],
                         ids=["nominal", "sheared tailwind", "dispersed"])
def test_predictor_with_the_true_dispersions_flies_what_the_truth_flies(model):
    """The energy-height rates with the model's factors and wind are those of the time-domain
    equations the truth vehicle flies: max L/D predicted with the truth's own dispersions lands
    where the truth does (RK4 in time, 0.05 s steps). Measured: range +0.9 to +2.4 ft, time
    0.005 s, velocity 0.006 ft/s, altitude 0.08 ft; the nominal case's 1.7 ft is the two schemes'
    own difference. Tolerances 3 ft, 0.01 s, 0.02 ft/s, 0.2 ft."""
    truth = fly(TruthVehicle(CASE, Dispersions(**model)))
    predicted = _max_ld(INITIAL_STATE, model=PredictionModel(**model)).final()
    assert truth.range_ft == pytest.approx(predicted["range_ft"], abs=3.0)
    assert truth.time_s == pytest.approx(predicted["time_s"], abs=0.01)
    assert truth.velocity_fps == pytest.approx(predicted["velocity_fps"], abs=0.02)
    assert truth.altitude_ft == pytest.approx(predicted["altitude_ft"], abs=0.2)


def _air(dispersions: Dispersions) -> dict:
    """A model atmosphere: the truth's air of ``dispersions`` as factors on the thesis's (model_air)."""
    return {"air": model_air.from_air_table(dispersions.air_table(CASE))}


@pytest.mark.parametrize("node_count, model", [
    (17, {}), (5, DISPERSED),
    (9, _air(Dispersions(atmosphere=Atmosphere("msis", latitude_deg=28.5, longitude_deg=-80.6,
                                                time_utc="2026-07-15T12:00")))),
    (9, _air(Dispersions(density_perturbation_sigma=0.02, temperature_perturbation_sigma_k=3.0, seed=4))),
    (9, _air(Dispersions(jet_peak_tailwind_fps=-120.0)))],
    ids=["17 nodes", "5 nodes, dispersed", "NRLMSIS air", "perturbed air", "jet stream"])
def test_sensitivities_are_the_central_differences_of_the_predictor(node_count, model):
    """The forward tangent of the RK4 (``predict_sensitivities``) against central differences of
    the predictor itself (1e-4 deg steps): final range, velocity, flight-path angle and time, and
    the velocity and flight-path angle at every point. Measured relative error at most 3.3e-9
    (the differences' own truncation error); pinned at 1e-6. In a model atmosphere (piecewise-linear
    tables, model_air) too: a difference whose two trajectories straddle a node of a steep table
    would differ from the tangent (a 1e-3 deg step through the jet: 9 %), which is exact for the
    discrete map everywhere else."""
    nodes = node_energies_ft(CASE.initial_energy_ft, CASE.final_energy_ft, node_count)
    deviations = 1.5 * np.sin(np.linspace(0.0, 3.0 * np.pi, node_count))
    prediction_model = PredictionModel(**model)
    trajectory, sensitivities = predict_sensitivities(CASE.initial_energy_ft, CASE.final_energy_ft, INITIAL_STATE,
                                                      nodes, deviations, model=prediction_model)
    alone = predict_profile(CASE.initial_energy_ft, CASE.final_energy_ft, INITIAL_STATE, nodes, deviations,
                            model=prediction_model)
    # The same RK4; the two kernels' fused multiply-adds (predict.KERNEL_FASTMATH) fall differently: round-off.
    np.testing.assert_allclose(trajectory.range_ft, alone.range_ft, rtol=1e-13)
    step_deg = 1e-4
    steps = step_deg * np.eye(node_count)
    batch = predict_profile(CASE.initial_energy_ft, CASE.final_energy_ft, INITIAL_STATE, nodes,
                            np.vstack([deviations + steps, deviations - steps]), model=prediction_model)
    for name in ("range_ft", "velocity_fps", "flight_path_angle_rad", "time_s"):
        values = getattr(batch, name)
        central = (values[:, :node_count] - values[:, node_count:]) / (2.0 * step_deg)
        exact = getattr(sensitivities, name)
        scale = np.max(np.abs(exact[-1]))
        assert np.max(np.abs(exact[-1] - central[-1])) <= 1e-6 * scale, name
        if name in ("velocity_fps", "flight_path_angle_rad"):
            assert np.max(np.abs(exact - central)) <= 1e-6 * np.max(np.abs(exact)), name


@pytest.mark.parametrize("field, value, message", [
    ("lift_scale", 0.0, "lift_scale must be > 0"),
    ("density_scale", float("nan"), "density_scale must be a finite number"),
    ("tailwind_fps", float("inf"), "tailwind_fps must be a finite number"),
])
def test_prediction_model_refuses_what_is_no_model(field, value, message):
    with pytest.raises(ValueError, match=message):
        PredictionModel(**{field: value})

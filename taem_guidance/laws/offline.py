"""Offline flights of a control law in energy height, from a flight case to the A&L-interface energy.

The same batched RK4 predictor the guidance uses (``taem_guidance.prediction.predict``); ``optimal`` first solves
for the maximum-range profile (``taem_guidance.prediction.optimize``) and flies it; ``trained`` flies a trained
feedback law (``taem_guidance.laws.trained_law``).
"""

import numpy as np

from taem_guidance.laws.qeg import DEFAULT_LAMBDA_CL_PER_S
from taem_guidance.laws.trained_law import TrainedLaw
from taem_guidance.prediction.optimize import OptimizerOptions, optimize_case
from taem_guidance.prediction.predict import (
    DEFAULT_MAX_STEP_FT, NOMINAL_MODEL, QEG_MAX_STEP_FT, ControlLaw, PredictionModel, Trajectory, integrate,
    predict_profile, qeg_shared_params,
)
from taem_sim.case import FlightCase

CONTROLLERS = ("max-ld", "cvqeg", "cdpqeg", "optimal", "trained")
QEG_LAWS = {"cvqeg": ControlLaw.CVQEG, "cdpqeg": ControlLaw.CDPQEG}


def fly_law(law: TrainedLaw, case: FlightCase, theta: np.ndarray | None = None,
            max_step_ft: float = DEFAULT_MAX_STEP_FT, model: PredictionModel = NOMINAL_MODEL) -> Trajectory:
    """The trajectory of the trained ``law`` from ``case``; with ``theta`` (B, P), one trajectory per parameter row."""
    rows = law.theta_array[None, :] if theta is None else np.atleast_2d(theta)
    states = np.tile([case.velocity_fps, case.flight_path_angle_rad, 0.0, 0.0], (rows.shape[0], 1))
    return integrate(ControlLaw.TRAINED, case.initial_energy_ft, case.final_energy_ft, states, rows,
                     law.shared_params, max_step_ft=max_step_ft, model=model)


def fly(case: FlightCase, controller: str, lambda_cl_per_s: float = DEFAULT_LAMBDA_CL_PER_S,
        feedback: bool = True, node_count: int = OptimizerOptions().node_count,
        law: TrainedLaw | None = None, model: PredictionModel = NOMINAL_MODEL) -> Trajectory:
    """The trajectory of ``controller`` from ``case``; ``lambda_cl_per_s`` and ``feedback`` set the QEG laws,
    ``node_count`` the optimal profile, ``law`` the trained law; the vehicle and air are ``model``'s (the
    thesis's by default; the laws themselves command by their own nominal model)."""
    if controller == "trained":
        if law is None:
            raise ValueError("the trained controller needs a trained law (taem law train)")
        return fly_law(law, case, model=model)
    if controller == "optimal":
        plan = optimize_case(case, OptimizerOptions(node_count=node_count), model=model)
        if not plan.converged:
            raise ValueError(f"the {node_count}-node range optimization did not converge ({plan.status.name}: "
                             f"{plan.message}); there is no optimal profile to fly")
        state = np.array([case.velocity_fps, case.flight_path_angle_rad, 0.0, 0.0])
        return predict_profile(case.initial_energy_ft, case.final_energy_ft, state, plan.node_energies_ft,
                               plan.deviations_deg, model=model)
    if controller in QEG_LAWS:
        state = np.array([[case.velocity_fps, case.flight_path_angle_rad, 0.0, 0.0]])
        return integrate(QEG_LAWS[controller], case.initial_energy_ft, case.final_energy_ft, state, np.zeros((1, 0)),
                         qeg_shared_params(lambda_cl_per_s, feedback), max_step_ft=QEG_MAX_STEP_FT, model=model)
    if controller == "max-ld":
        nodes = np.array([case.final_energy_ft, case.initial_energy_ft])
        state = np.array([[case.velocity_fps, case.flight_path_angle_rad, 0.0, 0.0]])
        return integrate(ControlLaw.PROFILE, case.initial_energy_ft, case.final_energy_ft, state, np.zeros((1, 2)),
                         nodes, nodes, model=model)
    raise ValueError(f"unknown controller {controller!r}; choose from {', '.join(CONTROLLERS)}")

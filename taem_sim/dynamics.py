"""Point-mass equations of motion of the X-34 in the vertical plane (App. B.5, EOM.m).

Flat earth, constant gravity, angle of attack as the control. Two forms:

* in time, ``time_rates``: dV/dt, dgamma/dt, dh/dt, dR/dt, used by the simulator, with the truth
  dispersions (winds, aerodynamic and density scale factors) as explicit arguments;
* in energy height, ``energy_rates``: dV/de, dgamma/de, dR/de, dt/de, the thesis's formulation,
  used by prediction and optimization. Energy height e = h + V^2/(2g) strictly decreases
  (de/dt = -D V / (m g)), so it serves as the independent variable and fixes the end of the
  trajectory at the A&L-interface energy.

Units: ft, ft/s, rad for gamma, deg for alpha (as in App. B), lbf, slug. All functions accept
scalars or 1-D float64 arrays (one element per state) and are numba-compiled.
"""

import numpy as np
from numba import njit

from taem_sim.aero import polynomial_coefficients
from taem_sim.atmosphere import piecewise_thermal
from taem_sim.constants import GRAVITY_FPS2, MASS_SLUG, WING_AREA_FT2


@njit(cache=True)
def energy_height_ft(velocity_fps, altitude_ft):
    """Energy height e = h + V^2 / (2 g), ft."""
    return altitude_ft + velocity_fps * velocity_fps / (2.0 * GRAVITY_FPS2)


@njit(cache=True)
def altitude_from_energy_ft(energy_height_ft, velocity_fps):
    """Altitude h = e - V^2 / (2 g), ft."""
    return energy_height_ft - velocity_fps * velocity_fps / (2.0 * GRAVITY_FPS2)


@njit(cache=True)
def flight_condition(velocity_fps, altitude_ft, density_scale=1.0):
    """Mach number and dynamic pressure (psf), and the density (slug/ft^3) and its gradient.

    Returns (mach, dynamic_pressure_psf, density_slug_ft3, density_gradient_slug_ft4).
    """
    density, sound_speed_fps, density_gradient = piecewise_thermal(altitude_ft)
    density = density * density_scale
    mach = velocity_fps / sound_speed_fps
    return mach, 0.5 * density * velocity_fps * velocity_fps, density, density_gradient * density_scale


@njit(cache=True)
def aerodynamic_forces(velocity_fps, altitude_ft, alpha_deg, lift_scale=1.0, drag_scale=1.0, density_scale=1.0):
    """Lift and drag (lbf) of the polynomial model, with optional truth scale factors."""
    mach, dynamic_pressure_psf, _, _ = flight_condition(velocity_fps, altitude_ft, density_scale)
    lift_coefficient, drag_coefficient = polynomial_coefficients(alpha_deg, mach)
    force_scale = dynamic_pressure_psf * WING_AREA_FT2
    return force_scale * lift_coefficient * lift_scale, force_scale * drag_coefficient * drag_scale


@njit(cache=True)
def _rates_and_drag(velocity_fps, flight_path_angle_rad, altitude_ft, alpha_deg, tailwind_fps, tailwind_gradient_per_s,
                    lift_scale, drag_scale, density_scale):
    lift, drag = aerodynamic_forces(velocity_fps, altitude_ft, alpha_deg, lift_scale, drag_scale, density_scale)
    sin_gamma = np.sin(flight_path_angle_rad)
    cos_gamma = np.cos(flight_path_angle_rad)
    altitude_rate = velocity_fps * sin_gamma
    wind_rate = tailwind_gradient_per_s * altitude_rate
    velocity_rate = -drag / MASS_SLUG - GRAVITY_FPS2 * sin_gamma - wind_rate * cos_gamma
    gamma_rate = (lift / MASS_SLUG - GRAVITY_FPS2 * cos_gamma + wind_rate * sin_gamma) / velocity_fps
    range_rate = velocity_fps * cos_gamma + tailwind_fps
    return velocity_rate, gamma_rate, altitude_rate, range_rate, drag


@njit(cache=True)
def time_rates(velocity_fps, flight_path_angle_rad, altitude_ft, alpha_deg, tailwind_fps=0.0,
               tailwind_gradient_per_s=0.0, lift_scale=1.0, drag_scale=1.0, density_scale=1.0):
    """Time derivatives (dV/dt ft/s^2, dgamma/dt rad/s, dh/dt ft/s, dR/dt ft/s) of the air-relative state.

    V and gamma are relative to the air mass. A horizontal wind W(h) (``tailwind_fps`` positive
    along the track, ``tailwind_gradient_per_s`` = dW/dh) adds W to the ground speed and, through
    its shear, the inertial terms -dW/dt cos(gamma) and +dW/dt sin(gamma)/V (Miele's
    formulation); with no wind the equations are exactly those of EOM.m.
    """
    velocity_rate, gamma_rate, altitude_rate, range_rate, _ = _rates_and_drag(
        velocity_fps, flight_path_angle_rad, altitude_ft, alpha_deg, tailwind_fps, tailwind_gradient_per_s,
        lift_scale, drag_scale, density_scale)
    return velocity_rate, gamma_rate, altitude_rate, range_rate


@njit(cache=True)
def energy_rates(energy_height_ft, velocity_fps, flight_path_angle_rad, alpha_deg):
    """Derivatives with respect to energy height (dV/de 1/s, dgamma/de rad/ft, dR/de, dt/de s/ft).

    Each time rate of EOM.m divided by de/dt = -D V / (m g); the altitude is recovered from e.
    """
    altitude_ft = altitude_from_energy_ft(energy_height_ft, velocity_fps)
    velocity_rate, gamma_rate, _, range_rate, drag = _rates_and_drag(
        velocity_fps, flight_path_angle_rad, altitude_ft, alpha_deg, 0.0, 0.0, 1.0, 1.0, 1.0)
    time_per_energy = -MASS_SLUG * GRAVITY_FPS2 / (drag * velocity_fps)
    return (velocity_rate * time_per_energy, gamma_rate * time_per_energy, range_rate * time_per_energy,
            time_per_energy)

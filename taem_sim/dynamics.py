"""Point-mass equations of motion of the X-34 (App. B.5, EOM.m), and their extension with bank.

Flat earth, constant gravity, angle of attack as the control. Two forms:

* in time, ``time_rates``: dV/dt, dgamma/dt, dh/dt, dR/dt, used by the simulator, with the truth
  dispersions (winds, aerodynamic and density scale factors) as explicit arguments; its
  vertical plane is the special case of ``banked_time_rates_in_air``, the 3-DOF point mass with
  the bank angle as a second control, heading and crossrange as states and a crosswind;
* in energy height, ``energy_rates``: dV/de, dgamma/de, dR/de, dt/de, the thesis's formulation,
  used by prediction and optimization, with the same scale factors and a linear wind as explicit
  inputs (the model's estimates of them). Energy height e = h + V^2/(2g) (air-relative V)
  strictly decreases (de/dt = -D V / (m g) without wind shear), so it serves as the independent
  variable and fixes the end of the trajectory at the A&L-interface energy.
  ``air_data_point`` and ``energy_rates_point`` are the same at one state, with the partial
  derivatives the predictor's sensitivities need; they are what compiled loops call.

Units: ft, ft/s, rad for gamma, deg for alpha (as in App. B), lbf, slug. The functions not named
``*_point`` accept scalars or 1-D float64 arrays (one element per state); all but
``energy_rates`` are numba-compiled.
"""

import math

import numpy as np
from numba import njit

from taem_sim.aero import polynomial_coefficients, polynomial_point
from taem_sim.atmosphere import piecewise_thermal, piecewise_thermal_point
from taem_sim.constants import GRAVITY_FPS2, MASS_SLUG, WING_AREA_FT2


@njit(cache=True)
def energy_height_ft(velocity_fps, altitude_ft):
    """Energy height e = h + V^2 / (2 g), ft."""
    return altitude_ft + velocity_fps * velocity_fps / (2.0 * GRAVITY_FPS2)


@njit(cache=True, inline="always")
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
def flight_condition_point(velocity_fps, altitude_ft):
    """``flight_condition`` at one state (floats) of the nominal atmosphere: (Mach, dynamic pressure psf).

    The same arithmetic as the array form (test_dynamics.py: equal to the bit), without its per-call
    arrays: what the guidance's per-command path calls.
    """
    density, sound_speed_fps, _, _ = piecewise_thermal_point(altitude_ft)
    return velocity_fps / sound_speed_fps, 0.5 * density * velocity_fps * velocity_fps


@njit(cache=True)
def forces_in_air(velocity_fps, alpha_deg, density_slug_ft3, sound_speed_fps, lift_scale=1.0, drag_scale=1.0):
    """Lift and drag (lbf) of the polynomial model in air of the given density and speed of sound."""
    mach = velocity_fps / sound_speed_fps
    dynamic_pressure_psf = 0.5 * density_slug_ft3 * velocity_fps * velocity_fps
    lift_coefficient, drag_coefficient = polynomial_coefficients(alpha_deg, mach)
    force_scale = dynamic_pressure_psf * WING_AREA_FT2
    return force_scale * lift_coefficient * lift_scale, force_scale * drag_coefficient * drag_scale


@njit(cache=True)
def aerodynamic_forces(velocity_fps, altitude_ft, alpha_deg, lift_scale=1.0, drag_scale=1.0, density_scale=1.0):
    """Lift and drag (lbf) of the polynomial model in the thesis atmosphere, with optional truth scale factors."""
    density, sound_speed_fps, _ = piecewise_thermal(altitude_ft)
    return forces_in_air(velocity_fps, alpha_deg, density * density_scale, sound_speed_fps, lift_scale, drag_scale)


@njit(cache=True)
def banked_time_rates_in_air(velocity_fps, flight_path_angle_rad, heading_rad, alpha_deg, bank_rad, density_slug_ft3,
                             sound_speed_fps, tailwind_fps=0.0, crosswind_fps=0.0, tailwind_gradient_per_s=0.0,
                             crosswind_gradient_per_s=0.0, lift_scale=1.0, drag_scale=1.0):
    """Time derivatives of the 3-DOF point mass with bank: (dV/dt, dgamma/dt, dh/dt, dx/dt, dpsi/dt, dy/dt).

    Frame (the TAEM frame): origin below the TAEM start on the runway plane, x along the initial
    ground track, y to its left, z up (REP 103). The heading psi of the air-relative velocity is
    counted from x towards y; a positive bank sigma lowers the right wing and turns right (psi
    falls): dgamma/dt = (L cos(sigma)/m - g cos(gamma) + ...)/V, dpsi/dt = (-L sin(sigma)/m + ...)/(V
    cos(gamma)). The wind (W_x along x, W_y along y, functions of h) adds to the ground speed, and its
    rate dW/dt = dW/dh dh/dt enters as an inertial force (Miele's formulation). With sigma = psi = 0
    and no crosswind the first four are ``time_rates_in_air``'s, to the bit (x is the range).
    """
    lift, drag = forces_in_air(velocity_fps, alpha_deg, density_slug_ft3, sound_speed_fps, lift_scale, drag_scale)
    sin_gamma = np.sin(flight_path_angle_rad)
    cos_gamma = np.cos(flight_path_angle_rad)
    sin_psi = np.sin(heading_rad)
    cos_psi = np.cos(heading_rad)
    altitude_rate = velocity_fps * sin_gamma
    tailwind_rate = tailwind_gradient_per_s * altitude_rate
    crosswind_rate = crosswind_gradient_per_s * altitude_rate
    along_rate = tailwind_rate * cos_psi + crosswind_rate * sin_psi   # dW/dt along the horizontal velocity
    velocity_rate = -drag / MASS_SLUG - GRAVITY_FPS2 * sin_gamma - along_rate * cos_gamma
    gamma_rate = ((lift * np.cos(bank_rad) / MASS_SLUG - GRAVITY_FPS2 * cos_gamma + along_rate * sin_gamma)
                  / velocity_fps)
    heading_rate = ((-lift * np.sin(bank_rad) / MASS_SLUG + tailwind_rate * sin_psi - crosswind_rate * cos_psi)
                    / (velocity_fps * cos_gamma))
    horizontal_fps = velocity_fps * cos_gamma
    return (velocity_rate, gamma_rate, altitude_rate, horizontal_fps * cos_psi + tailwind_fps, heading_rate,
            horizontal_fps * sin_psi + crosswind_fps)


@njit(cache=True)
def time_rates_in_air(velocity_fps, flight_path_angle_rad, alpha_deg, density_slug_ft3, sound_speed_fps,
                      tailwind_fps=0.0, tailwind_gradient_per_s=0.0, lift_scale=1.0, drag_scale=1.0):
    """``time_rates`` in air of the given density (slug/ft^3) and speed of sound (ft/s) at the
    vehicle, whatever atmosphere they come from: the vertical plane of ``banked_time_rates_in_air``."""
    velocity_rate, gamma_rate, altitude_rate, range_rate, _, _ = banked_time_rates_in_air(
        velocity_fps, flight_path_angle_rad, 0.0, alpha_deg, 0.0, density_slug_ft3, sound_speed_fps, tailwind_fps, 0.0,
        tailwind_gradient_per_s, 0.0, lift_scale, drag_scale)
    return velocity_rate, gamma_rate, altitude_rate, range_rate


@njit(cache=True)
def time_rates(velocity_fps, flight_path_angle_rad, altitude_ft, alpha_deg, tailwind_fps=0.0,
               tailwind_gradient_per_s=0.0, lift_scale=1.0, drag_scale=1.0, density_scale=1.0):
    """Time derivatives (dV/dt ft/s^2, dgamma/dt rad/s, dh/dt ft/s, dR/dt ft/s) of the air-relative state.

    V and gamma are relative to the air mass. A horizontal wind W(h) (``tailwind_fps`` positive
    along the track, ``tailwind_gradient_per_s`` = dW/dh) adds W to the ground speed and, through
    its shear, the inertial terms -dW/dt cos(gamma) and +dW/dt sin(gamma)/V (Miele's
    formulation); with no wind the equations are exactly those of EOM.m. The thesis atmosphere,
    its density times ``density_scale``.
    """
    density, sound_speed_fps, _ = piecewise_thermal(altitude_ft)
    return time_rates_in_air(velocity_fps, flight_path_angle_rad, alpha_deg, density * density_scale,
                             sound_speed_fps, tailwind_fps, tailwind_gradient_per_s, lift_scale, drag_scale)


@njit(cache=True, inline="always")
def air_data_point(energy_height_ft, velocity_fps, density_scale=1.0, density_factor=1.0, density_factor_slope=0.0,
                   sound_speed_factor=1.0, sound_speed_factor_slope=0.0):
    """At one (e, V) (floats): altitude (ft), Mach, dynamic pressure (psf), and the derivatives of
    Mach and dynamic pressure with respect to V at fixed e (through V and through h = e - V^2/2g).

    The atmosphere is the thesis's with its density times ``density_scale`` x f(h) and its speed of
    sound times s(h): a model atmosphere given as factors on the thesis's (a forecast, or what the
    guidance learnt), f and s and their slopes df/dh, ds/dh (1/ft) taken at this altitude by the
    caller. With the defaults it is the thesis atmosphere times ``density_scale``, to the bit.

    Returns (altitude_ft, mach, dmach_dv, dynamic_pressure_psf, ddynamic_pressure_dv).
    """
    altitude_ft = altitude_from_energy_ft(energy_height_ft, velocity_fps)
    density, sound_speed_fps, density_gradient, sound_speed_gradient = piecewise_thermal_point(altitude_ft)
    density_gradient = (density_gradient * density_factor + density * density_factor_slope) * density_scale
    density = density * density_factor * density_scale
    sound_speed_gradient = sound_speed_gradient * sound_speed_factor + sound_speed_fps * sound_speed_factor_slope
    sound_speed_fps = sound_speed_fps * sound_speed_factor
    daltitude_dv = -velocity_fps / GRAVITY_FPS2
    mach = velocity_fps / sound_speed_fps
    dmach_dv = (1.0 - mach * sound_speed_gradient * daltitude_dv) / sound_speed_fps
    dynamic_pressure = 0.5 * density * velocity_fps * velocity_fps
    ddynamic_pressure_dv = density * velocity_fps + 0.5 * velocity_fps * velocity_fps * density_gradient * daltitude_dv
    return altitude_ft, mach, dmach_dv, dynamic_pressure, ddynamic_pressure_dv


@njit(cache=True, inline="always")
def energy_rates_point(velocity_fps, flight_path_angle_rad, alpha_deg, altitude_ft, mach, dmach_dv,
                       dynamic_pressure_psf, ddynamic_pressure_dv, lift_scale=1.0, drag_scale=1.0, tailwind_fps=0.0,
                       tailwind_shear_per_s=0.0):
    """Derivatives with respect to energy height at one state, and their partial derivatives.

    ``time_rates`` (lift and drag scale factors, density scale already in the air data of
    ``air_data_point``, tailwind W(h) = W0 + shear h) each divided by the energy rate of the
    air-relative energy height e = h + V^2/2g,

        edot = hdot + V Vdot / g = -V (D + m dW/dt cos(gamma)) / (m g),   dW/dt = shear V sin(gamma),

    which the truth vehicle's interface test uses too. Returns the rates (dV/de 1/s, dgamma/de
    rad/ft, dR/de, dt/de s/ft) followed by, for each rate in that order, its partial derivatives
    with respect to V (at fixed e and alpha), gamma and alpha (deg): 16 floats.
    """
    v = velocity_fps
    shear = tailwind_shear_per_s
    lift_c, drag_c, lift_c_alpha, drag_c_alpha, lift_c_mach, drag_c_mach = polynomial_point(alpha_deg, mach)
    force_scale = dynamic_pressure_psf * WING_AREA_FT2
    lift = force_scale * lift_c * lift_scale
    drag = force_scale * drag_c * drag_scale
    # At fixed alpha, V moves the forces through qbar and, via Mach, the coefficients.
    lift_v = WING_AREA_FT2 * lift_scale * (ddynamic_pressure_dv * lift_c + dynamic_pressure_psf * lift_c_mach
                                           * dmach_dv)
    drag_v = WING_AREA_FT2 * drag_scale * (ddynamic_pressure_dv * drag_c + dynamic_pressure_psf * drag_c_mach
                                           * dmach_dv)
    lift_a = force_scale * lift_scale * lift_c_alpha
    drag_a = force_scale * drag_scale * drag_c_alpha
    s = math.sin(flight_path_angle_rad)
    c = math.cos(flight_path_angle_rad)
    cos_2g = c * c - s * s
    # Air-relative velocity and flight-path angle rates (time_rates, Miele's wind terms).
    vdot = -drag / MASS_SLUG - GRAVITY_FPS2 * s - shear * v * s * c
    vdot_v = -drag_v / MASS_SLUG - shear * s * c
    vdot_g = -GRAVITY_FPS2 * c - shear * v * cos_2g
    vdot_a = -drag_a / MASS_SLUG
    numerator = lift / MASS_SLUG - GRAVITY_FPS2 * c + shear * v * s * s
    gdot = numerator / v
    gdot_v = (lift_v / MASS_SLUG + shear * s * s - gdot) / v
    gdot_g = (GRAVITY_FPS2 * s + 2.0 * shear * v * s * c) / v
    gdot_a = lift_a / (MASS_SLUG * v)
    rdot = v * c + tailwind_fps + shear * altitude_ft
    rdot_v = c - shear * v / GRAVITY_FPS2
    rdot_g = -v * s
    mg = MASS_SLUG * GRAVITY_FPS2
    edot = -v * drag / mg - shear * v * v * s * c / GRAVITY_FPS2
    edot_v = -(drag + v * drag_v) / mg - 2.0 * shear * v * s * c / GRAVITY_FPS2
    edot_g = -shear * v * v * cos_2g / GRAVITY_FPS2
    edot_a = -v * drag_a / mg
    tau = 1.0 / edot
    tau2 = tau * tau
    tau_v = -edot_v * tau2
    tau_g = -edot_g * tau2
    tau_a = -edot_a * tau2
    return (vdot * tau, gdot * tau, rdot * tau, tau,
            vdot_v * tau + vdot * tau_v, vdot_g * tau + vdot * tau_g, vdot_a * tau + vdot * tau_a,
            gdot_v * tau + gdot * tau_v, gdot_g * tau + gdot * tau_g, gdot_a * tau + gdot * tau_a,
            rdot_v * tau + rdot * tau_v, rdot_g * tau + rdot * tau_g, rdot * tau_a,
            tau_v, tau_g, tau_a)


@njit(cache=True, inline="always")
def banked_energy_rates_point(velocity_fps, flight_path_angle_rad, heading_rad, alpha_deg, bank_rad, altitude_ft,
                              mach, dmach_dv, dynamic_pressure_psf, ddynamic_pressure_dv, lift_scale, drag_scale,
                              tailwind_fps, tailwind_shear_per_s, rates, jacobian):
    """``energy_rates_point`` of the 3-DOF point mass with bank (``banked_time_rates_in_air``'s equations, the
    wind W(h) = W0 + shear h along x, no crosswind), in place: ``rates`` (6,) the derivatives with respect
    to energy height of (V, gamma, psi, x, y, t), ``jacobian`` (6, 5) their partials with respect to V (at
    fixed e and alpha), gamma, psi, alpha (deg) and sigma (rad). With sigma = psi = 0, rates (V, gamma, x, t)
    and their partials in V, gamma and alpha are ``energy_rates_point``'s (test_banked.py).
    """
    v = velocity_fps
    k = tailwind_shear_per_s
    lift_c, drag_c, lift_c_alpha, drag_c_alpha, lift_c_mach, drag_c_mach = polynomial_point(alpha_deg, mach)
    force_scale = dynamic_pressure_psf * WING_AREA_FT2
    lift = force_scale * lift_c * lift_scale / MASS_SLUG            # per unit mass from here on
    drag = force_scale * drag_c * drag_scale / MASS_SLUG
    lift_v = WING_AREA_FT2 * lift_scale * (ddynamic_pressure_dv * lift_c + dynamic_pressure_psf * lift_c_mach
                                           * dmach_dv) / MASS_SLUG
    drag_v = WING_AREA_FT2 * drag_scale * (ddynamic_pressure_dv * drag_c + dynamic_pressure_psf * drag_c_mach
                                           * dmach_dv) / MASS_SLUG
    lift_a = force_scale * lift_scale * lift_c_alpha / MASS_SLUG
    drag_a = force_scale * drag_scale * drag_c_alpha / MASS_SLUG
    s, c = math.sin(flight_path_angle_rad), math.cos(flight_path_angle_rad)
    sp, cp = math.sin(heading_rad), math.cos(heading_rad)
    sb, cb = math.sin(bank_rad), math.cos(bank_rad)
    g = GRAVITY_FPS2
    # dW/dt along the horizontal velocity, a = shear V sin(gamma) cos(psi) (Miele's inertial term).
    a = k * v * s * cp
    a_v, a_g, a_p = k * s * cp, k * v * c * cp, -k * v * s * sp
    vdot = -drag - g * s - a * c
    vdot_v, vdot_g, vdot_p, vdot_a = -drag_v - a_v * c, -g * c - a_g * c + a * s, -a_p * c, -drag_a
    numerator = lift * cb - g * c + a * s
    gdot = numerator / v
    gdot_v = (lift_v * cb + a_v * s - gdot) / v
    gdot_g, gdot_p = (g * s + a_g * s + a * c) / v, a_p * s / v
    gdot_a, gdot_b = lift_a * cb / v, -lift * sb / v
    horizontal = v * c
    turn = -lift * sb + k * v * s * sp
    pdot = turn / horizontal
    pdot_v = (-lift_v * sb + k * s * sp - pdot * c) / horizontal
    pdot_g = (k * v * c * sp + pdot * v * s) / horizontal
    pdot_p = k * v * s * cp / horizontal
    pdot_a, pdot_b = -lift_a * sb / horizontal, -lift * cb / horizontal
    xdot = horizontal * cp + tailwind_fps + k * altitude_ft
    xdot_v, xdot_g, xdot_p = c * cp - k * v / g, -v * s * cp, -horizontal * sp
    ydot = horizontal * sp
    ydot_v, ydot_g, ydot_p = c * sp, -v * s * sp, horizontal * cp
    edot = -v * (drag + a * c) / g
    edot_v = -(drag + a * c) / g - v * (drag_v + a_v * c) / g
    edot_g = -v * (a_g * c - a * s) / g
    edot_p = -v * a_p * c / g
    edot_a = -v * drag_a / g
    tau = 1.0 / edot
    tau2 = tau * tau
    tau_v, tau_g, tau_p, tau_a = -edot_v * tau2, -edot_g * tau2, -edot_p * tau2, -edot_a * tau2
    time_rates = (vdot, gdot, pdot, xdot, ydot)
    partials = ((vdot_v, vdot_g, vdot_p, vdot_a, 0.0), (gdot_v, gdot_g, gdot_p, gdot_a, gdot_b),
                (pdot_v, pdot_g, pdot_p, pdot_a, pdot_b), (xdot_v, xdot_g, xdot_p, 0.0, 0.0),
                (ydot_v, ydot_g, ydot_p, 0.0, 0.0))
    for i in range(5):
        rate = time_rates[i]
        rates[i] = rate * tau
        d = partials[i]
        jacobian[i, 0] = d[0] * tau + rate * tau_v
        jacobian[i, 1] = d[1] * tau + rate * tau_g
        jacobian[i, 2] = d[2] * tau + rate * tau_p
        jacobian[i, 3] = d[3] * tau + rate * tau_a
        jacobian[i, 4] = d[4] * tau
    rates[5] = tau
    jacobian[5, 0], jacobian[5, 1], jacobian[5, 2], jacobian[5, 3], jacobian[5, 4] = tau_v, tau_g, tau_p, tau_a, 0.0


@njit(cache=True)
def _energy_rates_array(energy_height_ft, velocity_fps, flight_path_angle_rad, alpha_deg, lift_scale, drag_scale,
                        density_scale, tailwind_fps, tailwind_shear_per_s):
    rates = np.empty((4, energy_height_ft.size))
    for i in range(energy_height_ft.size):
        altitude, mach, dmach_dv, qbar, dqbar_dv = air_data_point(energy_height_ft[i], velocity_fps[i], density_scale)
        point = energy_rates_point(velocity_fps[i], flight_path_angle_rad[i], alpha_deg[i], altitude, mach, dmach_dv,
                                   qbar, dqbar_dv, lift_scale, drag_scale, tailwind_fps, tailwind_shear_per_s)
        for j in range(4):
            rates[j, i] = point[j]
    return rates


def energy_rates(energy_height_ft, velocity_fps, flight_path_angle_rad, alpha_deg, lift_scale=1.0, drag_scale=1.0,
                 density_scale=1.0, tailwind_fps=0.0, tailwind_shear_per_s=0.0):
    """Derivatives with respect to energy height (dV/de 1/s, dgamma/de rad/ft, dR/de, dt/de s/ft).

    Each time rate of ``time_rates`` (with the model's scale factors and a tailwind W(h) = W0 +
    shear h) divided by the rate of the air-relative energy height, ``energy_rates_point``; with
    the defaults, EOM.m's rates over de/dt = -D V / (m g). Inputs broadcast (scalars or arrays);
    the rates have their broadcast shape. (A Python function over a compiled loop; compiled code
    calls ``energy_rates_point``.)
    """
    arrays = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in
                                   (energy_height_ft, velocity_fps, flight_path_angle_rad, alpha_deg)))
    shape = arrays[0].shape
    rates = _energy_rates_array(*(np.array(a).ravel() for a in arrays), float(lift_scale),
                                float(drag_scale), float(density_scale), float(tailwind_fps),
                                float(tailwind_shear_per_s))
    return tuple(rates[j].reshape(shape) for j in range(4))

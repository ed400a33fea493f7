"""The intermediate vehicle model of the X-34 and its maximum-range glide (seed: *Optimal Symmetric
Flight with an Intermediate Vehicle Model*).

Drag is approximated by its level-flight value: lift balances the weight (C_L = W / (qbar S)) and
the drag is that of this C_L at the current (V, h). The gammadot equation drops out and the
flight-path angle becomes the control; the system loses one order. With energy height
e = h + V^2/2g as the independent variable (de/dt = -D V / W) and a(e, h) = W / D the
level-flight lift-to-drag ratio,

    dh/de = -a sin(gamma),   dR/de = -a cos(gamma),   dt/de = -a / V,

so with u = dh/de the range from e_f to e_0 is  R = integral of sqrt(a(e, h)^2 - u^2) de  and the
maximum-range problem is one of the calculus of variations in h(e): h(e_0) = h_0 given, h(e_f) free.
Its Euler-Lagrange equation, d(tan gamma)/de = a_h / cos(gamma), is the seed's Eq. 19 with T = 0,
gammadot = cos(gamma) (V / D) dD/dh|_e; the free end gives gamma(e_f) = 0. Dropping u altogether
(a further order reduction: the seed's energy-state model) leaves R <= integral of max_h a(e, h) de,
flown on the locus h*(e) of the best level-flight L/D at each energy: that is the "maximum-L/D
glide" the seed finds as the interior arc of the optimum.

Aerodynamics. ``Aerodynamics.MACH_DEPENDENT`` (the default) is the thesis's piecewise-polynomial
model (``taem_sim.aero.polynomial_coefficients``), the very vehicle the point-mass optimizer
flies, so the two optima are comparable. ``Aerodynamics.DRAG_POLAR`` is the constant Mach-0.6
drag polar of Table 4.1 (C_L = 0.12502 + 0.051718 alpha, C_D = 0.021348 + 0.26647 C_L^2): its
zero-lift drag is a quarter of the supersonic value, so its range says little about this glide,
which starts at Mach 1.5. Atmosphere: ``taem_sim.atmosphere.piecewise_thermal`` (through
``taem_sim.dynamics.flight_condition``).

The direct method: h at N + 1 nodes evenly spaced in energy, linear between them, midpoint
quadrature of the range; SLSQP with exact gradients (a_h by a central difference), |sin gamma| <=
``MAX_SIN_FLIGHT_PATH_ANGLE`` and the level-flight angle of attack <= ``ALPHA_MAX_DEG`` as bounds
on h. Units: ft, ft/s, s, rad (deg where the name says so).
"""

import math
import time
from dataclasses import dataclass
from enum import Enum

import numpy as np
from scipy.optimize import minimize

from taem_sim.aero import POLAR_CL0, POLAR_CL1_PER_DEG, drag_polar_coefficients, polynomial_coefficients
from taem_sim.case import FlightCase
from taem_sim.constants import ALPHA_MAX_DEG, GRAVITY_FPS2, WEIGHT_LBF, WING_AREA_FT2
from taem_sim.dynamics import flight_condition


class Aerodynamics(Enum):
    """Which lift and drag the level-flight drag is computed with."""

    MACH_DEPENDENT = "mach-dependent"
    DRAG_POLAR = "drag-polar"


# The path may not steepen beyond this (the model has no gamma rate limit; vertical arcs are the
# seed's degenerate limit). The optimum of the nominal case stays far inside it.
MAX_SIN_FLIGHT_PATH_ANGLE = 0.95
DEFAULT_SEGMENTS = 256
# The first level of the solve's refinement (see solve).
COARSE_SEGMENTS = 64
# Altitude step of the central difference of a(e, h): exact for quadratics, ~1e-9 relative here.
_ALTITUDE_STEP_FT = 1.0
SLSQP_TOLERANCE = 1e-10
# Bisections of the ceiling (from [0, e]: 2^-60 of ~1e5 ft) and the locus search: grid, tolerance.
_BISECTIONS = 60
_LOCUS_GRID = 400
_LOCUS_TOLERANCE_FT = 0.01
# "On the locus": within this of h*(e) (about one part in 60 of the altitudes flown).
INTERIOR_ARC_TOLERANCE_FT = 500.0
# A second, larger difference step: where the two slopes of a(e, h) disagree by more than
# _KINK_RELATIVE the stencil straddles a kink of the model.
_KINK_STEP_FT = 8.0
_KINK_RELATIVE = 1e-4
_TINY = 1e-12
# Altitudes are decided in kft: steps of order one and a well-scaled quasi-Newton start.
_ALTITUDE_SCALE_FT = 1000.0


def velocity_fps(energy_ft, altitude_ft):
    """V = sqrt(2 g (e - h)), ft/s."""
    return np.sqrt(2.0 * GRAVITY_FPS2 * (np.asarray(energy_ft, dtype=float) - altitude_ft))


def _required_lift_coefficient(energy_ft, altitude_ft):
    """C_L = W / (qbar S) at (e, h), and the Mach number there."""
    velocity = velocity_fps(energy_ft, altitude_ft)
    mach, dynamic_pressure_psf, _, _ = flight_condition(velocity, altitude_ft)
    return WEIGHT_LBF / (dynamic_pressure_psf * WING_AREA_FT2), mach


def _level_flight(energy_ft, altitude_ft, aerodynamics: Aerodynamics):
    """(alpha deg, C_L, C_D) of level flight at (e, h), flattened.

    The model's C_L is quadratic in alpha at a given Mach number, so its coefficients are read off
    three evaluations (alpha = -1, 0, 1 deg) and the root nearest the linear one taken in closed form.
    """
    energy, altitude = np.broadcast_arrays(np.asarray(energy_ft, dtype=float), np.asarray(altitude_ft, dtype=float))
    required, mach = _required_lift_coefficient(energy.ravel(), altitude.ravel())
    if aerodynamics is Aerodynamics.DRAG_POLAR:
        alpha = (required - POLAR_CL0) / POLAR_CL1_PER_DEG
        return alpha, required, drag_polar_coefficients(alpha)[1]
    count = mach.size
    lift = polynomial_coefficients(np.repeat(np.array([-1.0, 0.0, 1.0]), count), np.tile(mach, 3))[0].reshape(3, count)
    constant = lift[1]
    linear = 0.5 * (lift[2] - lift[0])
    quadratic = 0.5 * (lift[2] + lift[0]) - lift[1]
    excess = required - constant
    # The stable form of the quadratic's root; NaN where no alpha gives that much lift.
    with np.errstate(invalid="ignore"):
        alpha = 2.0 * excess / (linear + np.sqrt(linear * linear + 4.0 * quadratic * excess))
    return alpha, required, polynomial_coefficients(alpha, mach)[1]


def level_flight_alpha_deg(energy_ft, altitude_ft, aerodynamics: Aerodynamics = Aerodynamics.MACH_DEPENDENT):
    """Angle of attack (deg) at which lift equals the weight at (e, h) (arrays broadcast together)."""
    shape = np.broadcast_shapes(np.shape(energy_ft), np.shape(altitude_ft))
    return _level_flight(energy_ft, altitude_ft, aerodynamics)[0].reshape(shape)


def level_flight_lift_to_drag(energy_ft, altitude_ft, aerodynamics: Aerodynamics = Aerodynamics.MACH_DEPENDENT):
    """a(e, h) = W / D with lift equal to the weight: the level-flight L/D (arrays broadcast together)."""
    shape = np.broadcast_shapes(np.shape(energy_ft), np.shape(altitude_ft))
    _, lift, drag = _level_flight(energy_ft, altitude_ft, aerodynamics)
    return (lift / drag).reshape(shape)


def _lift_to_drag_and_slope(energy_ft: np.ndarray, altitude_ft: np.ndarray,
                            aerodynamics: Aerodynamics) -> tuple[np.ndarray, np.ndarray]:
    """a(e, h) and da/dh at constant e (1-D arrays), in one evaluation of the three altitudes."""
    count = altitude_ft.size
    offsets = np.repeat(np.array([0.0, _ALTITUDE_STEP_FT, -_ALTITUDE_STEP_FT]), count)
    values = level_flight_lift_to_drag(np.tile(energy_ft, 3), np.tile(altitude_ft, 3) + offsets,
                                       aerodynamics).reshape(3, count)
    return values[0], (values[1] - values[2]) / (2.0 * _ALTITUDE_STEP_FT)


def ceilings_ft(energy_ft: np.ndarray, aerodynamics: Aerodynamics = Aerodynamics.MACH_DEPENDENT) -> np.ndarray:
    """The highest altitude at each energy where level flight needs at most ALPHA_MAX_DEG (the data's end).

    The lift coefficient needed rises with altitude at constant energy (less speed and less
    density) without bound as V -> 0, while C_L at ALPHA_MAX_DEG stays near one: one crossing,
    found by bisection to about 1e-3 ft.
    """
    energies = np.atleast_1d(np.asarray(energy_ft, dtype=float))

    def excess(altitude_ft: np.ndarray) -> np.ndarray:
        required, mach = _required_lift_coefficient(energies, altitude_ft)
        limit = np.full(energies.size, ALPHA_MAX_DEG)
        if aerodynamics is Aerodynamics.MACH_DEPENDENT:
            return required - polynomial_coefficients(limit, mach)[0]
        return required - drag_polar_coefficients(limit)[0]

    low, high = np.zeros(energies.size), energies * (1.0 - 1e-9)
    if np.any(excess(low) >= 0.0):
        worst = float(energies[np.argmax(excess(low) >= 0.0)])
        raise ValueError(f"at energy height {worst:.1f} ft even sea-level flight needs more than "
                         f"{ALPHA_MAX_DEG:g} deg of angle of attack")
    for _ in range(_BISECTIONS):
        middle = 0.5 * (low + high)
        above = excess(middle) >= 0.0
        high = np.where(above, middle, high)
        low = np.where(above, low, middle)
    return low


@dataclass(frozen=True)
class EnergyStatePath:
    """The locus of the best level-flight L/D at each energy (the energy-state model's glide)."""

    energy_ft: np.ndarray
    altitude_ft: np.ndarray
    lift_to_drag: np.ndarray
    range_ft: float

    @property
    def velocity_fps(self) -> np.ndarray:
        return velocity_fps(self.energy_ft, self.altitude_ft)


def energy_state_path(initial_energy_ft: float, final_energy_ft: float, points: int = 257,
                      aerodynamics: Aerodynamics = Aerodynamics.MACH_DEPENDENT) -> EnergyStatePath:
    """h*(e) = argmax_h a(e, h) on ``points`` (odd) energies, and the range integral of max_h a(e, h) de.

    A bound on the range of the intermediate model (sqrt(a^2 - u^2) <= a <= max_h a), not of the
    point-mass model, whose lift need not equal the weight. a(e, .) can have two humps (the
    transonic drag rise), so each maximum is bracketed on a grid of ``_LOCUS_GRID`` altitudes first,
    then refined by golden sections (the maximum may sit on a kink of the model: a Mach node).
    """
    if isinstance(points, bool) or not isinstance(points, (int, np.integer)) or points < 3 or points % 2 == 0:
        raise ValueError(f"points must be an odd integer >= 3 (Simpson's rule), got {points!r}")
    energies = np.linspace(final_energy_ft, initial_energy_ft, points)
    fractions = np.linspace(0.0, 1.0, _LOCUS_GRID)
    grid = ceilings_ft(energies, aerodynamics)[:, None] * fractions
    values = level_flight_lift_to_drag(energies[:, None], grid, aerodynamics)
    best = np.argmax(values, axis=1)
    rows = np.arange(points)
    low = grid[rows, np.maximum(best - 1, 0)]
    high = grid[rows, np.minimum(best + 1, _LOCUS_GRID - 1)]
    ratio = 0.5 * (math.sqrt(5.0) - 1.0)
    while np.max(high - low) > _LOCUS_TOLERANCE_FT:
        left, right = high - ratio * (high - low), low + ratio * (high - low)
        keep_left = level_flight_lift_to_drag(energies, left, aerodynamics) >= \
            level_flight_lift_to_drag(energies, right, aerodynamics)
        high = np.where(keep_left, right, high)
        low = np.where(keep_left, low, left)
    altitudes = 0.5 * (low + high)
    lift_to_drag = level_flight_lift_to_drag(energies, altitudes, aerodynamics)
    # Simpson's rule (an odd number of points).
    weights = np.ones(points)
    weights[1:-1:2], weights[2:-1:2] = 4.0, 2.0
    range_ft = float((energies[1] - energies[0]) / 3.0 * weights @ lift_to_drag)
    return EnergyStatePath(energies, altitudes, lift_to_drag, range_ft)


@dataclass(frozen=True)
class IntermediateSolution:
    """The maximum-range path of the intermediate model: h at the nodes, and what it flies.

    Node arrays ascend in energy (index 0 at e_f, the last at e_0); per-segment arrays (the
    flight-path angle, constant on a segment) have one element less.
    """

    energy_ft: np.ndarray
    altitude_ft: np.ndarray
    flight_path_angle_rad: np.ndarray
    range_ft: float
    flight_time_s: float
    aerodynamics: Aerodynamics
    converged: bool
    message: str
    iterations: int
    solve_time_s: float
    # The seed's Eq. 19 at the interior nodes where a(e, h) is smooth, relative (see _Transcription),
    # and how many nodes sit on a kink of the model (Mach node, atmosphere layer), where it holds in
    # its non-smooth form only.
    euler_lagrange_residual: float
    kinked_nodes: int
    # The energy-state locus on the same energies.
    locus: EnergyStatePath

    @property
    def velocity_fps(self) -> np.ndarray:
        return velocity_fps(self.energy_ft, self.altitude_ft)

    @property
    def final_flight_path_angle_rad(self) -> float:
        return float(self.flight_path_angle_rad[0])

    @property
    def initial_flight_path_angle_rad(self) -> float:
        return float(self.flight_path_angle_rad[-1])

    def interior_arc(self, tolerance_ft: float = INTERIOR_ARC_TOLERANCE_FT) -> tuple[float, float, float]:
        """``arc_on_locus`` of this path."""
        return arc_on_locus(self.energy_ft, self.altitude_ft, self.locus, tolerance_ft)


def arc_on_locus(energy_ft: np.ndarray, altitude_ft: np.ndarray, locus: EnergyStatePath,
                 tolerance_ft: float = INTERIOR_ARC_TOLERANCE_FT) -> tuple[float, float, float]:
    """The longest energy interval on which a path h(e) stays within ``tolerance_ft`` of the locus h*(e).

    The path's points may run either way in energy; the locus is interpolated at them. Returns
    (lowest energy ft, highest energy ft, largest |h - h*| ft on it), NaNs if no point is near.
    """
    order = np.argsort(energy_ft)
    energy, altitude = np.asarray(energy_ft, dtype=float)[order], np.asarray(altitude_ft, dtype=float)[order]
    deviation = np.abs(altitude - np.interp(energy, locus.energy_ft, locus.altitude_ft))
    near = np.append(deviation <= tolerance_ft, False)
    best, start, run = (0, 0), None, 0
    for i, inside in enumerate(near):
        if inside and start is None:
            start = i
        elif not inside and start is not None:
            if i - start > run:
                best, run = (start, i - 1), i - start
            start = None
    if run == 0:
        return math.nan, math.nan, math.nan
    low, high = best
    return float(energy[low]), float(energy[high]), float(deviation[low:high + 1].max())


class _Transcription:
    """Range, its gradient and the path-angle constraint of the discrete problem, in h (kft) at nodes 0..N-1."""

    def __init__(self, energies_ft: np.ndarray, initial_altitude_ft: float, aerodynamics: Aerodynamics) -> None:
        self.energies_ft = energies_ft
        self.step_ft = float(energies_ft[1] - energies_ft[0])
        self.midpoints_ft = 0.5 * (energies_ft[1:] + energies_ft[:-1])
        self.initial_altitude_ft = initial_altitude_ft
        self.aerodynamics = aerodynamics
        self._last: tuple[bytes, tuple[np.ndarray, np.ndarray, np.ndarray]] | None = None

    def altitudes_ft(self, x: np.ndarray) -> np.ndarray:
        return np.append(x * _ALTITUDE_SCALE_FT, self.initial_altitude_ft)

    def segments(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per segment: a, da/dh at the midpoint altitude, and the slope u = dh/de (cached for the last x)."""
        key = x.tobytes()
        if self._last is None or self._last[0] != key:
            altitude = self.altitudes_ft(x)
            lift_to_drag, slope_h = _lift_to_drag_and_slope(self.midpoints_ft, 0.5 * (altitude[1:] + altitude[:-1]),
                                                            self.aerodynamics)
            self._last = (key, (lift_to_drag, slope_h, np.diff(altitude) / self.step_ft))
        return self._last[1]

    def range_ft(self, x: np.ndarray) -> float:
        lift_to_drag, _, slope = self.segments(x)
        return float(np.sum(np.sqrt(np.maximum(lift_to_drag ** 2 - slope ** 2, 0.0))) * self.step_ft)

    def range_gradient(self, x: np.ndarray) -> np.ndarray:
        """dR/dx (ft per kft of each node altitude)."""
        lift_to_drag, slope_h, slope = self.segments(x)
        integrand = np.sqrt(np.maximum(lift_to_drag ** 2 - slope ** 2, _TINY))
        mid = 0.5 * lift_to_drag * slope_h * self.step_ft / integrand
        across = slope / integrand
        gradient = np.zeros(self.energies_ft.size)
        gradient[:-1] += mid + across
        gradient[1:] += mid - across
        return gradient[:-1] * _ALTITUDE_SCALE_FT

    def steepness_margins(self, x: np.ndarray) -> np.ndarray:
        """(s_max a)^2 - u^2 >= 0 per segment, in (L/D)^2 units."""
        lift_to_drag, _, slope = self.segments(x)
        return (MAX_SIN_FLIGHT_PATH_ANGLE * lift_to_drag) ** 2 - slope ** 2

    def steepness_jacobian(self, x: np.ndarray) -> np.ndarray:
        lift_to_drag, slope_h, slope = self.segments(x)
        count = slope.size
        jacobian = np.zeros((count, count + 1))
        rows = np.arange(count)
        curvature = MAX_SIN_FLIGHT_PATH_ANGLE ** 2 * lift_to_drag * slope_h  # d/dh_mid of (s a)^2, halved
        jacobian[rows, rows] = curvature + 2.0 * slope / self.step_ft
        jacobian[rows, rows + 1] = curvature - 2.0 * slope / self.step_ft
        return jacobian[:, :-1] * _ALTITUDE_SCALE_FT

    def flight_time_s(self, x: np.ndarray) -> float:
        altitude = self.altitudes_ft(x)
        middle = 0.5 * (altitude[1:] + altitude[:-1])
        lift_to_drag = level_flight_lift_to_drag(self.midpoints_ft, middle, self.aerodynamics)
        return float(np.sum(lift_to_drag / velocity_fps(self.midpoints_ft, middle)) * self.step_ft)

    def euler_lagrange_residual(self, x: np.ndarray) -> tuple[float, int]:
        """Largest |d(tan gamma)/de - a_h / cos gamma| at the smooth interior nodes over the largest
        |d(tan gamma)/de|, and the number of interior nodes next to a kink of a(e, h).

        Stationarity of the midpoint transcription is the node-wise difference form of the seed's
        Eq. 19, (tan g_j - tan g_(j-1)) / de = (a_h sec g)_(j-1/2, j+1/2 mean): zero where the range
        is differentiable. At a node next to a segment whose midpoint sits on a kink (a Mach node
        of the aerodynamic model, an atmosphere layer), the optimum can rest on the kink and meets
        the condition only with a one-sided a_h; those nodes are counted, not measured.
        """
        lift_to_drag, slope_h, slope = self.segments(x)
        root = np.sqrt(lift_to_drag ** 2 - slope ** 2)
        tangent, secant = -slope / root, lift_to_drag / root
        left = np.diff(tangent) / self.step_ft
        right = 0.5 * (slope_h[1:] * secant[1:] + slope_h[:-1] * secant[:-1])
        altitude = self.altitudes_ft(x)
        middle = 0.5 * (altitude[1:] + altitude[:-1])
        wide = (level_flight_lift_to_drag(self.midpoints_ft, middle + _KINK_STEP_FT, self.aerodynamics)
                - level_flight_lift_to_drag(self.midpoints_ft, middle - _KINK_STEP_FT, self.aerodynamics)) \
            / (2.0 * _KINK_STEP_FT)
        kinked = np.abs(wide - slope_h) > _KINK_RELATIVE * np.max(np.abs(slope_h))
        smooth = ~(kinked[1:] | kinked[:-1])
        residual = float(np.max(np.abs(left - right)[smooth]) / np.max(np.abs(left)))
        return residual, int(np.count_nonzero(~smooth))


def _solve_level(problem: _Transcription, ceilings: np.ndarray, guess_ft: np.ndarray, max_iterations: int):
    """SLSQP on one transcription from the node altitudes ``guess_ft`` (all but the last, h_0)."""
    bounds = [(0.0, top / _ALTITUDE_SCALE_FT) for top in ceilings[:-1]]
    upper = np.array([high for _, high in bounds])
    return minimize(lambda x: -problem.range_ft(x) / _ALTITUDE_SCALE_FT,
                    np.clip(guess_ft[:-1] / _ALTITUDE_SCALE_FT, 0.0, upper),
                    jac=lambda x: -problem.range_gradient(x) / _ALTITUDE_SCALE_FT, method="SLSQP", bounds=bounds,
                    constraints=[{"type": "ineq", "fun": problem.steepness_margins, "jac": problem.steepness_jacobian}],
                    options={"maxiter": max_iterations, "ftol": SLSQP_TOLERANCE})


def solve(case: FlightCase = FlightCase(), segments: int = DEFAULT_SEGMENTS,
          aerodynamics: Aerodynamics = Aerodynamics.MACH_DEPENDENT, max_iterations: int = 500) -> IntermediateSolution:
    """The maximum-range path of the intermediate model from (V_0, h_0) of ``case`` to its final energy.

    The initial flight-path angle of the case is not a state of this model (gamma is the control
    and may jump at the start). Solved first on ``segments`` / 2^k <= ``COARSE_SEGMENTS`` segments
    from a straight line (from the locus at e_f to h_0), then on twice as many from the previous
    solution, up to ``segments``: SLSQP started on a fine grid far from the optimum can steer the
    first segments vertical, and starts on the locus itself can stall on one of its kinks (it
    rides Mach nodes and jumps across the transonic drag rise). ``solve_time_s`` covers all levels.
    """
    if isinstance(segments, bool) or not isinstance(segments, (int, np.integer)) or segments < 4 or segments % 2:
        raise ValueError(f"segments must be an even integer >= 4 (the locus uses Simpson's rule), got {segments!r}")
    started_s = time.perf_counter()
    levels = [int(segments)]
    while levels[0] > COARSE_SEGMENTS and levels[0] % 4 == 0:
        levels.insert(0, levels[0] // 2)
    guess_energies = guess_altitudes = None
    iterations = 0
    for level in levels:
        energies = np.linspace(case.final_energy_ft, case.initial_energy_ft, level + 1)
        ceilings = ceilings_ft(energies, aerodynamics)
        if case.altitude_ft > ceilings[-1]:
            raise ValueError(f"the initial altitude {case.altitude_ft:.0f} ft is above the level-flight ceiling "
                             f"{ceilings[-1]:.0f} ft of the intermediate model at the initial energy")
        if guess_altitudes is None:
            locus = energy_state_path(case.initial_energy_ft, case.final_energy_ft, 3, aerodynamics)
            guess = np.linspace(locus.altitude_ft[0], case.altitude_ft, energies.size)
        else:
            guess = np.interp(energies, guess_energies, guess_altitudes)
        problem = _Transcription(energies, case.altitude_ft, aerodynamics)
        solution = _solve_level(problem, ceilings, guess, max_iterations)
        iterations += int(solution.nit)
        x = np.asarray(solution.x, dtype=float)
        guess_energies, guess_altitudes = energies, problem.altitudes_ft(x)
    locus = energy_state_path(case.initial_energy_ft, case.final_energy_ft, int(segments) + 1, aerodynamics)
    lift_to_drag, _, slope = problem.segments(x)
    gamma = -np.arcsin(np.clip(slope / lift_to_drag, -1.0, 1.0))
    residual, kinked = problem.euler_lagrange_residual(x)
    return IntermediateSolution(energies, guess_altitudes, gamma, problem.range_ft(x), problem.flight_time_s(x),
                                aerodynamics, bool(solution.success), str(solution.message), iterations,
                                time.perf_counter() - started_s, residual, kinked, locus)

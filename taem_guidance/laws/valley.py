"""The drag valley of a quasi-equilibrium glide (thesis Secs. 4.2-4.3, Figs. 4.1-4.8; RangeOpt.m).

``drag_valley`` solves the QEG conditions (``taem_guidance.laws.qeg.solve_qeg``) over a velocity x
altitude grid: the QEG drag forms a valley in the V-h plane. ``valley_bottom`` finds, on each
contour of constant energy height e = h + V^2/(2g), the point of least QEG drag, and the QEG
alpha, gamma and dynamic pressure there: the states toward which the thesis's optimal trajectories
converge (Figs. 4.26-4.30). For example, the CDPQEG bottom of the nominal case::

    bottom = valley_bottom(drag_valley(QegMode.CDPQEG), default_energies_ft())

The contours are sampled finely (1 ft/s of velocity by default) and the grid is interpolated
bilinearly there, as RangeOpt.m does with bilininterp.m (a grid cell with an unsolved corner
gives no value). RangeOpt.m builds its contours as h = 1.5 h_j - V^2/g, which are not curves of
constant energy height; here they are e = h + V^2/(2g) exactly.

Units: ft, ft/s, lbf, psf, deg for alpha, rad for gamma. Grids are indexed [altitude, velocity],
as MATLAB's meshgrid(V, h).
"""

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import RegularGridInterpolator

from taem_guidance.laws.qeg import QegMode, solve_qeg
from taem_sim.case import FlightCase
from taem_sim.constants import GRAVITY_FPS2
from taem_sim.dynamics import energy_height_ft

# Grid of RangeOpt.m: V = 300:10:V0+150 ft/s, h = 8000:1000:h0+10000 ft.
DEFAULT_MIN_VELOCITY_FPS = 300.0
DEFAULT_VELOCITY_STEP_FPS = 10.0
VELOCITY_MARGIN_FPS = 150.0
DEFAULT_MIN_ALTITUDE_FT = 8000.0
DEFAULT_ALTITUDE_STEP_FT = 1000.0
ALTITUDE_MARGIN_FT = 10000.0
DEFAULT_CONTOUR_COUNT = 10
# Sampling of each energy contour (RangeOpt.m: 5 ft/s).
DEFAULT_CONTOUR_STEP_FPS = 1.0


def _axis(start: float, stop: float, step: float) -> np.ndarray:
    """start:step:stop as MATLAB's colon operator (stop included when on the step)."""
    return start + step * np.arange(int(np.floor((stop - start) / step + 1e-9)) + 1)


def default_velocities_fps(initial_velocity_fps: float = FlightCase().velocity_fps) -> np.ndarray:
    """300:10:V0+150 ft/s (RangeOpt.m)."""
    return _axis(DEFAULT_MIN_VELOCITY_FPS, initial_velocity_fps + VELOCITY_MARGIN_FPS, DEFAULT_VELOCITY_STEP_FPS)


def default_altitudes_ft(initial_altitude_ft: float = FlightCase().altitude_ft) -> np.ndarray:
    """8000:1000:h0+10000 ft (RangeOpt.m)."""
    return _axis(DEFAULT_MIN_ALTITUDE_FT, initial_altitude_ft + ALTITUDE_MARGIN_FT, DEFAULT_ALTITUDE_STEP_FT)


def default_energies_ft(case: FlightCase = FlightCase(), count: int = DEFAULT_CONTOUR_COUNT) -> np.ndarray:
    """``count`` energy heights evenly spaced from the A&L interface's to the initial one (ft), descending."""
    return np.linspace(case.initial_energy_ft, case.final_energy_ft, count)


@dataclass(frozen=True)
class ValleyGrid:
    """QEG states over a V-h grid; the 2-D arrays are [altitude index, velocity index], NaN where unsolved."""

    mode: QegMode
    velocity_fps: np.ndarray
    altitude_ft: np.ndarray
    drag_lbf: np.ndarray
    alpha_deg: np.ndarray
    flight_path_angle_rad: np.ndarray
    dynamic_pressure_psf: np.ndarray

    @property
    def energy_height_ft(self) -> np.ndarray:
        """e = h + V^2/(2g) at each grid point (ft)."""
        return energy_height_ft(self.velocity_fps[None, :], self.altitude_ft[:, None])


@dataclass(frozen=True)
class ValleyBottom:
    """Least-drag QEG point on each energy contour (arrays, one element per energy; NaN where none).

    ``is_interior`` is True where the least drag has solved contour samples on both sides, i.e. it is
    a bottom of the valley and not the edge of the grid or of the region where QEG has a solution.
    """

    mode: QegMode
    energy_height_ft: np.ndarray
    velocity_fps: np.ndarray
    altitude_ft: np.ndarray
    drag_lbf: np.ndarray
    alpha_deg: np.ndarray
    flight_path_angle_rad: np.ndarray
    dynamic_pressure_psf: np.ndarray
    is_interior: np.ndarray


def _check_axis(name: str, values, unit: str) -> np.ndarray:
    axis = np.asarray(values, dtype=float)
    if axis.ndim != 1 or axis.size < 2:
        raise ValueError(f"{name} must be a 1-D list of at least 2 values ({unit}), got shape {axis.shape}")
    if not np.all(np.isfinite(axis)) or not np.all(np.diff(axis) > 0.0):
        raise ValueError(f"{name} must be finite and strictly increasing ({unit})")
    return axis


def drag_valley(mode: QegMode, velocities_fps=None, altitudes_ft=None) -> ValleyGrid:
    """Solve the QEG conditions of ``mode`` at every (V, h) of the grid (default: RangeOpt.m's, nominal case).

    ``velocities_fps`` and ``altitudes_ft`` are strictly increasing 1-D arrays; velocities must be
    positive.
    """
    velocities = _check_axis("velocities", default_velocities_fps() if velocities_fps is None else velocities_fps,
                             "ft/s")
    altitudes = _check_axis("altitudes", default_altitudes_ft() if altitudes_ft is None else altitudes_ft, "ft")
    if velocities[0] <= 0.0:
        raise ValueError(f"velocities must be positive, got {velocities[0]:g} ft/s")
    solution = solve_qeg(mode, velocities[None, :], altitudes[:, None])
    return ValleyGrid(QegMode(mode), velocities, altitudes, solution.drag_lbf, solution.alpha_deg,
                      solution.flight_path_angle_rad, solution.dynamic_pressure_psf)


def _bilinear(grid: ValleyGrid, values: np.ndarray, velocity_fps: np.ndarray, altitude_ft: np.ndarray) -> np.ndarray:
    interpolator = RegularGridInterpolator((grid.altitude_ft, grid.velocity_fps), values, method="linear",
                                           bounds_error=False, fill_value=np.nan)
    return interpolator(np.column_stack([altitude_ft, velocity_fps]))


def contour_velocities_fps(grid: ValleyGrid, energy_ft: float,
                           step_fps: float = DEFAULT_CONTOUR_STEP_FPS) -> np.ndarray:
    """Velocities (ascending, about ``step_fps`` apart) of the part of contour e = ``energy_ft`` inside the grid."""
    def speed_at(altitude_ft: float) -> float:
        return float(np.sqrt(2.0 * GRAVITY_FPS2 * max(energy_ft - altitude_ft, 0.0)))

    low = max(grid.velocity_fps[0], speed_at(grid.altitude_ft[-1]))
    high = min(grid.velocity_fps[-1], speed_at(grid.altitude_ft[0]))
    if not high > low:
        return np.empty(0)
    return np.linspace(low, high, int(np.ceil((high - low) / step_fps)) + 1)


def valley_bottom(grid: ValleyGrid, energies_ft, contour_step_fps: float = DEFAULT_CONTOUR_STEP_FPS) -> ValleyBottom:
    """Least QEG drag on each contour of constant energy height in ``energies_ft`` (ft), and the states there.

    Each contour inside the grid is sampled every ``contour_step_fps`` of velocity; drag, alpha,
    gamma and dynamic pressure are bilinear interpolations of the grid (bilininterp.m).
    """
    if not contour_step_fps > 0.0:
        raise ValueError(f"contour_step_fps must be positive, got {contour_step_fps!r}")
    energies = np.atleast_1d(np.asarray(energies_ft, dtype=float))
    if energies.ndim != 1 or not np.all(np.isfinite(energies)):
        raise ValueError("energies_ft must be a finite number or 1-D list of numbers (ft)")
    count = energies.size
    velocity, altitude = np.full(count, np.nan), np.full(count, np.nan)
    is_interior = np.zeros(count, dtype=bool)
    for i, energy in enumerate(energies):
        contour_velocity = contour_velocities_fps(grid, energy, contour_step_fps)
        contour_altitude = energy - contour_velocity**2 / (2.0 * GRAVITY_FPS2)
        drag = _bilinear(grid, grid.drag_lbf, contour_velocity, contour_altitude)
        if not np.any(np.isfinite(drag)):
            continue
        k = int(np.nanargmin(drag))
        velocity[i], altitude[i] = contour_velocity[k], contour_altitude[k]
        is_interior[i] = 0 < k < drag.size - 1 and np.isfinite(drag[k - 1]) and np.isfinite(drag[k + 1])
    found = np.isfinite(velocity)

    def at_bottom(values: np.ndarray) -> np.ndarray:
        result = np.full(count, np.nan)
        result[found] = _bilinear(grid, values, velocity[found], altitude[found])
        return result

    return ValleyBottom(grid.mode, energies, velocity, altitude, at_bottom(grid.drag_lbf), at_bottom(grid.alpha_deg),
                        at_bottom(grid.flight_path_angle_rad), at_bottom(grid.dynamic_pressure_psf), is_interior)

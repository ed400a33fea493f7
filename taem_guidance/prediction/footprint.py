"""The footprint: where on the ground the vehicle can still reach the A&L interface from a state.

For a set of directions from the state (in the TAEM frame: x along the present heading, y to its
left), the farthest and the nearest interface points of two families of banked glides, each flown
with the plan's alpha profile (alpha*(Mach) plus the deviations of the maximum-range optimum, so
that straight ahead it is that optimum's flight and range):

* the far edge: turn at a constant bank to a new heading, then glide wings level. A turn costs
  the least range early, where the glide has all its energy left, and a steeper bank turns in less
  of it but tilts more of the lift out of the vertical plane: the edge is the farthest point over
  ``FootprintOptions.banks_deg`` for each heading change;
* the near edge: the same turn, then S-turns, weaving ``weave_amplitude_deg`` either side of the
  new heading at ``weave_bank_deg``: the path is as long, the ground covered shorter, the energy
  spent in the turns (the Shuttle's way of shedding energy before its heading alignment cylinder).

A glide counts if it flies the whole energy span down to the interface energy (finite, with a
positive velocity), and, when an interface velocity is given (the guidance's state interface),
arrives within ``velocity_tolerance_fps`` of it; at the energy interface alone, the thesis's, the
maximum-range optimum itself arrives slower than 539 ft/s (about 426 ft/s, nominal).
Both edges are those of these families: points the vehicle can reach, found by a search that a
full optimal-control solve of each direction could push a little further out (and in).

The glides are integrated in energy height, as the predictor does (RK4 over ``energy_grid_ft``'s
grid), batched in numpy over every (bank, heading change) pair, with the time rates of the truth's
3-DOF point mass (``taem_sim.dynamics.banked_time_rates_in_air``) divided by the rate of energy
height: one set of equations for the simulator and the prediction. The vehicle and air are those
of the ``PredictionModel`` (its factors and along-track wind line, blowing along the TAEM frame's x,
which a state flying another heading sees at ``wind_direction_rad`` from it; a model atmosphere
table, if any, is not applied here). Heading and bank: radians inside, degrees in the options; the bank law
is a saturated proportional law on the heading error (``HEADING_BLEND_DEG``), smooth enough for RK4.

Units: ft, ft/s, rad, s.
"""

import math
import time
from dataclasses import dataclass

import numpy as np

from taem_guidance.prediction.optimize import OptimizationResult, OptimizerOptions, optimize_range
from taem_guidance.prediction.predict import DEFAULT_MAX_STEP_FT, NOMINAL_MODEL, PredictionModel, energy_grid_ft, \
    profile_law
from taem_sim.atmosphere import piecewise_thermal
from taem_sim.constants import DEG_TO_RAD, GRAVITY_FPS2, RAD_TO_DEG
from taem_sim.dynamics import altitude_from_energy_ft, banked_time_rates_in_air

# The bank law: full bank while the heading is more than this from the wanted one, proportional within.
HEADING_BLEND_DEG = 3.0


@dataclass(frozen=True)
class FootprintOptions:
    """How the footprint is searched: edge directions, banks and heading changes of the families."""

    directions: int = 36                       # edge points on each edge, equally spaced in direction
    banks_deg: tuple[float, ...] = (15.0, 30.0, 45.0, 60.0)
    heading_changes: int = 37                  # from 0 to 180 deg, each way
    weave_bank_deg: float = 45.0
    weave_amplitude_deg: float = 60.0
    velocity_tolerance_fps: float = 30.0       # the interface box's velocity half-width
    max_step_ft: float = DEFAULT_MAX_STEP_FT

    def __post_init__(self) -> None:
        if not (isinstance(self.directions, int) and self.directions >= 4):
            raise ValueError(f"directions must be an integer >= 4, got {self.directions!r}")
        if not (isinstance(self.heading_changes, int) and self.heading_changes >= 2):
            raise ValueError(f"heading_changes must be an integer >= 2, got {self.heading_changes!r}")
        banks = (*self.banks_deg, self.weave_bank_deg)
        if not banks[:-1] or not all(math.isfinite(b) and 0.0 < b <= 60.0 for b in banks):
            raise ValueError(f"banks must be in (0, 60] deg, got {self.banks_deg!r} and {self.weave_bank_deg!r}")
        if not (0.0 < self.weave_amplitude_deg <= 90.0):
            raise ValueError(f"weave_amplitude_deg must be in (0, 90], got {self.weave_amplitude_deg!r}")
        if not (self.velocity_tolerance_fps > 0.0 and self.max_step_ft > 0.0):
            raise ValueError("velocity_tolerance_fps and max_step_ft must be > 0")


@dataclass(frozen=True)
class Glides:
    """The ends of a batch of banked glides: where (ft), at what velocity (ft/s), heading (rad) and time (s)."""

    downrange_ft: np.ndarray
    crossrange_ft: np.ndarray
    velocity_fps: np.ndarray
    heading_rad: np.ndarray
    time_s: np.ndarray
    reached: np.ndarray   # bool: finite, the whole energy span flown


@dataclass(frozen=True)
class Footprint:
    """The far and near edges (ft, TAEM frame) in each direction (deg from x towards y); NaN where no
    glide of the families ends in that direction."""

    directions_deg: np.ndarray
    far_downrange_ft: np.ndarray
    far_crossrange_ft: np.ndarray
    near_downrange_ft: np.ndarray
    near_crossrange_ft: np.ndarray
    straight_ahead_range_ft: float     # the plan's profile flown straight ahead, wings level
    glides: int                        # glides flown
    compute_time_s: float

    def reaches(self, downrange_ft: float, crossrange_ft: float, band: float = 1.0) -> bool:
        """Whether a point lies between the near and far edges in its direction (edges interpolated between the
        nearest two directions; outside the directions the families reach, no); with ``band`` < 1, within the
        middle ``band`` of the span between them."""
        near, far = self.edges_ft(math.atan2(crossrange_ft, downrange_ft))
        margin = 0.5 * (1.0 - band) * (far - near)
        return math.isfinite(far) and math.isfinite(near) and near + margin <= math.hypot(downrange_ft,
                                                                                          crossrange_ft) <= far - margin

    def edges_ft(self, direction_rad: float) -> tuple[float, float]:
        """The (near, far) edge distances (ft) in a direction, interpolated between the nearest two; NaN outside
        the directions the families reach."""
        step = 2.0 * math.pi / self.directions_deg.size
        position = (direction_rad - self.directions_deg[0] * DEG_TO_RAD) / step
        low = int(math.floor(position)) % self.directions_deg.size
        high = (low + 1) % self.directions_deg.size
        weight = position - math.floor(position)

        def edge(x: np.ndarray, y: np.ndarray) -> float:
            radii = np.hypot(x, y)
            return float((1.0 - weight) * radii[low] + weight * radii[high])

        return (edge(self.near_downrange_ft, self.near_crossrange_ft),
                edge(self.far_downrange_ft, self.far_crossrange_ft))

    def in_frame(self, downrange_ft: float, crossrange_ft: float, heading_rad: float) -> list[tuple[float, float]]:
        """``edge_points`` in the TAEM frame, from a state at (downrange, crossrange) flying ``heading_rad``."""
        cos_psi, sin_psi = math.cos(heading_rad), math.sin(heading_rad)
        return [(downrange_ft + cos_psi * p["downrange_ft"] - sin_psi * p["crossrange_ft"],
                 crossrange_ft + sin_psi * p["downrange_ft"] + cos_psi * p["crossrange_ft"])
                for p in self.edge_points()]

    def edge_points(self) -> list[dict[str, float]]:
        """The boundary as a ring: the far edge by increasing direction, then the near edge back."""
        far = [(x, y) for x, y in zip(self.far_downrange_ft, self.far_crossrange_ft) if math.isfinite(x)]
        near = [(x, y) for x, y in zip(self.near_downrange_ft, self.near_crossrange_ft) if math.isfinite(x)]
        return [{"downrange_ft": float(x), "crossrange_ft": float(y)} for x, y in far + near[::-1]]


def fly_banked(initial_energy_ft: float, final_energy_ft: float, velocity_fps: float, flight_path_angle_rad: float,
               node_energies_ft: np.ndarray, deviations_deg: np.ndarray, banks_rad: np.ndarray,
               headings_rad: np.ndarray, weave_rad: np.ndarray, max_step_ft: float = DEFAULT_MAX_STEP_FT,
               model: PredictionModel = NOMINAL_MODEL, wind_direction_rad: float = 0.0) -> Glides:
    """Fly a batch of glides from one state (heading 0, at the origin) to ``final_energy_ft``, each at the alpha
    profile (``node_energies_ft``, ``deviations_deg`` (N,)) and its own bank law: turn at ``banks_rad[b]`` to the
    heading ``headings_rad[b]``, then hold it (``weave_rad[b]`` = 0) or weave that far either side of it, first
    to the side of its sign (positive: left). The model's wind blows towards ``wind_direction_rad`` from the
    initial heading."""
    grid = energy_grid_ft(initial_energy_ft, final_energy_ft, node_energies_ft, max_step_ft)
    count = banks_rad.size
    deviations = np.tile(np.asarray(deviations_deg, dtype=float), (count, 1))
    nodes = np.asarray(node_energies_ft, dtype=float)
    # The heading aimed at now: the new heading, then (weaving) alternately either side of it.
    aim = headings_rad.astype(float).copy()
    weaving = np.zeros(count, dtype=bool)
    blend = HEADING_BLEND_DEG * DEG_TO_RAD
    along, across = math.cos(wind_direction_rad), math.sin(wind_direction_rad)

    def rates(energy_ft: float, state: np.ndarray) -> np.ndarray:
        velocity, gamma, heading = state[0], state[1], state[2]
        altitude = altitude_from_energy_ft(energy_ft, velocity)
        density, sound_speed, _ = piecewise_thermal(altitude)
        mach = velocity / sound_speed
        alpha = profile_law(energy_ft, velocity, gamma, altitude, mach, deviations, nodes)
        bank = banks_rad * np.clip((heading - aim) / blend, -1.0, 1.0)   # positive bank turns right (heading falls)
        wind = model.tailwind_fps + model.tailwind_shear_per_s * altitude
        v_dot, gamma_dot, h_dot, x_dot, psi_dot, y_dot = banked_time_rates_in_air(
            velocity, gamma, heading, alpha, bank, density * model.density_scale, sound_speed, wind * along,
            wind * across, model.tailwind_shear_per_s * along, model.tailwind_shear_per_s * across,
            model.lift_scale, model.drag_scale)
        energy_rate = h_dot + velocity * v_dot / GRAVITY_FPS2   # of the air-relative energy height
        return np.array([v_dot, gamma_dot, psi_dot, x_dot, y_dot, np.ones(count)]) / energy_rate

    state = np.zeros((6, count))   # V, gamma, psi, x, y, t
    state[0], state[1] = velocity_fps, flight_path_angle_rad
    with np.errstate(all="ignore"):   # a glide that breaks down becomes NaN and is not reached
        for e0, e1 in zip(grid[:-1], grid[1:]):
            de = e1 - e0
            k1 = rates(e0, state)
            k2 = rates(e0 + 0.5 * de, state + 0.5 * de * k1)
            k3 = rates(e0 + 0.5 * de, state + 0.5 * de * k2)
            k4 = rates(e1, state + de * k3)
            state = state + de / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            # Once at the new heading, weave: aim at the other side each time one side is reached.
            arrived = ~weaving & (np.abs(state[2] - headings_rad) < blend) & (weave_rad != 0.0)
            weaving |= arrived
            aim[arrived] = headings_rad[arrived] + weave_rad[arrived]
            swing = weaving & (np.abs(state[2] - aim) < blend)
            aim[swing] = 2.0 * headings_rad[swing] - aim[swing]
    reached = np.all(np.isfinite(state), axis=0) & (state[0] > 0.0)
    return Glides(state[3], state[4], state[0], state[2], state[5], reached)


def _edge(directions_rad: np.ndarray, glides: Glides, curves: list[np.ndarray], farthest: bool) -> np.ndarray:
    """The radius of the edge in each direction: over the curves (index arrays of glides ordered by heading
    change), each interpolated in the direction of its ends, the largest (far) or smallest (near); NaN where no
    curve reaches."""
    angle = np.arctan2(glides.crossrange_ft, glides.downrange_ft)
    radius = np.hypot(glides.downrange_ft, glides.crossrange_ft)
    edge = np.full(directions_rad.size, np.nan)
    for curve in curves:
        curve = curve[glides.reached[curve]]
        if curve.size < 2:
            continue
        # Unwrapped along the curve, so that a curve through 180 deg stays in one piece.
        angles, radii = np.unwrap(angle[curve]), radius[curve]
        order = np.argsort(angles)
        angles, radii = angles[order], radii[order]
        for shift in (-2.0 * np.pi, 0.0, 2.0 * np.pi):
            wanted = directions_rad + shift
            inside = (wanted >= angles[0]) & (wanted <= angles[-1])
            values = np.interp(wanted[inside], angles, radii)
            current = edge[inside]
            better = np.isnan(current) | ((values > current) if farthest else (values < current))
            current[better] = values[better]
            edge[inside] = current
    return edge


def footprint(initial_energy_ft: float, velocity_fps: float, flight_path_angle_rad: float, final_energy_ft: float,
              final_velocity_fps: float | None = None, plan: OptimizationResult | None = None,
              options: FootprintOptions = FootprintOptions(), model: PredictionModel = NOMINAL_MODEL,
              wind_direction_rad: float = 0.0, solve_options: OptimizerOptions = OptimizerOptions()) -> Footprint:
    """The footprint from a state (V, gamma at energy height e_0; range and heading counted from it) down to the
    interface energy e_f (and velocity V_f, if given), flying ``plan``'s alpha profile (None: solve the
    maximum-range plan with ``solve_options``), the model's wind blowing towards ``wind_direction_rad`` from
    the state's heading. ValueError when no plan converges."""
    started = time.perf_counter()
    if plan is None:
        plan = optimize_range(initial_energy_ft, np.array([velocity_fps, flight_path_angle_rad, 0.0, 0.0]),
                              final_energy_ft, solve_options, model=model)
    if not plan.converged:
        raise ValueError(f"no maximum-range plan from this state ({plan.status.name}: {plan.message}): no footprint")
    changes = np.linspace(0.0, np.pi, options.heading_changes)
    families = [(bank * DEG_TO_RAD, 0.0) for bank in options.banks_deg]
    families.append((options.weave_bank_deg * DEG_TO_RAD, options.weave_amplitude_deg * DEG_TO_RAD))
    banks, headings, weaves, curves = [], [], [], []
    for bank, weave in families:
        # One curve from the largest right turn (heading falls) through straight ahead to the largest left one.
        start = len(banks)
        for side in (-1.0, 1.0):
            turns = changes[::-1] if side < 0.0 else changes
            banks += [bank] * changes.size
            headings += list(side * turns)
            weaves += [side * weave] * changes.size   # the first S-turn to the side of the turn: a mirror pair
        curves.append(np.arange(start, len(banks)))
    glides = fly_banked(initial_energy_ft, final_energy_ft, velocity_fps, flight_path_angle_rad,
                        plan.node_energies_ft, plan.deviations_deg, np.array(banks), np.array(headings),
                        np.array(weaves), options.max_step_ft, model, wind_direction_rad)
    at_interface = glides.reached
    if final_velocity_fps is not None:
        at_interface = at_interface & (np.abs(glides.velocity_fps - final_velocity_fps)
                                       <= options.velocity_tolerance_fps)
    glides = Glides(glides.downrange_ft, glides.crossrange_ft, glides.velocity_fps, glides.heading_rad,
                    glides.time_s, at_interface)
    directions = np.linspace(-np.pi, np.pi, options.directions, endpoint=False)
    far = _edge(directions, glides, curves[:-1], farthest=True)   # the last family weaves
    near = _edge(directions, glides, curves, farthest=False)
    straight_ahead = curves[0][changes.size]   # the first family's left half starts with no turn
    return Footprint(directions * RAD_TO_DEG, far * np.cos(directions), far * np.sin(directions),
                     near * np.cos(directions), near * np.sin(directions), float(glides.downrange_ft[straight_ahead]),
                     len(banks), time.perf_counter() - started)

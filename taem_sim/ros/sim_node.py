"""sim_node: the truth vehicle of ``taem_sim.truth`` as a ROS 2 node.

Publishes /clock every integration step, /taem/state (VehicleState, SI, stamped with sim time)
at ``state_rate_hz`` of sim time and, once, /taem/flight_summary (latched) at the end;
subscribes /taem/alpha_command. All physics is in ``taem_sim.truth`` and
``taem_sim.dispersions``; this node converts units (ft/deg inside, SI/rad outside, REP 103),
paces sim time and decides which command is flown:

* real-time mode: sim time advances at ``real_time_factor`` x wall time (several steps per
  timer tick when the factor is large); lockstep mode: after each published state the node waits
  for the AlphaCommand whose ``state_stamp`` is that state's stamp, at most
  ``lockstep_timeout_s`` of wall time, then steps on with the held command (counted);
* the latest valid command is held; NaN/inf commands are ignored; after ``command_timeout_s`` of
  sim time without a valid command the vehicle flies its own backup, alpha*(Mach) (max L/D);
  every step flown on the backup or after a missed lockstep answer is counted in
  FlightSummary.command_timeouts.

Parameters are declared from ``PARAMETERS`` (``taem_sim.parameters.ParameterSpec``: name, default,
unit, allowed values); those not read-only may be changed while flying. Invalid values are refused
at start-up (exit status 2 with one line naming the parameter) and at run time (the
set_parameters result carries the reason; the old value is kept).
"""

import math
import sys
import time
from collections.abc import Mapping
from dataclasses import dataclass

from builtin_interfaces.msg import Time
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMessage
from taem_msgs.msg import AlphaCommand, FlightSummary, VehicleState

from taem_sim.ros import qos
from taem_sim.case import ALTITUDE_RANGE_FT, FLIGHT_PATH_ANGLE_RANGE_DEG, VELOCITY_RANGE_FPS, FlightCase
from taem_sim.constants import (
    DEG_TO_RAD, FT_TO_M, INTERFACE_ALTITUDE_FT, INTERFACE_VELOCITY_FPS, M_TO_FT, NOMINAL_ALTITUDE_FT,
    NOMINAL_FLIGHT_PATH_ANGLE_DEG, NOMINAL_VELOCITY_FPS, PSF_TO_PA, RAD_TO_DEG,
)
from taem_sim.dispersions import WIND_NOISE_NODE_SPACING_FT, Dispersions
from taem_sim.ros.runner import run
from taem_sim.parameters import ParameterSpec, parameter_problems
from taem_sim.ros.parameters import change_validator, declare_parameters, parameter_values
from taem_sim.truth import (
    DEFAULT_MAX_FLIGHT_TIME_S, DEFAULT_STEP_S, EndReason, TruthState, TruthVehicle, max_ld_alpha_deg,
)

NODE_NAME = 'sim_node'
FRAME_ID = 'taem'
# Wall-clock timer driving the simulation; in lockstep it only checks the answer timeout.
TICK_PERIOD_S = 0.01
# Work done in one tick at most, so that commands and parameter requests are still served.
TICK_WORK_LIMIT_S = 0.05
# Sim time the real-time mode may catch up at once after falling behind (in wall seconds).
MAX_CATCH_UP_WALL_S = 0.1
# After the summary, with exit_on_finish, stay up this long so that it is delivered.
LINGER_S = 1.0
# Two sim times closer than this are the same instant (float steps vs state periods).
_TIME_EPSILON_S = 1e-9

_END_REASONS = {
    EndReason.INTERFACE_ENERGY: FlightSummary.END_INTERFACE_ENERGY,
    EndReason.GROUND_CONTACT: FlightSummary.END_GROUND_CONTACT,
    EndReason.TIME_LIMIT: FlightSummary.END_ABORTED,
}


def _ft_range_m(bounds_ft: tuple[float, float]) -> dict:
    return {'low': bounds_ft[0] * FT_TO_M, 'high': bounds_ft[1] * FT_TO_M}


_GAMMA_RANGE_RAD = {'low': FLIGHT_PATH_ANGLE_RANGE_DEG[0] * DEG_TO_RAD,
                    'high': FLIGHT_PATH_ANGLE_RANGE_DEG[1] * DEG_TO_RAD}
_POSITIVE = {'low': 0.0, 'low_open': True}

PARAMETERS = (
    # Flight case (thesis Table 3.1 by default): where TAEM starts and the A&L interface to reach.
    ParameterSpec('initial_velocity_mps', NOMINAL_VELOCITY_FPS * FT_TO_M, 'm/s', 'airspeed at TAEM start',
                  **_ft_range_m(VELOCITY_RANGE_FPS), read_only=True),
    ParameterSpec('initial_altitude_m', NOMINAL_ALTITUDE_FT * FT_TO_M, 'm', 'altitude at TAEM start',
                  **_ft_range_m(ALTITUDE_RANGE_FT), read_only=True),
    ParameterSpec('initial_flight_path_angle_rad', NOMINAL_FLIGHT_PATH_ANGLE_DEG * DEG_TO_RAD, 'rad',
                  'flight-path angle at TAEM start, positive up', **_GAMMA_RANGE_RAD, read_only=True),
    ParameterSpec('interface_velocity_mps', INTERFACE_VELOCITY_FPS * FT_TO_M, 'm/s',
                  'airspeed of the A&L interface (with interface_altitude_m: the final energy height)',
                  **_ft_range_m(VELOCITY_RANGE_FPS), read_only=True),
    ParameterSpec('interface_altitude_m', INTERFACE_ALTITUDE_FT * FT_TO_M, 'm',
                  'altitude of the A&L interface (the flight ends at its energy height)',
                  **_ft_range_m(ALTITUDE_RANGE_FT), read_only=True),
    # Time: integration, publishing and pacing.
    ParameterSpec('step_s', DEFAULT_STEP_S, 's', 'integration step, sim time (command held over a step)',
                  high=1.0, **_POSITIVE, read_only=True),
    ParameterSpec('state_rate_hz', 10.0, 'Hz', 'VehicleState publishing rate, sim time (at most 1/step_s)',
                  high=1000.0, **_POSITIVE),
    ParameterSpec('real_time_factor', 1.0, '', 'sim seconds per wall second in real-time mode',
                  high=1e6, **_POSITIVE),
    ParameterSpec('lockstep', False, '', 'true: after each state, wait for the command answering it '
                  '(or lockstep_timeout_s) instead of pacing by the wall clock; the first state also waits '
                  'for a /taem/state subscriber'),
    ParameterSpec('lockstep_timeout_s', 0.5, 's', 'wall-clock wait for the command answering a state in lockstep; '
                  'then the held command is flown and the steps counted as command timeouts',
                  high=60.0, **_POSITIVE),
    ParameterSpec('command_timeout_s', 1.0, 's', 'sim time without a valid AlphaCommand after which the vehicle '
                  'flies its max-L/D backup alpha*(Mach)', high=3600.0, **_POSITIVE),
    ParameterSpec('paused', False, '', 'true: sim time stands still (no steps, no states, no /clock)'),
    ParameterSpec('start_subscribers', 0, '', 'the flight starts (its first state) only once this many '
                  'subscriptions have matched /taem/state, e.g. guidance and recorder, so that none misses '
                  'the start (0: at once)', low=0, high=100),
    ParameterSpec('max_flight_time_s', DEFAULT_MAX_FLIGHT_TIME_S, 's',
                  'sim time after which a flight that has not ended is stopped (END_ABORTED)',
                  high=86400.0, **_POSITIVE, read_only=True),
    ParameterSpec('exit_on_finish', False, '', 'true: exit (status 0) about 1 s after publishing the flight summary'),
    # Truth dispersions (taem_sim.dispersions): all zero / one is the guidance model itself.
    ParameterSpec('tailwind_mps', 0.0, 'm/s', 'horizontal wind along the track at h = 0 (negative: headwind)',
                  low=-150.0, high=150.0, read_only=True),
    ParameterSpec('tailwind_shear_per_s', 0.0, '1/s', 'wind gradient dW/dh, (m/s)/m: W(h) = tailwind_mps + shear h',
                  low=-0.05, high=0.05, read_only=True),
    ParameterSpec('wind_noise_sigma_mps', 0.0, 'm/s', 'standard deviation of the random wind-profile error '
                  '(Gauss-Markov in altitude, drawn from random_seed; 0: none)', low=0.0, high=50.0, read_only=True),
    ParameterSpec('wind_noise_correlation_m', 2000.0 * FT_TO_M, 'm',
                  'correlation length in altitude of the wind-profile error',
                  low=WIND_NOISE_NODE_SPACING_FT * FT_TO_M, high=1e5, read_only=True),
    ParameterSpec('lift_scale', 1.0, '', 'factor on the lift coefficient', high=10.0, **_POSITIVE, read_only=True),
    ParameterSpec('drag_scale', 1.0, '', 'factor on the drag coefficient', high=10.0, **_POSITIVE, read_only=True),
    ParameterSpec('density_scale', 1.0, '', 'factor on the air density', high=10.0, **_POSITIVE, read_only=True),
    ParameterSpec('alpha_time_constant_s', 0.0, 's', 'first-order lag of the flown alpha behind the command (0: none)',
                  low=0.0, high=10.0, read_only=True),
    ParameterSpec('alpha_rate_limit_rad_s', math.inf, 'rad/s', 'largest |d alpha/dt| flown (inf: none)',
                  high=math.inf, **_POSITIVE, read_only=True),
    ParameterSpec('random_seed', 0, '', 'seed of the random wind-profile error (same seed, same flight)',
                  low=0, high=2**31 - 1, read_only=True),
)


@dataclass(frozen=True)
class SimSettings:
    """The parameters converted to the flight model's units and validated."""

    case: FlightCase
    dispersions: Dispersions
    step_s: float
    state_period_s: float
    real_time_factor: float
    lockstep: bool
    lockstep_timeout_s: float
    command_timeout_s: float
    paused: bool
    start_subscribers: int
    max_flight_time_s: float
    exit_on_finish: bool


def settings_from(values: Mapping[str, object]) -> SimSettings:
    """Check every parameter value and build the settings; ValueError names what is wrong."""
    problems = parameter_problems(PARAMETERS, values)
    if problems:
        raise ValueError('; '.join(problems))
    values = {spec.name: spec.convert(values[spec.name]) for spec in PARAMETERS}
    if values['state_rate_hz'] * values['step_s'] > 1.0 + 1e-12:
        raise ValueError(f"state_rate_hz = {values['state_rate_hz']:g} is not allowed: at most one state per step, "
                         f"1/step_s = {1.0 / values['step_s']:g} Hz")
    try:
        case = FlightCase(values['initial_velocity_mps'] * M_TO_FT, values['initial_altitude_m'] * M_TO_FT,
                          values['initial_flight_path_angle_rad'] * RAD_TO_DEG,
                          values['interface_velocity_mps'] * M_TO_FT, values['interface_altitude_m'] * M_TO_FT)
    except ValueError as error:
        raise ValueError(f'initial_* / interface_* parameters: {error}') from None
    dispersions = Dispersions(
        tailwind_fps=values['tailwind_mps'] * M_TO_FT,
        tailwind_shear_per_s=values['tailwind_shear_per_s'],
        wind_noise_sigma_fps=values['wind_noise_sigma_mps'] * M_TO_FT,
        # max(): the smallest allowed value, 30.48 m, must not fall below 100 ft by rounding.
        wind_noise_correlation_ft=max(values['wind_noise_correlation_m'] * M_TO_FT, WIND_NOISE_NODE_SPACING_FT),
        lift_scale=values['lift_scale'], drag_scale=values['drag_scale'], density_scale=values['density_scale'],
        alpha_time_constant_s=values['alpha_time_constant_s'],
        alpha_rate_limit_deg_s=values['alpha_rate_limit_rad_s'] * RAD_TO_DEG,
        seed=values['random_seed'])
    return SimSettings(case, dispersions, values['step_s'], 1.0 / values['state_rate_hz'],
                       values['real_time_factor'], values['lockstep'], values['lockstep_timeout_s'],
                       values['command_timeout_s'], values['paused'], values['start_subscribers'],
                       values['max_flight_time_s'],
                       values['exit_on_finish'])


def sim_time(time_s: float) -> Time:
    """builtin_interfaces/Time of a sim time in seconds (rounded to the nanosecond)."""
    sec, nanosec = divmod(round(time_s * 1e9), 1_000_000_000)
    return Time(sec=sec, nanosec=nanosec)


def nanoseconds(stamp: Time) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def vehicle_state_message(state: TruthState) -> VehicleState:
    """The truth state in SI units and radians, stamped with its sim time."""
    message = VehicleState()
    message.header.stamp = sim_time(state.time_s)
    message.header.frame_id = FRAME_ID
    message.velocity = state.velocity_fps * FT_TO_M
    message.flight_path_angle = state.flight_path_angle_rad
    message.altitude = state.altitude_ft * FT_TO_M
    message.downrange = state.range_ft * FT_TO_M
    message.energy_height = state.energy_height_ft * FT_TO_M
    message.mach = state.mach
    message.dynamic_pressure = state.dynamic_pressure_psf * PSF_TO_PA
    message.alpha = state.alpha_deg * DEG_TO_RAD
    message.time_since_start = state.time_s
    return message


class SimNode(Node):
    """Flies one TruthVehicle from the flight case to its A&L interface (see the module docstring)."""

    def __init__(self) -> None:
        super().__init__(NODE_NAME)
        declare_parameters(self, PARAMETERS)
        self._settings = settings_from(parameter_values(self, PARAMETERS))
        self.add_on_set_parameters_callback(change_validator(self, PARAMETERS, settings_from))
        self.add_post_set_parameters_callback(self._apply_parameters)

        self._clock_publisher = self.create_publisher(ClockMessage, qos.CLOCK_TOPIC, qos.CLOCK_PUBLISHER_QOS)
        self._state_publisher = self.create_publisher(VehicleState, qos.STATE_TOPIC, qos.STATE_PUBLISHER_QOS)
        self._summary_publisher = self.create_publisher(FlightSummary, qos.SUMMARY_TOPIC, qos.SUMMARY_QOS)
        self.create_subscription(AlphaCommand, qos.COMMAND_TOPIC, self._on_command, qos.COMMAND_QOS)
        # Pacing is by the wall clock, whatever use_sim_time says: this node makes sim time.
        self._timer = self.create_timer(TICK_PERIOD_S, self._on_tick, clock=Clock(clock_type=ClockType.STEADY_TIME))

        settings = self._settings
        self._vehicle = TruthVehicle(settings.case, settings.dispersions, settings.step_s, settings.max_flight_time_s)
        self._started = False
        self._listener_wait_s = 0.0                 # lockstep: wall time waited for a state subscriber
        self._next_state_time_s = 0.0
        self._last_state_ns = -1
        self._awaited_state_ns: int | None = None  # lockstep: stamp of the state whose answer is awaited
        self._awaiting_since_s = 0.0                # wall clock (monotonic)
        self._answer_missed = False                 # lockstep: the current state's answer timed out
        self._last_command_time_s = 0.0             # sim time of the last valid command (start counts)
        self._last_command_state_ns = -1
        self._on_backup = False
        self._command_timeouts = 0
        self._lockstep_timeouts = 0
        self._invalid_commands = 0
        self._budget_s = 0.0                        # sim time owed by the real-time pacing
        self._last_tick_s = time.monotonic()
        self._finished_at_s: float | None = None    # wall clock (monotonic) of the summary
        case = settings.case
        self.get_logger().info(
            f'flight from V={case.velocity_fps * FT_TO_M:.1f} m/s h={case.altitude_ft * FT_TO_M:.0f} m '
            f'to e_f={case.final_energy_ft * FT_TO_M:.0f} m, step {settings.step_s:g} s, '
            + ('lockstep' if settings.lockstep else f'real time x{settings.real_time_factor:g}')
            + (', paused' if settings.paused else ''))

    @property
    def exit_requested(self) -> bool:
        """True once the summary has been out for LINGER_S and exit_on_finish is set."""
        return (self._finished_at_s is not None and self._settings.exit_on_finish
                and time.monotonic() - self._finished_at_s >= LINGER_S)

    def _apply_parameters(self, parameters) -> None:
        previous = self._settings
        self._settings = settings_from(parameter_values(self, PARAMETERS))
        if self._settings.state_period_s != previous.state_period_s and self._started:
            self._next_state_time_s = self._vehicle.state.time_s + self._settings.state_period_s
        if not self._settings.lockstep:
            self._awaited_state_ns = None
        self.get_logger().info('parameters set: ' + ', '.join(f'{p.name}={p.value!r}' for p in parameters))

    # Commands in.

    def _on_command(self, message: AlphaCommand) -> None:
        state_ns = nanoseconds(message.state_stamp)
        if state_ns < self._last_command_state_ns:
            return  # answers an older state than the command already held: out of order
        if not self._vehicle.command(message.alpha * RAD_TO_DEG):
            self._invalid_commands += 1
            self.get_logger().warning(f'ignored non-finite AlphaCommand alpha={message.alpha!r} '
                                      f'({self._invalid_commands} so far)', throttle_duration_sec=5.0)
            return
        self._last_command_state_ns = state_ns
        self._last_command_time_s = self._vehicle.state.time_s
        if self._on_backup:
            self._on_backup = False
            self.get_logger().info(f'AlphaCommand received at t={self._vehicle.state.time_s:.2f} s: '
                                   'guidance flies again')
        if state_ns == self._last_state_ns:
            self._answer_missed = False
        if state_ns == self._awaited_state_ns:
            self._awaited_state_ns = None
            if not self._settings.paused:
                self._run_until(time.monotonic() + TICK_WORK_LIMIT_S)

    # Time.

    def _on_tick(self) -> None:
        now = time.monotonic()
        elapsed_s, self._last_tick_s = now - self._last_tick_s, now
        settings = self._settings
        if self._finished_at_s is not None or settings.paused:
            return
        if not self._started:
            # Matched subscriptions, not the graph: a subscription shows in the graph before the
            # two processes have matched (seconds on a loaded machine).
            subscribers = self._state_publisher.get_subscription_count()
            if subscribers < settings.start_subscribers:
                return
            # In lockstep the first state waits (at most lockstep_timeout_s) for someone to answer it.
            self._listener_wait_s += elapsed_s
            if settings.lockstep and subscribers == 0 and self._listener_wait_s <= settings.lockstep_timeout_s:
                return
            self._start()
        if settings.lockstep:
            if self._awaited_state_ns is not None and now - self._awaiting_since_s > settings.lockstep_timeout_s:
                self._awaited_state_ns = None
                self._answer_missed = True
                self._lockstep_timeouts += 1
                self.get_logger().warning(
                    f'no AlphaCommand for the state at t={self._vehicle.state.time_s:.2f} s within '
                    f'{settings.lockstep_timeout_s:g} s: stepping on with the held command '
                    f'({self._lockstep_timeouts} so far)', throttle_duration_sec=5.0)
            self._run_until(now + TICK_WORK_LIMIT_S)
            return
        catch_up_s = settings.real_time_factor * MAX_CATCH_UP_WALL_S + settings.step_s
        self._budget_s = min(self._budget_s + elapsed_s * settings.real_time_factor, catch_up_s)
        deadline = now + TICK_WORK_LIMIT_S
        while self._budget_s >= settings.step_s and self._finished_at_s is None and time.monotonic() < deadline:
            self._step()
            self._budget_s -= settings.step_s

    def _run_until(self, deadline_s: float) -> None:
        """Lockstep: step until a state awaits its answer, the flight ends, or the wall-clock deadline."""
        while self._awaited_state_ns is None and self._finished_at_s is None and time.monotonic() < deadline_s:
            self._step()

    def _start(self) -> None:
        self._started = True
        self._publish_clock(self._vehicle.state)
        self._publish_state(self._vehicle.state)

    def _step(self) -> None:
        vehicle, settings = self._vehicle, self._settings
        state = vehicle.state
        if state.time_s - self._last_command_time_s > settings.command_timeout_s:
            if not self._on_backup:
                self._on_backup = True
                self.get_logger().warning(
                    f'no valid AlphaCommand for {settings.command_timeout_s:g} s of sim time at '
                    f't={state.time_s:.2f} s: flying the max-L/D backup alpha*(Mach)')
            vehicle.command(max_ld_alpha_deg(state))
        if self._on_backup or self._answer_missed:
            self._command_timeouts += 1
        state = vehicle.step()
        self._publish_clock(state)
        if vehicle.end_reason is not None:
            self._publish_state(state)
            self._finish(state)
        elif state.time_s >= self._next_state_time_s - _TIME_EPSILON_S:
            self._publish_state(state)

    # Messages out.

    def _publish_clock(self, state: TruthState) -> None:
        self._clock_publisher.publish(ClockMessage(clock=sim_time(state.time_s)))

    def _publish_state(self, state: TruthState) -> None:
        message = vehicle_state_message(state)
        self._state_publisher.publish(message)
        self._last_state_ns = nanoseconds(message.header.stamp)
        self._answer_missed = False
        while self._next_state_time_s <= state.time_s + _TIME_EPSILON_S:
            self._next_state_time_s += self._settings.state_period_s
        if self._settings.lockstep and self._vehicle.end_reason is None:
            self._awaited_state_ns = self._last_state_ns
            self._awaiting_since_s = time.monotonic()

    def _finish(self, state: TruthState) -> None:
        case, reason = self._settings.case, self._vehicle.end_reason
        summary = FlightSummary()
        summary.header.stamp = sim_time(state.time_s)
        summary.header.frame_id = FRAME_ID
        summary.end_reason = _END_REASONS[reason]
        summary.range = state.range_ft * FT_TO_M
        summary.flight_time = state.time_s
        summary.final_velocity = state.velocity_fps * FT_TO_M
        summary.final_altitude = state.altitude_ft * FT_TO_M
        summary.final_flight_path_angle = state.flight_path_angle_rad
        summary.final_energy_height = state.energy_height_ft * FT_TO_M
        summary.target_velocity = case.final_velocity_fps * FT_TO_M
        summary.target_altitude = case.final_altitude_ft * FT_TO_M
        summary.target_energy_height = case.final_energy_ft * FT_TO_M
        summary.steps = self._vehicle.steps
        summary.command_timeouts = self._command_timeouts
        self._summary_publisher.publish(summary)
        self._finished_at_s = time.monotonic()
        self._timer.cancel()
        self.get_logger().info(
            f'flight ended ({reason.name}) at t={state.time_s:.2f} s: range {summary.range:.1f} m, '
            f'V={summary.final_velocity:.1f} m/s, h={summary.final_altitude:.1f} m; {summary.steps} steps, '
            f'{self._command_timeouts} without a timely command ({self._lockstep_timeouts} lockstep timeouts), '
            f'{self._invalid_commands} invalid commands ignored')


def main(args: list[str] | None = None) -> int:
    return run(SimNode, NODE_NAME, args=args, error_label='invalid parameters',
               finished=lambda node: node.exit_requested)


if __name__ == '__main__':
    sys.exit(main())

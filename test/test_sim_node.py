"""sim_node as a real process: what it publishes, how it paces and which command it flies.

Every flight here is shortened (the interface energy is set high, ~73 s or ~12 s of sim time
instead of 783 s) and is also flown offline with ``taem_sim.truth`` from the same parameters:
the node only translates, so its summary must equal the offline flight to rounding.
"""

import math
import signal
import subprocess
from dataclasses import dataclass, field
from pathlib import Path

import pytest
import rclpy
import yaml
from builtin_interfaces.msg import Time
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter, parameter_value_to_python
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from taem_msgs.msg import AlphaCommand, FlightSummary, VehicleState

from conftest import has_traceback, spin_until
from taem_sim.aero import alpha_star_deg
from taem_sim.constants import DEG_TO_RAD, FT_TO_M, GRAVITY_FPS2, PSF_TO_PA
from taem_sim.dynamics import flight_condition
from taem_sim.ros.qos import CLOCK_TOPIC, COMMAND_QOS, COMMAND_TOPIC, STATE_TOPIC, SUMMARY_QOS, SUMMARY_TOPIC
from taem_sim.ros.sim_node import NODE_NAME
from taem_sim.sim_settings import PARAMETERS, settings_from
from taem_sim.truth import TruthVehicle, max_ld_law

pytestmark = pytest.mark.ros

CONFIG = Path(__file__).resolve().parents[1] / 'config' / 'sim_node.yaml'
# Interface energy 24.6 km instead of 4.4 km: ~73 s of sim time, 1466 steps.
SHORT = {'interface_altitude_m': 20000.0, 'interface_velocity_mps': 300.0}
# 29.6 km: ~12 s of sim time, for the flights that wait for lockstep timeouts.
SHORTER = {'interface_altitude_m': 25000.0, 'interface_velocity_mps': 300.0}
# Reader side: keep everything (the publishers are reliable keep-last; a deep reader is compatible).
KEEP_ALL_READER = QoSProfile(depth=100000, reliability=ReliabilityPolicy.RELIABLE)
PLAN_OFFSET_DEG = 2.0


def stamp_ns(stamp: Time) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def max_ld_plus_offset_rad(state: VehicleState) -> float:
    """The in-test guidance: alpha*(Mach) + 2 deg, from the state message alone."""
    return (float(alpha_star_deg(state.mach)) + PLAN_OFFSET_DEG) * DEG_TO_RAD


@dataclass
class Flight:
    summary: FlightSummary
    states: list = field(default_factory=list)
    clocks: list = field(default_factory=list)
    returncode: int | None = None
    log: str = ''


def parameter_values(overrides: dict) -> dict:
    values = {spec.name: spec.default for spec in PARAMETERS}
    values.update(overrides)
    return values


def ros_args(overrides: dict) -> list[str]:
    args = ['--ros-args']
    for name, value in overrides.items():
        text = str(value).lower() if isinstance(value, bool) else repr(value)
        args += ['-p', f'{name}:={text}']
    return args


def offline_flight(overrides: dict, law=None) -> tuple[TruthVehicle, int]:
    """The node's flight, flown with taem_sim.truth: (the vehicle at the end, steps without a timely command).

    ``law`` (state -> alpha deg, or (alpha, bank) deg) is applied at every published state, as an answering
    guidance would; without it the held initial command, then after command_timeout_s the backup.
    """
    settings = settings_from(parameter_values(overrides))
    vehicle = TruthVehicle(settings.case, settings.dispersions, settings.step_s, settings.max_flight_time_s)
    steps_per_state = round(settings.state_period_s / settings.step_s)
    untimely = 0
    while vehicle.end_reason is None:
        if law is not None and vehicle.steps % steps_per_state == 0:
            answer = law(vehicle.state)
            vehicle.command(*(answer if isinstance(answer, tuple) else (answer,)))
        elif law is None and vehicle.state.time_s > settings.command_timeout_s:
            vehicle.command(max_ld_law(vehicle.state))
            untimely += 1
        vehicle.step()
    return vehicle, untimely


class SimProbe:
    """A node in the test process: records what sim_node publishes, answers states, sets its parameters.

    ``answer(state) -> alpha rad`` (or a tuple (alpha, bank) rad) makes it a guidance answering every state
    it receives.
    """

    def __init__(self, context, answer=None) -> None:
        self.node = rclpy.create_node('sim_probe', context=context)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self.states: list[VehicleState] = []
        self.clocks: list[Time] = []
        self.summaries: list[FlightSummary] = []
        self.answer = answer
        self.commands = self.node.create_publisher(AlphaCommand, COMMAND_TOPIC, COMMAND_QOS)
        self.state_subscription = self.node.create_subscription(VehicleState, STATE_TOPIC, self._on_state,
                                                                KEEP_ALL_READER)
        self.clock_subscription = self.node.create_subscription(Clock, CLOCK_TOPIC,
                                                                lambda m: self.clocks.append(m.clock), KEEP_ALL_READER)
        self.node.create_subscription(FlightSummary, SUMMARY_TOPIC, self.summaries.append, SUMMARY_QOS)
        self.parameters = AsyncParameterClient(self.node, NODE_NAME)

    def _on_state(self, state: VehicleState) -> None:
        self.states.append(state)
        if self.answer is not None:
            answer = self.answer(state)
            alpha, bank = answer if isinstance(answer, tuple) else (answer, 0.0)
            command = AlphaCommand(alpha=alpha, bank=bank, source=AlphaCommand.SOURCE_MAX_LD,
                                   state_stamp=state.header.stamp)
            command.header.stamp = state.header.stamp
            self.commands.publish(command)

    def spin_until(self, predicate, timeout_s: float = 10.0):
        return spin_until(self.executor, predicate, timeout_s)

    def spin_for(self, seconds: float) -> None:
        spin_until(self.executor, lambda: False, seconds)

    def wait_for_sim(self) -> None:
        """Until every topic of sim_node is matched both ways and its parameter services answer."""
        assert self.spin_until(lambda: self.state_subscription.get_publisher_count() > 0
                               and self.clock_subscription.get_publisher_count() > 0
                               and self.commands.get_subscription_count() > 0
                               and self.parameters.services_are_ready(), 15.0), 'sim_node not discovered'

    def set(self, **values) -> list:
        """Set sim_node's parameters; the list of SetParametersResult."""
        future = self.parameters.set_parameters([Parameter(name, value=value) for name, value in values.items()])
        assert self.spin_until(future.done), f'no answer setting {values}'
        return future.result().results

    def set_all(self, **values) -> None:
        results = self.set(**values)
        assert all(result.successful for result in results), [result.reason for result in results]

    def get(self, name: str):
        future = self.parameters.get_parameters([name])
        assert self.spin_until(future.done), f'no answer getting {name}'
        return parameter_value_to_python(future.result().values[0])

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()


def start(ros_env, log_path: Path, overrides: dict) -> subprocess.Popen:
    log = open(log_path, 'a')
    proc = ros_env.popen([ros_env.bin('sim_node'), *ros_args(overrides)], stdout=log, stderr=subprocess.STDOUT)
    log.close()
    return proc


def fly(ros_env, context, log_path: Path, overrides: dict, answer=None, timeout_s: float = 30.0) -> Flight:
    """Start sim_node paused, wait for discovery, unpause, record until the summary and the exit."""
    probe = SimProbe(context, answer)
    try:
        proc = start(ros_env, log_path, {'paused': True, 'exit_on_finish': True, **overrides})
        probe.wait_for_sim()
        probe.set_all(paused=False)
        assert probe.spin_until(lambda: probe.summaries, timeout_s), 'no flight summary'
        summary = probe.summaries[0]
        # The final state and /clock were published just before the summary, on other topics.
        end_ns = stamp_ns(summary.header.stamp)
        probe.spin_until(lambda: probe.states and probe.clocks and stamp_ns(probe.states[-1].header.stamp) == end_ns
                         and stamp_ns(probe.clocks[-1]) == end_ns, 5.0)
        proc.wait(10.0)
    finally:
        probe.close()
    return Flight(summary, probe.states, probe.clocks, proc.returncode, log_path.read_text())


def test_config_file_lists_every_parameter_with_its_default():
    configured = yaml.safe_load(CONFIG.read_text())['sim_node']['ros__parameters']
    assert sorted(configured) == sorted(spec.name for spec in PARAMETERS)
    for spec in PARAMETERS:
        assert type(configured[spec.name]) is type(spec.default), spec.name
        if spec.is_number:
            assert configured[spec.name] == pytest.approx(spec.default, rel=1e-12), spec.name
        else:
            assert configured[spec.name] == spec.default, spec.name


def test_without_guidance_the_backup_flies_to_the_interface_with_si_states_and_sim_time(ros_env, rclpy_context,
                                                                                       tmp_path):
    overrides = {**SHORT, 'real_time_factor': 200.0}
    flight = fly(ros_env, rclpy_context, tmp_path / 'sim.log', overrides)
    vehicle, untimely = offline_flight(overrides)
    final, summary = vehicle.state, flight.summary

    # The flight: the offline truth flight, reported in SI, ended exactly on the interface energy.
    assert flight.returncode == 0, flight.log
    assert 'Traceback' not in flight.log
    assert summary.end_reason == FlightSummary.END_INTERFACE_ENERGY
    assert summary.range == pytest.approx(final.range_ft * FT_TO_M, rel=1e-12)
    assert summary.flight_time == pytest.approx(final.time_s, rel=1e-12)
    assert summary.final_energy_height == pytest.approx(summary.target_energy_height, abs=1e-4)
    assert summary.target_energy_height == pytest.approx(20000.0 + 300.0**2 / (2 * GRAVITY_FPS2 * FT_TO_M))
    assert summary.steps == vehicle.steps
    assert summary.command_timeouts == untimely > 1400

    # States: SI, stamped with sim time, every 0.1 s of it, from the initial state to the final one.
    states = flight.states
    first, last = states[0], states[-1]
    assert (stamp_ns(first.header.stamp), first.time_since_start, first.downrange) == (0, 0.0, 0.0)
    assert first.velocity == pytest.approx(457.2) and first.altitude == pytest.approx(21336.0)
    assert first.flight_path_angle == pytest.approx(-7.56 * DEG_TO_RAD)
    assert last.downrange == summary.range and last.time_since_start == summary.flight_time
    for state in states:
        assert stamp_ns(state.header.stamp) == round(state.time_since_start * 1e9)
        assert state.energy_height == pytest.approx(
            state.altitude + state.velocity**2 / (2 * GRAVITY_FPS2 * FT_TO_M), rel=1e-12)
    times = [s.time_since_start for s in states]
    assert times[1:-1] == pytest.approx([0.1 * k for k in range(1, len(times) - 1)])
    middle = states[len(states) // 2]
    mach, qbar_psf, _, _ = flight_condition(middle.velocity / FT_TO_M, middle.altitude / FT_TO_M)
    assert middle.mach == pytest.approx(mach, rel=1e-12)
    assert middle.dynamic_pressure == pytest.approx(qbar_psf * PSF_TO_PA, rel=1e-12)
    assert middle.alpha == pytest.approx(float(alpha_star_deg(middle.mach)) * DEG_TO_RAD, abs=0.01)

    # /clock: every step (the reader keeps all), increasing on the step grid, ending with the flight.
    clock_ns = [stamp_ns(c) for c in flight.clocks]
    assert clock_ns == sorted(set(clock_ns))
    assert clock_ns[:-1] == [50_000_000 * k for k in range(len(clock_ns) - 1)]
    assert clock_ns[-1] == stamp_ns(summary.header.stamp) == round(summary.flight_time * 1e9)
    assert len(clock_ns) == summary.steps + 1


def test_lockstep_flight_with_an_answering_guidance_is_deterministic(ros_env, rclpy_context, tmp_path):
    overrides = {**SHORT, 'lockstep': True}
    first = fly(ros_env, rclpy_context, tmp_path / 'first.log', overrides, answer=max_ld_plus_offset_rad)
    second = fly(ros_env, rclpy_context, tmp_path / 'second.log', overrides, answer=max_ld_plus_offset_rad)
    final = offline_flight(overrides, law=lambda s: float(alpha_star_deg(s.mach)) + PLAN_OFFSET_DEG)[0].state

    for flight in (first, second):
        assert flight.returncode == 0, flight.log
        assert flight.summary.command_timeouts == 0, flight.log
        assert flight.summary.end_reason == FlightSummary.END_INTERFACE_ENERGY
    assert abs(first.summary.range - second.summary.range) < 0.01 * FT_TO_M
    assert first.summary.range == pytest.approx(final.range_ft * FT_TO_M, rel=1e-9)
    # The answers were flown: the flown alpha is alpha*(Mach) + 2 deg, not the backup's alpha*.
    middle = first.states[len(first.states) // 2]
    assert middle.alpha == pytest.approx(max_ld_plus_offset_rad(middle), abs=0.01)


def test_a_bank_command_turns_the_vehicle_and_the_messages_carry_heading_crossrange_and_bank(
        ros_env, rclpy_context, tmp_path):
    overrides = {**SHORT, 'lockstep': True, 'crosswind_mps': 5.0}
    bank_deg = 20.0
    flight = fly(ros_env, rclpy_context, tmp_path / 'sim.log', overrides,
                 answer=lambda state: (max_ld_plus_offset_rad(state), bank_deg * DEG_TO_RAD))
    final = offline_flight(overrides,
                           law=lambda s: (float(alpha_star_deg(s.mach)) + PLAN_OFFSET_DEG, bank_deg))[0].state
    assert flight.returncode == 0, flight.log
    assert flight.summary.command_timeouts == 0, flight.log
    # Turning right: heading falls and the track bends to the right (negative crossrange) despite a
    # crosswind to the left; the node flies what the core flies.
    assert final.heading_rad < -0.1 and final.crossrange_ft < 0.0
    assert flight.summary.final_heading == pytest.approx(final.heading_rad, rel=1e-9)
    assert flight.summary.final_crossrange == pytest.approx(final.crossrange_ft * FT_TO_M, rel=1e-9)
    assert flight.states[0].bank == 0.0 and flight.states[0].header.frame_id == 'taem'
    assert flight.states[-1].bank == pytest.approx(bank_deg * DEG_TO_RAD, rel=1e-12)
    headings = [state.heading for state in flight.states]
    assert all(later <= earlier for earlier, later in zip(headings, headings[1:]))


def test_nan_commands_are_ignored(ros_env, rclpy_context, tmp_path):
    overrides = {**SHORT, 'real_time_factor': 200.0}
    flight = fly(ros_env, rclpy_context, tmp_path / 'sim.log', overrides, answer=lambda state: math.nan)
    vehicle, untimely = offline_flight(overrides)
    final = vehicle.state
    assert flight.returncode == 0, flight.log
    assert flight.summary.range == pytest.approx(final.range_ft * FT_TO_M, rel=1e-12)
    assert flight.summary.command_timeouts == untimely
    assert 'ignored non-finite AlphaCommand' in flight.log


def test_lockstep_without_answers_steps_on_after_the_timeout_and_counts_it(ros_env, rclpy_context, tmp_path):
    overrides = {**SHORTER, 'lockstep': True, 'lockstep_timeout_s': 0.005}
    flight = fly(ros_env, rclpy_context, tmp_path / 'sim.log', overrides)
    final = offline_flight(overrides)[0].state
    assert flight.returncode == 0, flight.log
    assert flight.summary.range == pytest.approx(final.range_ft * FT_TO_M, rel=1e-12)
    # Every step is untimely: first the missed answers, after command_timeout_s the backup.
    assert flight.summary.command_timeouts == flight.summary.steps
    assert 'stepping on with the held command' in flight.log


@pytest.mark.parametrize('overrides, message', [
    ({'lift_scale': -1.0}, 'lift_scale = -1.0 is not allowed: it must be > 0'),
    ({'interface_altitude_m': 40000.0}, 'must be below the initial energy height'),
    ({'state_rate_hz': 50.0}, 'state_rate_hz = 50 is not allowed: at most one state per step'),
])
def test_invalid_parameter_at_start_up_exits_with_a_clear_message(ros_env, overrides, message):
    proc = ros_env.popen([ros_env.bin('sim_node'), *ros_args(overrides)], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    out, err = proc.communicate(timeout=30)
    assert proc.returncode == 2
    assert err.startswith('sim_node: invalid parameters: ') and message in err, err
    assert 'Traceback' not in err + out


def test_run_time_parameters_are_validated_and_paused_stops_sim_time(ros_env, rclpy_context, tmp_path):
    probe = SimProbe(rclpy_context)
    try:
        proc = start(ros_env, tmp_path / 'sim.log', {'paused': True})
        probe.wait_for_sim()

        refused = probe.set(real_time_factor=-1.0)[0]
        assert not refused.successful
        assert 'real_time_factor = -1.0 is not allowed: it must be > 0' in refused.reason
        assert probe.get('real_time_factor') == 1.0
        read_only = probe.set(lift_scale=0.9)[0]
        assert not read_only.successful and 'read-only' in read_only.reason
        assert probe.get('lift_scale') == 1.0

        probe.spin_for(0.5)
        assert probe.states == [] and probe.clocks == []  # paused from the start: no sim time at all
        probe.set_all(real_time_factor=20.0, paused=False)
        assert probe.spin_until(lambda: len(probe.states) >= 5, 10.0)
        probe.set_all(paused=True)
        probe.spin_for(0.3)  # states already on the way
        paused_at = len(probe.states), len(probe.clocks)
        probe.spin_for(0.5)
        assert (len(probe.states), len(probe.clocks)) == paused_at
    finally:
        probe.close()

    proc.send_signal(signal.SIGTERM)
    assert proc.wait(10.0) == 0
    assert not has_traceback((tmp_path / 'sim.log').read_text())


def test_the_flight_starts_once_start_subscribers_have_matched_the_state(ros_env, rclpy_context, tmp_path):
    probe = SimProbe(rclpy_context)
    try:
        proc = start(ros_env, tmp_path / 'sim.log', {**SHORTER, 'real_time_factor': 200.0, 'exit_on_finish': True,
                                                     'start_subscribers': 2})
        probe.wait_for_sim()
        probe.spin_for(2.0)
        assert probe.states == [] and probe.clocks == [], 'the flight started with one subscriber of two'
        second = []
        probe.node.create_subscription(VehicleState, STATE_TOPIC, second.append, KEEP_ALL_READER)
        assert probe.spin_until(lambda: probe.summaries, 30.0), 'no flight summary'
        proc.wait(10.0)
    finally:
        probe.close()
    assert proc.returncode == 0
    # Both subscriptions got the flight from its first state.
    assert stamp_ns(probe.states[0].header.stamp) == 0 and stamp_ns(second[0].header.stamp) == 0

"""taem_msgs: every message imports, has its constants and documented units,
and VehicleState / AlphaCommand really cross a process boundary over DDS."""

import re
import textwrap

import pytest

from conftest import REPO, spin_until

MSG_DIR = REPO / 'msg_defs' / 'msg'

CONSTANTS = {
    'VehicleState': {},
    'AlphaCommand': {'SOURCE_OPTIMAL_PLAN': 0, 'SOURCE_MAX_LD': 1,
                     'SOURCE_CDPQEG': 2, 'SOURCE_CVQEG': 3},
    'GuidancePlan': {'STATUS_CONVERGED': 0, 'STATUS_ITERATION_LIMIT': 1,
                     'STATUS_TIME_LIMIT': 2, 'STATUS_FAILED': 3},
    'GuidanceStatus': {},
    'FlightSummary': {'END_INTERFACE_ENERGY': 0, 'END_GROUND_CONTACT': 1,
                      'END_ABORTED': 2},
}

FIELDS = {
    'VehicleState': ['header', 'velocity', 'flight_path_angle', 'altitude',
                     'downrange', 'energy_height', 'mach', 'dynamic_pressure',
                     'alpha', 'time_since_start', 'heading', 'crossrange', 'bank'],
    'AlphaCommand': ['header', 'alpha', 'bank', 'source', 'plan_id', 'state_stamp'],
    'GuidancePlan': ['header', 'plan_id', 'status', 'message', 'state_stamp', 'anchor_stamp',
                     'energy_nodes', 'alpha_deviation_nodes', 'bank_nodes', 'predicted_energy_height',
                     'predicted_velocity', 'predicted_flight_path_angle', 'predicted_range',
                     'predicted_final_velocity', 'predicted_final_altitude',
                     'predicted_final_flight_path_angle', 'predicted_flight_time',
                     'solve_time', 'iterations'],
    'GuidanceStatus': ['header', 'active_source', 'active_plan_id', 'plan_age',
                       'last_solve_time', 'plans_accepted', 'plans_rejected',
                       'solve_failures', 'solve_timeouts', 'solve_exceptions',
                       'invalid_states', 'stale_states', 'state_stale', 'last_event',
                       'lift_scale', 'lift_scale_sigma', 'drag_scale', 'drag_scale_sigma',
                       'density_scale', 'density_scale_sigma', 'sound_speed_scale', 'sound_speed_scale_sigma',
                       'tailwind', 'tailwind_sigma',
                       'tailwind_shear', 'estimate_samples', 'wind_scatter', 'interface_reserve',
                       'plan_velocity_error',
                       'plan_flight_path_angle_error', 'terminal_offset', 'terminal_predicted_velocity',
                       'target_plan_miss', 'target_reachable'],
    'FlightSummary': ['header', 'end_reason', 'range', 'flight_time',
                      'final_velocity', 'final_altitude', 'final_flight_path_angle',
                      'final_energy_height', 'final_crossrange', 'final_heading', 'target_velocity',
                      'target_altitude',
                      'target_energy_height', 'steps', 'command_timeouts', 'atmosphere'],
}


@pytest.mark.parametrize('name', sorted(FIELDS))
def test_message_imports_with_fields_and_constants(name):
    import taem_msgs.msg
    cls = getattr(taem_msgs.msg, name)
    msg = cls()
    assert list(msg.get_fields_and_field_types()) == FIELDS[name]
    for constant, value in CONSTANTS[name].items():
        assert getattr(cls, constant) == value, constant


@pytest.mark.parametrize('path', sorted(MSG_DIR.glob('*.msg')), ids=lambda p: p.stem)
def test_every_field_documents_its_unit(path):
    """REP 103 units must be written next to each field, not guessed."""
    field = re.compile(r'^\s*[A-Za-z][\w/]*(\[\d*\])?\s+[a-z]\w*\s*(#|$)')
    for lineno, line in enumerate(path.read_text().splitlines(), 1):
        if field.match(line) and '=' not in line.split('#')[0]:
            is_header_like = line.split()[0] in ('std_msgs/Header', 'builtin_interfaces/Time')
            # Header/Time fields are documented on the comment line above.
            assert '#' in line or is_header_like, f'{path.name}:{lineno}: {line!r}'


PUBLISHER = textwrap.dedent('''
    import sys, time
    import rclpy
    from builtin_interfaces.msg import Time
    from taem_msgs.msg import AlphaCommand, VehicleState

    rclpy.init()
    node = rclpy.create_node('test_publisher')
    state_pub = node.create_publisher(VehicleState, 'vehicle_state', 10)
    cmd_pub = node.create_publisher(AlphaCommand, 'alpha_command', 10)
    state = VehicleState(velocity=250.5, flight_path_angle=-0.1, altitude=15000.0,
                         downrange=1234.0, energy_height=18200.0, mach=0.8,
                         dynamic_pressure=9000.0, alpha=0.12, time_since_start=3.5, heading=-0.25,
                         crossrange=-420.0, bank=0.35)
    state.header.stamp = Time(sec=3, nanosec=500000000)
    cmd = AlphaCommand(alpha=0.15, bank=-0.5, source=AlphaCommand.SOURCE_CDPQEG, plan_id=7,
                       state_stamp=state.header.stamp)
    print('publisher up', flush=True)
    deadline = time.monotonic() + 60   # the test stops us long before that
    try:
        while rclpy.ok() and time.monotonic() < deadline:
            state_pub.publish(state)
            cmd_pub.publish(cmd)
            time.sleep(0.05)
    except KeyboardInterrupt:
        pass
''')


@pytest.mark.ros
@pytest.mark.timeout(60)
def test_vehicle_state_and_alpha_command_cross_processes(ros_env, rclpy_context):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from taem_msgs.msg import AlphaCommand, VehicleState

    publisher = ros_env.popen([ros_env.python, '-c', PUBLISHER])

    node = rclpy.create_node('test_subscriber', context=rclpy_context)
    received = {}
    node.create_subscription(VehicleState, 'vehicle_state',
                             lambda m: received.setdefault('state', m), 10)
    node.create_subscription(AlphaCommand, 'alpha_command',
                             lambda m: received.setdefault('cmd', m), 10)
    executor = SingleThreadedExecutor(context=rclpy_context)
    executor.add_node(node)
    try:
        spin_until(executor, lambda: len(received) == 2 or publisher.poll() is not None,
                   timeout=30)
    finally:
        executor.shutdown()
        node.destroy_node()

    assert publisher.poll() is None, f'publisher exited early with {publisher.returncode}'
    assert set(received) == {'state', 'cmd'}, f'received only {sorted(received)}'
    state, cmd = received['state'], received['cmd']
    assert state.velocity == 250.5
    assert state.altitude == 15000.0
    assert state.mach == 0.8
    assert (state.heading, state.crossrange, state.bank) == (-0.25, -420.0, 0.35)
    assert (state.header.stamp.sec, state.header.stamp.nanosec) == (3, 500000000)
    assert (cmd.alpha, cmd.bank) == (0.15, -0.5)
    assert cmd.source == AlphaCommand.SOURCE_CDPQEG
    assert cmd.plan_id == 7
    assert cmd.state_stamp == state.header.stamp


def test_msg_files_are_all_built():
    """Every .msg in msg_defs/ is listed in CMakeLists.txt (and so generated)."""
    cmake = (REPO / 'msg_defs' / 'CMakeLists.txt').read_text()
    for path in MSG_DIR.glob('*.msg'):
        assert f'"msg/{path.name}"' in cmake, path.name
    assert sorted(p.stem for p in MSG_DIR.glob('*.msg')) == sorted(FIELDS)

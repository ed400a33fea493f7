"""What `make build` leaves behind: the colcon install tree that `ros2 run`
and `source install/setup.bash` use, and the unsourced .venv entry points."""

import os
import subprocess
import textwrap

import pytest

from conftest import REPO, VENV_BIN, VENV_PYTHON

INSTALL = REPO / 'install'
EXECUTABLES = ['sim_node', 'guidance_node', 'recorder_node', 'taem']


@pytest.mark.parametrize('name', EXECUTABLES)
def test_ros2_run_executable_installed(name):
    """`ros2 run taem_guidance <name>` looks in lib/<package>/."""
    path = INSTALL / 'taem_guidance' / 'lib' / 'taem_guidance' / name
    assert path.is_file(), path
    assert os.access(path, os.X_OK), f'{path} is not executable'


@pytest.mark.parametrize('name', EXECUTABLES)
def test_venv_entry_point_installed(name):
    path = VENV_BIN / name
    assert path.is_file(), path
    assert os.access(path, os.X_OK), f'{path} is not executable'


def test_ament_index_and_share_files():
    share = INSTALL / 'taem_guidance' / 'share'
    assert (share / 'ament_index' / 'resource_index' / 'packages' / 'taem_guidance').is_file()
    assert (share / 'taem_guidance' / 'package.xml').is_file()
    assert (INSTALL / 'taem_msgs' / 'share' / 'taem_msgs' / 'msg' / 'VehicleState.msg').is_file()


def _bare_env(ros_env):
    """Only what a user's shell would have: no LD_LIBRARY_PATH, PYTHONPATH,
    sourced ROS setup or inherited bootstrap state of the ROS wheels."""
    keep = ('PATH', 'HOME', 'LANG', 'TMPDIR', 'ROS_DOMAIN_ID',
            'ROS_AUTOMATIC_DISCOVERY_RANGE')
    return {k: v for k, v in ros_env.items() if k in keep}


# Creating a publisher makes the rmw load the taem_msgs typesupport library by
# name (dlopen), the step that fails when the library path is not set up.
PUBLISH_ONCE = textwrap.dedent('''
    import rclpy
    from taem_msgs.msg import VehicleState
    rclpy.init()
    node = rclpy.create_node('layout_probe')
    node.create_publisher(VehicleState, 'vehicle_state', 1).publish(VehicleState(mach=0.5))
    node.destroy_node()
    rclpy.shutdown()
    print('ok')
''')


@pytest.mark.ros
def test_taem_msgs_usable_without_sourcing(ros_env):
    result = subprocess.run([str(VENV_PYTHON), '-c', PUBLISH_ONCE], env=_bare_env(ros_env),
                            cwd='/', capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip().endswith('ok')


@pytest.mark.ros
def test_taem_msgs_usable_after_sourcing_setup_bash(ros_env):
    script = f'source {INSTALL}/setup.bash && exec {VENV_PYTHON} -c "$PROBE"'
    env = dict(_bare_env(ros_env), PROBE=PUBLISH_ONCE)
    result = subprocess.run(['bash', '-c', script], env=env, cwd='/',
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip().endswith('ok')

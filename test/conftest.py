"""Shared fixtures for tests that start ROS 2 nodes.

Every ROS process a test starts must stay on loopback and on a domain of its
own, so that tests (and other people's test runs on the same machine) never
see each other's topics:

* ``ros_env``: a dict of environment variables for subprocesses (pass it as
  ``env=``) with ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and a
  ``ROS_DOMAIN_ID`` reserved for this test; it also knows the domain id
  (``ros_env.domain_id``), where the venv's executables are
  (``ros_env.bin('sim_node')``), and starts processes that are stopped at
  teardown (``ros_env.popen([...])``).
* ``rclpy_context``: rclpy initialised in this process on the same domain,
  shut down at teardown. ``rclpy_session(domain_id)`` does the same as a
  context manager.
* ``probe``: a ``GuidanceProbe`` (guidance_probe.py) in this process on that domain, closed at
  teardown: it feeds states to a guidance node and records what the nodes publish.
* ``spin_until(executor, predicate, timeout)``: spin until something arrived.

Domain ids are reserved with a lock file per id under the system temp dir
(flock, released automatically even if pytest dies), so concurrent pytest
runs on one machine never share a domain.
"""

import contextlib
import fcntl
import itertools
import os
import re
import signal
import subprocess
import tempfile
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
VENV_BIN = REPO / '.venv' / 'bin'
VENV_PYTHON = VENV_BIN / 'python'

# Also for this very process: rclpy reads these when a context is initialised.
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.pop('ROS_STATIC_PEERS', None)

# Domain ids handed out: 1..100. 0 (the default domain) is left to people
# running things by hand; ids above ~101 collide with the ephemeral port range.
_DOMAIN_MIN, _DOMAIN_MAX = 1, 100
_LOCK_DIR = Path(tempfile.gettempdir()) / 'taem_ros_domain_locks'
_counter = itertools.count()


@contextlib.contextmanager
def reserve_domain_id():
    """Yield a ROS_DOMAIN_ID that no other test on this machine holds."""
    _LOCK_DIR.mkdir(exist_ok=True)
    span = _DOMAIN_MAX - _DOMAIN_MIN + 1
    # Start at a pid-derived offset so parallel runs rarely probe the same ids.
    start = (os.getpid() * 7 + next(_counter)) % span
    for i in range(span):
        domain_id = _DOMAIN_MIN + (start + i) % span
        fd = os.open(_LOCK_DIR / f'{domain_id}.lock', os.O_CREAT | os.O_RDWR, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            continue
        try:
            yield domain_id
        finally:
            os.close(fd)  # releases the lock
        return
    raise RuntimeError(f'all ROS domain ids {_DOMAIN_MIN}..{_DOMAIN_MAX} are in use')


class RosEnv(dict):
    """Environment for ROS subprocesses of one test (a plain dict for ``env=``)."""

    def __init__(self, domain_id):
        super().__init__(os.environ)
        self.domain_id = domain_id
        self['ROS_DOMAIN_ID'] = str(domain_id)
        self['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
        self.pop('ROS_STATIC_PEERS', None)
        self['PYTHONUNBUFFERED'] = '1'  # so a failing node's output is complete
        self.python = str(VENV_PYTHON)
        self._procs = []

    @staticmethod
    def bin(name):
        """Path of an executable in .venv/bin (sim_node, guidance_node, taem...)."""
        return str(VENV_BIN / name)

    def popen(self, args, **kwargs):
        """Start a process with this env; it is stopped when the test ends."""
        kwargs.setdefault('env', self)
        kwargs.setdefault('cwd', REPO)
        proc = subprocess.Popen([str(a) for a in args], **kwargs)
        self._procs.append(proc)
        return proc

    def stop_all(self, timeout=5.0):
        """SIGINT (rclpy shuts down cleanly on it), then SIGKILL if needed."""
        for proc in self._procs:
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
        deadline = time.monotonic() + timeout
        for proc in self._procs:
            try:
                proc.wait(max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        self._procs.clear()


@pytest.fixture
def ros_domain_id():
    with reserve_domain_id() as domain_id:
        yield domain_id


@pytest.fixture
def ros_env(ros_domain_id):
    env = RosEnv(ros_domain_id)
    try:
        yield env
    finally:
        env.stop_all()


@contextlib.contextmanager
def rclpy_session(domain_id):
    """Initialise rclpy in this process in a fresh Context on ``domain_id``."""
    import rclpy
    from rclpy.context import Context

    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    try:
        yield context
    finally:
        context.try_shutdown()


@pytest.fixture
def rclpy_context(ros_env):
    """rclpy Context on the same domain as ``ros_env``'s subprocesses."""
    with rclpy_session(ros_env.domain_id) as context:
        yield context


@pytest.fixture
def probe(rclpy_context):
    from guidance_probe import GuidanceProbe  # imported here: only the ROS tests need it

    probe = GuidanceProbe(rclpy_context)
    yield probe
    probe.close()


def alive(pid):
    """True while process ``pid`` exists and is not a zombie."""
    try:
        return Path(f'/proc/{pid}/stat').read_text().rsplit(') ', 1)[1][0] != 'Z'
    except (OSError, IndexError):
        return False


def child_pids(pid):
    """The pids of the living children of process ``pid``."""
    children = []
    for stat in Path('/proc').glob('[0-9]*/stat'):
        try:
            fields = stat.read_text().rsplit(') ', 1)[1].split()
        except (OSError, IndexError):
            continue
        if int(fields[1]) == pid and fields[0] != 'Z':
            children.append(int(stat.parent.name))
    return children


# rclpy 7.1's Future.__del__ reads an attribute that a Task whose __init__ failed never set; Python prints that
# as "Exception ignored in: <function Future.__del__ ...>" with its traceback (seen once at a node's SIGTERM on a
# busy CI machine): rclpy's, not the node's.
_RCLPY_FUTURE_DEL = re.compile(r"Exception ignored in: <function Future\.__del__ at 0x[0-9a-f]+>\n"
                               r"Traceback \(most recent call last\):\n(?:  .*\n)+"
                               r"AttributeError: 'Task' object has no attribute '_exception'\n")


def has_traceback(log: str) -> bool:
    """Whether a node's log shows a Python traceback (other than rclpy's own in Future.__del__, above)."""
    return 'Traceback' in _RCLPY_FUTURE_DEL.sub('', log)


def solve_process_pids(pid):
    """The pids of the living solve processes of guidance node ``pid`` (its other child computes footprints)."""
    def command_line(child):
        try:
            return (Path('/proc') / str(child) / 'cmdline').read_bytes()
        except OSError:
            return b''
    return [child for child in child_pids(pid) if b'taem_guidance.guidance.solve_process' in command_line(child)]


def spin_until(executor, predicate, timeout=10.0, step=0.05):
    """Spin ``executor`` until ``predicate()`` is true; return its last value."""
    deadline = time.monotonic() + timeout
    while True:
        result = predicate()
        if result or time.monotonic() >= deadline:
            return result
        executor.spin_once(timeout_sec=step)

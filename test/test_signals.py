"""Every long-running ``taem`` subcommand, as a process, ends on SIGINT with status 130 and on
SIGTERM with status 143, without a traceback (taem_sim.ros.signals). ``taem fly`` is in
test_fly.py (it also has nodes to stop)."""

import ctypes
import os
import pickle
import signal
import time
import uuid
from pathlib import Path

import pytest

from conftest import spin_until
from test_play_topics import write_recording
from taem_sim.ros.signals import STOP_EXCEPTIONS, STOPPED, catches, exit_status, stop_signals_raise

STOP_SIGNALS = [signal.SIGINT, signal.SIGTERM]
READY_TIMEOUT_S = 120.0  # several Python processes starting at once on a loaded machine
# A stop held while LLVM compiles waits for it (signals._Deferred: about a second), and ending a
# process on a loaded machine takes seconds.
STOP_TIMEOUT_S = 30.0


def wait_for(predicate, timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.02)
    return True


def test_exit_status_is_the_shell_s_for_the_signal():
    assert [exit_status(stop()) for stop in STOPPED] == [130, 143]


class Command:
    """A ``taem`` subcommand started as a process, its output in files."""

    def __init__(self, ros_env, tmp_path: Path, name: str, *args: str) -> None:
        self.out, self.err = tmp_path / f"{name}.out", tmp_path / f"{name}.err"
        with open(self.out, "w") as out, open(self.err, "w") as err:
            self.process = ros_env.popen([ros_env.bin("taem"), *args], stdout=out, stderr=err)

    def printed(self) -> bool:
        return self.out.stat().st_size > 0

    def stop(self, number: int) -> tuple[int, str]:
        self.process.send_signal(number)
        return self.process.wait(STOP_TIMEOUT_S), self.err.read_text()


@pytest.mark.ros
@pytest.mark.slow
@pytest.mark.parametrize("number", STOP_SIGNALS, ids=["SIGINT", "SIGTERM"])
def test_live_graph_commands_end_cleanly_on_a_stop_signal(ros_env, rclpy_context, tmp_path, number):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    recording = tmp_path / "flight.mcap"
    write_recording(recording)
    player = Command(ros_env, tmp_path, "play", "play", str(recording), "--loop")
    echo = Command(ros_env, tmp_path, "echo", "topics", "echo", "/taem/state")
    hz = Command(ros_env, tmp_path, "hz", "topics", "hz", "/taem/state")
    waiting = Command(ros_env, tmp_path, "waiting", "topics", "echo", "/taem/nothing_here", "--timeout", "120")
    listing = Command(ros_env, tmp_path, "list", "topics", "list", "--wait", "120")
    # Spinning here only lets time pass: the commands talk to each other.
    executor = SingleThreadedExecutor(context=rclpy_context)
    executor.add_node(rclpy.create_node("bystander", context=rclpy_context))
    commands = [player, echo, hz, waiting, listing]
    assert spin_until(executor, lambda: echo.printed() and hz.printed()
                      and all(catches(c.process.pid, signal.SIGTERM) for c in commands), READY_TIMEOUT_S), \
        "the commands did not get going: " + "; ".join(
            f"{c.process.args[1:]}: {c.printed()}, {catches(c.process.pid, signal.SIGTERM)}, {c.err.read_text()}"
            for c in commands)
    executor.shutdown()
    expected = 128 + number
    # The player last: echo and hz are stopped while messages flow.
    for command in [echo, hz, waiting, listing, player]:
        returncode, err = command.stop(number)
        assert (returncode, err) == (expected, ""), f"taem {command.process.args[1:]}: {err}"


@pytest.mark.slow
@pytest.mark.parametrize("number", STOP_SIGNALS, ids=["SIGINT", "SIGTERM"])
def test_offline_commands_end_cleanly_on_a_stop_signal(ros_env, tmp_path, number):
    # Each computes for seconds once its handlers are in (at the defaults both are done within
    # 0.2-0.7 s, and a loaded machine could let them finish before the signal): a 65-node solve
    # on a fine predictor grid (~2 s), the drag valley on a fine grid (~6 s).
    commands = [Command(ros_env, tmp_path, "optimize", "optimize", "--nodes", "65", "--max-step-ft", "5"),
                Command(ros_env, tmp_path, "valley", "valley", "--out", str(tmp_path / "valley"),
                        "--v-step-fps", "1", "--h-step-ft", "100")]
    for command in commands:
        assert wait_for(lambda: catches(command.process.pid, signal.SIGTERM), READY_TIMEOUT_S)
        returncode, err = command.stop(number)
        assert (returncode, err) == (128 + number, ""), f"taem {command.process.args[1:]}: {err}"


def compile_in_llvm(on_object_compiled) -> int:
    """Compiles a function returning 42 with llvmlite, as numba does, calling
    ``on_object_compiled`` from LLVM's object-cache callback (C calling Python), and runs it."""
    import llvmlite.binding as llvm

    llvm.initialize_native_target()
    llvm.initialize_native_asmprinter()
    machine = llvm.Target.from_default_triple().create_target_machine()
    engine = llvm.create_mcjit_compiler(llvm.parse_assembly(""), machine)
    engine.set_object_cache(lambda module, buffer: on_object_compiled())
    engine.add_module(llvm.parse_assembly("define i32 @answer() {\n  ret i32 42\n}"))
    engine.finalize_object()
    return ctypes.CFUNCTYPE(ctypes.c_int)(engine.get_function_address("answer"))()


def send_and_wait(number: int) -> bool:
    os.kill(os.getpid(), number)
    time.sleep(0.1)   # the handler runs here, in the callback
    return True       # and the callback runs to its end


@pytest.mark.parametrize("number", STOP_SIGNALS, ids=["SIGINT", "SIGTERM"])
def test_a_stop_in_llvm_s_callback_is_raised_once_llvm_is_done(number):
    """Raised in the callback, the stop could not unwind LLVM under it (a lost stop, a numba
    RuntimeError or a segfault): it is held, and raised at the first line after LLVM returns."""
    finished = []
    with stop_signals_raise():
        with pytest.raises(STOP_EXCEPTIONS[number]):
            compile_in_llvm(lambda: finished.append(send_and_wait(number)))
            time.sleep(5.0)
    assert finished and all(finished)   # (LLVM notifies once per object: twice here)


class SendsAStopWhenUnpickled:
    def __init__(self, number: int) -> None:
        self.number = number

    def __reduce__(self):
        return send_and_wait, (self.number,)


@pytest.mark.parametrize("number", STOP_SIGNALS, ids=["SIGINT", "SIGTERM"])
def test_a_stop_in_numba_s_unpickling_is_raised_once_numba_is_done(number):
    """A compiled call unpickles its constants with numba's Python code, and ignores an exception
    raised there (CI: "SystemError: CPUDispatcher(...) returned a result with an exception set")."""
    from numba.core.serialize import _numba_unpickle

    unpickled = []
    with stop_signals_raise():
        with pytest.raises(STOP_EXCEPTIONS[number]):
            # (a key numba has not cached yet: it unpickles only once per key)
            unpickled.append(_numba_unpickle(0, pickle.dumps(SendsAStopWhenUnpickled(number)), uuid.uuid4().bytes))
            time.sleep(5.0)   # the next line: the stop is raised here
    assert unpickled == [True]


@pytest.mark.parametrize("number", STOP_SIGNALS, ids=["SIGINT", "SIGTERM"])
def test_a_stop_in_a_message_s_setter_is_raised_once_it_is_done(number):
    """rclpy's C converts a taken message with the message module's constructor and setters, and a
    stop raised there is lost in the conversion (test_fly: "RuntimeError: Unable to convert call
    argument '0' to Python object")."""
    from taem_msgs.msg import VehicleState

    class SendsAStopWhenChecked(float):
        def __lt__(self, other):   # the setter's range check
            send_and_wait(number)
            return float(self) < other

    built = []
    with stop_signals_raise():
        with pytest.raises(STOP_EXCEPTIONS[number]):
            built.append(VehicleState(check_fields=True, velocity=SendsAStopWhenChecked(500.0)))
            time.sleep(5.0)
    assert [state.velocity for state in built] == [500.0]


@pytest.mark.parametrize("number", STOP_SIGNALS, ids=["SIGINT", "SIGTERM"])
def test_a_stop_while_numba_compiles_ends_the_compile(number):
    """numba's compiler is Python called from Python: a stop there is not held (a first run on a
    cold cache would be deaf for its whole compile), it unwinds the compile."""
    import numba
    from numba.extending import overload

    def typed_in_python():
        pass

    @overload(typed_in_python)
    def _type_it():   # numba's compiler calls this while it types the kernel
        send_and_wait(number)
        return lambda: 42

    kernel = numba.njit(lambda: typed_in_python())
    answers = []
    with stop_signals_raise():
        with pytest.raises(STOP_EXCEPTIONS[number]):
            answers.append(kernel())
    assert answers == []


@pytest.mark.parametrize("number", STOP_SIGNALS, ids=["SIGINT", "SIGTERM"])
def test_a_held_stop_is_not_lost_when_the_block_ends_first(number):
    with pytest.raises(STOP_EXCEPTIONS[number]):
        with stop_signals_raise():
            compile_in_llvm(lambda: send_and_wait(number))
    time.sleep(0.1)   # and is not sent again after the block: this process is still here

"""Sim-time stamps: seconds <-> integer nanoseconds <-> (sec, nanosec), the one place they are converted.

A stamp is an integer count of nanoseconds of sim time; messages carry it as
``builtin_interfaces/Time`` (sec, nanosec), built and read in ``taem_sim.ros.conversions``.
Integers make stamps exact identities: the simulator matches a command to the state it answers
by its stamp. No ROS here.
"""

NS_PER_S = 1_000_000_000


def stamp_ns(time_s: float) -> int:
    """The stamp of a sim time in seconds, rounded to the nanosecond."""
    return round(time_s * 1e9)


def seconds(stamp: int) -> float:
    """The sim time in seconds of a stamp in nanoseconds."""
    return stamp * 1e-9


def split(stamp: int) -> tuple[int, int]:
    """(sec, nanosec) of a stamp in nanoseconds (nanosec in [0, 1e9))."""
    return divmod(stamp, NS_PER_S)


def joined(sec: int, nanosec: int) -> int:
    """The stamp in nanoseconds of (sec, nanosec)."""
    return sec * NS_PER_S + nanosec

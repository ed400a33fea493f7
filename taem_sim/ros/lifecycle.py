"""Managed (lifecycle) nodes of the stack: rclpy's ``LifecycleNode`` with the stack's conventions.

Every node goes unconfigured -> configure -> inactive -> activate -> active (and back by
deactivate, cleanup; shutdown from any), driven over ``lifecycle_msgs`` services by ``taem fly``,
``taem lifecycle set`` or ``ros2 lifecycle set``:

* ``configure``: the parameters are validated into the node's settings and its core is built
  (numerical code compiled and warmed); an invalid parameter fails the transition, and the reason
  is logged as an error (``/rosout``, where ``taem lifecycle`` and ``taem fly`` read it). A
  configured node's objects so far (imports, numba's dispatchers, the warmed core: about 150,000)
  are moved out of the garbage collector's reach (``gc.freeze``): a full collection of them takes
  about 30 ms (bench/gc_pauses.py), more than a command's budget at 20 Hz and forty times its
  usual latency; after the freeze one scans only what the node allocated since;
* ``activate``: publishing starts (lifecycle publishers) and the node acts on what it receives;
* ``deactivate``: it stops publishing and ignores its inputs, keeping its state;
* ``cleanup``: back to unconfigured, the core and the ROS entities destroyed.

The ``autostart`` parameter (default true) makes ``taem_sim.ros.runner.run`` configure and activate
the node as it starts, so that it runs as a plain node would (an invalid parameter is then one line
on stderr and exit status 2); launchers set it false and drive the transitions themselves.
"""

import gc
import traceback

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn

AUTOSTART_PARAMETER = "autostart"


class ManagedNode(LifecycleNode):
    """A lifecycle node whose subclass implements ``configure``, ``activate``, ``deactivate`` and
    ``cleanup``. ``configure`` raises one of ``configuration_errors`` for a configuration that
    cannot work: the transition then fails with that message (``configure_error``)."""

    configuration_errors: tuple[type[Exception], ...] = (ValueError,)

    def __init__(self, node_name: str, **kwargs) -> None:
        super().__init__(node_name, **kwargs)
        self.declare_parameter(AUTOSTART_PARAMETER, True, ParameterDescriptor(
            read_only=True, description="configure and activate at start-up (false: wait for a lifecycle manager)"))
        self.configure_error = ""
        # A failed configure is logged for a lifecycle manager; the runner's autostart prints it itself.
        self.log_configure_errors = True
        self._active = False

    @property
    def autostart(self) -> bool:
        return self.get_parameter(AUTOSTART_PARAMETER).value

    @property
    def active(self) -> bool:
        """True in the active state: the node publishes and acts on its inputs."""
        return self._active

    # -- what a subclass implements ------------------------------------------------------------

    def configure(self) -> None:
        """Validate the parameters, build the core and the ROS entities."""

    def activate(self) -> None:
        """Start acting (the lifecycle publishers are enabled already)."""

    def deactivate(self) -> None:
        """Stop acting (the lifecycle publishers are disabled afterwards)."""

    def cleanup(self) -> None:
        """Destroy what ``configure`` built; also called after a failed ``configure``."""

    # -- rclpy's transition callbacks ----------------------------------------------------------

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.configure_error = ""
        try:
            self.configure()
        except self.configuration_errors as error:
            self.configure_error = str(error)
            if self.log_configure_errors:
                self.get_logger().error(f"configure failed: {error}")
            self.cleanup()
            return TransitionCallbackReturn.FAILURE
        except Exception as error:  # noqa: BLE001 - rclpy would swallow it without a word
            self.configure_error = f"{type(error).__name__}: {error}"
            self.get_logger().error(f"configure raised:\n{traceback.format_exc()}")
            self.cleanup()
            return TransitionCallbackReturn.ERROR
        gc.collect()
        gc.freeze()  # the module docstring: no full collection scans the imports and the warmed core again
        self.get_logger().info("configured (inactive)")
        return super().on_configure(state)

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        result = super().on_activate(state)  # enables the lifecycle publishers
        self._active = True
        self.activate()
        self.get_logger().info("active")
        return result

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._active = False
        self.deactivate()
        self.get_logger().info("inactive")
        return super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.cleanup()
        self.get_logger().info("cleaned up (unconfigured)")
        return super().on_cleanup(state)

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        if self._active:
            self._active = False
            self.deactivate()
        self.cleanup()
        return super().on_shutdown(state)

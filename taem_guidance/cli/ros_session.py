"""rclpy for one ``taem`` subcommand: initialised on the environment's ROS_DOMAIN_ID, one node, its executor."""

import time

SPIN_STEP_S = 0.05


class RosSession:
    """``with RosSession("taem_x") as session:`` rclpy up, ``session.node`` spun by ``session.executor``."""

    def __init__(self, node_name: str) -> None:
        self._node_name = node_name

    def __enter__(self):
        # Imported here, not at the top: `taem` starts without ROS for every other subcommand.
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        from taem_sim.ros.signals import init_rclpy

        init_rclpy(args=[])
        self._rclpy = rclpy
        self.node = rclpy.create_node(self._node_name)
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        return self

    def spin_for(self, seconds: float) -> None:
        self.spin(lambda: False, seconds)

    def spin(self, predicate, timeout_s: float) -> bool:
        """Spin until ``predicate()`` holds (True) or ``timeout_s`` has passed (False)."""
        deadline = time.monotonic() + timeout_s
        while not predicate():
            if (remaining := deadline - time.monotonic()) <= 0:
                return False
            self.executor.spin_once(timeout_sec=min(remaining, SPIN_STEP_S))
        return True

    def __exit__(self, *exc_info):
        self.executor.shutdown()
        self.node.destroy_node()
        self._rclpy.try_shutdown()

"""X-34 vehicle and environment: the truth model flown by the simulator and predicted by guidance.

The top-level modules are the numerical core and import no ROS; ``ros/`` holds ``sim_node`` and
the ROS helpers the nodes of the stack share.
"""

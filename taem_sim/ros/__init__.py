"""The ROS 2 layer of the simulator, and the helpers every node of the stack shares.

``sim_node`` (the truth X-34 behind topics, a translator around ``taem_sim.sim_core``), ``qos``
(topic names and QoS profiles), ``conversions`` (messages <-> core values, SI <-> ft, Time <->
stamps), ``parameters`` (descriptors and run-time validation from the core's parameter tables)
and ``runner`` (the one ``main()`` of the nodes). Only this subpackage of ``taem_sim`` imports rclpy.
"""

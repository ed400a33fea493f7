"""The ROS 2 layer of the guidance: ``guidance_node``, ``recorder_node``, the flight monitor of
``taem fly`` and the graph helpers of recording (``graph``). Nodes only translate messages,
parameters and timers to and from the core (``taem_guidance``'s top-level modules)."""

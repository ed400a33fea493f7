"""TAEM maximum-range guidance.

The top-level modules are the numerical core (profile, prediction, optimization, control laws,
the guidance decisions, offline flights); they import no ROS. On top of it: ``ros/`` (the nodes),
``recording/`` (MCAP files and reports) and ``cli/`` (the ``taem`` command).
"""

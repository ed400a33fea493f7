"""TAEM maximum-range guidance: prediction, optimization, control laws and the ROS nodes."""

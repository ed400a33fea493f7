"""Recorded flights: MCAP writing, reading and recovery in rosbag2's layout (``mcap_io``), the
message definitions and stamps they store (``definitions``), the
recorder's parameter table (``settings``) and the figures and summaries of a recorded flight
(``report``). No rclpy: recordings are read and
written with the ``mcap`` libraries alone."""

"""Command-line options that become guidance_node parameters, shared by `taem fly` and `taem campaign run`.

Each one is a ``launcher.NodeOption`` of a parameter of guidance_node's own table
(``guidance.PARAMETERS``): its help shows the node's default, and ``launcher.node_parameters``
checks a given value against the same spec (one line naming the option and what it allows).
"""

from taem_guidance import guidance
from taem_guidance.cli.launcher import NodeOption, add_node_options
from taem_sim.parameters import DEGREES, DEGREES_PER_S, FEET

# (option, help); the defaults are the node's.
GUIDANCE_OPTIONS = (
    (NodeOption("--replan-period-s", "replan_period_s"), "sim time between solves"),
    (NodeOption("--nodes", "node_count"), "alpha-deviation nodes per plan"),
    (NodeOption("--fallback", "fallback_law"), "law flown without a valid plan"),
    (NodeOption("--trained-law", "trained_law_file"), "JSON file of the --fallback trained law (taem law "
     "train); none: the shipped law, config/trained_law.json"),
    (NodeOption("--interface-gamma-deg", "interface_flight_path_angle_rad", DEGREES),
     "flight-path angle every plan must reach at the interface energy; NaN: the mode's, free in energy mode as in "
     f"the thesis (range-optimal plans then dive into the interface), {guidance.STATE_FLIGHT_PATH_ANGLE_DEG:g} deg "
     "in state mode"),
    (NodeOption("--interface-gamma-window-deg", "interface_flight_path_angle_tolerance_rad", DEGREES),
     "half-width of a window about the interface gamma; 0: an equality; NaN: the mode's "
     f"({guidance.STATE_FLIGHT_PATH_ANGLE_WINDOW_DEG:g} deg about state mode's "
     f"{guidance.STATE_FLIGHT_PATH_ANGLE_DEG:g} deg, else 0)"),
    (NodeOption("--interface-mode", "interface_mode"),
     "what every plan meets at the A&L interface: its altitude and velocity (state) or its energy only (energy, "
     "the thesis's problem)"),
    (NodeOption("--tracking-frequency-rad-s", "tracking_frequency_rad_s"),
     "natural frequency of the plan's tracking feedback; 0: plans fly open loop, as in the thesis"),
    (NodeOption("--terminal-span-ft", "terminal_span_m", FEET),
     "energy height above the interface flown, in state mode, with the terminal correction toward the interface "
     "velocity instead of the tracking feedback; 0: none"),
    (NodeOption("--guidance-atmosphere-file", "atmosphere_file"), "the guidance's model atmosphere, a profile "
     "file (a forecast: CSV altitude_m,density_kg_m3,temperature_k[,tailwind_m_s]); none: the thesis atmosphere"),
    (NodeOption("--density-memory-ft", "density_memory_m", FEET), "depth below the vehicle over which the density "
     "factor learnt at the vehicle relaxes to the model atmosphere's; inf: held all the way down"),
    (NodeOption("--wind-departure-depth-ft", "wind_departure_depth_m", FEET), "depth below the vehicle over which "
     "the wind's measured departure from its fitted line is carried on in the model; NaN: "
     f"{guidance.RUNWAY_WIND_DEPARTURE_DEPTH_FT:,.0f} ft to a runway, none for maximum range; 0: the line alone"),
    (NodeOption("--target-downrange-ft", "target_downrange_m", FEET), "a runway's A&L interface point, x in the "
     "TAEM frame (along the initial heading); none: no target, maximum range"),
    (NodeOption("--target-crossrange-ft", "target_crossrange_m", FEET), "the target point's y (left of the "
     "initial track)"),
    (NodeOption("--target-heading-deg", "target_heading_rad", DEGREES), "the runway heading at the target, from "
     "the initial heading, positive left"),
    (NodeOption("--bank-law", "bank_law"), "runway: plans solved to the target with a bank profile (the default); "
     "heading_to_target: bank towards the target's bearing, the baseline; wings_level (docs/footprint.md)"),
    (NodeOption("--handover-rate-limit-deg-s", "handover_max_flight_path_angle_rate_rad_s", DEGREES_PER_S),
     "largest flight-path angle rate every plan may predict at the interface, a steady hand-over; NaN: "
     f"{guidance.HANDOVER_MAX_FLIGHT_PATH_ANGLE_RATE_DEG_S:g} deg/s to a runway, none for maximum range; 0: none"),
    (NodeOption("--interface-reserve", "interface_reserve_per_wind_scatter"),
     "in state mode, how many times the wind's estimated scatter about its fitted line each plan aims faster (and "
     "lower) at the interface energy than the interface state, a reserve the terminal correction flares away; 0: "
     "none"),
)


def add_guidance_options(group) -> None:
    """Add every option of GUIDANCE_OPTIONS to the argparse ``group``."""
    add_node_options(group, guidance.PARAMETERS, GUIDANCE_OPTIONS)

# Parameters of guidance_node (taem_guidance/guidance_node.py); these are its defaults.
# Meaning, units and allowed ranges: taem_guidance.guidance.PARAMETERS (and the README table).
# test/test_guidance_node.py checks that this file and the declared defaults agree.
guidance_node:
  ros__parameters:
    use_sim_time: true
    replan_period_s: 60.0            # s of sim time between solves
    control_rate_hz: 10.0            # Hz, steady-clock command timer
    node_count: 17                   # alpha-deviation nodes per plan
    solve_time_limit_s: 10.0         # s of wall time per solve (watchdog 1 s later)
    max_iterations: 200              # SLSQP iterations per solve
    fallback_law: trained            # trained (the law of trained_law_file) | max_ld | cdpqeg
    trained_law_file: ""             # JSON of a trained law (taem law train); "": the shipped config/trained_law.json
    atmosphere_file: ""              # the model atmosphere: a forecast profile file (CSV); "": the thesis atmosphere
    density_memory_m: .inf           # m below the vehicle over which learnt air factors relax to the model's (.inf: held)
    wind_departure_depth_m: .nan     # m below the vehicle the wind's measured departure from its line is carried; .nan: 610 m (2,000 ft) to a runway, none for max range
    lambda_cl_per_s: -0.05           # 1/s, CDPQEG fallback's closed-loop pole
    state_timeout_s: 1.0             # s of wall time without a valid state -> stale
    interface_velocity_mps: 164.2872 # m/s (539 ft/s), A&L interface
    interface_altitude_m: 3048.0     # m (10,000 ft), A&L interface
    interface_flight_path_angle_rad: .nan  # rad at the interface energy; .nan: the mode's (energy: free, the thesis; state: -8 deg)
    interface_flight_path_angle_tolerance_rad: .nan  # rad, half-width of a gamma window about it; 0: equality; .nan: the mode's (state: 3 deg)
    target_downrange_m: .nan         # m, a runway's A&L interface point in the TAEM frame, x; .nan: no target (maximum range)
    target_crossrange_m: 0.0         # m, its y (left of the initial track)
    target_heading_rad: 0.0          # rad, the runway heading there, from the initial heading, positive left
    bank_law: runway                 # runway (plans to a target; none: max range) | wings_level | heading_to_target
    interface_mode: state            # state (altitude and velocity at the interface energy) | energy (thesis)
    tracking_frequency_rad_s: 0.2    # rad/s, plan tracking feedback (damping 0.7); 0: open loop (thesis)
    terminal_span_m: 609.6           # m (2,000 ft) of energy height above the interface flown with the terminal correction (state mode); 0: none
    interface_reserve_per_wind_scatter: 3.0  # state mode: plans aim this many wind scatters faster (and lower) at the interface energy; 0: none
    handover_max_flight_path_angle_rate_rad_s: .nan  # rad/s, largest plan-predicted gamma rate at the interface; .nan: 0.1 deg/s to a runway, none for max range
    plan_max_age_s: 180.0            # s of sim time after the plan's state
    plan_envelope_velocity_mps: 30.0 # m/s, largest |V - V_plan(e)|
    plan_envelope_flight_path_angle_rad: 0.1   # rad, largest |gamma - gamma_plan(e)|
    solver_fault: none               # TESTS ONLY: none | raise | hang
    solve_worker: process            # process | thread (shares the GIL with the commands)
    solve_cpu: -1                    # CPU of the solve process (a core of its own); -1: any
    solve_priority: idle             # SCHED_IDLE: commands win the CPU; or normal
    plan_latency_s: .nan             # lockstep simulation: plans fly this long after their state (taem fly: 0.5)

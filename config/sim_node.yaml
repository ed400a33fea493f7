# Parameters of sim_node (taem_sim/sim_node.py); these are its defaults.
# Meaning, units and allowed values: taem_sim.sim_node.PARAMETERS (and the README table).
# (rt) = may be changed while flying; the others are read-only after start-up.
# test/test_sim_node.py checks that this file and the declared defaults agree.
#   .venv/bin/sim_node --ros-args --params-file config/sim_node.yaml -p lockstep:=true
sim_node:
  ros__parameters:
    # Flight case, thesis Table 3.1: 1500 ft/s at 70,000 ft, gamma -7.56 deg, to the A&L
    # interface energy of 539 ft/s at 10,000 ft.
    initial_velocity_mps: 457.2                      # m/s (1500 ft/s)
    initial_altitude_m: 21336.0                      # m (70,000 ft)
    initial_flight_path_angle_rad: -0.13194689145077132  # rad (-7.56 deg), positive up
    interface_velocity_mps: 164.2872                 # m/s (539 ft/s)
    interface_altitude_m: 3048.0                     # m (10,000 ft)
    # Time.
    step_s: 0.05                 # s of sim time per RK4 step, alpha command held over it
    state_rate_hz: 10.0          # (rt) Hz of sim time, /taem/state; at most 1/step_s
    real_time_factor: 1.0        # (rt) sim s per wall s when lockstep is false
    lockstep: false              # (rt) true: each state waits for the command answering it
    lockstep_timeout_s: 0.5      # (rt) s of wall time to wait for that command, then step on
    command_timeout_s: 1.0       # (rt) s of sim time without a valid command -> max-L/D backup
    paused: false                # (rt) true: sim time stands still
    start_subscribers: 0         # (rt) matched /taem/state subscriptions before the first state
    max_flight_time_s: 3600.0    # s of sim time, then the flight is stopped (END_ABORTED)
    exit_on_finish: false        # (rt) true: exit 0 about 1 s after the flight summary
    # Truth dispersions; these values are the guidance model itself.
    tailwind_mps: 0.0            # m/s at h = 0, negative = headwind
    tailwind_shear_per_s: 0.0    # (m/s)/m: W(h) = tailwind_mps + tailwind_shear_per_s * h
    crosswind_mps: 0.0           # m/s at h = 0 across the initial track, positive = blowing to its left
    crosswind_shear_per_s: 0.0   # (m/s)/m, the crosswind's gradient with altitude
    wind_noise_sigma_mps: 0.0    # m/s, random wind-profile error (0: none)
    wind_noise_correlation_m: 609.6  # m (2000 ft), its correlation length in altitude
    lift_scale: 1.0              # factor on C_L
    drag_scale: 1.0              # factor on C_D
    density_scale: 1.0           # factor on the air density
    alpha_time_constant_s: 0.0   # s, first-order lag of the flown alpha (0: none)
    alpha_rate_limit_rad_s: .inf # rad/s, largest |d alpha/dt| (.inf: none)
    random_seed: 0               # seed of the wind-profile error and the atmosphere's perturbations
    # Truth atmosphere (docs/atmospheres.md); these values are the thesis atmosphere itself.
    atmosphere: thesis           # thesis | file (atmosphere_file) | msis (NRLMSIS 2.1 at msis_*)
    atmosphere_file: ""          # profile file: CSV altitude_m,density_kg_m3,temperature_k[,tailwind_m_s]
    msis_latitude_deg: 0.0       # deg, geodetic latitude of the NRLMSIS site
    msis_longitude_deg: 0.0      # deg east
    msis_time_utc: ""            # ISO 8601 UTC, e.g. 2026-07-15T12:00
    msis_f107: 150.0             # sfu, previous day's F10.7 (never looked up)
    msis_f107a: 150.0            # sfu, its 81-day mean
    msis_ap: 4.0                 # daily Ap
    density_perturbation_sigma: 0.0        # 1-sigma relative density perturbation (0: none)
    temperature_perturbation_sigma_k: 0.0  # K, 1-sigma temperature perturbation
    perturbation_correlation_m: 4572.0     # m (15,000 ft), their correlation length in altitude
    jet_peak_tailwind_mps: 0.0   # m/s, a jet stream's peak tailwind (negative: headwind; 0: none)
    jet_altitude_m: 10668.0      # m (35,000 ft), its altitude
    jet_thickness_m: 2438.4      # m (8,000 ft), its full width at half the peak

# Health and bookkeeping of the guidance node, published periodically.

# stamp = simulation time of publication.
std_msgs/Header header

uint8 active_source         # 1 (enum), AlphaCommand.SOURCE_* currently flown
uint32 active_plan_id       # 1 (id), plan in use; 0 when none
float64 plan_age            # s, sim time since the active plan's state; -1 when none
float64 last_solve_time     # s, wall-clock time of the last solve

uint32 plans_accepted       # 1 (count), plans that became active
uint32 plans_rejected       # 1 (count), plans discarded (e.g. failed checks)
uint32 solve_failures       # 1 (count), solves that ended with STATUS_FAILED
uint32 solve_timeouts       # 1 (count), solves stopped by the time limit
uint32 solve_exceptions     # 1 (count), solves that raised
uint32 invalid_states       # 1 (count), VehicleState messages rejected as invalid
uint32 stale_states         # 1 (count), times the state input went stale

bool state_stale            # 1 (flag), true while no fresh VehicleState arrives
string last_event           # human-readable description of the last notable event

# What the guidance has learnt about the vehicle from the state stream (taem_guidance.estimate):
# factors on the model's lift, drag, air density and speed of sound (1 = the model) and the along-track wind,
# each with its 1-sigma uncertainty. NaN-free: before any measurement they are the prior.
float64 lift_scale          # 1, estimated C_L factor
float64 lift_scale_sigma    # 1, its 1-sigma uncertainty
float64 drag_scale          # 1, estimated C_D factor
float64 drag_scale_sigma    # 1
float64 density_scale       # 1, estimated air-density factor
float64 density_scale_sigma # 1
float64 sound_speed_scale   # 1, speed of sound met over the model atmosphere's (V / Mach against a(h))
float64 sound_speed_scale_sigma  # 1
float64 tailwind            # m/s, along-track wind at the vehicle's altitude (negative: headwind)
float64 tailwind_sigma      # m/s
float64 tailwind_shear      # 1/s, dW/dh of the fitted wind line W = W0 + shear h
uint32 estimate_samples     # 1 (count), force measurements taken
float64 wind_scatter        # m/s, RMS of the wind measurements about the fitted line: what it cannot follow
float64 interface_reserve   # m/s, how much faster than the interface state a plan solved now above the
                            # terminal correction's span aims (state mode; 0 in energy mode)

# Tracking of the active plan at the last command, at the vehicle's energy height; NaN without a plan.
float64 plan_velocity_error           # m/s, V - V_plan(e)
float64 plan_flight_path_angle_error  # rad, gamma - gamma_plan(e)

# Terminal correction at the last command (state mode, within terminal_span_m of the interface
# energy: taem_guidance.terminal); NaN outside that span or without a plan.
float64 terminal_offset               # rad, constant angle-of-attack offset flown on the plan's profile
float64 terminal_predicted_velocity   # m/s, interface velocity predicted at the interface energy

# A runway target (guidance_node's target_* parameters, bank_law runway): how far from its point the last
# accepted plan ends, and whether that is within 500 ft (the point is in reach; when not, the plans fly to
# the nearest point they can reach and /diagnostics says WARN).
float64 target_plan_miss              # m, NaN without a runway plan
bool target_reachable                 # 1, the point in reach (true without a runway plan)

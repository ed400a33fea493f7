# Angle-of-attack and bank-angle command from guidance to the simulator.

# Which law produced the command.
uint8 SOURCE_OPTIMAL_PLAN=0   # alpha*(Mach) + deviation from the active optimal plan
uint8 SOURCE_MAX_LD=1         # fallback: alpha of maximum lift-to-drag ratio
uint8 SOURCE_CDPQEG=2         # fallback: constant dynamic pressure, equilibrium glide
uint8 SOURCE_CVQEG=3          # fallback: constant velocity, equilibrium glide
uint8 SOURCE_TRAINED=4        # fallback: trained feedback law alpha*(Mach) + f(state; theta)

# stamp = simulation time at which the command was issued.
std_msgs/Header header

float64 alpha                 # rad, commanded angle of attack
float64 bank                  # rad, commanded bank angle, positive right wing down (0: wings level)
uint8 source                  # 1 (enum), one of SOURCE_*
uint32 plan_id                # 1 (id), plan the command comes from; 0 when no plan

# Stamp of the VehicleState this command answers (sim time); the simulator's
# lockstep mode waits for the command whose state_stamp matches its state.
builtin_interfaces/Time state_stamp

# Result of one trajectory optimisation: the alpha-deviation profile over
# energy height and the predicted end state at the A&L interface.

uint8 STATUS_CONVERGED=0        # optimiser converged
uint8 STATUS_ITERATION_LIMIT=1  # stopped at the iteration limit
uint8 STATUS_TIME_LIMIT=2       # stopped at the wall-clock limit
uint8 STATUS_FAILED=3           # no usable solution

# stamp = simulation time at which the plan was published.
std_msgs/Header header

uint32 plan_id                  # 1 (id), increasing, never 0
uint8 status                    # 1 (enum), one of STATUS_*
string message                  # human-readable optimiser message

builtin_interfaces/Time state_stamp  # stamp of the VehicleState planned from (sim time)
builtin_interfaces/Time anchor_stamp # stamp of the VehicleState it was checked against and predicted from:
                                     # the last valid one when its solve ended (sim time)

float64[] energy_nodes          # m, energy-height nodes, ascending
float64[] alpha_deviation_nodes # rad, deviation from alpha*(Mach) at each node
float64[] bank_nodes            # rad, a runway plan's bank at each node (positive right wing down);
                                # empty for a plan in the vertical plane (wings level)

# The track the plan predicts from its anchor to the interface energy, ascending energy height: the
# reference its tracking flies to (the flown track is /taem/state's, against the same energy height).
float64[] predicted_energy_height      # m
float64[] predicted_velocity           # m/s, airspeed at each predicted_energy_height
float64[] predicted_flight_path_angle  # rad, gamma at each predicted_energy_height, positive up

float64 predicted_range                   # m, downrange at the A&L interface, from TAEM start
float64 predicted_final_velocity          # m/s, airspeed at the A&L interface
float64 predicted_final_altitude          # m, altitude at the A&L interface
float64 predicted_final_flight_path_angle # rad, gamma at the A&L interface, positive up
float64 predicted_flight_time             # s, sim time from TAEM start to the A&L interface
float64 solve_time                        # s, wall-clock time the solve took
uint32 iterations                         # 1 (count), optimiser iterations

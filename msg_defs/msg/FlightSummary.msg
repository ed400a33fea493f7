# Published once by the simulator when a flight ends.

uint8 END_INTERFACE_ENERGY=0   # reached the A&L interface energy height
uint8 END_GROUND_CONTACT=1     # altitude reached zero first
uint8 END_ABORTED=2            # stopped early (timeout, shutdown, error)

# stamp = simulation time at the end of the flight.
std_msgs/Header header

uint8 end_reason               # 1 (enum), one of END_*

float64 range                  # m, downrange flown since TAEM start
float64 flight_time            # s, sim time since TAEM start
float64 final_velocity         # m/s, airspeed at the end
float64 final_altitude         # m, altitude at the end
float64 final_flight_path_angle  # rad, gamma at the end, positive up
float64 final_energy_height    # m, h + V^2 / (2 g) at the end
float64 final_crossrange       # m, to the left of the initial track at the end (TAEM frame)
float64 final_heading          # rad, heading of the airspeed at the end, from the initial one, positive left
float64 target_velocity        # m/s, airspeed wanted at the A&L interface
float64 target_altitude        # m, altitude wanted at the A&L interface
float64 target_energy_height   # m, energy height of the A&L interface

uint32 steps                   # 1 (count), integration steps flown
uint32 command_timeouts        # 1 (count), steps without a timely AlphaCommand

string atmosphere              # the truth's atmosphere, in words: its source and perturbations

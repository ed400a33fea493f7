# Point-mass state of the vehicle during the TAEM glide, as published by the
# simulator. SI units and radians throughout (REP 103).
#
# Positions are in the TAEM frame (frame_id "taem"): origin on the runway plane
# below the vehicle at TAEM start, x along its initial heading, y to the left of
# it, z up. Heading is counted from x towards y (counter-clockwise seen from
# above); a positive bank lowers the right wing and turns right.

# stamp = simulation time of this state (not wall clock); frame_id = "taem".
std_msgs/Header header

float64 velocity            # m/s, airspeed V
float64 flight_path_angle   # rad, gamma, positive up (climb)
float64 altitude            # m, above the runway plane
float64 downrange           # m, ground distance flown since TAEM start
float64 energy_height       # m, h + V^2 / (2 g)
float64 mach                # 1 (dimensionless), Mach number
float64 dynamic_pressure    # Pa, q = rho V^2 / 2
float64 alpha               # rad, angle of attack being flown
float64 time_since_start    # s, simulation time since TAEM start
float64 heading             # rad, psi: heading of the airspeed from x, positive to the left
float64 crossrange          # m, y: ground distance to the left of the initial track
float64 bank                # rad, sigma: bank angle being flown, positive right wing down

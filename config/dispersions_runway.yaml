# Monte Carlo dispersions with a runway: `taem campaign run --dispersions config/dispersions_runway.yaml`.
#
# Today's initial-state, wind, aerodynamic and flight-control dispersions (config/dispersions.yaml),
# and a runway target per flight (taem_guidance/campaign/targets.py): its A&L interface point drawn
# uniformly over the nominal footprint from the TAEM start (`taem footprint`), in the middle 80 % of
# the span between its near and far edges in each direction, and its runway heading the point's
# bearing from the TAEM start within +-30 deg. The guidance flies to it (bank_law runway, the
# default with a target) or, with `--bank-law heading_to_target`, steers at it with the
# maximum-range alpha (the baseline). Format and units: see config/dispersions.yaml and
# docs/campaigns.md.

target:
  footprint_band: 0.8
  heading_offset_deg: {distribution: uniform, low: -30.0, high: 30.0}

# The nominal case the initial-state scatter is added to: thesis Table 3.1 (Mach 1.5 at 70,000 ft
# down to the A&L interface, 539 ft/s at 10,000 ft).
case:
  velocity_fps: 1500.0
  altitude_ft: 70000.0
  flight_path_angle_deg: -7.56
  final_velocity_fps: 539.0
  final_altitude_ft: 10000.0

# Initial state at TAEM start: the navigation and entry-guidance hand-over error.
initial_velocity_offset_fps: {distribution: normal, three_sigma: 30.0, truncate_at_sigma: 3.0}
initial_altitude_offset_ft: {distribution: normal, three_sigma: 300.0, truncate_at_sigma: 3.0}
initial_flight_path_angle_offset_deg: {distribution: normal, three_sigma: 0.3, truncate_at_sigma: 3.0}

# Wind along the track W(h) = surface + shear h + profile error (positive: tailwind). 3 sigma of
# 60 ft/s at the surface and a shear of 0.001 (ft/s)/ft (60 ft/s more, or less, at 60,000 ft):
# a head- or tailwind of up to ~120 ft/s aloft, a strong but not extreme TAEM wind.
tailwind_fps: {distribution: normal, three_sigma: 60.0, truncate_at_sigma: 3.0}
tailwind_shear_per_s: {distribution: normal, three_sigma: 0.001, truncate_at_sigma: 3.0}
# The random departure of the actual wind from that profile (Gauss-Markov in altitude, its own
# seed per flight): its 1-sigma size, itself dispersed, and its correlation length.
wind_noise_sigma_fps: {distribution: uniform, low: 0.0, high: 20.0}
wind_noise_correlation_ft: 2000.0
# Wind across the track (positive: blowing to its left), surface value and shear: none in this set,
# whose campaigns fly the vertical plane (a crosswind drifts the glide sideways; its guidance to a
# runway is to come).
crosswind_fps: 0.0
crosswind_shear_per_s: 0.0

# Aerodynamic and atmosphere errors: factors on C_L, C_D and the air density.
lift_scale: {distribution: normal, three_sigma: 0.10, truncate_at_sigma: 3.0}
drag_scale: {distribution: normal, three_sigma: 0.10, truncate_at_sigma: 3.0}
density_scale: {distribution: normal, three_sigma: 0.08, truncate_at_sigma: 3.0}

# Angle-of-attack response of the flight control system: a lag of 0.1-0.5 s and a rate limit
# of 5-10 deg/s, uniform (actuator and control-law tuning, not a Gaussian error).
alpha_time_constant_s: {distribution: uniform, low: 0.1, high: 0.5}
alpha_rate_limit_deg_s: {distribution: uniform, low: 5.0, high: 10.0}

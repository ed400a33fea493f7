# Monte Carlo dispersions in real air: `taem campaign run --dispersions config/dispersions_real_air.yaml`.
#
# Today's initial-state, wind, aerodynamic and flight-control dispersions (config/dispersions.yaml),
# flown in NRLMSIS 2.1 atmospheres instead of the thesis atmosphere times a constant factor: four
# sites in every month (F10.7 150, Ap 4, the 15th at 12:00 UTC), one site and month drawn per
# flight, with Earth-GRAM-style perturbations about that mean and a jet stream. The density's
# error is then the site's and month's profile (10-20 % within one glide, changing sign) times the
# perturbation, so the constant factor `density_scale` is left at 1. Format and units: see
# config/dispersions.yaml and docs/campaigns.md (the `atmosphere` key: docs/atmospheres.md).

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

# Aerodynamic errors: factors on C_L and C_D (the air's are below).
lift_scale: {distribution: normal, three_sigma: 0.10, truncate_at_sigma: 3.0}
drag_scale: {distribution: normal, three_sigma: 0.10, truncate_at_sigma: 3.0}
density_scale: 1.0

# Angle-of-attack response of the flight control system: a lag of 0.1-0.5 s and a rate limit
# of 5-10 deg/s, uniform (actuator and control-law tuning, not a Gaussian error).
alpha_time_constant_s: {distribution: uniform, low: 0.1, high: 0.5}
alpha_rate_limit_deg_s: {distribution: uniform, low: 5.0, high: 10.0}

# The mean atmosphere: NRLMSIS 2.1 above one of these sites in one of these months (48 choices).
atmosphere:
  msis:
    sites:
      - {name: Edwards, latitude_deg: 34.9, longitude_deg: -117.9}
      - {name: Cape Canaveral, latitude_deg: 28.5, longitude_deg: -80.6}
      - {name: White Sands, latitude_deg: 32.4, longitude_deg: -106.5}
      - {name: Fairbanks, latitude_deg: 65.0, longitude_deg: -147.0}
    months: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12]
    year: 2026
    day: 15
    hour_utc: 12

# Earth-GRAM-style perturbations about that mean, correlated in altitude (1 sigma): density 1-3 %
# and temperature 1-4 K, as GRAM's day-to-day perturbations at 10-25 km, over 6,000-20,000 ft.
density_perturbation_sigma: {distribution: uniform, low: 0.01, high: 0.03}
temperature_perturbation_sigma_k: {distribution: uniform, low: 1.0, high: 4.0}
perturbation_correlation_ft: {distribution: uniform, low: 6000.0, high: 20000.0}

# A jet stream along the track (positive: tailwind): a peak of up to 150 ft/s (3 sigma) either way,
# at 30,000-40,000 ft, 4,000-10,000 ft thick (full width at half the peak).
jet_peak_tailwind_fps: {distribution: normal, three_sigma: 150.0, truncate_at_sigma: 3.0}
jet_altitude_ft: {distribution: uniform, low: 30000.0, high: 40000.0}
jet_thickness_ft: {distribution: uniform, low: 4000.0, high: 10000.0}

"""Physical constants, X-34 vehicle data and unit conversions: the only place numbers live.

The flight model works in the thesis's English units (ft, slug, lbf, s, deg for alpha) because
every coefficient of Appendix B is in them; the ROS interfaces convert to SI at the boundary
(REP 103) with the factors below.
"""

import math

# Environment (RangeOpt.m): flat earth, constant gravity.
GRAVITY_FPS2 = 32.174

# X-34 (RangeOpt.m).
WEIGHT_LBF = 18000.0
MASS_SLUG = WEIGHT_LBF / GRAVITY_FPS2
WING_AREA_FT2 = 357.5

# Angle-of-attack range of the Pamadi aerodynamic data (deg): the side constraints of the
# optimizer and the limits of every control law.
ALPHA_MIN_DEG = -6.0
ALPHA_MAX_DEG = 21.0

# Largest bank angle commanded (deg, either side): the Shuttle's TAEM banked up to about 50-60 deg on
# its heading alignment cylinder; beyond it the lift left for the glide falls as cos(bank).
BANK_MAX_DEG = 60.0

# Mach range of the aerodynamic fits; outside it the coefficients are those of the nearest end.
MACH_MIN = 0.3
MACH_MAX = 2.5

# Unit conversions (exact where the definition is exact).
FT_TO_M = 0.3048
M_TO_FT = 1.0 / FT_TO_M
DEG_TO_RAD = math.pi / 180.0
RAD_TO_DEG = 180.0 / math.pi
SLUG_TO_KG = 14.593902937206364
SLUG_PER_FT3_TO_KG_PER_M3 = SLUG_TO_KG / FT_TO_M**3
LBF_TO_N = 4.4482216152605
PSF_TO_PA = LBF_TO_N / FT_TO_M**2
PA_TO_PSF = 1.0 / PSF_TO_PA

# Nominal TAEM case (thesis Table 3.1) and the approach-and-landing (A&L) interface.
NOMINAL_VELOCITY_FPS = 1500.0
NOMINAL_ALTITUDE_FT = 70000.0
NOMINAL_FLIGHT_PATH_ANGLE_DEG = -7.56
INTERFACE_VELOCITY_FPS = 539.0
INTERFACE_ALTITUDE_FT = 10000.0


"""X-34 aerodynamics (App. B.7, B.8, B.14): lift and drag coefficients, alpha of maximum L/D.

Three models of the Pamadi X-34 free-flight database, all with alpha in degrees:

* ``polynomial_coefficients`` -- the thesis's model (AeroX34Piece.m, aeroflag 2): at each of 14
  Mach numbers a quadratic C_L(alpha) and a cubic C_D(alpha) (quartic at Mach 0.3), blended
  linearly in Mach between neighbours. Mach is clamped to [0.3, 2.5]; alpha is *not* clamped, so
  the polynomials extrapolate smoothly, which the optimizer relies on.
* ``drag_polar_coefficients`` -- the constant Mach-0.6 drag polar (aeroflag 1, Table 4.1), used
  by the QEG gain design.
* ``table_coefficients`` -- bilinear interpolation of the raw 14 x 10 table (aeroflag 3).

All functions accept scalars or 1-D float64 arrays and are numba-compiled (see atmosphere.py).
"""

import numpy as np
from numba import njit

from taem_sim.constants import ALPHA_MAX_DEG, ALPHA_MIN_DEG, MACH_MAX, MACH_MIN

MACH_NODES = np.array([0.3, 0.4, 0.6, 0.8, 0.9, 0.95, 1.05, 1.1, 1.25, 1.4, 1.6, 1.8, 2.0, 2.5])

# C_L = c0 + c1 alpha + c2 alpha^2 at each Mach node (AeroX34Piece.m).
LIFT_POLYNOMIALS = np.array([
    [0.120243583681818, 0.044815973815657, 0.000305253051347],
    [0.111777889442424, 0.047685938183838, 0.000242495228956],
    [0.125843609978788, 0.052403844978283, -0.000045702633838],
    [0.150403423575758, 0.056201102838384, -0.000484386868687],
    [0.144781904715151, 0.054418479921212, -0.000412454754209],
    [0.124584850103030, 0.059382875053535, -0.000448020641414],
    [0.147494721081818, 0.062149226147980, -0.000554612324074],
    [0.139602805190909, 0.060988223715657, -0.000476656287037],
    [0.098344894300000, 0.056138175607576, -0.000267505962121],
    [0.062388126543939, 0.050273437591667, -0.000110606575337],
    [0.027760065866667, 0.045391187575758, -0.000029742639731],
    [0.013758203596970, 0.041599119068182, -0.000030457564815],
    [0.003173159328788, 0.038331392819444, -0.000009417002104],
    [-0.012786233018182, 0.031831064522222, 0.000096250436027],
])

# C_D = d0 + d1 alpha + d2 alpha^2 + d3 alpha^3 + d4 alpha^4 (d4 is non-zero at Mach 0.3 only).
DRAG_POLYNOMIALS = np.array([
    [0.031926423286132, 0.001057762779073, 0.000635757419176, -0.000026799605697, 0.000001769082224],
    [0.037050781616783, -0.001684552200466, 0.000558370276871, 0.000018776594578, 0.0],
    [0.032454385122843, -0.001054567672688, 0.000771121311383, 0.000009174033972, 0.0],
    [0.034037732790676, 0.000954079710697, 0.001005127555685, -0.000006361458704, 0.0],
    [0.047506354107227, 0.001390132320254, 0.000984474559959, -0.000006168948905, 0.0],
    [0.059728821099533, 0.001490800524929, 0.001061648501943, -0.000007766471560, 0.0],
    [0.095795336369464, 0.001822186134097, 0.001020206368816, -0.000005670559620, 0.0],
    [0.094513090939860, 0.001515935925408, 0.001020064533411, -0.000005100002720, 0.0],
    [0.094370517387179, 0.000742240085794, 0.000921010922947, -0.000001595740777, 0.0],
    [0.093461532051049, 0.000102607718531, 0.000797274776353, 0.000000850082125, 0.0],
    [0.087639235368764, -0.000462916978762, 0.000743394199171, 0.000001962722237, 0.0],
    [0.083421829161306, -0.000709322583269, 0.000690870205840, 0.000001618017993, 0.0],
    [0.078706070395105, -0.000903218151968, 0.000641015107097, 0.000001960614226, 0.0],
    [0.070740798759907, -0.001332361985755, 0.000536386394328, 0.000004128794109, 0.0],
])

# alpha* = slope * Mach + intercept (deg) on each Mach interval (AeroX34AlphaStar.m).
ALPHA_STAR_SLOPE_DEG = np.array([
    -0.59, -5.66, -5.045, 9.76, 19.82, 16.16, 2.14, 6.853333333333348, 7.753333333333306,
    3.095, 2.005, 1.435, 1.25,
])
ALPHA_STAR_INTERCEPT_DEG = np.array([
    5.824, 7.852, 7.483, -4.361, -13.415, -9.938, 4.783, -0.401666666666683, -1.526666666666632,
    4.995, 6.739, 7.765, 8.135,
])

# Constant drag polar fitted at Mach 0.6 (Table 4.1): C_L = CL0 + CL1 alpha, C_D = CD0 + K C_L^2.
POLAR_CL0 = 0.12502
POLAR_CL1_PER_DEG = 0.051718
POLAR_CD0 = 0.021348
POLAR_K = 0.26647

# Raw Pamadi data (plotAeroDataPiece.m): rows are MACH_NODES, columns TABLE_ALPHA_DEG.
TABLE_ALPHA_DEG = np.array([-6.0, -3.0, 0.0, 3.0, 6.0, 9.0, 12.0, 15.0, 18.0, 21.0])
TABLE_LIFT = np.array([
    [-0.14006491, -0.010656475, 0.12224505, 0.25921151, 0.40081476, 0.54762663, 0.70021898, 0.85916366, 1.0250325, 1.1983974],
    [-0.17455883, -0.026113828, 0.11923699, 0.26362479, 0.40918075, 0.55803604, 0.71232183, 0.87416929, 1.0457096, 1.2290739],
    [-0.18935539, -0.032069034, 0.12511914, 0.28200215, 0.43837299, 0.59402468, 0.74875024, 0.90234266, 1.054595, 1.2053001],
    [-0.19789085, -0.024676125, 0.14511153, 0.30996015, 0.46835775, 0.61879238, 0.75975205, 0.8897248, 1.0071987, 1.1106617],
    [-0.18914612, -0.024662703, 0.13858922, 0.2988403, 0.4543212, 0.60326259, 0.74389513, 0.87444948, 0.99315629, 1.0982462],
    [-0.22937982, -0.063749737, 0.10920041, 0.28507508, 0.4594787, 0.62801572, 0.78629059, 0.92990775, 1.0544717, 1.1555868],
    [-0.23914716, -0.046017641, 0.14231179, 0.32436029, 0.49864703, 0.66369116, 0.81801185, 0.96012827, 1.0885596, 1.2018249],
    [-0.23865049, -0.049263664, 0.13557308, 0.31470838, 0.4869909, 0.65126928, 0.80639217, 0.95120822, 1.0845661, 1.2053144],
    [-0.24227162, -0.074424771, 0.093475934, 0.26003936, 0.42387437, 0.58358985, 0.73779465, 0.88509766, 1.0241077, 1.1534337],
    [-0.23626153, -0.091751913, 0.056577457, 0.20706638, 0.35805469, 0.50788216, 0.65488862, 0.79741388, 0.93379776, 1.06238],
    [-0.23896528, -0.11091202, 0.022182972, 0.15872623, 0.29712431, 0.43578375, 0.57311109, 0.70751288, 0.83739566, 0.96116599],
    [-0.23108235, -0.11326348, 0.008882674, 0.13396312, 0.26058483, 0.38735482, 0.51288007, 0.63576757, 0.75462431, 0.86805728],
    [-0.22270761, -0.11338797, -0.000532343, 0.11480057, 0.23155205, 0.34866337, 0.46507584, 0.57973073, 0.69156932, 0.79953291],
    [-0.19881586, -0.10791042, -0.014029355, 0.082472163, 0.18123896, 0.28191585, 0.38414765, 0.4875792, 0.59185532, 0.69662082],
])
TABLE_DRAG = np.array([
    [0.057726925, 0.032592316, 0.032122818, 0.042401573, 0.058842648, 0.083834307, 0.12438228, 0.18975301, 0.28911695, 0.42919183],
    [0.06320368, 0.046622803, 0.037050782, 0.037529426, 0.051100542, 0.080805941, 0.12968743, 0.20078682, 0.29714591, 0.42180652],
    [0.064560567, 0.042310481, 0.032454385, 0.036478473, 0.055868938, 0.092111974, 0.14669377, 0.22110053, 0.31681844, 0.43533369],
    [0.065871922, 0.040393401, 0.034037732, 0.04577436, 0.074572728, 0.11940228, 0.17923246, 0.2530327, 0.33977247, 0.43842119],
    [0.075939138, 0.052362789, 0.047506354, 0.06037046, 0.089955739, 0.13526282, 0.19529234, 0.26904491, 0.35552118, 0.45372178],
    [0.090680922, 0.065020951, 0.059728821, 0.073546364, 0.10521541, 0.1534778, 0.21707535, 0.2947499, 0.38524328, 0.48729733],
    [0.12281449, 0.09966374, 0.095795335, 0.11029065, 0.14223104, 0.19069789, 0.25477256, 0.33353642, 0.42607085, 0.5314572],
    [0.1232414, 0.099283563, 0.09451309, 0.10810378, 0.13922943, 0.18706384, 0.25078081, 0.32955414, 0.42255763, 0.52896508],
    [0.12341815, 0.10047598, 0.094370519, 0.10484325, 0.13163567, 0.17448927, 0.23314553, 0.30734595, 0.39683202, 0.50134522],
    [0.12136416, 0.10030623, 0.093461531, 0.10096778, 0.12296269, 0.15958397, 0.21096933, 0.2772565, 0.35858318, 0.45508708],
    [0.11675498, 0.095665541, 0.087639236, 0.092994026, 0.11204787, 0.14511874, 0.19252458, 0.25458336, 0.33161305, 0.42393159],
    [0.1121996, 0.091723942, 0.08342183, 0.087555381, 0.10438671, 0.13417795, 0.1771912, 0.2336886, 0.30393225, 0.38818428],
    [0.10677843, 0.087131925, 0.078706071, 0.081818488, 0.096786796, 0.12392862, 0.16356157, 0.21600327, 0.28157134, 0.3605834],
    [0.097153062, 0.079453884, 0.070740798, 0.071682668, 0.082948358, 0.10520673, 0.13912665, 0.18537699, 0.2446266, 0.31754436],
])


@njit(cache=True)
def _mach_interval(mach):
    """Index of the Mach interval [MACH_NODES[k], MACH_NODES[k+1]] and the blend weight of k+1."""
    clamped = np.minimum(np.maximum(mach, MACH_MIN), MACH_MAX)
    k = np.minimum(np.searchsorted(MACH_NODES, clamped, side="right") - 1, MACH_NODES.size - 2)
    weight = (clamped - MACH_NODES[k]) / (MACH_NODES[k + 1] - MACH_NODES[k])
    return k, weight


@njit(cache=True)
def _node_lift(k, alpha_deg):
    """C_L of the quadratic at Mach node ``k`` (Horner's rule)."""
    c = LIFT_POLYNOMIALS
    return c[k, 0] + alpha_deg * (c[k, 1] + alpha_deg * c[k, 2])


@njit(cache=True)
def _node_drag(k, alpha_deg):
    """C_D of the quartic at Mach node ``k`` (Horner's rule)."""
    c = DRAG_POLYNOMIALS
    return c[k, 0] + alpha_deg * (c[k, 1] + alpha_deg * (c[k, 2] + alpha_deg * (c[k, 3] + alpha_deg * c[k, 4])))


@njit(cache=True)
def polynomial_coefficients(alpha_deg, mach):
    """Lift and drag coefficients of the piecewise-polynomial model (AeroX34Piece.m, aeroflag 2)."""
    k, w = _mach_interval(mach)
    return ((1.0 - w) * _node_lift(k, alpha_deg) + w * _node_lift(k + 1, alpha_deg),
            (1.0 - w) * _node_drag(k, alpha_deg) + w * _node_drag(k + 1, alpha_deg))


@njit(cache=True, inline="always")
def _mach_interval_point(mach):
    """``_mach_interval`` at one Mach number, and whether Mach was inside [MACH_MIN, MACH_MAX]."""
    inside = MACH_MIN <= mach <= MACH_MAX
    clamped = min(max(mach, MACH_MIN), MACH_MAX)
    k = 0
    for j in range(1, MACH_NODES.size - 1):
        if clamped >= MACH_NODES[j]:
            k = j
    return k, (clamped - MACH_NODES[k]) / (MACH_NODES[k + 1] - MACH_NODES[k]), clamped, inside


@njit(cache=True, inline="always")
def polynomial_point(alpha_deg, mach):
    """``polynomial_coefficients`` at one (alpha, Mach) (floats), with the partial derivatives:
    (C_L, C_D, dC_L/dalpha, dC_D/dalpha per deg, dC_L/dMach, dC_D/dMach); the Mach derivatives are
    zero where Mach is clamped. Lean, for the predictor's inner loop (test_aero.py: equal to round-off).
    """
    k, w, _, inside = _mach_interval_point(mach)
    c = LIFT_POLYNOMIALS
    d = DRAG_POLYNOMIALS
    a = alpha_deg
    lift_low = c[k, 0] + a * (c[k, 1] + a * c[k, 2])
    lift_high = c[k + 1, 0] + a * (c[k + 1, 1] + a * c[k + 1, 2])
    drag_low = d[k, 0] + a * (d[k, 1] + a * (d[k, 2] + a * (d[k, 3] + a * d[k, 4])))
    drag_high = d[k + 1, 0] + a * (d[k + 1, 1] + a * (d[k + 1, 2] + a * (d[k + 1, 3] + a * d[k + 1, 4])))
    dlift_low = c[k, 1] + 2.0 * a * c[k, 2]
    dlift_high = c[k + 1, 1] + 2.0 * a * c[k + 1, 2]
    ddrag_low = d[k, 1] + a * (2.0 * d[k, 2] + a * (3.0 * d[k, 3] + 4.0 * a * d[k, 4]))
    ddrag_high = d[k + 1, 1] + a * (2.0 * d[k + 1, 2] + a * (3.0 * d[k + 1, 3] + 4.0 * a * d[k + 1, 4]))
    per_mach = 1.0 / (MACH_NODES[k + 1] - MACH_NODES[k]) if inside else 0.0
    return ((1.0 - w) * lift_low + w * lift_high, (1.0 - w) * drag_low + w * drag_high,
            (1.0 - w) * dlift_low + w * dlift_high, (1.0 - w) * ddrag_low + w * ddrag_high,
            (lift_high - lift_low) * per_mach, (drag_high - drag_low) * per_mach)


@njit(cache=True, inline="always")
def alpha_star_point(mach):
    """``alpha_star_deg`` at one Mach number (a float) and its slope d alpha*/dMach (deg; zero where clamped)."""
    k, _, clamped, inside = _mach_interval_point(mach)
    slope = ALPHA_STAR_SLOPE_DEG[k]
    return slope * clamped + ALPHA_STAR_INTERCEPT_DEG[k], slope if inside else 0.0


@njit(cache=True)
def drag_polar_coefficients(alpha_deg):
    """Lift and drag coefficients of the constant Mach-0.6 drag polar (Table 4.1)."""
    lift = POLAR_CL0 + POLAR_CL1_PER_DEG * alpha_deg
    return lift, POLAR_CD0 + POLAR_K * lift * lift


def table_coefficients(alpha_deg, mach):
    """Lift and drag coefficients by bilinear interpolation of the raw Pamadi table (aeroflag 3).

    Mach is clamped to the table like the other models; alpha outside [-6, 21] deg gives NaN, as
    MATLAB's interp2 does, because the table says nothing there.
    """
    alpha = np.asarray(alpha_deg, dtype=float)
    k, w = _mach_interval(np.asarray(mach, dtype=float) + np.zeros_like(alpha))
    inside = (alpha >= TABLE_ALPHA_DEG[0]) & (alpha <= TABLE_ALPHA_DEG[-1])
    j = np.clip(np.searchsorted(TABLE_ALPHA_DEG, alpha, side="right") - 1, 0, TABLE_ALPHA_DEG.size - 2)
    u = (alpha - TABLE_ALPHA_DEG[j]) / (TABLE_ALPHA_DEG[j + 1] - TABLE_ALPHA_DEG[j])

    def bilinear(table):
        low = (1.0 - u) * table[k, j] + u * table[k, j + 1]
        high = (1.0 - u) * table[k + 1, j] + u * table[k + 1, j + 1]
        return np.where(inside, (1.0 - w) * low + w * high, np.nan)

    return bilinear(TABLE_LIFT), bilinear(TABLE_DRAG)


@njit(cache=True)
def alpha_star_deg(mach):
    """Angle of attack of maximum L/D (deg) of the polynomial model (AeroX34AlphaStar.m).

    Thirteen linear pieces in Mach, Mach clamped to [0.3, 2.5].
    """
    clamped = np.minimum(np.maximum(mach, MACH_MIN), MACH_MAX)
    k = np.minimum(np.searchsorted(MACH_NODES, clamped, side="right") - 1, MACH_NODES.size - 2)
    return ALPHA_STAR_SLOPE_DEG[k] * clamped + ALPHA_STAR_INTERCEPT_DEG[k]


def max_ld_alpha_deg(mach) -> np.ndarray:
    """Angle of attack of maximum L/D (deg) at ``mach`` of any shape (a 0-d array for a number):
    the max-L/D law, flown by the guidance's fallback and by the simulator's own backup."""
    mach_array = np.asarray(mach, dtype=float)
    return alpha_star_deg(mach_array.ravel()).reshape(mach_array.shape)


def limit_alpha_deg(alpha_deg: float) -> float:
    """``alpha_deg`` clipped to the aerodynamic data's range [ALPHA_MIN_DEG, ALPHA_MAX_DEG]."""
    return min(max(float(alpha_deg), ALPHA_MIN_DEG), ALPHA_MAX_DEG)


def polar_alpha_star_deg() -> float:
    """Angle of attack of maximum L/D of the constant drag polar, (sqrt(CD0/K) - CL0) / CL1 (deg)."""
    return (np.sqrt(POLAR_CD0 / POLAR_K) - POLAR_CL0) / POLAR_CL1_PER_DEG

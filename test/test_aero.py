"""taem_sim.aero: the polynomial model against the raw Pamadi table, its Mach blend and clamps, the
table and drag-polar models, and alpha*(Mach) against the numerical argmax of L/D."""

import numpy as np
import pytest

from taem_sim.aero import (
    MACH_NODES, POLAR_CD0, POLAR_CL0, POLAR_CL1_PER_DEG, POLAR_K, TABLE_ALPHA_DEG, TABLE_DRAG, TABLE_LIFT,
    alpha_star_deg, alpha_star_point, drag_polar_coefficients, limit_alpha_deg, max_ld_alpha_deg,
    polar_alpha_star_deg, polynomial_coefficients, polynomial_point, table_coefficients,
)
from taem_sim.constants import ALPHA_MAX_DEG, ALPHA_MIN_DEG

# App. B.7 (AeroX34Piece.m), typed independently of aero.py: the Mach 0.6 and 0.8 polynomials,
# coefficients of alpha^0, alpha^1, ...
LIFT_MACH_0_6 = (0.125843609978788, 0.052403844978283, -0.000045702633838)
DRAG_MACH_0_6 = (0.032454385122843, -0.001054567672688, 0.000771121311383, 0.000009174033972)
LIFT_MACH_0_8 = (0.150403423575758, 0.056201102838384, -0.000484386868687)
DRAG_MACH_0_8 = (0.034037732790676, 0.000954079710697, 0.001005127555685, -0.000006361458704)

INTERIOR_MACH_NODES = MACH_NODES[1:-1]


def _poly(coefficients, alpha_deg):
    return np.polynomial.polynomial.polyval(alpha_deg, coefficients)


def _at_nodes(model):
    """A model's (C_L, C_D) on the 14 x 10 grid of the Pamadi table."""
    alpha, mach = np.meshgrid(TABLE_ALPHA_DEG, MACH_NODES)
    lift, drag = model(alpha.ravel(), mach.ravel())
    return lift.reshape(alpha.shape), drag.reshape(alpha.shape)


@pytest.fixture(scope="module")
def fit_errors():
    lift, drag = _at_nodes(polynomial_coefficients)
    lift_to_drag, table_lift_to_drag = lift / drag, TABLE_LIFT / TABLE_DRAG
    away_from_zero_lift = np.abs(TABLE_LIFT) >= 0.05
    errors = {
        "abs CL": np.abs(lift - TABLE_LIFT).max(),
        "abs CD": np.abs(drag - TABLE_DRAG).max(),
        "abs CD, Mach >= 0.4": np.abs(drag - TABLE_DRAG)[1:].max(),
        "abs L/D": np.abs(lift_to_drag - table_lift_to_drag).max(),
        "rel CL, |CL| >= 0.05": np.abs(lift / TABLE_LIFT - 1.0)[away_from_zero_lift].max(),
        "rel CD": np.abs(drag / TABLE_DRAG - 1.0).max(),
        "rel L/D, alpha >= 3 deg": np.abs(lift_to_drag / table_lift_to_drag - 1.0)[:, TABLE_ALPHA_DEG >= 3.0].max(),
    }
    print("\npolynomial model vs the 140 Pamadi points, worst errors:")
    for name, value in errors.items():
        print(f"  {name:26s} {value:.6g}")
    return errors


def test_polynomial_fit_reproduces_pamadi_table_within_measured_errors(fit_errors):
    """Worst errors of the thesis's fits over the 140 table points (pinned at the measured value
    rounded up). The thesis gives no number, only "a reasonably accurate model of the data"
    (Sec. 2.2) and the visual comparison of Fig. 2.1. Measured:

    * |dC_L| 0.01846 (Mach 0.95, alpha 21; the quadratics leave a cubic residual at every Mach),
      relative 14.1 % where |C_L| >= 0.05 (Mach 0.95, alpha 0: table 0.109, fit 0.125);
    * |dC_D| 0.002750 (Mach 0.3, alpha -3: the quartic), relative 8.4 % there;
    * |d(L/D)| 0.284 (Mach 0.3, alpha 3); relative 4.8 % for alpha >= 3 deg (Mach 0.95, alpha 3),
      the range of alpha that max-L/D flight uses.
    """
    assert fit_errors["abs CL"] <= 0.0185
    assert fit_errors["abs CD"] <= 0.00275
    assert fit_errors["abs L/D"] <= 0.285
    assert fit_errors["rel CL, |CL| >= 0.05"] <= 0.141
    assert fit_errors["rel CD"] <= 0.0844
    assert fit_errors["rel L/D, alpha >= 3 deg"] <= 0.048


def test_drag_cubics_reproduce_the_table_to_its_printed_digits_above_mach_0_3(fit_errors):
    """From Mach 0.4 up the Pamadi C_D is a cubic in alpha: the fits hit all 130 points to 5.4e-9
    (the table has 8 significant digits). Tolerance 1e-8, so any mistyped table entry or
    coefficient shows (a 3.4e-8 transcription error in the Mach 1.05 row was found this way)."""
    assert fit_errors["abs CD, Mach >= 0.4"] <= 1e-8


def test_polynomials_at_a_node_and_the_mach_blend_follow_app_b7():
    """At Mach 0.6 the App. B.7 polynomials; at Mach 0.7 the average of those of 0.6 and 0.8."""
    alpha = np.linspace(-6.0, 21.0, 10)
    lift, drag = polynomial_coefficients(alpha, np.full_like(alpha, 0.6))
    np.testing.assert_allclose(lift, _poly(LIFT_MACH_0_6, alpha), rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(drag, _poly(DRAG_MACH_0_6, alpha), rtol=1e-13, atol=1e-15)
    lift, drag = polynomial_coefficients(alpha, np.full_like(alpha, 0.7))
    np.testing.assert_allclose(lift, 0.5 * (_poly(LIFT_MACH_0_6, alpha) + _poly(LIFT_MACH_0_8, alpha)), rtol=1e-12)
    np.testing.assert_allclose(drag, 0.5 * (_poly(DRAG_MACH_0_6, alpha) + _poly(DRAG_MACH_0_8, alpha)), rtol=1e-12)


@pytest.mark.parametrize("outside, edge", [(0.1, 0.3), (0.29, 0.3), (3.0, 2.5), (2.51, 2.5)])
def test_polynomial_model_clamps_mach_to_the_data(outside, edge):
    alpha = np.linspace(-6.0, 21.0, 28)
    clamped = polynomial_coefficients(alpha, np.full_like(alpha, outside))
    reference = polynomial_coefficients(alpha, np.full_like(alpha, edge))
    for value, expected in zip(clamped, reference):
        np.testing.assert_array_equal(value, expected)


def test_polynomial_model_extrapolates_alpha_without_clamping():
    """Sec. 2.2: no alpha limiter, so the optimizer sees gradients outside [-6, 21] deg."""
    alpha = np.array([-10.0, -6.0, 21.0, 25.0])
    lift, drag = polynomial_coefficients(alpha, np.full_like(alpha, 0.6))
    np.testing.assert_allclose(lift, _poly(LIFT_MACH_0_6, alpha), rtol=1e-13)
    np.testing.assert_allclose(drag, _poly(DRAG_MACH_0_6, alpha), rtol=1e-13)
    assert lift[3] > lift[2] + 0.1 and drag[3] > drag[2] + 0.1
    assert lift[0] < lift[1] - 0.1


@pytest.mark.parametrize("mach", INTERIOR_MACH_NODES)
def test_mach_blend_is_continuous_at_the_nodes(mach):
    """Just below a node (one ulp) the blend of the lower interval equals the node polynomial; the
    coefficients change by at most dC/dMach * 1 ulp ~ 1e-15. Tolerance 1e-12."""
    alpha = np.linspace(-6.0, 21.0, 10)
    below = polynomial_coefficients(alpha, np.full_like(alpha, np.nextafter(mach, 0.0)))
    at = polynomial_coefficients(alpha, np.full_like(alpha, mach))
    for value, expected in zip(below, at):
        np.testing.assert_allclose(value, expected, rtol=0.0, atol=1e-12)


def test_polynomial_model_scalar_equals_vectorized():
    alpha = np.array([-6.0, -1.3, 4.7, 11.0, 21.0, 24.0])
    mach = np.array([0.2, 0.55, 0.97, 1.3, 2.2, 2.7])
    lift, drag = polynomial_coefficients(alpha, mach)
    for i in range(alpha.size):
        assert polynomial_coefficients(float(alpha[i]), float(mach[i])) == (lift[i], drag[i])


def test_table_model_reproduces_the_table_at_its_nodes():
    lift, drag = _at_nodes(table_coefficients)
    np.testing.assert_array_equal(lift, TABLE_LIFT)
    np.testing.assert_array_equal(drag, TABLE_DRAG)


def test_table_model_interpolates_bilinearly_and_clamps_mach():
    """Halfway between Mach 0.4 and 0.6 and alpha 0 and 3 deg: the mean of the four corners."""
    lift, drag = table_coefficients(np.array([1.5]), np.array([0.5]))
    assert lift[0] == pytest.approx(TABLE_LIFT[1:3, 2:4].mean(), rel=1e-14)
    assert drag[0] == pytest.approx(TABLE_DRAG[1:3, 2:4].mean(), rel=1e-14)
    lift, drag = table_coefficients(np.array([9.0, 9.0]), np.array([0.1, 3.0]))
    assert (lift[0], drag[0]) == (TABLE_LIFT[0, 5], TABLE_DRAG[0, 5])
    assert (lift[1], drag[1]) == (TABLE_LIFT[-1, 5], TABLE_DRAG[-1, 5])


def test_table_model_is_nan_outside_the_alpha_range_of_the_data():
    """As MATLAB's interp2: the table says nothing below -6 or above 21 deg."""
    alpha = np.array([-6.5, -6.0, 21.0, 21.5])
    lift, drag = table_coefficients(alpha, np.full_like(alpha, 1.0))
    np.testing.assert_array_equal(np.isnan(lift), [True, False, False, True])
    np.testing.assert_array_equal(np.isnan(drag), [True, False, False, True])


def test_drag_polar_has_the_table_4_1_values():
    assert (POLAR_CL0, POLAR_CL1_PER_DEG, POLAR_CD0, POLAR_K) == (0.12502, 0.051718, 0.021348, 0.26647)
    lift, drag = drag_polar_coefficients(np.array([-6.0, 0.0, 10.0]))
    np.testing.assert_allclose(lift, [0.12502 - 6 * 0.051718, 0.12502, 0.12502 + 10 * 0.051718], rtol=1e-15)
    np.testing.assert_allclose(drag, 0.021348 + 0.26647 * lift**2, rtol=1e-15)


def test_drag_polar_alpha_star_maximizes_its_lift_to_drag_ratio():
    """(sqrt(CD0/K) - CL0)/CL1 vs a 0.0001-deg grid argmax of C_L/C_D, and vs App. B.8's 3.05555 deg
    (computed there from the unrounded fit, 0.125020962569697 etc.: 5e-5 deg apart)."""
    alpha = np.arange(0.0, 8.0, 1e-4)
    lift, drag = drag_polar_coefficients(alpha)
    assert polar_alpha_star_deg() == pytest.approx(alpha[np.argmax(lift / drag)], abs=1e-4)
    assert polar_alpha_star_deg() == pytest.approx(3.05555, abs=1e-4)


@pytest.mark.parametrize("mach", INTERIOR_MACH_NODES)
def test_alpha_star_is_continuous_at_every_mach_node(mach):
    """The 13 linear pieces of AeroX34AlphaStar.m meet at the nodes to 4e-15 deg (measured)."""
    assert alpha_star_deg(np.nextafter(mach, 0.0)) == pytest.approx(alpha_star_deg(mach), abs=1e-10)


def test_alpha_star_follows_app_b8():
    mach = np.array([0.35, 1.0, 1.3, 2.25])
    expected = [-0.59 * 0.35 + 5.824, 16.16 * 1.0 - 9.938, 7.753333333333306 * 1.3 - 1.526666666666632,
                1.25 * 2.25 + 8.135]
    np.testing.assert_allclose(alpha_star_deg(mach), expected, rtol=1e-14)


def test_alpha_star_matches_the_numerical_argmax_of_lift_to_drag():
    """The thesis's own procedure (Sec. 2.2): argmax of C_L/C_D of the polynomial model over alpha
    in [-3, 21] deg at 0.001-deg steps, at Mach 0.30, 0.31, ..., 2.50.

    AeroX34AlphaStar.m is a piecewise-linear fit of those points: measured worst 0.067 deg (at
    Mach 1.00, the transonic peak), tolerance 0.07 deg; the L/D lost by flying the fit instead
    of the true maximum is at most 3.7e-5 of L/D (tolerance 5e-5).
    """
    alpha = np.arange(-3.0, 21.0 + 5e-4, 1e-3)
    worst_alpha_error_deg = worst_lift_to_drag_loss = 0.0
    for mach in np.round(np.arange(0.30, 2.505, 0.01), 2):
        lift, drag = polynomial_coefficients(alpha, np.full_like(alpha, mach))
        lift_to_drag = lift / drag
        best = np.argmax(lift_to_drag)
        star = alpha_star_deg(np.array([mach]))
        lift_star, drag_star = polynomial_coefficients(star, np.array([mach]))
        worst_alpha_error_deg = max(worst_alpha_error_deg, abs(star[0] - alpha[best]))
        worst_lift_to_drag_loss = max(worst_lift_to_drag_loss, 1.0 - lift_star[0] / drag_star[0] / lift_to_drag[best])
    print(f"\nalpha*(Mach) vs argmax L/D: worst {worst_alpha_error_deg:.4f} deg, "
          f"worst L/D loss {worst_lift_to_drag_loss:.2e}")
    assert worst_alpha_error_deg <= 0.07
    assert worst_lift_to_drag_loss <= 5e-5


@pytest.mark.parametrize("outside, edge", [(0.1, 0.3), (3.0, 2.5)])
def test_alpha_star_clamps_mach_to_the_data(outside, edge):
    assert alpha_star_deg(outside) == alpha_star_deg(edge)


def test_max_ld_alpha_is_alpha_star_for_any_shape():
    mach = np.array([[0.3, 0.95], [1.5, 2.5]])
    np.testing.assert_array_equal(max_ld_alpha_deg(mach), alpha_star_deg(mach.ravel()).reshape(2, 2))
    assert max_ld_alpha_deg(0.6).shape == ()


def test_limit_alpha_clips_to_the_data_range():
    assert limit_alpha_deg(-40.0) == ALPHA_MIN_DEG and limit_alpha_deg(40.0) == ALPHA_MAX_DEG
    assert limit_alpha_deg(np.float64(5.5)) == 5.5 and type(limit_alpha_deg(np.float64(5.5))) is float


# (alpha deg, Mach) inside every Mach interval, on both clamps, and alpha beyond the data.
POINT_CASES = [(a, m) for a in (-8.0, -2.0, 4.5, 11.0, 23.0) for m in (0.1, 0.35, 0.7, 0.93, 1.0, 1.2, 1.5, 2.2, 3.0)]


@pytest.mark.parametrize("alpha_deg, mach", POINT_CASES)
def test_point_forms_equal_the_array_model_and_differentiate_it(alpha_deg, mach):
    """polynomial_point and alpha_star_point (the predictor's inner loop): the array model's values
    to round-off, and partial derivatives equal to central differences (zero in Mach where clamped)."""
    lift, drag = polynomial_coefficients(np.array([alpha_deg]), np.array([mach]))
    point = polynomial_point(alpha_deg, mach)
    assert point[0] == pytest.approx(lift[0], rel=1e-14, abs=1e-16)
    assert point[1] == pytest.approx(drag[0], rel=1e-14, abs=1e-16)
    h_alpha, h_mach = 1e-5, 1e-6
    plus, minus = polynomial_point(alpha_deg + h_alpha, mach), polynomial_point(alpha_deg - h_alpha, mach)
    assert point[2] == pytest.approx((plus[0] - minus[0]) / (2 * h_alpha), rel=1e-7)
    assert point[3] == pytest.approx((plus[1] - minus[1]) / (2 * h_alpha), rel=1e-7, abs=1e-12)
    plus, minus = polynomial_point(alpha_deg, mach + h_mach), polynomial_point(alpha_deg, mach - h_mach)
    assert point[4] == pytest.approx((plus[0] - minus[0]) / (2 * h_mach), rel=1e-6, abs=1e-9)
    assert point[5] == pytest.approx((plus[1] - minus[1]) / (2 * h_mach), rel=1e-6, abs=1e-9)
    alpha_star, slope = alpha_star_point(mach)
    assert alpha_star == pytest.approx(float(alpha_star_deg(np.array([mach]))[0]), rel=1e-15)
    assert slope == pytest.approx((alpha_star_point(mach + h_mach)[0] - alpha_star_point(mach - h_mach)[0])
                                  / (2 * h_mach), rel=1e-6, abs=1e-9)

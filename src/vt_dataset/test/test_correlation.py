import math

import numpy as np
import pytest

from vt_dataset.correlation import betainc, partial, pearson, t_test_p


def test_pearson_hand_computed():
    # x = 1..5, y = 2, 4, 5, 4, 5: Sxy = 6, Sxx = 10, Syy = 6 -> r = 6 / sqrt(60)
    c = pearson(np.array([1, 2, 3, 4, 5.0]), np.array([2, 4, 5, 4, 5.0]))
    assert c.r == pytest.approx(6 / math.sqrt(60))
    assert c.n == 5 and c.dof == 3
    # t = r sqrt(3 / (1 - r^2)) = 2.1213...; two-sided p for 3 dof (tabulated: 0.1240)
    assert c.p == pytest.approx(0.12402706265755, rel=1e-9)


def test_perfect_and_constant_inputs():
    assert pearson(np.arange(6.0), 3 * np.arange(6.0) + 1).r == pytest.approx(1.0)
    assert pearson(np.arange(6.0), 3 * np.arange(6.0) + 1).p < 1e-20
    assert math.isnan(pearson(np.arange(6.0), np.ones(6)).r)
    assert pearson(np.array([1, 2, np.nan, 4.0]), np.array([1, 2, 3, 5.0])).n == 3


def test_partial_removes_the_control():
    # y and x both depend on h; once h is regressed out, the residuals are the independent noises.
    rng = np.random.default_rng(0)
    h = rng.normal(size=200)
    e1, e2 = rng.normal(size=200), rng.normal(size=200)
    x, y = h + 0.1 * e1, h + 0.1 * e2
    assert pearson(x, y).r > 0.95
    part = partial(x, y, h)
    assert abs(part.r) < 0.3 and part.dof == 197
    # the partial r equals the correlation of the OLS residuals
    design = np.column_stack([np.ones(200), h])
    rx = x - design @ np.linalg.lstsq(design, x, rcond=None)[0]
    ry = y - design @ np.linalg.lstsq(design, y, rcond=None)[0]
    assert part.r == pytest.approx(float(np.corrcoef(rx, ry)[0, 1]))


# References computed once with SciPy 1.17 (scipy.stats.pearsonr, scipy.special.betainc, and the
# t distribution for the partial r), so the test runs, and checks, without SciPy installed.
X11 = np.array([-0.492, -0.62, 0.49, 0.357, 0.105, -0.93, -0.029, 0.695, -1.344, -0.458, -1.901])
Y11 = np.array([-1.29, -1.842, -0.235, -1.267, 0.271, 0.157, -0.187, -2.517, -0.539, -0.049, 0.113])


def test_against_scipy_reference_values():
    x4, y4 = np.array([0.001, 0.299, -0.274, -0.891]), np.array([-0.455, -0.992, 0.06, 1.34])
    for x, y, r, p in ((x4, y4, -0.9993792654721559, 0.0006207345278439469),
                       (X11, Y11, -0.39010087019722095, 0.23559457902827394)):
        ours = pearson(x, y)
        assert ours.r == pytest.approx(r, abs=1e-12) and ours.p == pytest.approx(p, rel=1e-9)
    part = partial(X11, Y11, np.sqrt(np.arange(11.0)))
    assert part.dof == 8
    assert part.r == pytest.approx(-0.3219846172832344, abs=1e-12) and part.p == pytest.approx(0.3642504334240196,
                                                                                               rel=1e-9)
    for a, b, x, want in ((0.5, 0.5, 0.3, 0.36901011956554536), (20.0, 0.5, 0.9, 0.041327483918087285),
                          (1.5, 0.5, 0.01, 0.0004256932865778925)):
        assert betainc(a, b, x) == pytest.approx(want, rel=1e-12)
    assert math.isnan(t_test_p(0.5, 0))

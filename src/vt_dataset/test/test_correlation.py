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


def test_against_scipy_when_available():
    stats = pytest.importorskip('scipy.stats')
    special = pytest.importorskip('scipy.special')
    rng = np.random.default_rng(7)
    for n in (4, 11, 40):
        x, y = rng.normal(size=n), rng.normal(size=n)
        ours, ref = pearson(x, y), stats.pearsonr(x, y)
        assert ours.r == pytest.approx(ref[0], abs=1e-12) and ours.p == pytest.approx(ref[1], rel=1e-9)
    for a, b, x in ((0.5, 0.5, 0.3), (20.0, 0.5, 0.9), (1.5, 0.5, 0.01)):
        assert betainc(a, b, x) == pytest.approx(float(special.betainc(a, b, x)), rel=1e-12)
    assert math.isnan(t_test_p(0.5, 0))

"""Pearson and partial Pearson correlations with two-sided p-values, in plain numpy.

Appendix C.4 correlates per-task properties with the overlay benefit Δ, raw and after regressing
headroom out of both (partial correlation). The p-value is the t-test on r with n - 2 degrees of
freedom (n - 2 - k for k controls), computed through the regularized incomplete beta function
so that no SciPy is needed on the robot PC.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from vt_dataset.errors import DatasetError


@dataclasses.dataclass(frozen=True)
class Correlation:
    """r in [-1, 1], its two-sided p-value, the sample size and the degrees of freedom."""

    r: float
    p: float
    n: int
    dof: int


def _betacf(a: float, b: float, x: float) -> float:
    """Continued fraction of the incomplete beta function (modified Lentz)."""
    tiny = 1e-300
    qab, qap, qam = a + b, a + 1.0, a - 1.0
    c, d = 1.0, 1.0 - qab * x / qap
    d = 1.0 / (d if abs(d) > tiny else tiny)
    h = d
    for m in range(1, 500):
        m2 = 2 * m
        aa = m * (b - m) * x / ((qam + m2) * (a + m2))
        d = 1.0 + aa * d
        d = 1.0 / (d if abs(d) > tiny else tiny)
        c = 1.0 + aa / c
        c = c if abs(c) > tiny else tiny
        h *= d * c
        aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2))
        d = 1.0 + aa * d
        d = 1.0 / (d if abs(d) > tiny else tiny)
        c = 1.0 + aa / c
        c = c if abs(c) > tiny else tiny
        delta = d * c
        h *= delta
        if abs(delta - 1.0) < 1e-15:
            break
    return h


def betainc(a: float, b: float, x: float) -> float:
    """Regularized incomplete beta I_x(a, b) for a, b > 0 and x in [0, 1]."""
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    log_front = math.lgamma(a + b) - math.lgamma(a) - math.lgamma(b) + a * math.log(x) + b * math.log1p(-x)
    if x < (a + 1.0) / (a + b + 2.0):
        return math.exp(log_front) * _betacf(a, b, x) / a
    return 1.0 - math.exp(log_front) * _betacf(b, a, 1.0 - x) / b


def t_test_p(r: float, dof: int) -> float:
    """Two-sided p-value of a correlation r with ``dof`` degrees of freedom."""
    if dof <= 0 or not math.isfinite(r):
        return math.nan
    r2 = min(r * r, 1.0)
    if r2 >= 1.0:
        return 0.0
    # t = r sqrt(dof / (1 - r^2)); P(|T| > |t|) = I_{dof/(dof+t^2)}(dof/2, 1/2) = I_{1-r^2}(dof/2, 1/2)
    return betainc(dof / 2.0, 0.5, 1.0 - r2)


def _clean(x: np.ndarray, y: np.ndarray, controls: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    mask = np.isfinite(x) & np.isfinite(y) & np.all(np.isfinite(controls), axis=1)
    return x[mask], y[mask], controls[mask]


def pearson(x: np.ndarray, y: np.ndarray) -> Correlation:
    """Pearson r of two samples (pairs with a NaN are dropped)."""
    return partial(x, y, np.zeros((len(np.asarray(x)), 0)))


def partial(x: np.ndarray, y: np.ndarray, controls: np.ndarray) -> Correlation:
    """Partial Pearson r of x and y after regressing ``controls`` (n, k) and an intercept out of both.

    :return: r is NaN when either residual has no variance (a constant predictor).
    """
    x = np.asarray(x, dtype=np.float64).reshape(-1)
    y = np.asarray(y, dtype=np.float64).reshape(-1)
    controls = np.asarray(controls, dtype=np.float64)
    if controls.ndim == 1:
        controls = controls.reshape(-1, 1)
    if not x.shape == y.shape or controls.shape[0] != x.shape[0]:
        raise DatasetError(f'correlation inputs differ in length: {x.shape[0]}, {y.shape[0]}, {controls.shape[0]}')
    x, y, controls = _clean(x, y, controls)
    n, k = x.shape[0], controls.shape[1]
    dof = n - 2 - k
    design = np.column_stack([np.ones(n), controls])
    if n < k + 2:
        return Correlation(math.nan, math.nan, n, dof)
    rx = x - design @ np.linalg.lstsq(design, x, rcond=None)[0]
    ry = y - design @ np.linalg.lstsq(design, y, rcond=None)[0]
    ssx, ssy = float(rx @ rx), float(ry @ ry)
    # a residual that is rounding noise (a constant input) has no correlation
    if ssx <= 1e-20 * max(float(x @ x), 1e-300) or ssy <= 1e-20 * max(float(y @ y), 1e-300):
        return Correlation(math.nan, math.nan, n, dof)
    denom = math.sqrt(ssx * ssy)
    if denom <= 1e-300:
        return Correlation(math.nan, math.nan, n, dof)
    r = float(np.clip((rx @ ry) / denom, -1.0, 1.0))
    return Correlation(r, t_test_p(r, dof), n, dof)

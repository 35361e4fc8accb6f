"""Bootstrap confidence intervals, with numpy alone (no scipy, no pandas: the runner's summary.json uses them).

Two statistics, two intervals:

- `bootstrap_ci`: the BCa interval (Efron & Tibshirani 14.3, 15.4) of any vectorised statistic of one
  sample (the mean; the IQM), 9999 resamples with a fixed seed, the percentile interval where BCa is not
  finite. It is scipy.stats.bootstrap's computation step for step; `normal` picks the standard normal cdf
  and quantile: the standard library's ("stdlib", for summary.json: the train path imports no scipy) or
  scipy.special's ("scipy": bit for bit scipy.stats.bootstrap, as ranking.json's IQM CIs and the budget
  curves have always been computed). The two differ by a few ulps of a bound at most.
- `paired_percentile_ci`: the percentile interval of a statistic of two paired samples (x[i], y[i] share run
  i's key), resampling run indices jointly: the sweep's CI of P(improvement) of the confirmed best.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from statistics import NormalDist
from typing import Any

import numpy as np

CONFIDENCE = 0.95
BOOTSTRAP_RESAMPLES = 9999
BOOTSTRAP_SEED = 0
_NORMAL = NormalDist()


def bootstrap_ci(values: np.ndarray, confidence: float = CONFIDENCE, n_resamples: int = BOOTSTRAP_RESAMPLES,
                 seed: int = BOOTSTRAP_SEED, statistic: Callable[..., Any] = np.mean,
                 normal: str = "scipy") -> tuple[float, float]:
    """BCa bootstrap CI of `statistic` (called as statistic(array, axis=-1)) of `values`, the percentile
    interval where BCa is not finite; (v, v) if all values are equal, NaN if n < 2. `normal`: "scipy" or
    "stdlib" (see the module docstring)."""
    values = np.asarray(values, dtype=float)
    if values.size < 2:
        return math.nan, math.nan
    if np.ptp(values) == 0:
        return float(values[0]), float(values[0])
    ndtr, ndtri = _normal_functions(normal)
    rng = np.random.default_rng(seed)
    resampled = statistic(values[rng.integers(0, values.size, (n_resamples, values.size))], axis=-1)
    alpha = (1 - confidence) / 2
    low, high = _quantile_linear(resampled, _bca_levels(values, resampled, alpha, statistic, ndtr, ndtri))
    if not (np.isfinite(low) and np.isfinite(high)):  # BCa degenerates on few distinct values
        low, high = _quantile_linear(resampled, (alpha, 1 - alpha))
    return float(low), float(high)


def paired_percentile_ci(x: np.ndarray, y: np.ndarray, statistic: Callable[[np.ndarray, np.ndarray], float],
                         n_resamples: int, confidence: float = CONFIDENCE, seed: int = BOOTSTRAP_SEED) -> list[float]:
    """Percentile CI of statistic(x, y) resampling the indices of the pairs (x[i], y[i]) jointly."""
    rng = np.random.default_rng(seed)
    n = min(x.size, y.size)
    draws = [statistic(x[idx], y[idx]) for idx in rng.integers(0, n, size=(n_resamples, n))]
    low, high = np.percentile(draws, [100 * (1 - confidence) / 2, 100 * (1 + confidence) / 2])
    return [float(low), float(high)]


def _normal_functions(normal: str) -> tuple[Callable[[float], float], Callable[[float], float]]:
    """(cdf, quantile) of the standard normal from the standard library or from scipy.special."""
    if normal == "stdlib":
        return _ndtr, _ndtri
    if normal == "scipy":
        import scipy.special

        return (lambda x: float(scipy.special.ndtr(x))), (lambda p: float(scipy.special.ndtri(p)))
    raise ValueError(f"normal must be 'scipy' or 'stdlib', not {normal!r}")


def _bca_levels(values: np.ndarray, resampled: np.ndarray, alpha: float, statistic: Callable[..., Any],
                ndtr: Callable[[float], float], ndtri: Callable[[float], float]) -> tuple[float, float]:
    """The BCa interval's two quantile levels (Efron & Tibshirani 14.3, 15.4), in scipy's operation order."""
    theta = statistic(values, axis=-1)
    below = np.count_nonzero(resampled < theta) + np.count_nonzero(resampled <= theta)
    z0 = np.float64(ndtri(below / (2 * resampled.size)))
    n = values.size
    keep = ~np.eye(n, dtype=bool)
    jack = statistic(values[np.broadcast_to(np.arange(n), (n, n))[keep].reshape(n, n - 1)], axis=-1)
    u = (float(n) - 1) * (jack.mean(keepdims=True) - jack)
    with np.errstate(all="ignore"):  # numpy's inf/NaN arithmetic, as scipy's arrays do
        accel = 1 / 6 * (np.sum(u**3) / float(n) ** 3) / (np.sum(u**2) / float(n) ** 2) ** (3 / 2)
        z_alpha = ndtri(alpha)
        levels = []
        for z in (z_alpha, -z_alpha):
            num = z0 + z
            levels.append(ndtr(float(z0 + num / (1 - accel * num))))
    return levels[0], levels[1]


def _quantile_linear(sorted_or_not: np.ndarray, levels: Any) -> tuple[float, float]:
    """Hyndman-Fan type 7 quantiles at `levels`, as scipy.stats.quantile computes them; NaN outside [0, 1]."""
    y = np.sort(sorted_or_not)
    n = y.size
    out = []
    for p in levels:
        p = float(p)
        if not 0 <= p <= 1:  # also NaN
            out.append(math.nan)
            continue
        jg = p * n + (1 - p)
        jp1 = jg // 1
        j = jp1 - 1
        g = 0.0 if j < 0 else jg % 1
        j, jp1 = int(min(max(j, 0.0), n - 1)), int(min(max(jp1, 0.0), n - 1))
        out.append((1 - g) * y[j] + g * y[jp1])
    return out[0], out[1]


def _ndtr(x: float) -> float:
    """Standard normal cdf; erfc in the tails, where 1 + erf would lose the small probability."""
    if math.isnan(x):
        return math.nan
    z = x * math.sqrt(0.5)
    if abs(z) < math.sqrt(0.5):
        return 0.5 + 0.5 * math.erf(z)
    tail = 0.5 * math.erfc(abs(z))
    return 1.0 - tail if z > 0 else tail


def _ndtri(p: float) -> float:
    """Inverse of the standard normal cdf (-inf at 0, inf at 1, NaN outside [0, 1])."""
    if p == 0:
        return -math.inf
    if p == 1:
        return math.inf
    if not 0 < p < 1:
        return math.nan
    return _NORMAL.inv_cdf(p)

"""Statistics over seeds: median, interquartile mean, percentile-bootstrap confidence intervals.

The interquartile mean (IQM) is the mean of the middle 50 % of the values (``trim_mean`` with
25 % cut at each end), the aggregate Agarwal et al. (NeurIPS 2021, the ``rliable`` library)
recommend over the mean (outlier-sensitive) and the median (high variance for few runs).
Intervals are 95 % percentile bootstraps over seeds, with a fixed generator so that a table
is reproduced exactly. With one seed the interval is the value itself. Values may be ``inf``
(a step that never settles): the statistics stay well defined (an IQM over a middle that
holds ``inf`` is ``inf``).
"""

from __future__ import annotations

import numpy as np

__all__ = ["iqm", "median", "bootstrap_ci", "aggregate", "N_BOOTSTRAP", "CONFIDENCE"]

N_BOOTSTRAP = 2000
CONFIDENCE = 0.95


def iqm(values) -> float:
    """Interquartile mean: ``scipy.stats.trim_mean(values, 0.25)`` (rliable's definition)."""
    v = np.sort(np.asarray(values, dtype=float).ravel())
    if v.size == 0:
        raise ValueError("the IQM of no values")
    cut = int(0.25 * v.size)  # trim_mean's rule: int(proportion * n) from each end
    return float(np.mean(v[cut: v.size - cut]))


def median(values) -> float:
    v = np.asarray(values, dtype=float).ravel()
    if v.size == 0:
        raise ValueError("the median of no values")
    return float(np.median(v))


def bootstrap_ci(values, statistic, n_bootstrap: int = N_BOOTSTRAP, confidence: float = CONFIDENCE,
                 seed: int = 0) -> tuple[float, float]:
    """Percentile-bootstrap interval of ``statistic`` over resamples (with replacement) of ``values``."""
    v = np.asarray(values, dtype=float).ravel()
    if v.size == 0:
        raise ValueError("a confidence interval of no values")
    if v.size == 1:
        return float(v[0]), float(v[0])
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, v.size, size=(n_bootstrap, v.size))
    stats = np.array([statistic(v[i]) for i in idx])
    alpha = (1 - confidence) / 2
    # "inverted_cdf" picks sample values (no interpolation between inf and a finite value)
    lo, hi = np.quantile(stats, [alpha, 1 - alpha], method="inverted_cdf")
    return float(lo), float(hi)


def aggregate(values, seed: int = 0, n_bootstrap: int = N_BOOTSTRAP) -> dict:
    """``{"n", "median", "median_lo", "median_hi", "iqm", "iqm_lo", "iqm_hi"}`` of ``values``."""
    v = np.asarray(values, dtype=float).ravel()
    out = {"n": int(v.size), "median": median(v), "iqm": iqm(v)}
    out["median_lo"], out["median_hi"] = bootstrap_ci(v, np.median, n_bootstrap, seed=seed)
    out["iqm_lo"], out["iqm_hi"] = bootstrap_ci(v, iqm, n_bootstrap, seed=seed)
    return out

"""Statistics over per-episode records: cluster bootstrap CIs, paired comparisons, power, seeds.

Episodes are not independent draws: the R2R-style sets evaluate one path with several
instructions (the full profile, like R2R-CE, has three a path), and paths share houses. So
every interval and test here takes ``clusters`` (one label per episode, e.g. its path's
``trajectory_id``) and resamples or sign-flips *whole clusters*; without ``clusters`` each
episode is its own cluster (the naive i.i.d. statistics).

* :func:`bootstrap_ci`: the mean and a percentile cluster-bootstrap 95 % interval (clusters
  drawn with replacement, ``n_boot`` times, fixed seed; the statistic is the pooled mean of the
  drawn clusters' episodes).
* :func:`paired_comparison`: two runs on the *same* episodes; the mean difference b - a with a
  paired cluster-bootstrap CI, a two-sided sign-flip permutation p-value (one sign per
  cluster: exact in distribution for the null "a and b are exchangeable within each cluster"),
  and the smallest difference the design could detect (:func:`detectable_difference`).
* :func:`house_spread`: the per-house means and their spread (how much a result moves from
  one unseen house to the next).
* :func:`across_seeds`: mean and sample standard deviation of per-seed means.
Pure numpy (environment side).
"""

from __future__ import annotations

import math
from statistics import NormalDist

import numpy as np


def cluster_index(clusters, n: int) -> np.ndarray:
    """Integer cluster ids 0..C-1 (in order of first appearance) for ``n`` episodes; ``None``
    makes every episode its own cluster."""
    if clusters is None:
        return np.arange(n)
    labels = [str(c) for c in clusters]
    if len(labels) != n:
        raise ValueError(f"need one cluster label per value: {len(labels)} labels for {n} values")
    first: dict[str, int] = {}
    return np.array([first.setdefault(c, len(first)) for c in labels], dtype=np.int64)


def _cluster_sums(values: np.ndarray, clusters) -> tuple[np.ndarray, np.ndarray]:
    """(per-cluster sums, per-cluster episode counts), both of shape (C,)."""
    idx = cluster_index(clusters, values.size)
    return np.bincount(idx, weights=values), np.bincount(idx).astype(float)


def bootstrap_ci(values, clusters=None, n_boot: int = 2000, confidence: float = 0.95,
                 seed: int = 0) -> tuple[float, float, float]:
    """(mean, low, high) of ``values``, the interval from resampling whole clusters."""
    v = np.asarray(values, float)
    if v.size == 0:
        return math.nan, math.nan, math.nan
    sums, counts = _cluster_sums(v, clusters)
    rng = np.random.default_rng(seed)
    draw = rng.integers(0, sums.size, (n_boot, sums.size))  # (n_boot, C) cluster indices
    means = sums[draw].sum(axis=1) / counts[draw].sum(axis=1)
    alpha = (1 - confidence) / 2
    return float(v.mean()), float(np.quantile(means, alpha)), float(np.quantile(means, 1 - alpha))


def mean_standard_error(values, clusters=None) -> float:
    """Cluster-robust standard error of the pooled mean (the ratio estimator's linearised variance,
    sqrt(C / (C - 1) * sum_c (s_c - m n_c)^2) / N, with C clusters, sums s_c, sizes n_c, N episodes);
    0 with fewer than two clusters."""
    v = np.asarray(values, float)
    sums, counts = _cluster_sums(v, clusters)
    c = sums.size
    if c < 2:
        return 0.0
    resid = sums - v.mean() * counts
    return float(math.sqrt(c / (c - 1) * np.sum(resid**2)) / v.size)


def detectable_difference(standard_error: float, alpha: float = 0.05, power: float = 0.8) -> float:
    """The smallest true difference a two-sided test at level ``alpha`` detects with probability
    ``power``, for an estimate with this standard error: (z_{1-alpha/2} + z_power) * se
    (2.80 se at the defaults)."""
    z = NormalDist().inv_cdf
    return float((z(1 - alpha / 2) + z(power)) * standard_error)


def paired_comparison(a, b, clusters=None, n_boot: int = 2000, n_perm: int = 10000,
                      seed: int = 0) -> dict[str, float]:
    """Difference of means b - a over paired episodes, its cluster-bootstrap CI, a cluster
    sign-flip p-value, the cluster-robust standard error and the smallest difference detectable
    at 80 % power and the 5 % level with that standard error (``detectable``); ``n`` episodes
    in ``clusters`` clusters."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    if a.shape != b.shape or a.size == 0:
        raise ValueError(f"paired_comparison needs two equal, non-empty arrays, got {a.shape} and {b.shape}")
    d = b - a
    mean, lo, hi = bootstrap_ci(d, clusters, n_boot, seed=seed)
    sums, _ = _cluster_sums(d, clusters)
    rng = np.random.default_rng(seed + 1)
    signs = rng.choice([-1.0, 1.0], size=(n_perm, sums.size))  # one sign per cluster
    null = np.abs(signs @ sums) / d.size
    p = float((1 + np.sum(null >= abs(d.mean()) - 1e-12)) / (n_perm + 1))
    se = mean_standard_error(d, clusters)
    return {"diff": mean, "low": lo, "high": hi, "p_value": p, "n": int(d.size), "clusters": int(sums.size),
            "se": se, "detectable": detectable_difference(se)}


def house_spread(values, houses) -> dict[str, float]:
    """Per-house means of ``values`` (one house label per value): how many houses, and the mean,
    sample std, min and max of the per-house means."""
    v = np.asarray(values, float)
    if v.size == 0:
        return {"houses": 0, "mean": math.nan, "std": math.nan, "min": math.nan, "max": math.nan}
    sums, counts = _cluster_sums(v, houses)
    per_house = sums / counts
    return {"houses": int(per_house.size), "mean": float(per_house.mean()),
            "std": float(per_house.std(ddof=1)) if per_house.size > 1 else 0.0,
            "min": float(per_house.min()), "max": float(per_house.max())}


def across_seeds(per_seed_means) -> tuple[float, float]:
    """(mean, sample std) of per-seed means; std is 0 for one seed."""
    v = np.asarray(per_seed_means, float)
    return float(v.mean()), float(v.std(ddof=1)) if v.size > 1 else 0.0

"""Statistics over per-episode records: bootstrap CIs, paired comparisons, seed aggregation.

* :func:`bootstrap_ci`: the mean and a percentile bootstrap 95 % interval (resampling
  episodes with replacement, ``n_boot`` times, fixed seed).
* :func:`paired_comparison`: two runs on the *same* episodes; the mean difference b - a with a
  paired bootstrap CI and a two-sided sign-flip permutation p-value (exact in distribution
  for the null "a and b are exchangeable within each episode").
* :func:`across_seeds`: mean and sample standard deviation of per-seed means.
Pure numpy (environment side).
"""

from __future__ import annotations

import math

import numpy as np


def bootstrap_ci(values, n_boot: int = 2000, confidence: float = 0.95, seed: int = 0) -> tuple[float, float, float]:
    """(mean, low, high) of ``values``."""
    v = np.asarray(values, float)
    if v.size == 0:
        return math.nan, math.nan, math.nan
    rng = np.random.default_rng(seed)
    means = v[rng.integers(0, v.size, (n_boot, v.size))].mean(axis=1)
    alpha = (1 - confidence) / 2
    return float(v.mean()), float(np.quantile(means, alpha)), float(np.quantile(means, 1 - alpha))


def paired_comparison(a, b, n_boot: int = 2000, n_perm: int = 10000, seed: int = 0) -> dict[str, float]:
    """Difference of means b - a over paired episodes, its bootstrap CI and a permutation p-value."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    if a.shape != b.shape or a.size == 0:
        raise ValueError(f"paired_comparison needs two equal, non-empty arrays, got {a.shape} and {b.shape}")
    d = b - a
    mean, lo, hi = bootstrap_ci(d, n_boot, seed=seed)
    rng = np.random.default_rng(seed + 1)
    signs = rng.choice([-1.0, 1.0], size=(n_perm, d.size))
    null = np.abs((signs * d).mean(axis=1))
    p = float((1 + np.sum(null >= abs(d.mean()) - 1e-12)) / (n_perm + 1))
    return {"diff": mean, "low": lo, "high": hi, "p_value": p, "n": int(d.size)}


def across_seeds(per_seed_means) -> tuple[float, float]:
    """(mean, sample std) of per-seed means; std is 0 for one seed."""
    v = np.asarray(per_seed_means, float)
    return float(v.mean()), float(v.std(ddof=1)) if v.size > 1 else 0.0

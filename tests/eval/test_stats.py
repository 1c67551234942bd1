import math

import numpy as np
import pytest

from dgnav.eval.stats import (
    across_seeds,
    bootstrap_ci,
    cluster_index,
    detectable_difference,
    house_spread,
    mean_standard_error,
    paired_comparison,
)


def test_bootstrap_ci_brackets_the_mean_and_shrinks_with_n():
    rng = np.random.default_rng(0)
    small, large = rng.random(30), rng.random(3000)
    m, lo, hi = bootstrap_ci(small)
    assert lo < m < hi
    m2, lo2, hi2 = bootstrap_ci(large)
    assert hi2 - lo2 < (hi - lo) / 5
    assert bootstrap_ci([1.0, 1.0, 1.0]) == (1.0, 1.0, 1.0)
    assert bootstrap_ci(small) == bootstrap_ci(small)  # seeded


def test_bootstrap_interval_covers_a_known_mean_about_95_percent_of_the_time():
    # 1000 seeded samples of 60 uniform(0, 1) values: a 95 % interval covers the mean 0.5 in about
    # 950 of them (binomial sd of the count ~6.9; the percentile bootstrap runs a little short at
    # n = 60). [925, 965] holds a correct interval and fails a 90 % one (~900 expected) by 3.5 sd.
    rng = np.random.default_rng(7)
    covered = sum(lo <= 0.5 <= hi for lo, hi in
                  (bootstrap_ci(rng.random(60), n_boot=1000, seed=k)[1:] for k in range(1000)))
    assert 925 <= covered <= 965
    # its width is the normal approximation's 2 * 1.96 * sqrt(p (1 - p) / n) within 15 %
    v = (np.arange(400) % 10 < 3).astype(float)  # exactly 30 % successes
    _, lo, hi = bootstrap_ci(v, n_boot=4000)
    assert hi - lo == pytest.approx(2 * 1.96 * math.sqrt(0.3 * 0.7 / 400), rel=0.15)


def test_the_clustered_interval_is_wider_when_paths_repeat_their_outcome():
    # 40 paths, each evaluated with 3 instructions that all succeed or all fail: really 40 draws, not 120
    path_ok = (np.arange(40) % 5 < 2).astype(float)
    values, paths = np.repeat(path_ok, 3), np.repeat(np.arange(40), 3)
    m, lo, hi = bootstrap_ci(values, n_boot=4000)
    mc, loc, hic = bootstrap_ci(values, paths, n_boot=4000)
    assert m == mc == pytest.approx(0.4)
    assert (hic - loc) == pytest.approx((hi - lo) * math.sqrt(3), rel=0.15)  # design effect 3
    assert mean_standard_error(values, paths) == pytest.approx(math.sqrt(3) * mean_standard_error(values), rel=0.02)
    # singleton clusters are the naive statistics exactly
    assert bootstrap_ci(values, np.arange(120)) == bootstrap_ci(values)


def test_cluster_standard_error_by_hand():
    # clusters {1, 0} and {1, 1, 1, 0}: N = 6, mean 2/3; residuals s_c - m n_c = 1 - 4/3, 3 - 8/3
    values, clusters = [1, 0, 1, 1, 1, 0], ["a", "a", "b", "b", "b", "b"]
    resid = np.array([1 - 4 / 3, 3 - 8 / 3])
    assert mean_standard_error(values, clusters) == pytest.approx(math.sqrt(2 * np.sum(resid**2)) / 6)
    assert mean_standard_error([1.0, 0.0], ["a", "a"]) == 0.0  # one cluster
    assert cluster_index(["x", "y", "x"], 3).tolist() == [0, 1, 0]
    with pytest.raises(ValueError):
        cluster_index(["x"], 2)


def test_paired_comparison():
    rng = np.random.default_rng(1)
    a = rng.integers(0, 2, 200).astype(float)
    same = paired_comparison(a, a)
    assert same["diff"] == 0 and same["p_value"] == pytest.approx(1.0)
    b = np.maximum(a, rng.random(200) < 0.5)  # b succeeds wherever a does, and more
    better = paired_comparison(a, b)
    assert better["diff"] > 0 and better["low"] > 0 and better["p_value"] < 0.001
    with pytest.raises(ValueError):
        paired_comparison([1.0], [1.0, 2.0])


def _eight_won_two_lost_paths():
    """(a, b, paths): b beats a on 8 of 40 paths and loses on 2, each path seen 3 times alike."""
    wins = np.zeros(40)
    wins[:8], wins[8:10] = 1, -1
    d = np.repeat(wins, 3)
    return np.where(d < 0, 1.0, 0.0), np.where(d > 0, 1.0, 0.0), np.repeat(np.arange(40), 3)


def test_the_sign_flip_test_flips_whole_paths():
    # b beats a on 8 of 40 paths and loses on 2, each path seen 3 times with the same outcome:
    # per episode that looks like 24 wins against 6 (p ~ 0.001), per path it is 8 against 2
    a, b, paths = _eight_won_two_lost_paths()
    naive, clustered = paired_comparison(a, b), paired_comparison(a, b, paths)
    assert naive["p_value"] < 0.005
    # exact two-sided sign test on 10 discordant paths with 8 wins: 2 * P(X >= 8) = 0.109
    assert clustered["p_value"] == pytest.approx(0.109, abs=0.015)
    assert clustered["clusters"] == 40 and naive["clusters"] == 120
    assert clustered["high"] - clustered["low"] > 1.4 * (naive["high"] - naive["low"])
    assert clustered["detectable"] == pytest.approx(2.8016 * clustered["se"], rel=1e-3)


def test_detectable_difference_is_z_sum_times_se():
    assert detectable_difference(1.0) == pytest.approx(1.959964 + 0.841621, rel=1e-5)
    assert detectable_difference(2.0, alpha=0.05, power=0.5) == pytest.approx(2 * 1.959964, rel=1e-5)


def test_house_spread():
    s = house_spread([1, 0, 1, 1, 0, 0], ["h1", "h1", "h2", "h2", "h3", "h3"])
    assert s["houses"] == 3 and s["mean"] == pytest.approx(0.5) and s["min"] == 0 and s["max"] == 1
    assert s["std"] == pytest.approx(np.std([0.5, 1, 0], ddof=1))
    assert house_spread([], [])["houses"] == 0


def test_across_seeds():
    assert across_seeds([0.5]) == (0.5, 0.0)
    m, s = across_seeds([0.4, 0.6])
    assert m == pytest.approx(0.5) and s == pytest.approx(np.std([0.4, 0.6], ddof=1))


def test_instruction_shuffle_never_keeps_the_same_path():
    from dgnav.eval.shuffle import shuffled_across_paths

    ids = [k // 3 for k in range(30)]  # 10 paths with 3 instructions each
    perm = shuffled_across_paths(ids, np.random.default_rng(0))
    assert sorted(perm.tolist()) == list(range(30))
    assert all(ids[p] != ids[i] for i, p in enumerate(perm))


def test_the_cluster_bootstrap_resamples_the_pooled_mean_with_unequal_clusters():
    # 10 paths of 1 episode that succeed, 10 of 9 that fail: pooled mean 0.1, mean of path means 0.5
    values = np.r_[np.ones(10), np.zeros(90)]
    clusters = np.r_[np.arange(10), np.repeat(np.arange(10, 20), 9)]
    m, lo, hi = bootstrap_ci(values, clusters, n_boot=4000)
    assert m == 0.1 and lo < 0.1 < hi < 0.25


def test_the_paired_standard_error_is_the_clustered_one():
    """The power notes' detectable difference rests on this se: with 3 instructions a path that
    agree, the clustered se is about sqrt(3) times the episodes' one."""
    a, b, paths = _eight_won_two_lost_paths()
    naive, clustered = paired_comparison(a, b), paired_comparison(a, b, paths)
    assert clustered["se"] == mean_standard_error(b - a, paths) > 1.5 * naive["se"]

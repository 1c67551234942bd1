import numpy as np
import pytest

from dgnav.eval.stats import across_seeds, bootstrap_ci, paired_comparison


def test_bootstrap_ci_brackets_the_mean_and_shrinks_with_n():
    rng = np.random.default_rng(0)
    small, large = rng.random(30), rng.random(3000)
    m, lo, hi = bootstrap_ci(small)
    assert lo < m < hi
    m2, lo2, hi2 = bootstrap_ci(large)
    assert hi2 - lo2 < (hi - lo) / 5
    assert bootstrap_ci([1.0, 1.0, 1.0]) == (1.0, 1.0, 1.0)
    assert bootstrap_ci(small) == bootstrap_ci(small)  # seeded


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


def test_across_seeds():
    assert across_seeds([0.5]) == (0.5, 0.0)
    m, s = across_seeds([0.4, 0.6])
    assert m == pytest.approx(0.5) and s == pytest.approx(np.std([0.4, 0.6], ddof=1))


def test_instruction_shuffle_never_keeps_the_same_path():
    from dgnav.eval.evaluate import shuffled_across_paths

    ids = [k // 3 for k in range(30)]  # 10 paths with 3 instructions each
    perm = shuffled_across_paths(ids, np.random.default_rng(0))
    assert sorted(perm.tolist()) == list(range(30))
    assert all(ids[p] != ids[i] for i, p in enumerate(perm))

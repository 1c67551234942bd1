import math

import numpy as np
import pytest

from dgnav.errors import ConfigError
from dgnav.mapping.adaptive import GammaConfig, SigmaStats, angular_dispersion, calibrate, gamma_from_sigma

D = math.radians


def test_dispersion_paper_definition():
    # Population std of (-30, 0, 30) deg = 30 * sqrt(2/3) deg.
    assert angular_dispersion([D(-30), 0.0, D(30)]) == pytest.approx(D(30) * math.sqrt(2 / 3))
    assert angular_dispersion([0.3, 0.3, 0.3]) == pytest.approx(0.0)
    assert math.isnan(angular_dispersion([0.2]))
    assert math.isnan(angular_dispersion([]))


def test_reference_mode_exposes_the_wrap_flaw_and_circular_does_not():
    angles = [D(5), D(-5)]
    assert angular_dispersion(angles, "linear") == pytest.approx(D(5))
    assert angular_dispersion(angles, "reference") == pytest.approx(D(175))  # 5 and 355 deg
    assert angular_dispersion(angles, "circular") == pytest.approx(D(5), rel=0.01)
    # Circular: candidates at +-179 deg (just behind) are close together.
    assert angular_dispersion([D(179), D(-179)], "circular") == pytest.approx(D(1), rel=0.01)
    assert angular_dispersion([D(179), D(-179)], "linear") == pytest.approx(D(179))
    with pytest.raises(ConfigError):
        angular_dispersion([0, 1], "median")


def test_fixed_and_global_linear():
    assert gamma_from_sigma(2.0, GammaConfig()) == 0.5
    g = GammaConfig(strategy="global_linear")  # alpha 0.86, beta 0.23: 0.5 at ~1.57, 0.25 at ~2.65
    assert gamma_from_sigma(1.0, g) == 0.5
    assert gamma_from_sigma(2.0, g) == pytest.approx(0.86 - 0.46)
    assert gamma_from_sigma(3.0, g) == 0.25


def test_conditional_linear_by_hand():
    c = GammaConfig(strategy="conditional_linear", sigma_med=1.0, sigma_max=2.0)
    assert gamma_from_sigma(0.5, c) == 0.5
    assert gamma_from_sigma(1.0, c) == 0.5  # continuous at sigma_med
    assert gamma_from_sigma(1.5, c) == pytest.approx(0.375)
    assert gamma_from_sigma(2.0, c) == pytest.approx(0.25)
    assert gamma_from_sigma(5.0, c) == pytest.approx(0.25)
    assert gamma_from_sigma(math.nan, c) == 0.5  # fewer than two candidates


@pytest.mark.parametrize("strategy", ["sigmoid", "exponential"])
def test_nonlinear_shapes_share_end_points_and_are_monotone(strategy):
    c = GammaConfig(strategy=strategy, sigma_med=1.0, sigma_max=2.0)
    assert gamma_from_sigma(1.0, c) == pytest.approx(0.5)
    assert gamma_from_sigma(2.0, c) == pytest.approx(0.25)
    values = [gamma_from_sigma(s, c) for s in np.linspace(1.0, 2.0, 21)]
    assert all(a >= b - 1e-12 for a, b in zip(values, values[1:]))
    mid = gamma_from_sigma(1.5, c)
    if strategy == "exponential":
        assert mid > 0.375  # late activation
    else:
        assert mid == pytest.approx(0.375, abs=1e-9)  # symmetric logistic passes the midpoint
        assert gamma_from_sigma(1.1, c) > 0.49  # saturation near the ends


def test_random_needs_rng_and_stays_in_range():
    c = GammaConfig(strategy="random")
    with pytest.raises(ConfigError, match="rng"):
        gamma_from_sigma(1.0, c)
    rng = np.random.default_rng(0)
    draws = [gamma_from_sigma(1.0, c, rng) for _ in range(200)]
    assert 0.25 <= min(draws) and max(draws) <= 0.5 and np.std(draws) > 0.05


def test_config_validation():
    with pytest.raises(ConfigError, match="gamma_fix"):
        GammaConfig(gamma_fix=0.2)
    with pytest.raises(ConfigError, match="sigma_med < sigma_max"):
        GammaConfig(strategy="conditional_linear", sigma_med=2.0, sigma_max=1.0)
    with pytest.raises(ConfigError, match="strategy"):
        GammaConfig(strategy="cubic")
    with pytest.raises(ConfigError, match="beta"):
        GammaConfig(beta=-1.0)


def test_calibrate_and_json_round_trip():
    rng = np.random.default_rng(0)
    sigmas = np.concatenate([rng.normal(1.2, 0.3, 2000), [np.nan, 50.0]])  # one outlier
    stats = calibrate(sigmas, max_quantile=0.99)
    assert stats.n == 2001
    assert stats.sigma_med == pytest.approx(1.2, abs=0.03)
    assert stats.sigma_max < 2.5  # the 99% quantile, not the outlier
    assert stats.max_quantile == 0.99
    # The global map runs from gamma_max at the low quantile to gamma_min at sigma_max.
    g = GammaConfig.from_stats(stats, "global_linear")
    assert gamma_from_sigma(stats.sigma_low, g) == pytest.approx(0.5)
    assert gamma_from_sigma(stats.sigma_max, g) == pytest.approx(0.25)
    assert SigmaStats.from_json(stats.to_json()) == stats
    # a calibration to another gamma range carries that range (and its top as gamma_fix)
    wide = calibrate(sigmas, gamma_min=0.2, gamma_max=0.6)
    for strategy in ("global_linear", "conditional_linear"):
        g = GammaConfig.from_stats(wide, strategy)
        assert (g.gamma_min, g.gamma_max, g.gamma_fix) == (0.2, 0.6, 0.6)
        assert gamma_from_sigma(wide.sigma_max, g) == pytest.approx(0.2)
    assert gamma_from_sigma(wide.sigma_low, GammaConfig.from_stats(wide, "global_linear")) == pytest.approx(0.6)
    assert GammaConfig.from_stats(wide, "conditional_linear", gamma_fix=0.4).gamma_fix == 0.4
    with pytest.raises(ConfigError, match="version"):
        SigmaStats.from_json(stats.to_json().replace('"version": 1', '"version": 9'))
    with pytest.raises(ConfigError):
        SigmaStats.from_json("{oops")
    with pytest.raises(ConfigError, match="at least 8"):
        calibrate([1.0, 2.0])


def test_linear_dispersion_wraps_angles_given_in_0_2pi():
    # 350 deg is -10 deg: the pair (-10, +10) has population std 10 deg, not ~170 deg.
    assert angular_dispersion([D(350), D(10)]) == pytest.approx(D(10))
    assert angular_dispersion([D(350), D(10)]) == pytest.approx(angular_dispersion([D(-10), D(10)]))


def test_circular_dispersion_is_sqrt_minus_two_ln_r_at_large_spread():
    # (-60, +60) deg: R = cos 60 = 0.5, sigma = sqrt(-2 ln 0.5) = sqrt(2 ln 2) = 1.17741
    # (the angular deviation sqrt(2 (1 - R)) would give 1.0).
    assert angular_dispersion([D(-60), D(60)], "circular") == pytest.approx(math.sqrt(2 * math.log(2)))


def test_global_linear_clips_to_gamma_max_not_gamma_fix():
    # Eq. 2 clips to [gamma_min, gamma_max]; gamma_fix (used by the other strategies) plays no part.
    g = GammaConfig(strategy="global_linear", gamma_fix=0.3)
    assert gamma_from_sigma(1.0, g) == pytest.approx(0.5)  # 0.86 - 0.23 = 0.63 -> 0.5
    assert gamma_from_sigma(2.0, g) == pytest.approx(0.40)  # 0.86 - 0.46


def test_sigmoid_default_steepness_value_by_hand():
    # k = 12, x = 0.25: s(v) = 1 / (1 + e^{-12 (v - 0.5)}); s(0.25) = 1/(1+e^3) = 0.0474259,
    # s(0) = 1/(1+e^6) = 0.0024726, s(1) = 0.9975274 -> shape 0.0451766 -> gamma 0.5 - 0.25 * 0.0451766.
    c = GammaConfig(strategy="sigmoid", sigma_med=1.0, sigma_max=2.0)
    assert gamma_from_sigma(1.25, c) == pytest.approx(0.4887058, abs=1e-6)


def test_exponential_default_k_value_by_hand():
    # k = 4, x = 0.5: (e^2 - 1) / (e^4 - 1) = 1 / (e^2 + 1) = 0.1192029 -> gamma 0.5 - 0.25 * 0.1192029.
    c = GammaConfig(strategy="exponential", sigma_med=1.0, sigma_max=2.0)
    assert gamma_from_sigma(1.5, c) == pytest.approx(0.4701993, abs=1e-6)


def test_random_still_draws_when_sigma_is_nan():
    # Module doc: with fewer than two candidates every mapping returns gamma_fix except "random".
    c = GammaConfig(strategy="random")
    rng = np.random.default_rng(0)
    draws = [gamma_from_sigma(math.nan, c, rng) for _ in range(50)]
    assert 0.25 <= min(draws) and max(draws) <= 0.5 and np.std(draws) > 0.03


def test_calibrate_defaults_and_slope_on_0_to_100():
    # sigmas 0, 1, ..., 100: quantiles are exact: median 50, q0.99 = 99, q0.05 = 5.
    # beta = (0.5 - 0.25) / (99 - 5), alpha = 0.5 + 5 beta; at the median gamma = 0.5 - 45 beta = 0.380319.
    stats = calibrate(np.arange(101.0))
    assert (stats.sigma_med, stats.sigma_max, stats.sigma_low) == (50.0, 99.0, 5.0)
    assert stats.beta == pytest.approx(0.25 / 94) and stats.alpha == pytest.approx(0.5 + 5 * 0.25 / 94)
    g = GammaConfig.from_stats(stats, "global_linear")
    assert gamma_from_sigma(50.0, g) == pytest.approx(0.5 - 45 * 0.25 / 94)

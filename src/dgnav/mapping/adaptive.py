"""Scene-aware adaptive merge threshold: angular dispersion sigma_t -> threshold gamma_t.

Paper eq. (1): with N_c candidate waypoints at relative angles theta_i (counter-clockwise from
the agent's heading, wrapped to (-pi, pi]), sigma_t is their population standard deviation

    sigma_t = sqrt(1/N_c * sum_i (theta_i - mean(theta))^2).

``mode="circular"`` uses the circular standard deviation sqrt(-2 ln R), R the mean resultant
length, which does not jump at +-pi. ``mode="reference"`` reproduces the reference code's
np.std of angles in [0, 2 pi): two candidates at +5 and -5 deg then look maximally dispersed
(the flaw docs/design.md 2.3 asks us to expose, not hide). Fewer than two candidates: NaN, and
every mapping returns gamma_fix except "random", which still draws from U[gamma_min, gamma_max].

Mappings (docs/design.md 2.3, paper eqs. 2-3), gamma in metres:

* fixed:              gamma = gamma_fix (ETPNav: 0.5 m)
* global_linear:      gamma = clip(alpha - beta * sigma, gamma_min, gamma_max)          (eq. 2)
* conditional_linear: gamma_fix if sigma <= sigma_med, else
                      gamma_fix - x * (gamma_fix - gamma_min), x = (sigma - sigma_med) /
                      (sigma_max - sigma_med), clipped to [gamma_min, gamma_fix]        (eq. 3)
* sigmoid:            as conditional_linear with x replaced by a logistic curve of
                      steepness k (12) rescaled to pass through (0, 0) and (1, 1)
* exponential:        as conditional_linear with x replaced by (e^{k x} - 1) / (e^k - 1), k = 4
* random:             gamma ~ U[gamma_min, gamma_max] each step (needs ``rng``)
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass

import numpy as np

from dgnav.errors import ConfigError

STRATEGIES = ("fixed", "global_linear", "conditional_linear", "sigmoid", "exponential", "random")
DISPERSION_MODES = ("linear", "circular", "reference")
STATS_VERSION = 1


def angular_dispersion(angles_rad, mode: str = "linear") -> float:
    """Dispersion sigma_t of candidate angles relative to the heading (radians); NaN if < 2."""
    if mode not in DISPERSION_MODES:
        raise ConfigError(f"angular_dispersion mode must be one of {DISPERSION_MODES}, got {mode!r}")
    a = np.asarray(angles_rad, float).ravel()
    if a.size < 2:
        return math.nan
    if mode == "linear":
        return float(np.std(np.pi - np.mod(np.pi - a, 2 * np.pi)))  # wrapped to (-pi, pi]
    if mode == "reference":
        return float(np.std(np.mod(a, 2 * np.pi)))
    r = float(np.hypot(np.mean(np.cos(a)), np.mean(np.sin(a))))
    return float(math.sqrt(-2.0 * math.log(max(r, 1e-12))))


@dataclass(frozen=True)
class GammaConfig:
    """How sigma_t becomes the merge threshold gamma_t (metres); see the module docstring."""

    strategy: str = "fixed"
    gamma_fix: float = 0.5
    gamma_min: float = 0.25
    gamma_max: float = 0.5
    sigma_med: float = 1.57
    sigma_max: float = 2.65
    alpha: float = 0.86
    beta: float = 0.23
    sigmoid_steepness: float = 12.0
    exponential_k: float = 4.0
    dispersion_mode: str = "linear"

    def __post_init__(self):
        if self.strategy not in STRATEGIES:
            raise ConfigError(f"GammaConfig.strategy must be one of {STRATEGIES}, got {self.strategy!r}")
        if self.dispersion_mode not in DISPERSION_MODES:
            raise ConfigError(f"GammaConfig.dispersion_mode must be one of {DISPERSION_MODES}")
        if not 0 < self.gamma_min <= self.gamma_max:
            raise ConfigError(f"GammaConfig needs 0 < gamma_min <= gamma_max, got {self.gamma_min}, {self.gamma_max}")
        if not self.gamma_min <= self.gamma_fix <= self.gamma_max:
            raise ConfigError(f"GammaConfig needs gamma_min <= gamma_fix <= gamma_max, got gamma_fix {self.gamma_fix}")
        if self.strategy in ("conditional_linear", "sigmoid", "exponential") and not self.sigma_med < self.sigma_max:
            raise ConfigError(f"GammaConfig needs sigma_med < sigma_max, got {self.sigma_med}, {self.sigma_max}")
        if self.beta < 0:
            raise ConfigError(f"GammaConfig.beta must be >= 0 (gamma falls as sigma rises), got {self.beta}")
        if self.sigmoid_steepness <= 0 or self.exponential_k <= 0:
            raise ConfigError("GammaConfig.sigmoid_steepness and exponential_k must be positive")

    @classmethod
    def from_stats(cls, stats: SigmaStats, strategy: str, **overrides) -> GammaConfig:
        """A config whose sigma_med, sigma_max, alpha, beta and gamma range come from a calibration
        (gamma_fix, the low-dispersion threshold, is the range's top); ``overrides`` win."""
        calibrated = dict(sigma_med=stats.sigma_med, sigma_max=stats.sigma_max, alpha=stats.alpha, beta=stats.beta,
                          gamma_min=stats.gamma_min, gamma_max=stats.gamma_max, gamma_fix=stats.gamma_max,
                          dispersion_mode=stats.dispersion_mode)
        return cls(strategy=strategy, **(calibrated | overrides))


def _shape(x: float, config: GammaConfig) -> float:
    """Fraction in [0, 1] of the way from gamma_fix to gamma_min, for x in [0, 1]."""
    if config.strategy == "sigmoid":
        k = config.sigmoid_steepness

        def s(v):
            return 1.0 / (1.0 + math.exp(-k * (v - 0.5)))

        return (s(x) - s(0.0)) / (s(1.0) - s(0.0))
    if config.strategy == "exponential":
        k = config.exponential_k
        return (math.exp(k * x) - 1.0) / (math.exp(k) - 1.0)
    return x


def gamma_from_sigma(sigma: float, config: GammaConfig, rng: np.random.Generator | None = None) -> float:
    """The merge threshold gamma_t (m) for dispersion ``sigma`` under ``config``."""
    c = config
    if c.strategy == "random":
        if rng is None:
            raise ConfigError("gamma_from_sigma: the 'random' strategy needs an rng")
        return float(rng.uniform(c.gamma_min, c.gamma_max))
    if c.strategy == "fixed" or sigma is None or not math.isfinite(sigma):
        return c.gamma_fix
    if c.strategy == "global_linear":
        return float(np.clip(c.alpha - c.beta * sigma, c.gamma_min, c.gamma_max))
    if sigma <= c.sigma_med:
        return c.gamma_fix
    x = min((sigma - c.sigma_med) / (c.sigma_max - c.sigma_med), 1.0)
    return float(np.clip(c.gamma_fix - _shape(x, c) * (c.gamma_fix - c.gamma_min), c.gamma_min, c.gamma_fix))


@dataclass(frozen=True)
class SigmaStats:
    """Calibration of sigma_t on the baseline's val_seen rollouts (saved as versioned JSON).

    sigma_med is the median; sigma_max the ``max_quantile`` quantile (not the maximum, so one
    outlier cannot set it); alpha / beta map [sigma at ``low_quantile``, sigma_max] linearly onto
    [gamma_max, gamma_min] for the global linear strategy. mean / std are the Gaussian fit and
    ``normality_p`` the p-value of D'Agostino-Pearson's normality test (Fig. 3).
    """

    n: int
    mean: float
    std: float
    sigma_med: float
    sigma_max: float
    sigma_low: float
    max_quantile: float
    low_quantile: float
    alpha: float
    beta: float
    gamma_min: float
    gamma_max: float
    normality_p: float
    dispersion_mode: str = "linear"
    version: int = STATS_VERSION

    def to_json(self) -> str:
        return json.dumps(asdict(self), sort_keys=True, indent=1)

    @classmethod
    def from_json(cls, text: str) -> SigmaStats:
        try:
            data = json.loads(text)
            if data.get("version") != STATS_VERSION:
                raise ConfigError(f"SigmaStats version {data.get('version')!r}, expected {STATS_VERSION}")
            return cls(**data)
        except ConfigError:
            raise
        except (ValueError, TypeError, AttributeError) as exc:
            raise ConfigError(f"invalid SigmaStats JSON: {exc}") from exc


def calibrate(sigmas, max_quantile: float = 0.99, low_quantile: float = 0.05, gamma_min: float = 0.25,
              gamma_max: float = 0.5, dispersion_mode: str = "linear") -> SigmaStats:
    """Fit :class:`SigmaStats` to dispersions collected at every step (NaNs are ignored)."""
    from scipy import stats as st

    s = np.asarray(sigmas, float)
    s = s[np.isfinite(s)]
    if s.size < 8:
        raise ConfigError(f"calibrate needs at least 8 finite sigma values, got {s.size}")
    if not 0 < low_quantile < 0.5 < max_quantile <= 1:
        raise ConfigError("calibrate needs 0 < low_quantile < 0.5 < max_quantile <= 1")
    med, top, low = (float(np.quantile(s, q)) for q in (0.5, max_quantile, low_quantile))
    if not top > med:
        raise ConfigError(f"calibrate: sigma values too concentrated (median {med}, q{max_quantile} {top})")
    beta = (gamma_max - gamma_min) / (top - low) if top > low else 0.0
    alpha = gamma_max + beta * low
    p = float(st.normaltest(s).pvalue) if s.size >= 20 else math.nan
    return SigmaStats(int(s.size), float(s.mean()), float(s.std()), med, top, low, max_quantile, low_quantile,
                      float(alpha), float(beta), gamma_min, gamma_max, p, dispersion_mode)




def table_iii_configs(stats: SigmaStats) -> dict[str, GammaConfig]:
    """Table III's rows (mapping strategy x function), calibrated by ``stats``."""
    return {name: GammaConfig.from_stats(stats, strategy) for name, strategy in (
        ("global linear", "global_linear"), ("conditional linear", "conditional_linear"),
        ("conditional sigmoid", "sigmoid"), ("conditional exponential", "exponential"))}


def table_iv_configs(stats: SigmaStats) -> dict[str, GammaConfig]:
    """Table IV's rows: fixed 0.25 / 0.40 / 0.50, random U[gamma_min, gamma_max], and the dynamic
    (conditional linear) threshold calibrated by ``stats``."""
    return {
        "fixed 0.25": GammaConfig(gamma_fix=0.25),
        "fixed 0.40": GammaConfig(gamma_fix=0.40),
        "fixed 0.50": GammaConfig(gamma_fix=0.50),
        "random": GammaConfig(strategy="random"),
        "dynamic": GammaConfig.from_stats(stats, "conditional_linear"),
    }

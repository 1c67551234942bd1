"""Figures of the adaptive threshold: the sigma_t distribution (paper Fig. 3), the mapping
shapes gamma(sigma) (Fig. 7) and gamma_t histograms (Figs. 5 and 6). Read saved values only."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from dgnav.mapping.adaptive import GammaConfig, SigmaStats, gamma_from_sigma


def draw_sigma_histogram(sigmas, stats: SigmaStats, title: str = "sigma_t on val_seen") -> Figure:
    """Histogram of sigma_t with the Gaussian fit, sigma_med and sigma_max."""
    s = np.asarray(sigmas, float)
    s = s[np.isfinite(s)]
    fig = Figure(figsize=(6, 3.6))
    ax = fig.subplots()
    ax.hist(s, bins=40, density=True, color="#8fb3d9", edgecolor="white", label=f"sigma_t ({len(s)} steps)")
    x = np.linspace(s.min(), s.max(), 200)
    pdf = np.exp(-0.5 * ((x - stats.mean) / stats.std) ** 2) / (stats.std * np.sqrt(2 * np.pi))
    ax.plot(x, pdf, color="#c0392b", label=f"Gaussian fit (mean {stats.mean:.2f}, std {stats.std:.2f})")
    ax.axvline(stats.sigma_med, color="black", linestyle="--", label=f"sigma_med {stats.sigma_med:.2f}")
    ax.axvline(stats.sigma_max, color="grey", linestyle=":",
               label=f"sigma_max (q{stats.max_quantile:g}) {stats.sigma_max:.2f}")
    ax.set_xlabel(f"sigma_t (rad, {stats.dispersion_mode} dispersion)")
    ax.set_ylabel("density")
    ax.set_title(f"{title}; normality test p = {stats.normality_p:.2g}", fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def draw_gamma_mappings(stats: SigmaStats, strategies=("global_linear", "conditional_linear", "sigmoid",
                                                       "exponential")) -> Figure:
    """gamma(sigma) for each strategy with the calibrated end points."""
    fig = Figure(figsize=(6, 3.6))
    ax = fig.subplots()
    x = np.linspace(0, max(stats.sigma_max * 1.15, 0.1), 300)
    for name in strategies:
        cfg = GammaConfig.from_stats(stats, name)
        ax.plot(x, [gamma_from_sigma(v, cfg) for v in x], label=name)
    ax.axvline(stats.sigma_med, color="black", linestyle="--", linewidth=0.8,
               label=f"sigma_med = {stats.sigma_med:.2f}")
    ax.axvline(stats.sigma_max, color="grey", linestyle=":", linewidth=0.8,
               label=f"sigma_max = {stats.sigma_max:.2f}")
    ax.set_xlabel("sigma_t (rad)")
    ax.set_ylabel("gamma_t (m)")
    ax.set_title("Fig. 7: merge threshold mappings gamma(sigma), calibrated on val_seen", fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def draw_gamma_histograms(gammas_by_strategy: dict[str, list[float]], exclude=(), title: str = "") -> Figure:
    """Distribution of gamma_t over all steps, one histogram per strategy. ``exclude``: values
    left out (Fig. 5 leaves out the bounds 0.25 and 0.5, where most steps sit)."""
    fig = Figure(figsize=(6, 3.6))
    ax = fig.subplots()
    bins = np.linspace(0.24, 0.51, 28)
    for name, g in gammas_by_strategy.items():
        g = np.asarray(g, float)
        kept = g[~np.isclose(g[:, None], np.asarray(exclude, float)[None, :]).any(1)] if len(exclude) else g
        ax.hist(kept, bins=bins, histtype="step", linewidth=1.5,
                label=f"{name} ({len(kept)} of {len(g)} steps)")
    ax.set_xlabel("gamma_t (m)")
    ax.set_ylabel("steps")
    if exclude:
        title = (title + " " if title else "") + f"(excluding gamma = {', '.join(f'{v:g}' for v in exclude)})"
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    return fig

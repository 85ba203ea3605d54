"""Figures of case batches: peak-load histograms, load against case parameters, elasticity
heat maps. (The worst case's time history reuses `plots.landing_figure`.)"""

from __future__ import annotations

import numpy as np

from .plots import pyplot as _plt


def peak_load_histograms(peak_force_lb, gear_names, title: str = "", bins: int = 40):
    """One histogram of peak gear load (1000 lbf) per gear, with p50/p95/p99 marked."""
    plt = _plt()
    f = np.asarray(peak_force_lb, float) / 1000.0
    n_g = len(gear_names)
    fig, axes = plt.subplots(1, n_g, figsize=(3.6 * n_g, 3.4), squeeze=False)
    for i, (ax, name) in enumerate(zip(axes[0], gear_names)):
        ax.hist(f[:, i], bins=bins, color="C0", alpha=0.8)
        for q, ls in ((50, ":"), (95, "--"), (99, "-")):
            v = np.percentile(f[:, i], q)
            ax.axvline(v, color="k", ls=ls, lw=0.9, label=f"p{q} = {v:.0f}")
        ax.set_xlabel(f"{name} peak load (1000 lbf)")
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("cases")
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def load_vs_parameters(columns: dict, peak_force_lb, gear_names, names, title: str = ""):
    """Scatter of each gear's peak load against each case parameter in `names`."""
    plt = _plt()
    f = np.asarray(peak_force_lb, float) / 1000.0
    fig, axes = plt.subplots(1, len(names), figsize=(3.6 * len(names), 3.4), squeeze=False)
    for ax, name in zip(axes[0], names):
        x = np.asarray(columns[name], float)
        for i, g in enumerate(gear_names):
            ax.scatter(x, f[:, i], s=4, alpha=0.5, label=g, color=f"C{i}")
        ax.set_xlabel(name)
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("peak gear load (1000 lbf)")
    axes[0][0].legend(fontsize=7, markerscale=3)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def elasticity_heatmap(elasticity, gear_names, parameter_names, title: str = ""):
    """Heat map of (G, P) elasticities d ln F_i / d ln p_j with the numbers written in."""
    plt = _plt()
    e = np.asarray(elasticity, float)
    lim = max(float(np.nanmax(np.abs(e))) if np.isfinite(e).any() else 1.0, 1e-3)
    fig, ax = plt.subplots(figsize=(1.0 + 0.85 * len(parameter_names), 1.6 + 0.5 * len(gear_names)))
    im = ax.imshow(e, cmap="RdBu_r", vmin=-lim, vmax=lim, aspect="auto")
    ax.set_xticks(range(len(parameter_names)))
    ax.set_xticklabels(
        [
            p.replace("_lb_ft", "")
            .replace("_lb_s_ft", "")
            .replace("_slug_ft2", "")
            .replace("_lb", "")
            for p in parameter_names
        ],
        rotation=45,
        ha="right",
        fontsize=8,
    )
    ax.set_yticks(range(len(gear_names)))
    ax.set_yticklabels(gear_names, fontsize=8)
    for i in range(e.shape[0]):
        for j in range(e.shape[1]):
            txt = "—" if not np.isfinite(e[i, j]) else f"{e[i, j]:.2f}"
            ax.text(j, i, txt, ha="center", va="center", fontsize=7)
    fig.colorbar(im, ax=ax, label="d ln F_peak / d ln p")
    if title:
        ax.set_title(title, fontsize=9)
    fig.tight_layout()
    return fig

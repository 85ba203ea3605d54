"""Figures of case batches: peak-load histograms, load against case parameters, elasticity
heat maps. (The worst case's time history reuses `plots.landing_figure`.)"""

from __future__ import annotations

import numpy as np

from .plots import pyplot as _plt

AXIS_NAMES = {
    "sink_rate_ft_s": "sink rate (ft/s)",
    "relative_sink_ft_s": "relative sink speed, sink − deck velocity (ft/s)",
    "deck_velocity_down_ft_s": "deck vertical velocity at contact (ft/s, down +)",
    "pitch_deg": "pitch at touchdown (deg, nose-up +)",
    "roll_deg": "roll at touchdown (deg, right-wing-down +)",
    "pitch_rate_deg_s": "pitch rate at touchdown (deg/s, nose-up +)",
    "roll_rate_deg_s": "roll rate at touchdown (deg/s, right-wing-down +)",
    "gap_ft": "height of the lowest gear above the deck (ft)",
    "time_offset_s": "touchdown time in the ship's motion (s)",
    "touchdown_aft_ft": "touchdown spot aft of the motion centre (ft)",
    "touchdown_starboard_ft": "touchdown spot to starboard (ft)",
    "hs_ft": "significant wave height H_s (ft)",
    "modal_period_s": "modal wave period T_p (s)",
    "heading_deg": "ship heading to the waves (deg)",
    "ship_speed_kn": "ship speed (kn)",
}
"""Axis names of a sweep's case columns (cases.csv's names) in words, with their units."""

_UNITS = (
    ("_lb_s_ft", "lbf s/ft"),
    ("_slug_ft2", "slug ft²"),
    ("_ft_s", "ft/s"),
    ("_deg_s", "deg/s"),
    ("_lb_ft", "lbf/ft"),
    ("_deg", "deg"),
    ("_ft", "ft"),
    ("_lb", "lbf"),
    ("_s", "s"),
)


def axis_name(column: str) -> str:
    """A case column or design parameter in words: `AXIS_NAMES`, else its name with the unit
    suffix as a unit (`stiffness.nose_lb_ft` -> `stiffness, nose (lbf/ft)`)."""
    if column in AXIS_NAMES:
        return AXIS_NAMES[column]
    for suffix, unit in _UNITS:
        if column.endswith(suffix):
            return f"{_words(column[: -len(suffix)])} ({unit})"
    return _words(column)


def parameter_label(name: str) -> str:
    """A design parameter without its unit (elasticities have none): `stiffness_lb_ft.nose` ->
    `stiffness, nose`; `iyy_slug_ft2` -> `I_yy`."""
    base, _, gear = name.partition(".")
    for suffix, _unit in _UNITS:
        if base.endswith(suffix):
            base = base[: -len(suffix)]
            break
    inertia = {"ixx": "I_xx", "iyy": "I_yy", "izz": "I_zz", "ixz": "I_xz"}
    base = inertia.get(base) or _words(base)
    return base + (f", {_words(gear)}" if gear else "")


def _words(name: str) -> str:
    return name.replace(".", ", ").replace("_", " ")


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
        ax.set_xlabel(axis_name(name), fontsize=8)
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("peak gear load (1000 lbf)")
    axes[0][0].legend(fontsize=7, markerscale=3)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def _cases_label(n) -> str:
    """`n` (the cases behind each of a gear's means) in words: one number, or its range."""
    n = np.atleast_1d(np.asarray(n, int))
    lo, hi = int(n.min()), int(n.max())
    return f"{lo} cases" if lo == hi else f"{lo}–{hi} cases"


def elasticity_heatmap(elasticity, gear_names, parameter_names, title: str = "", counts=None):
    """Heat map of (G, P) elasticities d ln F_i / d ln p_j with the numbers written in, one row
    per gear, each with its own symmetric colour scale (a nose's elasticity ten times the
    mains' would otherwise wash out every main-gear cell). `counts` ((G,) or (G, P)): how many
    cases each mean is over (a gear that never touches in a case has no elasticity there),
    written under each gear's name."""
    plt = _plt()
    e = np.asarray(elasticity, float)
    n_g, n_p = e.shape
    if counts is not None:
        counts = np.broadcast_to(np.asarray(counts, int).reshape(n_g, -1), (n_g, n_p))
    fig, axes = plt.subplots(
        n_g, 1, figsize=(2.2 + 0.95 * n_p, 1.3 + 0.75 * n_g), squeeze=False, sharex=True
    )
    for i, (ax, gear) in enumerate(zip(axes[:, 0], gear_names)):
        row = e[i : i + 1]
        finite = np.isfinite(row)
        lim = max(float(np.max(np.abs(row[finite]))) if finite.any() else 1.0, 1e-3)
        im = ax.imshow(row, cmap="RdBu_r", vmin=-lim, vmax=lim, aspect="auto")
        ax.set_yticks([0])
        label = gear if counts is None else f"{gear}\n{_cases_label(counts[i])}"
        ax.set_yticklabels([label], fontsize=8)
        for j in range(n_p):
            v = row[0, j]
            txt = "—" if not np.isfinite(v) else f"{v:.2f}"
            txt = "0.00" if txt == "-0.00" else txt  # a sign the rounding left no digit for
            dark = np.isfinite(v) and abs(v) > 0.6 * lim
            ax.text(j, 0, txt, ha="center", va="center", fontsize=7, color="w" if dark else "k")
        cb = fig.colorbar(im, ax=ax, pad=0.01, aspect=6)
        cb.ax.tick_params(labelsize=6)
    last = axes[-1, 0]
    last.set_xticks(range(n_p))
    last.set_xticklabels(
        [parameter_label(p) for p in parameter_names], rotation=40, ha="right", fontsize=7
    )
    fig.supylabel("gear (colour scale per gear)", fontsize=8)
    fig.suptitle(
        (title + "\n" if title else "") + "elasticity d ln F_peak / d ln p (dimensionless)",
        fontsize=9,
    )
    fig.tight_layout()
    return fig

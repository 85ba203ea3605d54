"""Figures of an optimisation run: convergence, peak-load distributions, worst-case histories."""

from __future__ import annotations

import numpy as np

from landing_jax.io.plots import pyplot as _plt


def convergence_figure(
    history: list[dict],
    constraint_tol: float,
    best_step: int,
    kkt_tol=None,
    multiplier_steps=None,
    title: str = "",
    round_cases=None,
):
    """Per step: the objective (smooth and exact); on log axes the KKT residual, feasibility
    and worst violation against their tolerances, and the step size (the line search's or the
    rate) with the penalty mu and the largest multiplier. Zeros on the log axes (a point that
    meets every constraint, multipliers at 0, the start's and an L-BFGS multiplier update's
    step size) are left out: gaps in the lines. The multiplier updates (`multiplier_steps`,
    default the rows' `multiplier_update`; see `_history.multiplier_update_steps`) are marked by
    an x on the penalty's line. With the outer loop's rounds (a `round` in the rows), each
    round's first step carries a dash-dotted vertical line on every panel, odd rounds a light
    band, and the top panel a label "round k, n cases" (`round_cases[k]`, the round's training
    cases; "round k" without them)."""
    plt = _plt()
    steps = np.arange(len(history))
    col = lambda k: np.asarray([r[k] for r in history], float)
    fig, ax = plt.subplots(3, 1, figsize=(7, 8.5), sharex=True)
    ax[0].plot(steps, col("objective"), label="smooth objective J")
    ax[0].plot(steps, col("exact_objective"), label="exact (hard max)")
    ax[0].set_ylabel("peak load / reference")
    pos = lambda x: np.where(x > 0, x, np.nan)
    ax[1].plot(steps, pos(col("kkt_residual")), label="KKT residual (projected gradient)")
    ax[1].plot(steps, pos(col("feasibility")), label="feasibility max|max(g, -λ/μ)|")
    ax[1].plot(steps, pos(col("worst_violation")), ls=":", label="worst violation max(0, g)")
    if kkt_tol is not None:
        ax[1].axhline(kkt_tol, color="C0", lw=0.8, ls="--", label=f"kkt_tol {kkt_tol:g}")
    ax[1].axhline(
        constraint_tol, color="C1", lw=0.8, ls="--", label=f"constraint_tol {constraint_tol:g}"
    )
    ax[1].set_yscale("log")
    ax[1].set_ylabel("residual (relative; 0 not drawn)")
    ax[2].plot(
        steps, pos(col("step_size")), ".-", ms=3, label="step size (L-BFGS line search) or rate"
    )
    ax[2].plot(steps, col("penalty"), label="penalty μ")
    if "multiplier_max" in history[0]:
        ax[2].plot(steps, pos(col("multiplier_max")), color="C2", label="largest multiplier λ")
    if multiplier_steps is None:
        flags = [r.get("multiplier_update", 0) for r in history]
        multiplier_steps = steps[np.asarray(flags, bool)]
    outer = np.asarray(multiplier_steps, int)
    ax[2].plot(
        outer,
        col("penalty")[outer],
        "x",
        color="C1",
        label=f"multiplier update ({outer.size})",
    )
    ax[2].set_yscale("log")
    ax[2].set_ylabel("step size, μ, λ (0 not drawn)")
    ax[2].set_xlabel("step")
    _mark_rounds(ax, round_starts(history), len(history), round_cases)
    for a in ax:
        a.axvline(best_step, color="0.5", ls="--", lw=0.8, label=f"selected (step {best_step})")
        a.grid(alpha=0.3)
        a.legend(fontsize=7, framealpha=0.6)  # the lines show through where it covers them
    if title:
        fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    return fig


def round_starts(history: list[dict]) -> list[tuple[int, int]]:
    """(round, its first step) for each outer round in the rows' `round`, in order; [] for a
    history without rounds."""
    if not history or "round" not in history[0]:
        return []
    rounds = [int(r["round"]) for r in history]
    return [(k, i) for i, k in enumerate(rounds) if i == 0 or k != rounds[i - 1]]


def _mark_rounds(ax, starts, n_steps: int, round_cases) -> None:
    """The round marks of `convergence_figure`: a line at each round's first step (gid
    "round k"), a band over each odd round, the labels on the top panel."""
    from matplotlib.transforms import blended_transform_factory

    ends = [s for _, s in starts[1:]] + [n_steps - 1]
    for a in ax:
        for j, ((k, s), e) in enumerate(zip(starts, ends)):
            label = f"outer round starts ({len(starts)} rounds)" if j == 0 and a is ax[0] else None
            line = a.axvline(s, color="0.25", ls="-.", lw=0.9, label=label or f"_round {k}")
            line.set_gid(f"round {k}")
            if k % 2:
                a.axvspan(s, e, color="0.5", alpha=0.08, lw=0)
    top = blended_transform_factory(ax[0].transData, ax[0].transAxes)
    for k, s in starts:
        n = None if round_cases is None or k >= len(round_cases) else round_cases[k]
        words = f"round {k}" if n is None else f"round {k}, {n} cases"
        ax[0].text(s, 0.98, f" {words}", transform=top, fontsize=7, va="top", gid=f"round {k}")


def distribution_figure(
    names, before: np.ndarray, after: np.ndarray, title: str, labels=("baseline", "optimised")
):
    """Histograms of per-case peak load per gear (N, G), before and after, each one's maximum
    a solid line."""
    plt = _plt()
    g = len(names)
    fig, ax = plt.subplots(1, g, figsize=(3.6 * g, 3.4), squeeze=False)
    for i, n in enumerate(names):
        a = ax[0, i]
        lo = min(before[:, i].min(), after[:, i].min()) / 1000
        hi = max(before[:, i].max(), after[:, i].max()) / 1000
        bins = np.linspace(lo, hi, 31)
        a.hist(before[:, i] / 1000, bins, alpha=0.55, label=labels[0])
        a.hist(after[:, i] / 1000, bins, alpha=0.55, label=labels[1])
        a.axvline(before[:, i].max() / 1000, color="C0", lw=1, label=f"{labels[0]} max")
        a.axvline(after[:, i].max() / 1000, color="C1", lw=1, label=f"{labels[1]} max")
        a.set_title(n, fontsize=9)
        a.set_xlabel("peak load (1000 lbf)")
        a.grid(alpha=0.3)
    ax[0, 0].set_ylabel("cases")
    ax[0, 0].legend(fontsize=8)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def worst_case_figure(names, panels):
    """`panels`: list of (title, t (n,), force_before (n, G), force_after (n, G)); the time axis
    ends a little after the last instant any gear pushes."""
    plt = _plt()
    fig, ax = plt.subplots(1, len(panels), figsize=(6 * len(panels), 3.8), squeeze=False)
    for a, (title, t, fb, fa) in zip(ax[0], panels):
        t = np.asarray(t)
        for i, n in enumerate(names):
            a.plot(t, fb[:, i] / 1000, color=f"C{i}", ls="--", lw=1, label=f"{n} baseline")
            a.plot(t, fa[:, i] / 1000, color=f"C{i}", lw=1.5, label=f"{n} optimised")
        pushing = np.flatnonzero(np.any((np.asarray(fb) > 0) | (np.asarray(fa) > 0), axis=1))
        if pushing.size and pushing[-1] < t.size - 1:
            a.set_xlim(t[0], min(t[-1], 1.25 * t[pushing[-1]] + 0.02 * (t[-1] - t[0])))
        a.set_title(title, fontsize=9)
        a.set_xlabel("time from touchdown (s)")
        a.set_ylabel("deck reaction on the gear (1000 lbf)")
        a.grid(alpha=0.3)
        a.legend(fontsize=7)
    fig.tight_layout()
    return fig

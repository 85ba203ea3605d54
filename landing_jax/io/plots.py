"""Figures like the paper's (Kolar 2003, Figs. 2-12): displacements, rates and gear loads."""

from __future__ import annotations

import numpy as np


def pyplot():
    """`matplotlib.pyplot`, imported when a figure is drawn. The backend is the caller's: the
    command line (`landing_jax.io.cli.main`) picks Agg; a notebook keeps its own."""
    import matplotlib.pyplot as plt

    return plt


def landing_figure(traj, title: str = ""):
    """Three panels against time: (z in, theta deg, phi deg), their rates, and gear loads,
    with contact changes marked."""
    plt = pyplot()
    t = np.asarray(traj.time_s)
    q, qd = np.asarray(traj.q), np.asarray(traj.q_dot)
    force = np.asarray(traj.force_lb)
    fig, ax = plt.subplots(3, 1, figsize=(7.5, 8.5), sharex=True)
    ax[0].plot(t, q[:, 0] * 12, label="heave z (in, down)")
    ax[0].plot(t, np.degrees(q[:, 1]), label="pitch θ (deg, nose-up)")
    ax[0].plot(t, np.degrees(q[:, 2]), label="roll φ (deg, right-wing-down)")
    ax[1].plot(t, qd[:, 0] * 12, label="ż (in/s)")
    ax[1].plot(t, np.degrees(qd[:, 1]), label="θ̇ (deg/s)")
    ax[1].plot(t, np.degrees(qd[:, 2]), label="φ̇ (deg/s)")
    for i, name in enumerate(traj.gear_names):
        ax[2].plot(t, force[:, i] / 1000, label=name)
    ax[2].set_ylabel("gear load (1000 lbf)")
    ax[2].set_xlabel("time from touchdown (s)")
    changes = np.asarray(traj.contact_change_s)
    changes = changes[np.isfinite(changes)]
    first = np.asarray(traj.loads.first_contact_s)
    marks = changes if changes.size else first[np.isfinite(first)]
    for a in ax:
        for tc in marks:
            a.axvline(tc, color="0.6", lw=0.8, ls="--")
        a.grid(alpha=0.3)
        a.legend(fontsize=8, loc="best")
    ax[0].set_ylabel("displacement")
    ax[1].set_ylabel("rate")
    if title:
        ax[0].set_title(title)
    fig.tight_layout()
    return fig

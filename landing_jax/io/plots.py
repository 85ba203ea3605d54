"""Figures of one landing: the panels a loads engineer reports (`landing-jax simulate`'s
landing.png and every sweep's worst_case.png).

Units, one per axis: force in 1000 lbf, stroke and deck displacement in inches, stroke rate in
ft/s, heave in inches, attitude in degrees, n_z dimensionless. Signs as docs/conventions.md:
heave and deck displacement positive DOWN, pitch nose-up, roll right-wing-down, stroke positive
in compression.
"""

from __future__ import annotations

import numpy as np

PANELS = (
    "gear force",
    "load-stroke loop",
    "stroke",
    "stroke rate",
    "deck under each gear",
    "CG load factor",
    "heave",
    "attitude",
)
"""The titles of `landing_figure`'s panels, in reading order (left to right, top to bottom)."""


def pyplot():
    """`matplotlib.pyplot`, imported when a figure is drawn. The backend is the caller's: the
    command line (`landing_jax.io.cli.main`) picks Agg; a notebook keeps its own."""
    import matplotlib.pyplot as plt

    return plt


def deck_label(deck: dict | None, parameters: dict | None = None) -> str:
    """The deck model in words, from a resolved `[deck]` table (and, for one case of a batch, its
    drawn `parameters`: H_s, modal period, touchdown time)."""
    p = parameters or {}
    d = dict(deck or {})
    d.update({k: v for k, v in p.items() if k in ("hs_ft", "modal_period_s", "sea_state")})
    model = d.get("model", "still")
    if model == "still":
        return "still deck"
    if model == "sinusoidal":
        parts = [
            f"{name} {d[k]:g} {unit}"
            for name, k, unit in (
                ("heave", "heave_amplitude_ft", "ft"),
                ("pitch", "pitch_amplitude_deg", "deg"),
                ("roll", "roll_amplitude_deg", "deg"),
            )
            if d.get(k)
        ]
        parts = [p.replace(" deg", "°") for p in parts]
        return "sinusoidal deck" + (f" ({', '.join(parts)})" if parts else "")
    sea = [f"sea state {d['sea_state']}"] if d.get("sea_state") is not None else []
    if d.get("hs_ft") is not None:
        sea.append(f"H_s {float(d['hs_ft']):.1f} ft")
    if d.get("modal_period_s") is not None:
        sea.append(f"T_p {float(d['modal_period_s']):.1f} s")
    if p.get("time_offset_s") is not None:
        sea.append(f"t₀ {float(p['time_offset_s']):.0f} s")
    return "spectral deck" + (f" ({', '.join(sea)})" if sea else "")


def case_title(touchdown, deck_text: str, deck_velocity_ft_s: float | None = None) -> str:
    """`sink 24.6 ft/s, pitch 3.0°, roll 1.0°; still deck; deck speed at contact +0.00 ft/s
    (+ down)`: the case a figure shows. `deck_velocity_ft_s` is the deck's vertical velocity at
    the touchdown spot at t = 0, positive down (a rising deck is negative)."""
    sink = float(np.asarray(touchdown.sink_rate_ft_s))
    pitch = np.degrees(float(np.asarray(touchdown.pitch_rad)))
    roll = np.degrees(float(np.asarray(touchdown.roll_rad)))
    text = f"sink {sink:.1f} ft/s, pitch {pitch:.1f}°, roll {roll:.1f}°; {deck_text}"
    if deck_velocity_ft_s is not None:
        text += f"; deck vertical speed at contact {deck_velocity_ft_s:+.2f} ft/s (+ down)"
    return text


def _shown_until(t, force, margin=0.25):
    """End of the time axis: the last instant any gear pushes, plus `margin` of it (the whole
    run if a gear still pushes at its end, or none ever does)."""
    pushing = np.flatnonzero(np.any(force > 0, axis=1))
    if pushing.size == 0 or pushing[-1] == t.size - 1:
        return float(t[-1])
    return float(min(t[-1], t[pushing[-1]] * (1 + margin) + (t[-1] - t[0]) * 0.02))


def _contact_marks(traj):
    """[(t, label)]: exact mode's contact changes, each labelled with the gears that touched
    (+) or left (-); smooth mode's first contact of each gear."""
    names = traj.gear_names
    times = np.asarray(traj.contact_change_s, float)
    active = np.asarray(traj.contact_change_active, bool)
    first = np.asarray(traj.loads.first_contact_s, float)
    t0 = float(np.asarray(traj.time_s)[0])
    before = np.isfinite(first) & (first <= t0)  # touching at the start
    marks = [(t0, " ".join(f"+{n}" for n, b in zip(names, before) if b))] if before.any() else []
    for t, act in zip(times, active):
        if not np.isfinite(t):
            continue
        on = [f"+{n}" for n, a, b in zip(names, act, before) if a and not b]
        off = [f"−{n}" for n, a, b in zip(names, act, before) if b and not a]
        marks.append((float(t), " ".join(on + off) or "contact change"))
        before = act
    if np.isfinite(times).any():
        return marks
    by_time: dict[float, list[str]] = {}
    for n, t in zip(names, first):
        if np.isfinite(t):
            by_time.setdefault(float(t), []).append(f"+{n}")
    return [(t, " ".join(v)) for t, v in sorted(by_time.items())]


LANDING_LAYOUT = dict(left=0.08, right=0.975, bottom=0.045, top=0.933, wspace=0.21, hspace=0.34)
"""The landing figure's margins and gaps (fractions of the 11 x 12.5 in figure): what
`tight_layout` chose on still, sinusoidal, sea-state and oleo landings, rounded out. Fixed,
because `tight_layout` lays every tick label out in a draw of its own: 0.3-0.4 s, a sixth of
a `landing-jax simulate` (the axis labels are placed outside the tick labels either way)."""


_LANDING_LABELS = {
    "gear force": "deck reaction on the gear (1000 lbf)",
    "load-stroke loop": "deck reaction on the gear (1000 lbf)",
    "stroke": "stroke (in, compression +; < 0: off the deck)",
    "stroke rate": "stroke rate (ft/s, compression +)",
    "deck under each gear": "deck displacement d_i(t) − d_i(0) (in, down +)",
    "CG load factor": "CG load factor n_z = Σ F / W",
    "heave": "CG heave z (in, down +)",
    "attitude": "attitude (deg)",
}


def landing_axes(ticks: int = 0):
    """`landing_figure`'s empty figure: `(fig, {panel: axes})` with every title, label, grid and
    margin, nothing that depends on the landing. `ticks` > 0 makes that many tick marks on
    every axis now (matplotlib makes them when the figure is first drawn, ~0.15 s), for a
    process that lays the figure out before its data arrive (`figure_process`)."""
    plt = pyplot()
    fig, axes = plt.subplots(4, 2, figsize=(11, 12.5))
    ax = dict(zip(PANELS, axes.flat))
    for name, a in ax.items():
        a.set_title(name, fontsize=9)
        a.set_ylabel(_LANDING_LABELS[name], fontsize=8)
        a.grid(alpha=0.3)
        if name == "load-stroke loop":
            a.set_xlabel("stroke (in, compression +)", fontsize=8)
        else:
            a.set_xlabel("time from touchdown (s)", fontsize=8)
        for axis in (a.xaxis, a.yaxis) if ticks else ():
            axis.get_major_ticks(ticks)
    fig.subplots_adjust(**LANDING_LAYOUT)
    return fig, ax


def landing_figure(traj, title: str = "", deck_ft=None, efficiency=None, axes=None):
    """The landing in eight panels (`PANELS`) against time from touchdown: gear force, the
    load-stroke loop (force against stroke), stroke, stroke rate, the deck under each gear
    (`deck_ft` (n, G), ft, positive down; the panel says so when it is not given), the CG load
    factor n_z = sum F / W, heave, pitch and roll. Contact changes are dashed lines, each named
    in the force panel. `efficiency` (G,) adds each strut's efficiency to the loop's legend.
    `axes`: an empty figure from `landing_axes` to draw into (default: a new one)."""
    t = np.asarray(traj.time_s)
    force = np.asarray(traj.force_lb)
    stroke = np.asarray(traj.stroke_ft)
    rate = np.asarray(traj.stroke_rate_ft_s)
    q = np.asarray(traj.q)
    n_z = np.asarray(traj.load_factor)
    names = traj.gear_names
    t_end = _shown_until(t, force)
    w = t <= t_end
    fig, ax = landing_axes() if axes is None else axes
    for i, name in enumerate(names):
        c = f"C{i}"
        ax["gear force"].plot(t[w], force[w, i] / 1000, color=c, label=name)
        ax["stroke"].plot(t[w], stroke[w, i] * 12, color=c, label=name)
        ax["stroke rate"].plot(t[w], rate[w, i], color=c, label=name)
        on = w & (stroke[:, i] > 0)
        label = name
        if efficiency is not None and np.isfinite(efficiency[i]):
            label += f" (η = {efficiency[i]:.2f})"
        if on.any():
            loop = ax["load-stroke loop"]
            loop.plot(stroke[on, i] * 12, force[on, i] / 1000, color=c, label=label)
        if deck_ft is not None:
            d = np.asarray(deck_ft)[:, i]
            ax["deck under each gear"].plot(t[w], (d[w] - d[0]) * 12, color=c, label=name)
    ax["CG load factor"].plot(t[w], n_z[w], color="k", label="n_z = Σ F / W")
    ax["heave"].plot(t[w], q[w, 0] * 12, color="k", label="heave z")
    ax["attitude"].plot(t[w], np.degrees(q[w, 1]), label="pitch θ (nose-up +)")
    ax["attitude"].plot(t[w], np.degrees(q[w, 2]), label="roll φ (right-wing-down +)")
    still = deck_ft is not None and not np.any(np.asarray(deck_ft) != 0)
    if deck_ft is None or still:
        ax["deck under each gear"].text(
            0.5, 0.5, "still deck: d_i = 0" if still else "deck motion not given",
            ha="center", va="bottom", transform=ax["deck under each gear"].transAxes,
            bbox=dict(facecolor="w", edgecolor="0.7"),
        )  # fmt: skip
    for name, a in ax.items():
        if name != "load-stroke loop":
            a.set_xlim(t[0], t_end)
        if a.get_legend_handles_labels()[0]:
            a.legend(fontsize=7, loc="best")
    _mark_contacts(traj, [a for n, a in ax.items() if n != "load-stroke loop"], ax["gear force"])
    shown = "" if t_end >= t[-1] else f" (shown to {t_end:.3g} s of {t[-1]:.3g} s)"
    fig.suptitle((title + "\n" if title else "") + f"time from touchdown{shown}", fontsize=10)
    return fig


def _mark_contacts(traj, time_axes, named):
    """A dashed line at each contact change on every time axis; its gears named in `named`."""
    marks = _contact_marks(traj)
    for tc, _ in marks:
        for a in time_axes:
            a.axvline(tc, color="0.55", lw=0.8, ls="--")
    top = named.get_ylim()[1]
    for tc, text in marks:
        named.annotate(
            text, (tc, top), xytext=(2, -2), textcoords="offset points", rotation=90,
            ha="left", va="top", fontsize=6.5, color="0.3",
        )  # fmt: skip

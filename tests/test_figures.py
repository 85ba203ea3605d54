"""The figure helpers draw the panels, labels and scales they promise (matplotlib Figures
inspected, no files): landing.png / worst_case.png, the elasticity heat map, readable axes."""

import matplotlib
import numpy as np
import pytest
from helpers import EXACT, single_gear_aircraft

import landing_jax as lj
from landing_jax.io import plots, plots_batch

matplotlib.use("Agg")


@pytest.fixture(scope="module")
def drop():
    """The single-gear exact drop of test_energy.py (same compiled solve)."""
    ac = single_gear_aircraft(300_000.0)
    td = lj.Touchdown(24.6)
    traj = lj.simulate(ac, td, None, EXACT)
    return ac, td, traj


def test_landing_figure_has_every_panel_with_one_unit_per_axis(drop):
    ac, td, traj = drop
    deck = lj.Deck.sinusoidal(heave_amplitude_ft=3.0, heave_period_s=8.0)
    from landing_jax.io.outputs import deck_displacement_ft

    deck_ft = deck_displacement_ft(deck, ac, traj.time_s)
    # the deck's heave 3 sin(2 pi t / 8), down +, under the gear at the CG: an independent sine
    t = np.asarray(traj.time_s)
    np.testing.assert_allclose(deck_ft[:, 0], 3.0 * np.sin(2 * np.pi * t / 8.0), atol=1e-12)
    title = plots.case_title(td, plots.deck_label({"model": "still"}), 0.0)
    fig = plots.landing_figure(traj, title, deck_ft, [0.5])
    axes = fig.axes
    assert [a.get_title() for a in axes] == list(plots.PANELS)
    by = dict(zip(plots.PANELS, axes))
    units = {
        "gear force": "(1000 lbf)",
        "load-stroke loop": "(1000 lbf)",
        "stroke": "(in, compression +; < 0: off the deck)",
        "stroke rate": "(ft/s, compression +)",
        "deck under each gear": "(in, down +)",
        "heave": "(in, down +)",
        "attitude": "(deg)",
    }
    for name, unit in units.items():
        assert by[name].get_ylabel().endswith(unit), name
        assert by[name].get_ylabel().count(" (") == 1, name  # one unit per axis
    assert by["CG load factor"].get_ylabel() == "CG load factor n_z = Σ F / W"
    assert by["load-stroke loop"].get_xlabel() == "stroke (in, compression +)"
    assert all(
        a.get_xlabel() == "time from touchdown (s)"
        for n, a in by.items()
        if n != "load-stroke loop"
    )
    # legends name the gear (with its efficiency in the loop) and the contact change is named
    assert [t.get_text() for t in by["load-stroke loop"].get_legend().get_texts()] == [
        "center (η = 0.50)"
    ]
    marks = [(t.get_text(), t.xy[0]) for t in by["gear force"].texts]
    t_off = np.pi * np.sqrt(float(ac.mass_slug) / 300_000.0)  # the spring lets go (closed form)
    assert [m[0] for m in marks] == ["+center", "−center"] and marks[0][1] == 0.0
    assert marks[1][1] == pytest.approx(t_off, rel=1e-6)
    assert "sink 24.6 ft/s, pitch 0.0°, roll 0.0°; still deck" in fig._suptitle.get_text()
    assert "deck vertical speed at contact +0.00 ft/s (+ down)" in fig._suptitle.get_text()
    # the time axis fitted to the contact: the spring lets go at pi sqrt(m/k) = 0.118 s
    assert t_off < by["stroke"].get_xlim()[1] < 0.3
    # the deck panel plots d(t) - d(0) in inches
    line = by["deck under each gear"].get_lines()[0]
    y = line.get_ydata()
    assert y[0] == 0.0 and np.max(y) == pytest.approx(
        12 * 3.0 * np.sin(2 * np.pi * line.get_xdata()[-1] / 8)
    )
    matplotlib.pyplot.close(fig)


def test_deck_labels_state_the_model():
    assert plots.deck_label({"model": "still"}) == "still deck"
    sin = {"model": "sinusoidal", "heave_amplitude_ft": 3.0, "roll_amplitude_deg": 3.0}
    assert plots.deck_label(sin) == "sinusoidal deck (heave 3 ft, roll 3°)"
    spec = plots.deck_label(
        {"model": "spectral"},
        {"sea_state": 5, "hs_ft": 9.78, "modal_period_s": 11.66, "time_offset_s": 175.8},
    )
    assert spec == "spectral deck (sea state 5, H_s 9.8 ft, T_p 11.7 s, t₀ 176 s)"


def test_heatmap_has_a_colour_scale_per_gear():
    """A nose elasticity of 26.6 beside mains' 0.3-0.6 (sweep_ss5): each row scaled to itself."""
    e = np.array([[0.31, -0.14, 0.57], [0.13, 0.39, 0.43], [-1.45, 2.71, 26.6]])
    names = ["stiffness_lb_ft.left_main", "damping_lb_s_ft.nose", "iyy_slug_ft2"]
    fig = plots_batch.elasticity_heatmap(e, ["left_main", "right_main", "nose"], names)
    images = [im for a in fig.axes for im in a.get_images()]
    assert [im.get_clim() for im in images] == [(-0.57, 0.57), (-0.43, 0.43), (-26.6, 26.6)]
    labels = [t.get_text() for t in fig.axes[2].get_xticklabels()]  # the last gear's row
    assert labels == ["stiffness, left main", "damping, nose", "I_yy"]
    matplotlib.pyplot.close(fig)


def test_heatmap_rows_say_how_many_cases_each_mean_is_over():
    """Elasticities of 4 cases where the nose never touches in case 1 (NaN, as batch
    sensitivities give): each gear's row names the cases its means are over, the same count
    that `_nanmean` averages (checked against the mean by hand)."""
    from landing_jax.io.cli_batch import _defined, _nanmean

    e = np.arange(4 * 3 * 2, dtype=float).reshape(4, 3, 2)  # (cases, gears, parameters)
    e[1, 2, :] = np.nan  # the nose, case 1
    e[3, 1, 0] = np.nan  # one entry of the right main: its means are over 3 and 4 cases
    mean, n = _nanmean(e), _defined(e)
    assert mean[2, 0] == (e[0, 2, 0] + e[2, 2, 0] + e[3, 2, 0]) / 3
    fig = plots_batch.elasticity_heatmap(
        mean, ["left_main", "right_main", "nose"], ["iyy_slug_ft2", "weight_lb"], counts=n
    )
    rows = [a.get_yticklabels()[0].get_text() for a in fig.axes if a.get_images()]
    assert rows == ["left_main\n4 cases", "right_main\n3–4 cases", "nose\n3 cases"]
    matplotlib.pyplot.close(fig)
    # a mean that rounds to zero is written 0.00, whatever its sign
    tiny = np.array([[-0.004, 0.004, -0.4]])
    fig = plots_batch.elasticity_heatmap(tiny, ["nose"], ["a", "b", "c"])
    assert [t.get_text() for t in fig.axes[0].texts] == ["0.00", "0.00", "-0.40"]
    matplotlib.pyplot.close(fig)


def test_load_vs_parameters_names_its_axes_in_words():
    cols = {
        "relative_sink_ft_s": np.arange(4.0),
        "deck_velocity_down_ft_s": np.arange(4.0),
        "x_deg": np.ones(4),
    }
    fig = plots_batch.load_vs_parameters(cols, np.ones((4, 1)), ["nose"], list(cols))
    assert [a.get_xlabel() for a in fig.axes] == [
        "relative sink speed, sink − deck velocity (ft/s)",
        "deck vertical velocity at contact (ft/s, down +)",
        "x (deg)",
    ]
    matplotlib.pyplot.close(fig)


def test_benchmark_duration_axis_is_labelled_with_the_durations():
    """The log duration axis of benchmark.png: its ticks are the durations measured, written as
    numbers, no minor-tick labels (matplotlib's own wrote 3×10⁻¹ ... over each other)."""
    from landing_jax.experiments.benchmark import _time_vs_duration

    durations = [0.25, 0.5, 1.0, 2.0, 4.0]
    dur = [
        dict(
            duration_s=d,
            landing_jax=dict(n=1024, run_s=0.7 * d),
            rk4=dict(run_s=9.0 * d),
            scipy=dict(per_case_s=0.015),
        )
        for d in durations
    ]
    fig, ax = matplotlib.pyplot.subplots()
    _time_vs_duration(ax, {"scaling": {"duration": dur}})
    fig.canvas.draw()
    assert list(ax.get_xticks()) == durations
    assert [t.get_text() for t in ax.get_xticklabels()] == ["0.25", "0.5", "1", "2", "4"]
    assert all(t.get_text() == "" for t in ax.get_xticklabels(minor=True))
    assert ax.get_ylabel() == "run time for 1024 cases (s)"
    matplotlib.pyplot.close(fig)


def test_deck_motion_phase_legends_cover_no_curve():
    """deck_motion_phase.png's phase panels: the legend sits in headroom above every curve (the
    peak loads and the deck velocity on the twin axis), so no plotted point lies under it."""
    from landing_jax.experiments.deck_motion import phase_figure

    phase = np.arange(0.0, 361.0, 5.0)
    rad = np.radians(phase)
    force = 1000.0 * np.stack(
        [170 + 40 * np.sin(rad), 140 + 50 * np.cos(rad), 40 + 20 * np.sin(rad)], 1
    )
    cols = {
        "deck_velocity_down_ft_s": 4.0 * np.cos(rad),
        "relative_roll_deg": 3.0 * np.sin(rad),
        "relative_pitch_deg": 3.0 + 1.5 * np.cos(rad),
        "relative_sink_ft_s": 24.6 + 4.0 * np.cos(rad),
    }
    names = ["left_main", "right_main", "nose"]
    f_still = np.array([173e3, 138e3, 30e3])
    fig = phase_figure(names, phase, force, f_still, cols, 24.6, spot_force=0.9 * force)
    fig.canvas.draw()
    legends = [a.get_legend() for a in fig.axes if a.get_legend() is not None]
    phase_legends = [lg for lg in legends if len(lg.get_texts()) == 7]
    assert len(phase_legends) == 2  # one per phase panel: 3 gears, 3 still decks, the deck
    for lg in phase_legends:
        box = lg.get_window_extent()
        for a in lg.axes.get_shared_x_axes().get_siblings(lg.axes):  # the panel and its twin
            for line in a.get_lines():
                xy = line.get_transform().transform(np.c_[line.get_xdata(), line.get_ydata()])
                s = np.linspace(0.0, 1.0, 50)[:, None, None]  # points along every segment
                pts = (xy[:-1] + s * (xy[1:] - xy[:-1])).reshape(-1, 2)
                inside = (
                    (pts[:, 0] > box.x0)
                    & (pts[:, 0] < box.x1)
                    & (pts[:, 1] > box.y0)
                    & (pts[:, 1] < box.y1)
                )
                assert not inside.any(), line.get_label()
    matplotlib.pyplot.close(fig)

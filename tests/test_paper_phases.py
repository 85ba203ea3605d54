"""RM -> LM -> N touchdown of the paper's aircraft: exact mode vs the phase-by-phase modal
solution, and energy conservation."""

import numpy as np
import pytest
from helpers import DURATION_S, EXACT, approx, rm_lm_n_touchdown

import landing_jax as lj


@pytest.fixture(scope="module")
def paper(kolar):
    td = rm_lm_n_touchdown()
    traj = lj.simulate(kolar, td, None, EXACT)
    modal = lj.modal_landing(kolar, td, DURATION_S)
    return td, traj, modal


def test_contact_order_and_times_match_modal(paper):
    _, traj, modal = paper
    first = np.asarray(traj.loads.first_contact_s)
    names = traj.gear_names
    order = [names[i] for i in np.argsort(first)]
    assert order == ["right_main", "left_main", "nose"]
    assert first[names.index("right_main")] == 0.0
    np.testing.assert_allclose(first, modal.first_contact_s, rtol=1e-6, atol=1e-12)
    # every phase boundary of the modal solution is an event of exact mode
    events = np.asarray(traj.contact_change_s)
    events = events[np.isfinite(events)]
    boundaries = [p.t_end_s for p in modal.phases[:-1]]
    np.testing.assert_allclose(events, boundaries, rtol=1e-6)
    assert [p.in_contact for p in modal.phases[:3]] == [
        ("right_main",),
        ("left_main", "right_main"),
        ("left_main", "right_main", "nose"),
    ]


def test_peak_loads_match_modal(paper):
    _, traj, modal = paper
    np.testing.assert_allclose(traj.loads.peak_force_lb, modal.peak_force_lb, rtol=1e-6)
    np.testing.assert_allclose(traj.loads.peak_stroke_ft, modal.peak_stroke_ft, rtol=1e-6)


def test_state_at_phase_changes_matches_modal(paper):
    _, traj, modal = paper
    for k, phase in enumerate(modal.phases[1:4]):
        np.testing.assert_allclose(
            traj.contact_change_state[k], phase.state_start, rtol=1e-6, atol=1e-9
        )


def test_energy_conserved_undamped(kolar, paper):
    """T + sum 1/2 k delta^2 is constant with zero damping, lift = weight, still deck (exact
    mode's event states and the solution between them: every output point)."""
    td, traj, _ = paper
    landing = lj.Landing.build(kolar, td, lj.Deck.still())
    y = np.concatenate([np.asarray(traj.q), np.asarray(traj.q_dot)], axis=1)
    energy = np.array(
        [
            landing.with_active(act).energy_ft_lb(t, yy)
            for t, yy, act in zip(np.asarray(traj.time_s), y, np.asarray(traj.in_contact))
        ]
    )
    e0 = 0.5 * float(kolar.mass_slug) * 24.6**2
    assert energy[0] == approx(e0, rel=1e-12)
    # docs/accuracy.md: conserved to 4e-12 over the 0.3 s (measured 4.0e-12); ~10x
    assert np.max(np.abs(energy / e0 - 1)) < 4e-11

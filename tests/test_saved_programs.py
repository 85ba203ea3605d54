"""`landing-jax simulate`'s stored program (`io/saved_programs.py`): read back, it gives the
numbers `lj.simulate`, `lj.strut_energy` and the deck give (the trajectory bit for bit),
without tracing or compiling; a damaged file is replaced; its key tells apart what the trace
depends on."""

import dataclasses

import jax
import numpy as np
import pytest

import landing_jax as lj
from landing_jax.io import outputs, saved_programs

SETTINGS = lj.SolverSettings(duration_s=0.3, n_output=61)
TOUCHDOWN = lj.Touchdown(sink_rate_ft_s=12.0, pitch_rad=0.05, roll_rad=0.01)
DECK = lj.Deck.sinusoidal(heave_amplitude_ft=2.0, heave_period_s=8.0, pitch_amplitude_rad=0.02)
"""One component per axis: the still deck's shapes, so the same compiled programs."""


@pytest.fixture
def folder(tmp_path, monkeypatch):
    monkeypatch.setattr(saved_programs, "programs_dir", lambda: tmp_path)
    return tmp_path


@pytest.fixture(scope="module")
def reference():
    traj = lj.simulate(lj.kolar2003(), TOUCHDOWN, DECK, SETTINGS)
    return traj, lj.strut_energy(traj)


def leaves(tree):
    return [np.asarray(x) for x in jax.tree.leaves(tree)]


def no_compiling(monkeypatch):
    def fail(*args):
        raise AssertionError("compiled although a program was stored")

    monkeypatch.setattr(saved_programs, "_compile_fresh", fail)


def test_a_stored_program_gives_simulates_numbers_without_compiling(folder, reference, monkeypatch):
    first = saved_programs.landing_saved(lj.kolar2003(), TOUCHDOWN, DECK, SETTINGS)
    (stored,) = folder.glob("simulate-*.bin")
    no_compiling(monkeypatch)
    again = saved_programs.landing_saved(lj.kolar2003(), TOUCHDOWN, DECK, SETTINGS)
    traj, energy = reference
    assert (
        isinstance(again.trajectory, lj.Trajectory)
        and again.trajectory.gear_names == traj.gear_names
    )
    assert all(
        a.dtype == b.dtype and a.tobytes() == b.tobytes()
        for a, b in zip(leaves(first), leaves(again))
    )  # the same executable
    # the trajectory is simulate's bit for bit (one program, compiled twice)
    assert all(a.tobytes() == c.tobytes() for a, c in zip(leaves(again.trajectory), leaves(traj)))
    assert float(traj.loads.peak_force_lb[0]) > 1e4
    for b, c in zip(leaves(again.energy), leaves(energy)):  # fused with the solve: to rounding
        np.testing.assert_allclose(b, c, rtol=1e-13, atol=0)
    # the deck under each gear and its speed at the spot, as written without the program
    deck_ft = outputs.deck_displacement_ft(DECK, lj.kolar2003(), traj.time_s)
    assert np.abs(deck_ft).max() > 0.1
    np.testing.assert_allclose(again.deck_ft, deck_ft, rtol=0, atol=1e-13)
    v0 = outputs.deck_velocity_at_spot_ft_s(DECK)
    assert abs(float(again.deck_velocity_ft_s) - v0) <= 1e-14 * abs(v0) and v0 != 0


def test_a_damaged_program_is_replaced(folder, reference):
    saved_programs.landing_saved(lj.kolar2003(), TOUCHDOWN, DECK, SETTINGS)
    (stored,) = folder.glob("simulate-*.bin")
    stored.write_bytes(b"not a program")
    landed = saved_programs.landing_saved(lj.kolar2003(), TOUCHDOWN, DECK, SETTINGS)
    assert all(
        a.tobytes() == c.tobytes() for a, c in zip(leaves(landed.trajectory), leaves(reference[0]))
    )
    assert stored.stat().st_size > 1e5  # stored again


def test_without_a_folder_nothing_is_stored_and_the_numbers_are_the_same(
    tmp_path, reference, monkeypatch
):
    monkeypatch.setattr(saved_programs, "programs_dir", lambda: None)
    landed = saved_programs.landing_saved(lj.kolar2003(), TOUCHDOWN, DECK, SETTINGS)
    assert list(tmp_path.iterdir()) == []
    assert all(
        a.tobytes() == c.tobytes() for a, c in zip(leaves(landed.trajectory), leaves(reference[0]))
    )


def test_the_key_tells_apart_what_the_trace_depends_on():
    def key(deck=None, settings=SETTINGS, aircraft=None):
        inputs = lj.strong_floats((aircraft or lj.kolar2003(), TOUCHDOWN, deck or lj.Deck.still()))
        return saved_programs.program_key(inputs, settings)

    base = key()
    assert key() == base  # built again: the same key
    assert key(settings=dataclasses.replace(SETTINGS, n_output=62)) != base
    assert key(settings=dataclasses.replace(SETTINGS, rtol=1e-7)) != base
    two = lj.Deck.sinusoidal(heave_amplitude_ft=[1.0, 2.0], heave_period_s=[8.0, 9.0])
    assert key(deck=two) != base  # two components: other shapes
    assert key(aircraft=lj.kolar2003_oleo()) != base  # another gear class
    # the values are inputs, not part of the program
    assert key(deck=lj.Deck.sinusoidal(heave_amplitude_ft=3.0, heave_period_s=7.0)) == base

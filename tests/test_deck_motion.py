"""Experiment kind `deck_motion` (landing_jax/experiments/deck_motion.py) on the tiny version of
experiments/deck_motion_effect.toml: 1 still case, 2 x 8 phases, 2 sea states x 8 cases, all in
one chunk of 33, so every run here shares one compiled batch; the single-landing references
compile once per contact mode."""

import copy
import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

import landing_jax as lj
from landing_jax._cases import pad_components
from landing_jax.experiments import deck_motion as dm
from landing_jax.io.config import _merge, read_config
from landing_jax.io.schema import ConfigError
from landing_jax.io.units import missing_units

CONFIG = Path(__file__).resolve().parents[1] / "experiments" / "deck_motion_effect.toml"
SOURCE = str(CONFIG)
N_PHASES = dm.TINY["deck_motion"]["n_phases"]
SOLVER_RTOL = 5e-6
"""Peak agreement of two smooth solves of the same landing that take different adaptive step
sequences (batched vs alone; zero-amplitude padding changes the last bits of the deck sums, e.g.
144 vs 152 steps): the peak accuracy of rtol = 1e-7 solves, measured <= 3.0e-6 (phase 135 deg's
nose)."""
SMOOTH_VS_EXACT_RTOL = 6e-5
"""docs/experiments.md, deck motion: smooth-contact batch peaks match single exact-mode landings
to within 1e-5. Measured on this tiny sweep (default contact width 1e-3 ft, rtol 1e-7): <= 6.0e-6
over the still deck and all 8 phases (the nose at 270 deg the worst; 225 deg: 2.3e-7); 10x."""


def tiny_raw(sinusoid=None, **deck_motion):
    raw = _merge(read_config(CONFIG), dm.TINY)
    over = {"deck_motion": dict(deck_motion)}
    if sinusoid is not None:
        over["deck_motion"]["sinusoid"] = sinusoid
    return _merge(raw, over)


def read_csv(path):
    with open(path) as f:
        rows = list(csv.DictReader(f))
    return {k: np.array([float(r[k]) if r[k] != "" else np.inf for r in rows]) for k in rows[0]}


def peaks(cols, names, prefix=""):
    return np.stack([cols[f"{prefix}{g}_peak_force_lb"] for g in names], axis=1)


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("deck_motion")
    raw = tiny_raw()
    metrics = dm.run(raw, SOURCE, out, progress=False)
    return raw, metrics, out


@pytest.fixture(scope="module")
def model():
    raw = tiny_raw()
    sim, resolved = dm._resolve(raw, SOURCE)
    return sim, resolved


def test_outputs_and_byte_identical_rerun(tiny_run, tmp_path):
    raw, metrics, out = tiny_run
    names = metrics["gear_names"]
    assert names == ["left_main", "right_main", "nose"]
    for f in (
        "metrics.json",
        "phase_sweep.csv",
        "sea_states.csv",
        "deck_motion_phase.png",
        "deck_motion_sea_states.png",
    ):
        assert (out / f).is_file(), f
    on_disk = json.loads((out / "metrics.json").read_text())  # every number has its unit
    assert missing_units(on_disk) == [] and next(iter(on_disk)) == "units"
    phase = read_csv(out / "phase_sweep.csv")
    np.testing.assert_array_equal(phase["phase_deg"], 360.0 * np.arange(N_PHASES) / N_PHASES)
    # the spot's deck velocity and the relative roll against d_i of docs/conventions.md at the spot
    # (X = -L, Y = 0): d = h + L theta_s, phases phi + psi of every axis
    sin = dm.check(raw, SOURCE)["deck_motion"]["sinusoid"]
    w = 2 * np.pi / 8.0
    arg = lambda axis: np.radians(phase["phase_deg"] + sin[f"{axis}_phase_deg"])
    v = sin["heave_amplitude_ft"] * w * np.cos(arg("heave")) + 150.0 * np.radians(
        sin["pitch_amplitude_deg"]
    ) * w * np.cos(arg("pitch"))
    np.testing.assert_allclose(phase["deck_velocity_down_ft_s"], v, rtol=1e-12, atol=1e-12)
    roll = 1.0 - sin["roll_amplitude_deg"] * np.sin(arg("roll"))
    np.testing.assert_allclose(phase["relative_roll_deg"], roll, rtol=1e-12, atol=1e-12)
    seas = read_csv(out / "sea_states.csv")
    assert len(seas["case"]) == 2 * 8 and set(seas["sea_state"]) == {3.0, 6.0}
    # the metrics summarise the tables
    f = peaks(phase, names)
    for i, g in enumerate(names):
        m = metrics["sinusoidal"]["peak_force_lb"][g]
        assert m["max"] == f[:, i].max() and m["min"] == f[:, i].min()
        assert m["phase_of_max_deg"] == phase["phase_deg"][np.argmax(f[:, i])]
        s6 = seas[f"{g}_peak_force_lb"][seas["sea_state"] == 6]
        assert metrics["sea_states"]["6"]["peak_force_lb"][g]["p90"] == np.percentile(s6, 90)
    # the sinusoidal deck (3 ft heave, 1.5 deg pitch at 150 ft aft) moves the peaks visibly
    assert metrics["sinusoidal"]["peak_force_lb"]["left_main"]["max_over_still"] > 1.1
    # a second run of the same config: byte-identical numbers
    dm.run(raw, SOURCE, tmp_path, progress=False)
    for f in ("metrics.json", "phase_sweep.csv", "sea_states.csv"):
        assert (tmp_path / f).read_bytes() == (out / f).read_bytes(), f


def test_phase_cases_equal_single_landings(tiny_run, model):
    """A phase of the batched sweep = the same landing simulated alone (lj.landing_loads,
    unpadded deck); and smooth contact = exact contact within SMOOTH_VS_EXACT_RTOL (the docs'
    claim), on phases 0, 135 and 270 deg (270: the worst measured) and the still deck."""
    _, metrics, out = tiny_run
    sim, resolved = model
    names = metrics["gear_names"]
    phase = read_csv(out / "phase_sweep.csv")
    batched = peaks(phase, names)
    exact = sim.settings.replace(contact="exact")
    for j in (0, 3, 6):
        deck = dm.sinusoidal_deck(resolved["sinusoid"], time_offset_s=phase["time_offset_s"][j])
        alone = lj.landing_loads(sim.aircraft, sim.touchdown, deck, sim.settings)
        np.testing.assert_allclose(batched[j], alone.peak_force_lb, rtol=SOLVER_RTOL)
        ref = lj.landing_loads(sim.aircraft, sim.touchdown, deck, exact)
        np.testing.assert_allclose(batched[j], ref.peak_force_lb, rtol=SMOOTH_VS_EXACT_RTOL)
    still = lj.landing_loads(sim.aircraft, sim.touchdown, lj.Deck.still(), exact)
    f_still = [metrics["still"]["peak_force_lb"][g] for g in names]
    np.testing.assert_allclose(f_still, still.peak_force_lb, rtol=SMOOTH_VS_EXACT_RTOL)


def test_exact_mode_after_a_separation_in_free_flight(tiny_run, model):
    """Phase 225 deg: the right main separates and the nose touches within the next (free
    flight, 0.01 s) step. Exact mode once missed that touchdown (the separation event left the
    margin at -4e-16) and let the aircraft through the deck (nose 'peak' 672,000 lbf)."""
    _, metrics, out = tiny_run
    sim, resolved = model
    phase = read_csv(out / "phase_sweep.csv")
    j = 5
    assert phase["phase_deg"][j] == 225.0
    deck = dm.sinusoidal_deck(resolved["sinusoid"], time_offset_s=phase["time_offset_s"][j])
    ref = lj.landing_loads(sim.aircraft, sim.touchdown, deck, sim.settings.replace(contact="exact"))
    np.testing.assert_allclose(
        peaks(phase, metrics["gear_names"])[j], ref.peak_force_lb, rtol=SMOOTH_VS_EXACT_RTOL
    )


def test_vanishing_heave_gives_still_deck(tmp_path):
    """Pure heave of 1e-6 ft: every phase lands as on the still deck (the deck moves < 1e-7 ft
    during the impact)."""
    sinusoid = dict(heave_amplitude_ft=1e-6, pitch_amplitude_deg=0.0, roll_amplitude_deg=0.0)
    m = dm.run(tiny_raw(sinusoid, figures=False), SOURCE, tmp_path, progress=False)
    phase = read_csv(tmp_path / "phase_sweep.csv")
    f_still = np.array([m["still"]["peak_force_lb"][g] for g in m["gear_names"]])
    for prefix in ("", "spot_heave_"):
        np.testing.assert_allclose(
            peaks(phase, m["gear_names"], prefix),
            np.broadcast_to(f_still, (N_PHASES, 3)),
            rtol=SOLVER_RTOL,
        )


def test_slow_heave_adds_its_velocity_to_the_sink(tmp_path, model):
    """Heave only, period 2000 s, velocity amplitude 5 ft/s: at touchdown the deck moves at a
    near-constant velocity v_d = A w cos(phase) (down +), so the landing is the still-deck
    landing at sink rate v - v_d. What is left is the deck's acceleration A w^2 sin(phase), an
    inertial force m a on the aircraft: bound |dF| <= 2 m A w^2 (a suddenly applied load's
    dynamic amplification), plus solver tolerance."""
    sim, _ = model
    period, v_amp = 2000.0, 5.0
    omega = 2 * math.pi / period
    amp = v_amp / omega
    sinusoid = dict(
        heave_amplitude_ft=amp,
        heave_period_s=period,
        pitch_amplitude_deg=0.0,
        roll_amplitude_deg=0.0,
    )
    m = dm.run(tiny_raw(sinusoid, figures=False), SOURCE, tmp_path, progress=False)
    names = m["gear_names"]
    phase = read_csv(tmp_path / "phase_sweep.csv")
    psi = np.radians(phase["phase_deg"])
    v_deck = amp * omega * np.cos(psi)
    np.testing.assert_allclose(phase["deck_velocity_down_ft_s"], v_deck, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(phase["relative_sink_ft_s"], 24.6 - v_deck, rtol=1e-12)
    # still-deck landings at the relative sink speed (same chunk shape: no new compile)
    td = sim.touchdown
    n = N_PHASES
    full = lambda x: np.full(n, float(x))
    tds = lj.Touchdown(
        24.6 - v_deck, full(td.pitch_rad), full(td.roll_rad), full(0), full(0), full(0)
    )
    still = pad_components(lj.Deck.still(), sim.resolved["deck"]["n_components"])
    decks = dm._broadcast(still, n)
    ref = lj.batch_loads(sim.aircraft, lj.CaseBatch(tds, decks), sim.settings, chunk_size=33)
    ref = np.asarray(ref.peak_force_lb)
    got = peaks(phase, names)
    bound = 2 * float(sim.aircraft.mass_slug) * amp * omega**2 + 1e-5 * ref
    assert np.all(np.abs(got - ref) <= bound), (np.abs(got - ref) / ref).max()
    # and the shift is real: +-5 ft/s of deck velocity moves the main-gear peaks by ~+-20 %
    assert got[:, 0].max() / got[:, 0].min() > 1.3


def _error(raw):
    with pytest.raises(ConfigError) as e:
        dm.check(raw, SOURCE)
    return str(e.value)


def test_check_resolves_and_names_bad_keys():
    r = dm.check(tiny_raw(), SOURCE)
    assert r["deck_motion"]["sweep_period_s"] == 8.0
    assert r["deck_motion"]["sinusoid"]["touchdown_aft_ft"] == 150.0
    assert r["deck_motion"]["seed"] == 3 and r["deck"]["model"] == "spectral"
    msg = _error(tiny_raw(n_phase=8))
    assert SOURCE in msg and "[deck_motion]" in msg and "'n_phase'" in msg
    assert "did you mean 'n_phases'" in msg
    msg = _error(tiny_raw(sinusoid={"heave_amplitude": 1.0}))
    assert "[deck_motion.sinusoid]" in msg and "did you mean 'heave_amplitude_ft'" in msg
    assert "[deck_motion] sea_states" in _error(tiny_raw(sea_states=[2, 5]))
    assert "[deck_motion] chunk_size" in _error(tiny_raw(chunk_size=0))
    msg = _error(tiny_raw(sinusoid={"roll_period_s": 9.0}))
    assert "[deck_motion] sweep_period_s" in msg and "different periods" in msg
    raw = tiny_raw()
    raw["deck"] = {"model": "still"}
    assert "[deck] model" in _error(raw)
    raw = copy.deepcopy(tiny_raw())
    raw["deck_motions"] = {}
    assert "'deck_motions'" in _error(raw) and "did you mean 'deck_motion'" in _error(raw)


def test_a_missed_contact_change_raises_instead_of_tunnelling(tiny_run, model, monkeypatch):
    """Without the hysteresis the 225 deg landing misses the nose touchdown; the end-of-phase
    guard then raises instead of returning the tunnelled aircraft's 672,000 lbf."""
    import jax

    from landing_jax import _simulate

    _, _, out = tiny_run
    sim, resolved = model
    phase = read_csv(out / "phase_sweep.csv")
    deck = dm.sinusoidal_deck(resolved["sinusoid"], time_offset_s=phase["time_offset_s"][5])
    monkeypatch.setattr(_simulate, "_EVENT_HYSTERESIS_FT", 0.0)
    # the constant is read when a solve is traced: settings no other call uses (one more step
    # allowed, never reached) make the compiled-function cache trace this solve anew, with the
    # patched constant, and keep it apart from every other solve (no cache to clear)
    settings = sim.settings.replace(contact="exact", max_steps=sim.settings.max_steps + 1)
    with pytest.raises(Exception, match="a contact change was missed"):
        jax.block_until_ready(lj.landing_loads(sim.aircraft, sim.touchdown, deck, settings))

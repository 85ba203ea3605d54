"""Case generators and the [cases] / [deck] spectral config (no simulation here)."""

import itertools
from pathlib import Path

import numpy as np
import pytest

import landing_jax as lj
from landing_jax._cases import generate_cases, pad_components, sample_parameters
from landing_jax.io.cli_batch import check_sensitivity_config, check_sweep_config
from landing_jax.io.config import read_config, simulation_from_config

EXPERIMENTS = Path(__file__).resolve().parents[1] / "experiments"
RANGES = {
    "sink_rate_ft_s": (10.0, 24.6),
    "pitch_deg": (0.0, 6.0),
    "roll_deg": (-3.0, 3.0),
    "gap_ft": 0.25,
}


@pytest.mark.parametrize("generator", ["monte_carlo", "latin_hypercube"])
def test_random_generators_reproducible_and_in_range(generator):
    a = sample_parameters(RANGES, 50, seed=7, generator=generator)
    b = sample_parameters(RANGES, 50, seed=7, generator=generator)
    c = sample_parameters(RANGES, 50, seed=8, generator=generator)
    for k in RANGES:
        np.testing.assert_array_equal(np.asarray(a[k]), np.asarray(b[k]))
    assert not np.allclose(np.asarray(a["sink_rate_ft_s"]), np.asarray(c["sink_rate_ft_s"]))
    for k, spec in RANGES.items():
        x = np.asarray(a[k])
        if isinstance(spec, tuple):
            assert np.all((x >= spec[0]) & (x <= spec[1])) and x.std() > 0
        else:
            np.testing.assert_array_equal(x, spec)


def test_latin_hypercube_one_point_per_stratum():
    n = 40
    p = sample_parameters(RANGES, n, seed=1, generator="latin_hypercube")
    for k in ("sink_rate_ft_s", "pitch_deg", "roll_deg"):
        lo, hi = RANGES[k]
        strata = np.floor((np.asarray(p[k]) - lo) / (hi - lo) * n).astype(int)
        assert sorted(strata) == list(range(n)), k


def test_full_grid_has_every_combination():
    levels = {"sink_rate_ft_s": 3, "pitch_deg": 4, "roll_deg": 2}
    p = sample_parameters(RANGES, None, seed=0, generator="grid", levels=levels)
    assert p["sink_rate_ft_s"].shape == (24,)
    expect = {k: np.linspace(*RANGES[k], m) for k, m in levels.items()}
    got = set(zip(*(np.round(np.asarray(p[k]), 12) for k in levels)))
    want = set(itertools.product(*(np.round(v, 12) for v in expect.values())))
    assert got == want
    with pytest.raises(ValueError, match="24 cases"):
        sample_parameters(RANGES, 10, seed=0, generator="grid", levels=levels)


def test_sea_state_cases_defaults():
    cases = lj.sea_state_cases(32, seed=3, sea_state=5)
    p = {k: np.asarray(v) for k, v in cases.parameters.items()}
    lo, hi = lj.SEA_STATES[5].hs_range_ft
    assert np.all((p["hs_ft"] >= lo) & (p["hs_ft"] <= hi))
    assert np.all((p["sink_rate_ft_s"] >= 10.0) & (p["sink_rate_ft_s"] <= 24.6))
    assert np.all((p["time_offset_s"] >= 0) & (p["time_offset_s"] <= 600))
    np.testing.assert_allclose(np.asarray(cases.deck.time_offset_s), p["time_offset_s"])
    np.testing.assert_allclose(np.degrees(np.asarray(cases.touchdown.pitch_rad)), p["pitch_deg"])
    assert cases.deck.heave_amplitude_ft.shape == (32, 64)
    # each case has its own phases; the same seed gives the same batch
    phases = np.asarray(cases.deck.heave_phase_rad)
    assert not np.allclose(phases[0], phases[1])
    again = lj.sea_state_cases(32, seed=3, sea_state=5)
    np.testing.assert_array_equal(phases, np.asarray(again.deck.heave_phase_rad))
    # each deck's significant heave is its drawn sea's (64 components)
    from landing_jax._spectral import deck_significant_amplitudes, response_significant_amplitudes

    heave = np.asarray(deck_significant_amplitudes(cases.deck)[0])
    expect = [
        float(response_significant_amplitudes(h, t)[0])
        for h, t in zip(p["hs_ft"][:8], p["modal_period_s"][:8])
    ]
    np.testing.assert_allclose(heave[:8], expect, rtol=0.05)


def test_pad_components_keeps_the_motion():
    deck = lj.Deck.sinusoidal(heave_amplitude_ft=2.0, heave_period_s=8.0, pitch_amplitude_rad=0.01)
    padded = pad_components(deck, 16)
    assert padded.roll_period_s.shape == (16,)
    for t in (0.0, 0.37, 5.0):
        np.testing.assert_array_equal(
            np.asarray(deck.ship_motion(t)[0]), np.asarray(padded.ship_motion(t)[0])
        )


def test_sinusoidal_case_ranges():
    ranges = dict(
        RANGES, heave_amplitude_ft=(0.0, 3.0), heave_period_s=8.0, time_offset_s=(0.0, 8.0)
    )
    cases = generate_cases(ranges, 8, seed=0, deck_model="sinusoidal")
    assert cases.deck.heave_amplitude_ft.shape == (8, 1)
    np.testing.assert_allclose(
        np.asarray(cases.deck.heave_amplitude_ft[:, 0]),
        np.asarray(cases.parameters["heave_amplitude_ft"]),
    )
    with pytest.raises(ValueError, match="unknown case parameter 'heave_amplitude_ft'"):
        generate_cases(ranges, 8, seed=0, deck_model="still")
    with pytest.raises(ValueError, match="'hs_ft' is required"):
        generate_cases(RANGES, 8, seed=0, deck_model="spectral")


BASE = {
    "kind": "sweep",
    "aircraft": {"preset": "kolar2003"},
    "deck": {"model": "spectral", "sea_state": 5, "n_components": 8, "touchdown_aft_ft": 150.0},
    "cases": {"count": 6, "seed": 2, "ranges": {"sink_rate_ft_s": [10.0, 20.0]}},
}


def _with(**sections):
    raw = {k: (dict(v) if isinstance(v, dict) else v) for k, v in BASE.items()}
    for k, v in sections.items():
        raw[k] = v
    return raw


def test_cases_from_config():
    cases = lj.cases_from_config(_with(), "cfg.toml")
    assert cases.n_cases == 6 and cases.deck.heave_amplitude_ft.shape == (6, 8)
    sink = np.asarray(cases.touchdown.sink_rate_ft_s)
    assert np.all((sink >= 10) & (sink <= 20))
    # a fixed [deck] sea: hs and modal period from the preset (no [cases] sea_state)
    np.testing.assert_allclose(np.asarray(cases.parameters["hs_ft"]), lj.SEA_STATES[5].hs_ft)
    ranged = lj.cases_from_config(_with(cases=dict(BASE["cases"], sea_state=5)), "cfg.toml")
    assert np.asarray(ranged.parameters["hs_ft"]).std() > 0
    again = lj.cases_from_config(_with(), "cfg.toml")
    np.testing.assert_array_equal(
        np.asarray(cases.deck.roll_phase_rad), np.asarray(again.deck.roll_phase_rad)
    )


@pytest.mark.parametrize(
    "change, words",
    [
        (
            {"cases": {"count": 4, "ranges": {"sink_rate": [1, 2]}}},
            ["cfg.toml", "[cases.ranges]", "sink_rate", "did you mean 'sink_rate_ft_s'"],
        ),
        (
            {"cases": {"count": 4, "ranges": {"pitch_deg": [5.0, 1.0]}}},
            ["cfg.toml", "[cases] ranges.pitch_deg", "lo <= hi"],
        ),
        ({"cases": {"count": 4, "generator": "sobol"}}, ["[cases] generator", "'grid'"]),
        ({"cases": {"count": 0}}, ["[cases] count"]),
        (
            {
                "cases": {
                    "generator": "grid",
                    "count": 5,
                    "levels": {"pitch_deg": 3},
                    "ranges": {"pitch_deg": [0, 6]},
                }
            },
            ["[cases]", "3 cases, not count = 5"],
        ),
        (
            {"cases": {"levels": {"pitch_deg": 3}, "generator": "grid"}},
            ["[cases] levels.pitch_deg", "no range"],
        ),
        ({"deck": {"model": "sinusoidal", "sea_state": 5}}, ["[deck] sea_state", "sinusoidal"]),
        (
            {"deck": {"model": "spectral", "sea_state": 5, "heave_amplitude_ft": 1.0}},
            ["[deck] heave_amplitude_ft", "spectral"],
        ),
        ({"deck": {"model": "spectral"}}, ["[deck] hs_ft", "sea_state"]),
        ({"deck": {"model": "spectral", "sea_state": 9}}, ["[deck] sea_state", "3, 4, 5 or 6"]),
        (
            {"cases": {"count": 4, "sea_state": 5}, "deck": {"model": "still"}},
            ["[cases] sea_state", "spectral"],
        ),
    ],
)
def test_config_errors_name_file_section_key(change, words):
    with pytest.raises(lj.ConfigError) as e:
        lj.cases_from_config(_with(**change), "cfg.toml")
    for w in words:
        assert w in str(e.value), (w, str(e.value))


def test_existing_deck_configs_unchanged():
    raw = read_config(EXPERIMENTS / "simulate_kolar2003.toml")
    sim = simulation_from_config(raw, "simulate_kolar2003.toml")
    assert set(sim.resolved["deck"]) == {
        "model",
        "heave_amplitude_ft",
        "heave_period_s",
        "heave_phase_deg",
        "pitch_amplitude_deg",
        "pitch_period_s",
        "pitch_phase_deg",
        "roll_amplitude_deg",
        "roll_period_s",
        "roll_phase_deg",
        "touchdown_aft_ft",
        "touchdown_starboard_ft",
        "time_offset_s",
    }
    spectral = simulation_from_config(
        {
            "aircraft": {"preset": "kolar2003"},
            "deck": {"model": "spectral", "sea_state": 4, "phase_seed": 3},
        },
        "x.toml",
    )
    expect = lj.sea_state_deck(__import__("jax").random.key(3), 4, touchdown_aft_ft=0.0)
    np.testing.assert_allclose(
        np.asarray(spectral.deck.pitch_amplitude_rad),
        np.asarray(expect.pitch_amplitude_rad),
        rtol=1e-14,
    )


def test_example_configs_validate():
    study, sw = check_sweep_config(read_config(EXPERIMENTS / "sweep_ss5.toml"), "sweep_ss5.toml")
    assert study.cases.n_cases == 1000 and sw["sensitivity_cases"] == 32
    study, s = check_sensitivity_config(
        read_config(EXPERIMENTS / "sensitivity_ss5.toml"), "sensitivity_ss5.toml"
    )
    assert study.cases.n_cases == 200 and s["chunk_size"] == 50

"""Config validation (messages name the key) and the `landing-jax simulate` command."""

import json
import re

import numpy as np
import pytest
from helpers import approx

import landing_jax as lj
from landing_jax.io.cli import main
from landing_jax.io.config import read_config, simulation_from_config

BASE = """
[aircraft]
preset = "kolar2003"
[touchdown]
sink_rate_ft_s = 20.0
pitch_deg = 3.0
roll_deg = 1.0
[solver]
duration_s = 0.3
"""


def _load(tmp_path, text, name="c.toml"):
    p = tmp_path / name
    p.write_text(text)
    return simulation_from_config(read_config(p), source=str(p))


def test_preset_config_builds_paper_aircraft(tmp_path):
    sim = _load(tmp_path, BASE)
    ref = lj.kolar2003()
    assert sim.aircraft.gear_names == ref.gear_names
    np.testing.assert_allclose(sim.aircraft.gear_x_ft, ref.gear_x_ft)
    np.testing.assert_allclose(sim.aircraft.gear.stiffness_lb_ft, 300_000.0)
    assert sim.touchdown.pitch_rad == approx(np.deg2rad(3.0))
    assert sim.resolved["solver"]["contact"] == "smooth"
    assert sim.resolved["gear"]["nose"]["x_ft"] == approx(12.2867)


@pytest.mark.parametrize(
    "extra, match",
    [
        (
            ("sink_rate_ft_s = 20.0", "sink_rate = 20.0"),
            r"\[touchdown\]: unknown key 'sink_rate' \(did you mean 'sink_rate_ft_s'\?\)",
        ),
        ("[solver]\nsink_rate = 3.0\n", r"\[solver\]: unknown key 'sink_rate'"),
        (
            "[gear.nose]\nstiffness_lb_ft = -5.0\n",
            r"\[gear.nose\] stiffness_lb_ft = -5.0: expected a positive number",
        ),
        (
            '[gear.nose]\nstiffness_lb_ft = "stiff"\n',
            r"stiffness_lb_ft = 'stiff': expected a number",
        ),
        (
            '[solver]\ncontact = "exakt"\n',
            r"\[solver\] contact = 'exakt': expected one of 'smooth', 'exact'",
        ),
        ("[deck]\nheave_amplitude_ft = 2.0\n", r"a still deck has no motion"),
        ('[decks]\nmodel = "still"\n', r"unknown key 'decks' \(did you mean 'deck'\?\)"),
    ],
)
def test_bad_configs_name_the_key(tmp_path, extra, match):
    text = BASE.replace("[solver]\nduration_s = 0.3\n", "")
    text = text.replace(*extra) if isinstance(extra, tuple) else text + extra
    with pytest.raises(lj.ConfigError, match=match) as e:
        _load(tmp_path, text)
    assert "c.toml" in str(e.value)


def test_missing_gear_definitions(tmp_path):
    # a custom gear without a position
    with pytest.raises(lj.ConfigError, match=r"\[gear.tail\] x_ft: missing"):
        _load(tmp_path, BASE + "[gear.tail]\nstiffness_lb_ft = 1e5\n")
    # no preset: every gear needs its stiffness
    no_preset = """
[aircraft]
weight_lb = 13700.0
ixx_slug_ft2 = 5200.0
iyy_slug_ft2 = 19000.0
nose_arm_ft = 12.0
main_arm_ft = 1.6
track_ft = 12.8
[gear.left_main]
stiffness_lb_ft = 3e5
[gear.right_main]
stiffness_lb_ft = 3e5
[gear.nose]
damping_lb_s_ft = 10.0
"""
    with pytest.raises(lj.ConfigError, match=r"\[gear.nose\] stiffness_lb_ft: missing"):
        _load(tmp_path, no_preset)
    with pytest.raises(lj.ConfigError, match="no gear"):
        _load(tmp_path, "[aircraft]\nweight_lb = 1.0\nixx_slug_ft2 = 1.0\niyy_slug_ft2 = 1.0\n")


def test_extends_merges_and_reports_missing_parent(tmp_path):
    (tmp_path / "base.toml").write_text(BASE)
    sim = _load(
        tmp_path, 'extends = "base.toml"\n[touchdown]\nsink_rate_ft_s = 12.0\n', "child.toml"
    )
    assert float(sim.touchdown.sink_rate_ft_s) == 12.0
    assert float(sim.touchdown.pitch_rad) == approx(np.deg2rad(3.0))
    with pytest.raises(lj.ConfigError, match=r"orphan.toml: extends = 'nope.toml': no such file"):
        _load(tmp_path, 'extends = "nope.toml"\n', "orphan.toml")


def test_simulate_cli_writes_outputs(tmp_path):
    cfg = tmp_path / "sim.toml"
    # nose-up pitch of 20 deg keeps the nose gear off the deck for 0.3 s
    cfg.write_text(BASE.replace("pitch_deg = 3.0", "pitch_deg = 20.0"))
    out = tmp_path / "out"
    assert main(["simulate", str(cfg), "--out", str(out)]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["contact"] == "smooth"
    for key in ("peak_force_lb", "max_stroke_ft", "first_contact_s"):
        assert set(metrics[key]) == {"left_main", "right_main", "nose"}
    # a gear that never touches: no load (0), no stroke, no times (null), never -0.0
    assert metrics["peak_force_lb"]["nose"] == 0.0 and metrics["first_contact_s"]["nose"] is None
    assert (
        metrics["max_stroke_ft"]["nose"] is None and metrics["time_of_peak_force_s"]["nose"] is None
    )
    for name in ("metrics.json", "history.csv"):
        assert not re.search(r"-0\.0(?!\d)", (out / name).read_text()), name
    assert metrics["peak_force_lb"]["right_main"] > 1e4
    header = (out / "history.csv").read_text().splitlines()[0].split(",")
    assert header[0] == "time_s" and "nose_force_lb" in header
    assert (out / "landing.png").stat().st_size > 10_000
    # energy, efficiency and n_z: a gear that never touches absorbs 0 and has no efficiency
    assert metrics["energy_absorbed_ft_lb"]["nose"] == 0.0
    assert metrics["strut_efficiency"]["nose"] is None
    for g in ("left_main", "right_main"):  # undamped linear springs: the triangle, eta = 1/2
        assert metrics["energy_absorbed_ft_lb"][g] > 0
        assert metrics["strut_efficiency"][g] == approx(0.5, rel=1e-3)  # left main: -1.8e-4
    assert set(metrics["definitions"]) == {"energy_absorbed_ft_lb", "strut_efficiency", "n_z"}
    rows = np.genfromtxt(out / "history.csv", delimiter=",", names=True)
    total = sum(rows[f"{g}_force_lb"] for g in lj.TRICYCLE)
    assert rows["n_z"] == approx(total / 13_700.0, rel=1e-12, abs=1e-15)
    assert metrics["peak_n_z"] == approx(rows["n_z"].max(), rel=1e-12)
    assert not np.any(rows["nose_deck_displacement_ft"])  # a still deck
    bad = tmp_path / "bad.toml"
    bad.write_text("[solver]\nduraton_s = 1.0\n")
    assert main(["simulate", str(bad), "--out", str(out)]) == 2

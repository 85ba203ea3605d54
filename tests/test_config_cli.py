"""Config validation (messages name the key) and the `landing-jax simulate` command."""

import json
import re

import numpy as np
import pytest
from helpers import approx

import landing_jax as lj
from landing_jax.io.cli import SIMULATE_EPILOG, build_parser, main
from landing_jax.io.config import read_config, simulation_from_config
from landing_jax.io.console import landing_table
from landing_jax.io.units import missing_units, units_block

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


def test_simulate_cli_writes_outputs(tmp_path, capsys):
    cfg = tmp_path / "sim.toml"
    # nose-up pitch of 20 deg keeps the nose gear off the deck for 0.3 s; strokes (which the
    # linear gear's dynamics do not see): the left main's below its 0.61 ft peak, none for the
    # right main, and one for the nose that never touches
    strokes = "[gear.left_main]\nstroke_ft = 0.5\n[gear.nose]\nstroke_ft = 0.8\n"
    cfg.write_text(BASE.replace("pitch_deg = 3.0", "pitch_deg = 20.0") + strokes)
    out = tmp_path / "out"
    assert main(["simulate", str(cfg), "--out", str(out)]) == 0
    printed = capsys.readouterr()
    metrics = json.loads((out / "metrics.json").read_text())
    # bottomed: null only without a stroke; a gear that never touches has not bottomed
    assert metrics["max_stroke_ft"]["left_main"] > 0.5
    assert metrics["bottomed"] == {"left_main": True, "right_main": None, "nose": False}
    # every number in metrics.json has its unit in the `units` block
    assert missing_units(metrics) == [] and next(iter(metrics)) == "units"
    units = metrics["units"]
    assert units["peak_force_lb"].startswith("lbf") and units["max_stroke_ft"].startswith("ft")
    assert units["first_contact_s"] == "s" and units["peak_load_factor"].startswith("g: n_z")
    # the console table: aligned rows, inches in its header, "no contact" for the nose
    table = printed.out.splitlines()[1:6]
    assert "max stroke (in)" in table[0] and len({len(r) for r in table[:4]}) == 1, table
    assert table[4] == "bottomed: left_main yes, right_main not checked (no stroke_ft), nose no"
    nose = table[3].split()
    assert nose[:3] == ["nose", "0.0", "—"] and "no contact" in table[3]
    assert "never" not in printed.out
    left = table[1].split()
    assert float(left[2]) == approx(12 * metrics["max_stroke_ft"]["left_main"], abs=5e-4)
    # a line on stderr as each stage starts
    stages = [ln for ln in printed.err.splitlines() if ln.startswith("landing-jax simulate [")]
    assert len(stages) == 2 and "solving" in stages[0] and "writing" in stages[1]
    # every file written is one `simulate --help` lists
    assert {f.name for f in out.iterdir()} == {
        "metrics.json",
        "history.csv",
        "landing.png",
        "resolved.json",
        ".landing_jax_run",
    }
    for f in out.iterdir():
        assert f"  {f.name}  " in SIMULATE_EPILOG, f.name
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


def test_version(capsys):
    import importlib.metadata
    import subprocess
    import sys
    import tomllib
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    version = tomllib.loads((root / "pyproject.toml").read_text())["project"]["version"]
    assert lj.__version__ == version == importlib.metadata.version("landing_jax")
    with pytest.raises(SystemExit) as e:
        main(["--version"])
    assert e.value.code == 0
    assert capsys.readouterr().out.startswith(f"landing-jax {version} (jax ")
    run = subprocess.run(
        [sys.executable, "-m", "landing_jax", "--version"], capture_output=True, text=True
    )
    assert run.returncode == 0 and run.stdout.startswith(f"landing-jax {version} ")


COMMAND_NAMES = ("simulate", "sweep", "sensitivity", "optimize", "run")


@pytest.mark.parametrize("command", COMMAND_NAMES)
def test_one_spelling_for_quiet(command):
    parser = build_parser()
    extra = [] if command == "run" else ["--out", "o"]
    for flags, quiet in (([], False), (["--quiet"], True), (["--no-progress"], True)):
        args = parser.parse_args([command, "c.toml", *extra, *flags])
        assert args.quiet is quiet, flags
    sub = parser._subparsers._group_actions[0].choices[command]
    text = sub.format_help()
    assert "--quiet" in text and "--no-progress" not in text  # the old spelling is hidden


@pytest.mark.parametrize("command", COMMAND_NAMES)
def test_help_lists_outputs_and_an_example_that_exists(command):
    from pathlib import Path

    from landing_jax.experiments.runner import plan

    root = Path(__file__).resolve().parents[1]
    sub = build_parser()._subparsers._group_actions[0].choices[command]
    text = sub.format_help()
    assert "metrics.json" in text and "example" in text
    examples = re.findall(rf"landing-jax {command} (experiments/\S+\.toml)", text)
    assert examples, text
    for path in examples:
        kind = plan(root / path).kind  # the config exists and validates
        assert command == "run" or kind == command, path


def test_run_help_lists_every_kind():
    from landing_jax.experiments.cli import KIND_HELP
    from landing_jax.experiments.runner import KINDS

    assert list(KIND_HELP) == list(KINDS)
    text = build_parser()._subparsers._group_actions[0].choices["run"].format_help()
    for kind in KINDS:
        assert re.search(rf"^  {kind} +\S", text, re.M), kind


def test_landing_table_for_gears_that_never_touch():
    metrics = {
        "contact": "exact",
        "peak_load_factor": 1.5,
        "bottomed": {"a": True, "b": None, "c": False},
        "peak_force_lb": {"a": 12345.678, "b": 0.0, "c": 0.0},
        "max_stroke_ft": {"a": 0.25, "b": None, "c": None},
        "first_contact_s": {"a": 0.0125, "b": None, "c": None},
    }
    lines = landing_table(metrics).splitlines()
    assert lines[0] == "contact: exact   peak load factor: 1.500"
    assert len({len(r) for r in lines[1:5]}) == 1
    assert lines[2].split() == ["a", "12345.7", "3.000", "0.01250"]
    assert lines[3].split() == ["b", "0.0", "—", "no", "contact"]
    assert lines[4] == lines[3].replace("b", "c", 1)
    assert lines[5] == "bottomed: a yes, b not checked (no stroke_ft), c no"
    del metrics["bottomed"]
    assert len(landing_table(metrics).splitlines()) == 5


def test_units_block_takes_the_innermost_unit():
    metrics = {
        "units": {"stale": "x"},
        "peak_force_lb": {"nose": {"p50": 1.0, "max": 2.0, "phase_of_max_deg": 90.0}},
        "spearman_worst_load_vs_parameter": {"sink_rate_ft_s": 0.5},
        "worst_case": {"case": 3, "gear": "nose", "parameters": {"pitch_deg": 2.0}},
        "changes": [{"t_s": 0.1, "state": {"theta_dot_rad_s": 0.0}}],
        "ok": True,
        "parameters": {"damping_lb_s_ft.nose": 1500.0},
        "mystery": {"x": 1.0},
    }
    assert units_block(metrics) == {
        "peak_force_lb": "lbf, the deck's reaction on the gear, >= 0 (the gear only pushes)",
        "phase_of_max_deg": "deg",
        "spearman_worst_load_vs_parameter": "1 (Spearman rank correlation, -1 to 1)",
        "case": "case index (row of cases.csv, from 0)",
        "pitch_deg": "deg, positive nose-up",
        "t_s": "s",
        "theta_dot_rad_s": "rad/s, positive nose-up",
        "damping_lb_s_ft": "lbf·s/ft",
    }
    assert missing_units(metrics) == ["mystery.x"]
    assert missing_units(metrics, {"mystery": "widgets"}) == []

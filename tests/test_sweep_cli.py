"""`landing-jax sweep` / `sensitivity` end to end on a small config (shapes and settings shared
with test_batch.py and test_sensitivity.py, so nothing but the worst-case plot compiles anew)."""

import csv
import json
import re

import numpy as np
import pytest
from helpers import approx

import landing_jax as lj
from landing_jax.io.cli import main
from landing_jax.io.cli_batch import SENSITIVITY_EPILOG, SWEEP_EPILOG, run_sensitivity, run_sweep
from landing_jax.io.config import read_config
from landing_jax.io.units import missing_units

CONFIG = """
kind = "sweep"
name = "tiny_sweep"
seed = 11

[aircraft]
preset = "kolar2003"
[gear.left_main]
damping_lb_s_ft = 3000.0
[gear.right_main]
damping_lb_s_ft = 3000.0
[gear.nose]
damping_lb_s_ft = 3000.0

[deck]
model = "spectral"
sea_state = 5
touchdown_aft_ft = 150.0

[cases]
count = 32
chunk_size = 32
sea_state = 5
[cases.ranges]
sink_rate_ft_s = [10.0, 24.6]
pitch_deg = [0.0, 6.0]
roll_deg = [-3.0, 3.0]
time_offset_s = [0.0, 600.0]

[solver]
duration_s = 0.3
rtol = 1e-10
atol = 1e-12
max_steps = 512

[sweep]
sensitivity_cases = 3

[sensitivity]
count = 3
"""


@pytest.fixture(scope="module")
def config(tmp_path_factory):
    path = tmp_path_factory.mktemp("cfg") / "tiny_sweep.toml"
    path.write_text(CONFIG)
    return path


@pytest.fixture(scope="module")
def sweep(config, tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep")
    assert main(["sweep", str(config), "--out", str(out), "--quiet"]) == 0
    return out


def _rows(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def test_sweep_writes_tables_metrics_and_figures(sweep):
    for name in (
        "cases.csv",
        "metrics.json",
        "resolved.json",
        "peak_load_hist.png",
        "peak_load_vs_parameters.png",
        "elasticity_heatmap.png",
        "worst_case.png",
    ):
        assert (sweep / name).stat().st_size > 0, name
    rows = _rows(sweep / "cases.csv")
    metrics = json.loads((sweep / "metrics.json").read_text())
    assert len(rows) == 32 == metrics["count"]
    for col in (
        "sink_rate_ft_s",
        "hs_ft",
        "time_offset_s",
        "relative_sink_ft_s",
        "right_main_peak_force_lb",
        "nose_first_contact_s",
        "solver_steps",
    ):
        assert col in rows[0], col
    for gear in lj.TRICYCLE:
        f = np.array([float(r[f"{gear}_peak_force_lb"]) for r in rows])
        for q in (50, 95, 99):
            assert metrics["peak_force_lb"][gear][f"p{q}"] == approx(np.percentile(f, q))
        assert metrics["peak_force_lb"][gear]["max"] == f.max()
    worst = metrics["worst_case"]
    row = rows[worst["case"]]
    assert float(row[f"{worst['gear']}_peak_force_lb"]) == worst["peak_force_lb"]
    assert worst["peak_force_lb"] == max(m["max"] for m in metrics["peak_force_lb"].values())
    assert float(row["sink_rate_ft_s"]) == worst["parameters"]["sink_rate_ft_s"]
    relative = [float(r["sink_rate_ft_s"]) - float(r["deck_velocity_down_ft_s"]) for r in rows]
    np.testing.assert_allclose([float(r["relative_sink_ft_s"]) for r in rows], relative)
    assert set(metrics["mean_force_elasticity"]) == set(lj.TRICYCLE)
    assert {r["status"] for r in rows} == {"ok"} and metrics["failed"] == 0
    assert metrics["status"]["ok"] == 32
    for name in ("cases.csv", "metrics.json"):  # no -0.0 anywhere (a zero load is 0.0)
        assert not re.search(r"-0\.0(?!\d)", (sweep / name).read_text()), name
    # units: every number of metrics.json has one; the deck velocity's sign is in its name
    assert missing_units(metrics) == [] and next(iter(metrics)) == "units"
    assert "positive DOWN" in metrics["units"]["deck_velocity_down_ft_s"]
    assert metrics["units"]["spearman_worst_load_vs_parameter"].startswith("1 (Spearman")
    assert metrics["units"]["hs_ft"] == "ft" and metrics["units"]["case"].startswith("case index")
    gears = "|".join(metrics["peak_force_lb"])
    for f in sweep.iterdir():  # `sweep --help` names every file the sweep writes
        name = re.sub(rf"^worst_({gears})\.", "worst_<gear>.", f.name)
        assert f.name == ".landing_jax_run" or name in SWEEP_EPILOG, f.name


def test_sweep_matches_the_library_and_is_deterministic(sweep, config, tmp_path, capsys):
    raw = read_config(config)
    cases = lj.cases_from_config(raw, str(config))
    rows = _rows(sweep / "cases.csv")
    np.testing.assert_array_equal(
        [float(r["hs_ft"]) for r in rows], np.asarray(cases.parameters["hs_ft"])
    )
    raw["sweep"]["figures"] = False
    capsys.readouterr()
    metrics = run_sweep(raw, str(config), tmp_path, progress=True)
    # a line on stderr as each stage starts, the sensitivities' too (~30 s of the sweep)
    err = capsys.readouterr().err
    stages = re.findall(r"^landing-jax sweep \[ *[\d.]+ s\]: (\w+)", err, re.M)
    assert stages == ["solving", "writing", "worst", "sensitivities", "done"], err
    assert (tmp_path / "metrics.json").read_bytes() == (sweep / "metrics.json").read_bytes()
    assert (tmp_path / "cases.csv").read_bytes() == (sweep / "cases.csv").read_bytes()
    assert metrics["count"] == 32


def test_sensitivity_command(config, tmp_path):
    metrics = run_sensitivity(read_config(config), str(config), tmp_path, progress=False)
    rows = _rows(tmp_path / "jacobians.csv")
    assert len(rows) == 3 * 3 and metrics["count"] == 3
    assert (tmp_path / "elasticity_heatmap.png").stat().st_size > 0
    e = [float(r["elasticity_force.weight_lb"]) for r in rows if r["gear"] == "nose"]
    assert metrics["mean_force_elasticity"]["nose"]["weight_lb"] == approx(np.mean(e))
    mean = _rows(tmp_path / "elasticity_mean.csv")
    assert [r["gear"] for r in mean] == list(lj.TRICYCLE)
    assert missing_units(metrics) == [] and metrics["units"]["weight_lb"] == "lbf"
    for f in tmp_path.iterdir():  # `sensitivity --help` names every file it writes
        assert f.name in SENSITIVITY_EPILOG, f.name


def test_bad_config_exits_2(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(CONFIG.replace("sink_rate_ft_s = [10.0, 24.6]", "sink_rate = [10.0, 24.6]"))
    assert main(["sweep", str(bad), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "bad.toml: [cases.ranges]" in err and "sink_rate_ft_s" in err


def test_spearman_matches_scipy_and_is_null_for_constant_parameters():
    from scipy.stats import spearmanr

    from landing_jax.io.cli_batch import _spearman

    rng = np.random.default_rng(3)
    x = np.round(rng.uniform(0, 5, 40))  # ties
    y = x**2 + rng.normal(0, 3, 40)
    assert _spearman(x, y) == approx(spearmanr(x, y).statistic, rel=1e-12)
    assert _spearman(np.zeros(40), y) is None


def test_sweep_writes_the_worst_cases_histories(sweep):
    """worst_case.csv and worst_<gear>.csv: the history of the case with the largest peak (of
    any gear, and of each gear), re-solved: its force on the output grid peaks at cases.csv's
    peak (the continuous solution's), n_z = sum F / W, the deck under each gear is a column."""
    metrics = json.loads((sweep / "metrics.json").read_text())
    rows = _rows(sweep / "cases.csv")
    assert set(metrics["worst_case_per_gear"]) == set(lj.TRICYCLE)
    stems = {"worst_case": metrics["worst_case"]["gear"]} | {f"worst_{g}": g for g in lj.TRICYCLE}
    for stem, gear in stems.items():
        assert (sweep / f"{stem}.png").stat().st_size > 0, stem
        hist = _rows(sweep / f"{stem}.csv")
        w = metrics["worst_case"] if stem == "worst_case" else metrics["worst_case_per_gear"][gear]
        peak = float(rows[w["case"]][f"{gear}_peak_force_lb"])
        assert w["peak_force_lb"] == peak
        assert peak == max(float(r[f"{gear}_peak_force_lb"]) for r in rows)
        col = lambda name: np.array([float(r[name]) for r in hist])
        # grid peak vs the interpolated peak of the continuous solution: measured <= 2e-5 below
        grid_peak = col(f"{gear}_force_lb").max()
        assert grid_peak <= peak * (1 + 1e-9) and grid_peak == approx(peak, rel=2e-4)
        total = sum(col(f"{g}_force_lb") for g in lj.TRICYCLE)
        assert col("n_z") == approx(total / 13_700.0, rel=1e-12, abs=1e-15)
        for g in lj.TRICYCLE:
            assert f"{g}_deck_displacement_ft" in hist[0] and f"{g}_stroke_rate_ft_s" in hist[0]
        assert np.ptp(col(f"{gear}_deck_displacement_ft")) > 0  # a moving (spectral) deck

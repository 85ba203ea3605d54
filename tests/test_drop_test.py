"""Experiment kind `drop_test` (landing_jax/experiments/drop_test.py) on the tiny version of
experiments/drop_test_oleo.toml (801 output points, one sink rate): end to end through the
runner, the tuned gear's efficiency against the textbook band, the energy balance, and the strut
with its orifice opened up against the closed-form energy balance of the air spring alone.
Every drop here has the same shapes and settings, so the module compiles one solve (~12 s)."""

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest
from helpers import approx

from landing_jax._aircraft import GRAVITY_FT_S2
from landing_jax._modal import bisect_root
from landing_jax.experiments import drop_test as dt
from landing_jax.experiments.runner import run_experiment
from landing_jax.io.config import _merge, read_config
from landing_jax.io.schema import ConfigError
from landing_jax.io.units import missing_units

CONFIG = Path(__file__).resolve().parents[1] / "experiments" / "drop_test_oleo.toml"
SOURCE = str(CONFIG)
P_ATM_PSI = 14.696

ENERGY_RTOL = 2e-4
"""|energy residual| at max stroke, relative to 1/2 m v^2, on 801 output points: trapezoid
work integrals, error O(dt^2) with dt = 6.25e-4 s. Measured -6.5e-5 (801 points) and -1.1e-6
(the real config's 4001 points: 25 times finer in dt^2, as the trapezoid error predicts)."""

OPEN = {"orifice_diameter_in": 50.0, "rebound_orifice_diameter_in": 50.0, "seal_friction_lb": 0.0}
"""The orifices opened up (oil force ~1e-6 of the air spring's) and no friction: the strut is
its air spring alone, a conservative system."""


def tiny_raw(gear=None, **over):
    raw = _merge(read_config(CONFIG), dt.TINY)
    if gear:
        raw = _merge(raw, {"gear": {"main": gear}})
    return _merge(raw, over)


def drop(raw, v):
    sim, _ = dt._resolve(raw, SOURCE)
    traj = dt.simulate_drop(sim, v)
    cols, m = dt.analyse_drop(sim, traj, v)
    return sim, traj, cols, m


def air_closed_form(g):
    """(F_air(s), integral_0^s F_air ds) of the polytropic spring, written out (lbf, ft lbf)."""
    p0, v0 = g["air_precharge_psi"] * 144.0, g["air_volume_in3"] / 1728.0
    a, n = g["piston_area_in2"] / 144.0, g["polytropic_exponent"]
    pa = P_ATM_PSI * 144.0

    def force(s):
        return p0 * a * (v0 / (v0 - a * s)) ** n - pa * a

    def energy(s):
        return p0 * v0 / (n - 1.0) * ((v0 / (v0 - a * s)) ** (n - 1.0) - 1.0) - pa * a * s

    return force, energy


def read_csv(path):
    with open(path) as f:
        rows = list(csv.DictReader(f))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    """The tiny config through the runner, as `landing-jax run` runs it."""
    d = tmp_path_factory.mktemp("drop_test")
    cfg = d / "tiny.toml"
    cfg.write_text(
        f'extends = "{CONFIG}"\nname = "drop_tiny"\n[solver]\nn_output = 801\n'
        "[drop_test]\nsink_rates_ft_s = []\n"
    )
    out, metrics = run_experiment(cfg, out=d / "run", progress=False)
    return cfg, out, metrics


def test_runner_end_to_end_and_byte_identical(tiny_run, tmp_path):
    cfg, out, metrics = tiny_run
    for f in (
        "metrics.json",
        "drop_10_ft_s.csv",
        "load_stroke.png",
        "history.png",
        "resolved.json",
        "env.json",
        "log.txt",
    ):
        assert (out / f).is_file(), f
    resolved = json.loads((out / "resolved.json").read_text())
    assert resolved["kind"] == "drop_test"
    on_disk = json.loads((out / "metrics.json").read_text())  # every number has its unit
    assert missing_units(on_disk) == [] and on_disk["units"]["strut_efficiency"].startswith("1")
    assert resolved["config"]["drop_test"]["sink_rates_ft_s"] == [10.0]
    assert metrics["design_sink_rate_ft_s"] == 10.0 and len(metrics["drops"]) == 1
    cols = read_csv(out / "drop_10_ft_s.csv")
    assert len(cols["time_s"]) == 801 and cols["time_s"][-1] == 0.5
    # the CSV's air-spring column is the closed form at the CSV's stroke
    force, _ = air_closed_form(resolved["config"]["gear"]["main"])
    np.testing.assert_allclose(cols["air_spring_force_lb"], force(cols["stroke_ft"]), rtol=1e-12)
    # a second run of the same config: byte-identical numbers and tables
    again = tmp_path / "again"
    dt.run(read_config(cfg), str(cfg), again, progress=False)
    for f in ("metrics.json", "drop_10_ft_s.csv"):
        assert (again / f).read_bytes() == (out / f).read_bytes(), f


# docs/experiments.md's drop-test table, the 10 ft/s row (and the text around it), as printed:
# (metrics key, printed value, half a unit of its last printed digit). The docs' run has 4001
# output points, the tiny run 801: measured 6e-5 apart in efficiency, and the grid peak of the
# ground force 0.2 lbf below the 4001-point one (16,489.5 here), hence its 1 lbf.
DOCS_10_FT_S = (
    ("strut_efficiency", 0.827, 5e-4),
    ("gear_efficiency", 0.792, 5e-4),
    ("peak_strut_force_lb", 16_173.0, 0.5),
    ("peak_ground_force_lb", 16_686.0, 1.0),
    ("load_factor", 2.76, 5e-3),
    ("max_stroke_ft", 0.666, 5e-4),
    ("stroke_used_fraction", 0.83, 5e-3),
    ("max_tyre_deflection_ft", 0.083, 5e-4),
    # the peak's grid sample: 0.2062 on the page's 4001 points, 0.2046 on this run's 801
    ("peak_stroke_fraction", 0.21, 7e-3),
    ("damping_share_at_peak", 0.74, 5e-3),
    ("air_force_at_peak_lb", 4_191.0, 10.0),  # at that sample: 4,191 (4001 points), 4,185 (801)
    ("time_of_lift_off_s", 0.24, 5e-3),
    ("time_of_top_out_s", 0.44, 5e-3),
    ("rebound_speed_at_top_out_ft_s", 3.7, 5e-2),
)
DOCS_GEAR = (
    ("static_pressure_psia", 408.0, 0.5),
    ("full_stroke_pressure_psia", 1_468.0, 0.5),
    ("compression_ratio", 5.0, 0.05),
)


def test_the_docs_10_ft_s_row_as_printed(tiny_run):
    """docs/experiments.md, "Drop test of an oleo gear": the 10 ft/s row of its table, the
    air-spring force at the peak, lift-off and top-out times and the rebound speed, and the
    gear's pressures and compression ratio, each to the rounding the page prints them with."""
    m = tiny_run[2]
    for table, rows in ((m["design"], DOCS_10_FT_S), (m["gear"], DOCS_GEAR)):
        for key, printed, half_unit in rows:
            assert table[key] == approx(printed, abs=half_unit), (key, table[key])
    assert not m["design"]["bottomed"] and m["design"]["topped_out_on_rebound"]


def test_efficiency_of_the_tuned_gear_is_in_the_textbook_band(tiny_run):
    """Currey (1988) ch. 5 / Conway (1958): oleo-pneumatic efficiency 0.75-0.90; the tuned
    strut at FAR 25.473's 10 ft/s (measured 0.8267 on 4001 points)."""
    m = tiny_run[2]["design"]
    lo, hi = dt.TEXTBOOK_EFFICIENCY_BAND
    assert (lo, hi) == (0.75, 0.90)
    assert lo <= m["strut_efficiency"] <= hi and m["strut_efficiency_in_textbook_band"]
    # strut and tyre in series: the tyre (a linear spring, efficiency 1/2) lowers the gear's
    assert 0.5 < m["gear_efficiency"] < m["strut_efficiency"]
    # it does not bottom at the limit sink rate, and the (early) peak is the orifice's
    assert not m["bottomed"] and m["max_stroke_ft"] < 0.8
    assert m["peak_stroke_fraction"] < 0.5 and m["damping_share_at_peak"] > 0.5
    assert m["load_factor"] == approx(m["peak_ground_force_lb"] / 6050.0, rel=1e-14)
    # the grid's peaks against the solver's (located between output points)
    assert m["peak_ground_force_lb"] == approx(m["solver_peak_ground_force_lb"], rel=1e-4)
    assert m["max_stroke_ft"] == approx(m["solver_peak_stroke_ft"], rel=1e-5)
    # with lift = weight, the air spring pushes the strut back to top-out on the rebound
    assert m["topped_out_on_rebound"] and m["time_of_top_out_s"] > m["time_of_max_stroke_s"]


def test_energy_balance_at_max_stroke(tiny_run):
    """1/2 m v^2 + work of weight less lift = strut work + tyre work + kinetic energy left."""
    m = tiny_run[2]["design"]
    e = m["energy_ft_lb"]
    assert e["kinetic_at_contact"] == approx(0.5 * 6050.0 / GRAVITY_FT_S2 * 100.0, rel=1e-14)
    assert abs(e["residual_relative"]) < ENERGY_RTOL
    # lift = weight: the net force of weight less lift is the unsprung weight, over the stroke
    assert e["work_of_weight_less_lift"] == approx(-150.0 * m["max_stroke_ft"], rel=1e-9)
    assert e["strut_dissipated"] > 0 and e["kinetic_at_max_stroke"] < 1e-3 * e["kinetic_at_contact"]


def test_energy_balance_with_gravity_work():
    """lift_ratio = 0.5: the weight less lift does work on the dropped mass; same balance."""
    raw = tiny_raw(aircraft={"lift_ratio": 0.5})
    _, _, _, m = drop(raw, 10.0)
    e = m["energy_ft_lb"]
    assert e["work_of_weight_less_lift"] > 0.2 * e["kinetic_at_contact"]
    assert abs(e["residual_relative"]) < ENERGY_RTOL


@pytest.fixture(scope="module")
def open_drops():
    """The strut with its orifices opened up, at 7 ft/s (it bottoms at 10 ft/s: the air spring
    alone stores 6,370 ft lbf over the stroke), unsprung weight 150 lb and a quarter of it."""
    v = 7.0
    return v, {wu: drop(tiny_raw(dict(OPEN, unsprung_weight_lb=wu)), v) for wu in (150.0, 37.5)}


def test_open_orifice_conserves_energy_with_the_closed_form_air_spring(open_drops):
    """Conservative strut: at max stroke, 1/2 m v^2 = integral F_air ds (closed form, from the
    free-flight extension s_0) + top-out stop energy + tyre energy + kinetic energy - work of
    weight less lift; exact up to the solver's tolerance."""
    v, drops = open_drops
    for wu, (sim, traj, cols, m) in drops.items():
        g = sim.resolved["gear"]["main"]
        _, energy = air_closed_form(g)
        i = int(np.argmax(cols["stroke_ft"]))
        s0, sm = cols["stroke_ft"][0], cols["stroke_ft"][i]
        # the stop's energy at s_0 (it holds the pre-charge load), by quadrature of its force
        grid = np.linspace(s0, 0.0, 20001)
        stop = -np.trapezoid(np.asarray(sim.aircraft.gear.stop_force_lb(grid[:, None]))[:, 0], grid)
        ms, mu = (6050.0 - wu) / GRAVITY_FT_S2, wu / GRAVITY_FT_S2
        z_dot, s_dot = np.asarray(traj.q_dot[i, 0]), np.asarray(traj.stroke_rate_ft_s[i, 0])
        kinetic = 0.5 * ms * z_dot**2 + 0.5 * mu * (z_dot - s_dot) ** 2
        tyre = cols["ground_force_lb"][i] ** 2 / (2.0 * g["tyre_stiffness_lb_ft"])
        lhs = energy(sm) - energy(s0) + tyre + kinetic + wu * (sm - s0) - stop
        # measured 3.0e-6 (rtol 1e-7 solve; the 801-point grid's max-stroke sample)
        assert lhs == approx(0.5 * 6050.0 / GRAVITY_FT_S2 * v * v, rel=1e-5), wu
        assert not m["bottomed"]
        assert m["energy_ft_lb"]["strut_dissipated"] == approx(0.0, abs=1e-4 * energy(sm))
        # the efficiency of a pure air spring: integral F ds / (F(s_m) s_m), closed form
        force, _ = air_closed_form(g)
        eta = (energy(sm) - energy(s0) - stop) / (force(sm) * (sm - s0))
        assert m["strut_efficiency"] == approx(eta, rel=5e-5), wu  # measured <= 6.1e-6


def test_open_orifice_max_stroke_matches_the_quasi_static_closed_form(open_drops):
    """1/2 m_s v^2 = integral_0^s F_air ds + F_air(s)^2 / (2 k_t): the sprung mass's energy into
    the air spring and a quasi-static tyre. The wheel breaks the assumption: it hits the deck at
    v and, with no oil to damp it, rings on its tyre (wheel hop, force amplitude
    dF = v sqrt(m_u k_t) from its impact), so at the max-stroke instant the tyre holds
    F dF / k_t + dF^2 / (2 k_t) more or less than the quasi-static F^2 / (2 k_t), and the wheel's
    own 1/2 m_u v^2 and the work of weight less lift, m_u g s, enter. The error is therefore
    O(sqrt(m_u / m)), not O(m_u / m): measured +3.1% in stroke at m_u / m = 0.025, +1.6% at a
    quarter of it (the ratio 0.52 ~ sqrt(1/4))."""
    v, drops = open_drops
    err = {}
    for wu, (sim, _, _, m) in drops.items():
        g = sim.resolved["gear"]["main"]
        force, energy = air_closed_form(g)
        k = g["tyre_stiffness_lb_ft"]
        ms, mu = (6050.0 - wu) / GRAVITY_FT_S2, wu / GRAVITY_FT_S2
        s_cf = bisect_root(
            lambda s: energy(s) + force(s) ** 2 / (2 * k) - 0.5 * ms * v * v, 0.0, 0.8
        )
        sm = m["max_stroke_ft"]
        mismatch = energy(sm) + force(sm) ** 2 / (2 * k) - 0.5 * ms * v * v
        hop = v * math.sqrt(mu * k)
        bound = force(sm) * hop / k + hop**2 / (2 * k) + 0.5 * mu * v * v + wu * sm
        assert abs(mismatch) < bound, wu
        err[wu] = sm / s_cf - 1.0
        assert 0 < err[wu] < 0.3 * math.sqrt(wu / 6050.0), wu  # measured 0.20 sqrt(m_u / m)
    # the mismatch is the wheel's: a quarter of the unsprung mass, about half the error
    assert 0.3 < err[37.5] / err[150.0] < 0.7


def test_check_resolves_and_rejects():
    r = dt.check(read_config(CONFIG), SOURCE)
    assert r["drop_test"]["sink_rates_ft_s"] == [6.0, 8.0, 10.0, 12.0, 15.0]
    assert r["drop_test"]["design_sink_rate_ft_s"] == 10.0
    assert r["gear"]["main"]["orifice_diameter_in"] == 0.75
    bad = [
        (
            {"drop_test": {"sink_rate_ft_s": [5.0]}},
            r"\[drop_test\]: unknown key 'sink_rate_ft_s' \(did you mean 'sink_rates_ft_s'\?\)",
        ),
        ({"drop_test": {"sink_rates_ft_s": [5.0, -1.0]}}, r"\[drop_test\] sink_rates_ft_s"),
        (
            {"gear": {"nose": dict(read_config(CONFIG)["gear"]["main"], x_ft=5.0)}},
            r"a drop test drops one gear; got 2 \(main, nose\)",
        ),
        ({"gear": {"main": {"x_ft": 1.0}}}, r"\[gear.main\] x_ft = 1.0: the dropped gear sits"),
        ({"deck": {"model": "sinusoidal"}}, r"\[deck\] model = 'sinusoidal'"),
        ({"touchdown": {"pitch_deg": 2.0}}, r"\[touchdown\] pitch_deg = 2.0"),
        ({"touchdown": {"sink_rate_ft_s": 0.0}}, r"needs a positive sink rate"),
        ({"kind": "simulate"}, r"this module runs 'drop_test'"),
    ]
    for over, words in bad:
        with pytest.raises(ConfigError, match=words):
            dt.check(_merge(read_config(CONFIG), over), SOURCE)

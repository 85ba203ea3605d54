"""The `reproduce_paper` experiment (landing_jax/experiments/reproduce.py) on its own config:
Kolar (2003)'s eigenvalue, tau1 and tau2 against the paper, the modal solution and a closed form
of phase I; files, determinism and config errors. The config's solver settings equal
tests/helpers.py EXACT (one exact-mode compile serves the whole module; it would also serve
test_paper_phases.py but for the weakly typed gear arrays of `lj.kolar2003()`, which the
config-built aircraft does not have)."""

import copy
import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest
from helpers import EXACT, approx
from scipy.optimize import brentq
from test_closed_forms import paper_eigenvalues

import landing_jax as lj
from landing_jax.experiments import reproduce as rp
from landing_jax.io.config import read_config
from landing_jax.io.units import missing_units

CONFIG = Path(__file__).resolve().parents[1] / "experiments" / "kolar2003_reproduction.toml"
FILES = (
    "metrics.json",
    "phases.csv",
    "history.csv",
    "kolar2003_phases.png",
    "kolar2003_landing.png",
    "kolar2003_damped.png",
)

# the paper's numbers (Kolar 2003, section 3)
W, A, B, C, IXX, IYY, K, V = 13_700.0, 12.2867, 1.6167, 12.7933, 5_200.0, 19_000.0, 3e5, 24.6
M = W / lj.GRAVITY_FT_S2


@pytest.fixture(scope="module")
def raw():
    return read_config(CONFIG)


@pytest.fixture(scope="module")
def result(raw, tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce")
    metrics = rp.run(raw, str(CONFIG), out, progress=False)
    return out, metrics


def _phase_one_tau1(roll_rad):
    """tau1 from the closed form of phase I (right main alone, a 1-DOF spring):
    s_RM(t) = (v / w) sin(w t), and the left main falls dw_LM = v t - rho (v t - s_RM), with
    rho = g_LM M^-1 g_RM / g_RM M^-1 g_RM; it touches when dw_LM = c phi0."""
    inv_rm = 1 / M + B**2 / IYY + (C / 2) ** 2 / IXX
    rho = (1 / M + B**2 / IYY - (C / 2) ** 2 / IXX) / inv_rm
    w = math.sqrt(K * inv_rm)

    def gap(t):
        return V * t - rho * (V * t - V / w * math.sin(w * t)) - C * roll_rad

    return brentq(gap, 1e-6, 0.05, xtol=1e-15, rtol=1e-15)


def test_config_solver_settings_are_the_tests_exact(raw):
    sim = rp._sim(raw, str(CONFIG))
    assert sim.settings == EXACT


def test_eigenvalue_matches_the_paper(result):
    _, m = result
    lam = m["eigenvalues_rad2_s2"]["right_main"]
    closed = K * (1 / M + B**2 / IYY + (C / 2) ** 2 / IXX)
    assert lam[:2] == [0.0, 0.0]
    assert lam[2] == approx(closed, rel=1e-12)
    assert lam[2] == approx(3106.4131, abs=1e-4)
    assert abs(lam[2] - 3106) <= 0.5  # the paper's "3106", to its rounding
    row = m["comparison"][0]
    assert row["paper"] == 3106.0 and row["matches"] is True
    # every phase's eigenvalues are those of the paper's eqs. (6)-(8) for its contact set, written
    # out by hand (the paper prints only phase I's); and docs/experiments.md's table quotes phase
    # II's and III's non-zero ones to 0.1 (rad/s)^2
    quoted = {2: [1491.6, 4721.2], 3: [1318.9, 3260.9, 4721.2]}
    for p in m["phases"]:
        want = paper_eigenvalues(p["in_contact"])
        np.testing.assert_allclose(p["eigenvalues_rad2_s2"], want, rtol=1e-10, atol=1e-9)
        lam = np.asarray(p["eigenvalues_rad2_s2"])
        if len(p["in_contact"]) in quoted:
            np.testing.assert_allclose(lam[lam > 0], quoted[len(p["in_contact"])], atol=0.05)


def test_taus_exact_vs_modal_vs_closed_form(result):
    _, m = result
    assert m["contact_order"] == ["right_main", "left_main", "nose"]
    assert m["tau1_s"] == approx(m["tau1_modal_s"], rel=1e-6, abs=0)
    assert m["tau2_s"] == approx(m["tau2_modal_s"], rel=1e-6, abs=0)
    assert m["tau1_s"] == approx(_phase_one_tau1(math.radians(1.0)), rel=1e-9)
    assert m["tau1_s"] == approx(0.0088899, abs=1e-7)
    assert m["tau2_s"] == approx(0.0393507, abs=1e-7)
    cc = m["modal_cross_check"]
    assert cc["phase_sets_agree"] and cc["same_gears_touch"]
    assert cc["max_abs_phase_change_time_difference_s"] < 1e-9
    assert cc["max_abs_state_difference_at_phase_changes"] < 1e-8
    assert cc["max_rel_peak_force_difference"] < 1e-6


def test_attitude_study(result):
    """The roll that gives the paper's tau1, and the highest pitch with a nose touchdown."""
    _, m = result
    s = m["attitude_study"]
    roll = math.radians(s["roll_deg_for_paper_tau1"])
    assert _phase_one_tau1(roll) == approx(0.008, rel=1e-9)
    assert s["tau1_exact_s"] == approx(0.008, rel=1e-9)
    assert s["tau1_modal_s"] == approx(0.008, rel=1e-9)
    pmax = s["pitch_max_for_nose_contact_deg"]
    assert 3.9 < pmax < 4.0 and 0.07 < s["tau2_latest_s"] < 0.08
    nose = lj.kolar2003().gear_index("nose")
    for pitch, touches in ((pmax - 0.01, True), (pmax + 0.01, False)):
        td = lj.Touchdown.from_degrees(V, pitch, s["roll_deg_for_paper_tau1"])
        first = lj.modal_landing(lj.kolar2003(), td, 0.3).first_contact_s[nose]
        assert np.isfinite(first) == touches
        if touches:
            assert first <= s["tau2_latest_s"]
    assert s["above_bound_nose_never_returns"]
    # the right main's phase-I impulse at tau1: m_eff v (1 - cos w tau1), m_eff = k / w^2
    lam = K * (1 / M + B**2 / IYY + (C / 2) ** 2 / IXX)
    j = K / lam * V * (1 - math.cos(math.sqrt(lam) * 0.008))
    assert m["paper_state_10_impulse"]["landing_jax_lb_s"] == approx(j, rel=1e-7)


def test_the_docs_numbers_as_printed(result):
    """docs/experiments.md, "Kolar (2003) reproduced": every number it quotes from this run, to
    the rounding it prints (half a unit of the last digit): the fitted roll and the pitch bound,
    tau2's latest value, the impulse that eq. (10) implies (and how many times the spring's it
    is, and when the spring would reach it), the paper's zero-crossing criteria applied to our
    solution, the table's states, and the undamped and damped peaks and strokes."""
    _, m = result
    s, imp, crit = m["attitude_study"], m["paper_state_10_impulse"], m["paper_criteria"]
    rows = {r["quantity"]: r["landing_jax"] for r in m["comparison"]}
    printed = [
        (s["roll_deg_for_paper_tau1"], 0.896, 5e-4),
        (s["pitch_max_for_nose_contact_deg"], 3.954, 5e-4),
        (s["tau2_latest_s"], 0.0749, 5e-5),
        (imp["paper_from_z_dot_lb_s"], 2674.0, 0.5),
        (imp["paper_from_z_dot_lb_s"] / imp["landing_jax_lb_s"], 11.5, 0.05),
        (imp["time_right_main_gives_paper_impulse_s"], 0.030, 5e-4),
        (crit["roll_zero_crossing_s"], 0.027, 5e-4),
        (crit["pitch_zero_crossing_s"], 0.090, 5e-4),
        (m["tau1_s"], 0.00889, 5e-6),
        (m["tau2_s"], 0.0394, 5e-5),
        (rows["state at tau1 (eq. 10): z_dot"], 288.65, 5e-3),
        (rows["state at tau1 (eq. 10): phi_dot"], -0.2857, 5e-5),
        (rows["state at tau2 (eq. 11): theta"], 0.0440, 5e-5),
    ]
    for g, force, stroke_in, damped in (
        ("left_main", 219_828.0, 8.79, 172_631.0),
        ("right_main", 159_238.0, 6.37, 137_702.0),
        ("nose", 44_614.0, 1.78, 30_203.0),
    ):
        printed += [
            (m["peak_force_lb"][g], force, 0.5),
            (12 * m["peak_stroke_ft"][g], stroke_in, 5e-3),
            (m["damped"]["peak_force_lb"][g], damped, 0.5),
        ]
    for got, want, half_unit in printed:
        assert got == approx(want, abs=half_unit), (got, want)
    # eq. (10)'s z_dot and phi_dot imply the same impulse "to 0.1 %" (as rounded)
    assert abs(imp["paper_from_z_dot_lb_s"] / imp["paper_from_phi_dot_lb_s"] - 1) < 1.5e-3


def test_comparison_is_honest(result):
    _, m = result
    rows = {r["quantity"]: r for r in m["comparison"]}
    keys = {"quantity", "paper", "landing_jax", "relative_difference", "matches", "note"}
    assert all(keys <= set(r) and r["note"] for r in m["comparison"])
    tau1 = rows["tau1: left main touchdown"]
    assert tau1["paper"] == 0.008 and not tau1["matches"]
    assert tau1["relative_difference"] == approx(m["tau1_s"] / 0.008 - 1, rel=1e-12)
    assert not rows["tau2: nose touchdown"]["matches"]
    assert m["attitude_study"]["tau2_latest_s"] < 0.186
    # a row matches exactly when within half a unit of the paper's last digit
    for r in m["comparison"]:
        if r["landing_jax"] is not None:
            assert r["matches"] == (abs(r["landing_jax"] - r["paper"]) <= r["tolerance"] * 1.000001)
            assert r["note"].startswith("Matches" if r["matches"] else "Does not match")
    assert m["comparison_summary"]["matches"] == sum(r["matches"] for r in m["comparison"])


def test_files_and_phase_table(result):
    out, m = result
    for name in FILES:
        assert (out / name).stat().st_size > 0
    for name in FILES[3:]:
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    on_disk = json.loads((out / "metrics.json").read_text())
    assert on_disk["tau1_s"] == m["tau1_s"]
    assert missing_units(on_disk) == [] and on_disk["units"]["eigenvalues_rad2_s2"] == "rad²/s²"
    rows = list(csv.DictReader((out / "phases.csv").open()))
    assert [r["in_contact"] for r in rows[:3]] == [
        "right_main",
        "left_main+right_main",
        "left_main+right_main+nose",
    ]
    # the event is located 1e-10 ft past the crossing (the event hysteresis): ~4e-12 s after tau1
    assert float(rows[1]["t_start_s"]) == approx(m["tau1_s"], abs=1e-10)
    for r in rows:
        assert float(r["t_end_s"]) == approx(float(r["t_end_modal_s"]), abs=1e-9)
    hist = list(csv.DictReader((out / "history.csv").open()))
    assert len(hist) == EXACT.n_output
    assert {int(h["phase"]) for h in hist} == set(range(len(rows)))
    d = m["damped"]
    for g, f in d["peak_force_lb"].items():
        assert 0 < f < m["peak_force_lb"][g]


def test_metrics_and_tables_byte_identical(raw, result, tmp_path):
    out, _ = result
    rp.run(raw, str(CONFIG), tmp_path, progress=False)
    for name in ("metrics.json", "phases.csv", "history.csv"):
        assert (tmp_path / name).read_bytes() == (out / name).read_bytes(), name


def test_check_resolves_and_rejects(raw):
    resolved = rp.check(raw, "exp.toml")
    assert resolved["reproduce"]["modal_scan_step_s"] == 2e-5
    assert resolved["solver"]["contact"] == "exact"
    json.dumps(resolved)
    bad = copy.deepcopy(raw)
    bad["reproduce"]["atitude_study"] = True
    with pytest.raises(
        lj.ConfigError,
        match=r"exp\.toml: \[reproduce\]: unknown key "
        r"'atitude_study' \(did you mean 'attitude_study'",
    ):
        rp.check(bad, "exp.toml")
    cases = (
        (("solver", "contact", "smooth"), r"\[solver\] contact"),
        (("touchdown", "roll_deg", -1.0), r"\[touchdown\] pitch_deg, roll_deg"),
        (("reproduce", "damped", "yes"), r"\[reproduce\] damped = 'yes'"),
        (("deck", "model", "sinusoidal"), r"\[deck\] model"),
        (("touchdown", "gap_ft", 0.1), r"\[touchdown\] gap_ft"),
    )
    for (section, key, value), msg in cases:
        bad = copy.deepcopy(raw)
        bad[section][key] = value
        with pytest.raises(lj.ConfigError, match=msg):
            rp.check(bad, "exp.toml")
    bad = copy.deepcopy(raw)
    bad["gear"] = {"nose": {"damping_lb_s_ft": 100.0}}
    with pytest.raises(lj.ConfigError, match=r"\[gear.nose\] damping_lb_s_ft"):
        rp.check(bad, "exp.toml")

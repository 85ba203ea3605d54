"""Bad config input: every file, type, size and value a user can get wrong ends in a ConfigError
naming the file and the key (or a ConfigWarning, for attitudes the small-angle kinematics cannot
vouch for), before anything is drawn or solved. Specific regressions first, then a
property-based test (hypothesis) that mutates valid configs at random.

Nothing here solves or compiles a solve: configs are validated by the experiment kinds' `check`
(what `landing-jax run` does before it runs anything). Drawing the cases of a `[cases]` batch is
JAX work done after every check; `_no_drawing` replaces it, so no test compiles a batch shape.
"""

import contextlib
import copy
import dataclasses
import json
import math
import re
import warnings
from pathlib import Path
from types import SimpleNamespace
from unittest import mock

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import landing_jax as lj
from landing_jax import ConfigWarning
from landing_jax.experiments import benchmark, drop_test
from landing_jax.experiments.runner import KINDS, experiment_kind
from landing_jax.io import cases_config as _cases
from landing_jax.io.config import (
    MEMORY_LIMIT_BYTES,
    PYTHON_ONLY_SETTINGS,
    SOLVER_SCHEMA,
    read_config,
    settings_from_config,
    simulation_from_config,
)
from landing_jax.io.schema import ConfigError, is_finite_number, is_range, validate

ROOT = Path(__file__).resolve().parents[1]
SRC = "fuzz.toml"

SWEEP = {
    "kind": "sweep",
    "name": "fuzz",
    "description": "a small sweep",
    "seed": 1,
    "aircraft": {"preset": "kolar2003"},
    "gear": {
        "left_main": {"damping_lb_s_ft": 3000.0, "stroke_ft": 0.8},
        "nose": {"damping_lb_s_ft": 1500.0},
    },
    "touchdown": {"sink_rate_ft_s": 20.0, "pitch_deg": 3.0, "roll_deg": 1.0},
    "deck": {
        "model": "sinusoidal",
        "heave_amplitude_ft": 2.0,
        "heave_period_s": 8.0,
        "pitch_amplitude_deg": 1.0,
        "pitch_period_s": 7.0,
        "touchdown_aft_ft": 150.0,
    },
    "solver": {"duration_s": 0.3, "max_steps": 256, "rtol": 1e-6, "atol": 1e-8},
    "cases": {
        "count": 4,
        "chunk_size": 4,
        "generator": "latin_hypercube",
        "ranges": {
            "sink_rate_ft_s": [18.0, 24.6],
            "pitch_deg": [1.0, 5.0],
            "time_offset_s": [0.0, 60.0],
        },
    },
    "sweep": {"sensitivity_cases": 0, "figures": False},
}
"""A valid sweep config (linear gear, sinusoidal deck, a [cases] batch)."""
OLEO = read_config(ROOT / "experiments" / "drop_test_oleo.toml")
"""A valid oleo config (every oleo gear key), the drop test's."""
SPECTRAL = {
    "kind": "simulate",
    "aircraft": {"preset": "kolar2003"},
    "deck": {
        "model": "spectral",
        "hs_ft": 10.0,
        "modal_period_s": 9.0,
        "n_components": 8,
        "phase_seed": 3,
        "heading_deg": 150.0,
    },
    "solver": {"duration_s": 0.3},
}
"""A valid single landing on a spectral deck (every spectral key is a default or given)."""


@contextlib.contextmanager
def _no_drawing():
    """`[cases]` validated in full, the batch not drawn (a stand-in with its size)."""

    def fake(ranges, n, seed, generator, *args, **kwargs):
        n = 1 if n is None else n
        sink = ranges["sink_rate_ft_s"]
        sink = np.full(n, max(sink) if isinstance(sink, tuple) else sink)
        return SimpleNamespace(n_cases=n, touchdown=SimpleNamespace(sink_rate_ft_s=sink))

    with mock.patch.object(_cases, "generate_cases", fake):
        yield


def check(raw, source=SRC):
    """What `landing-jax run` validates before anything runs: the kind's `check`."""
    with _no_drawing():
        return KINDS[experiment_kind(raw, source)].check(raw, source)


def _with(base, path, value):
    raw = copy.deepcopy(base)
    table = raw
    for k in path[:-1]:
        table = table.setdefault(k, {})
    table[path[-1]] = value
    return raw


def _raises(raw, *words):
    with pytest.raises(lj.ConfigError) as e:
        check(raw)
    msg = str(e.value)
    for w in (SRC, *words):
        assert w in msg, (w, msg)
    return msg


# --- files ------------------------------------------------------------------------------------


def test_unreadable_files_name_the_file(tmp_path):
    cases = {
        "binary.toml": (b"\x00\x01\x7fELF\x02", "a binary file"),
        "latin1.toml": ('name = "café"\n'.encode("latin-1"), "not UTF-8 text (byte 0xe9"),
        "bad.toml": (b"[solver\nx = 1\n", "not valid TOML"),
        "deep.toml": (b"x = " + b"[" * 5000 + b"]" * 5000, "nested too deeply"),
    }
    for name, (data, words) in cases.items():
        (tmp_path / name).write_bytes(data)
        with pytest.raises(lj.ConfigError, match=re.escape(words)) as e:
            read_config(tmp_path / name)
        assert str(tmp_path / name) in str(e.value)
    with pytest.raises(lj.ConfigError, match=r"missing\.toml: config file not found"):
        read_config(tmp_path / "missing.toml")
    (tmp_path / "folder.toml").mkdir()
    with pytest.raises(lj.ConfigError, match=r"folder\.toml: a directory, not a config file"):
        read_config(tmp_path / "folder.toml")


def test_extends_chains_cycles_and_bad_parents(tmp_path):
    n = 1200  # each file extends the next: no RecursionError, the chain's limit
    for i in range(n):
        (tmp_path / f"c{i}.toml").write_text(f'extends = "c{i + 1}.toml"\n' if i < n - 1 else "")
    with pytest.raises(
        lj.ConfigError,
        match=r"c31\.toml: extends = 'c32\.toml': the extends "
        r"chain is longer than 32 files",
    ):
        read_config(tmp_path / "c0.toml")
    assert read_config(tmp_path / f"c{n - 32}.toml") == {}  # 32 files: fine
    (tmp_path / "a.toml").write_text('extends = "b.toml"\n')
    (tmp_path / "b.toml").write_text('extends = "a.toml"\n')
    with pytest.raises(
        lj.ConfigError,
        match=r"b\.toml: extends = 'a\.toml' makes a cycle "
        r"\(a\.toml -> b\.toml -> a\.toml\)",
    ):
        read_config(tmp_path / "a.toml")
    (tmp_path / "self.toml").write_text('extends = "self.toml"\n')
    with pytest.raises(lj.ConfigError, match=r"self\.toml: extends = 'self\.toml' makes a cycle"):
        read_config(tmp_path / "self.toml")
    (tmp_path / "latin1.toml").write_bytes('name = "café"\n'.encode("latin-1"))
    (tmp_path / "child.toml").write_text('extends = "latin1.toml"\n')
    with pytest.raises(
        lj.ConfigError,
        match=r"child\.toml: extends = 'latin1\.toml': .*latin1"
        r"\.toml: not UTF-8",
    ):
        read_config(tmp_path / "child.toml")
    (tmp_path / "sub").mkdir()
    for text, words in (
        ('extends = "sub"\n', "extends = 'sub': .*sub: a directory"),
        ("extends = 3\n", "extends = 3: expected a file name"),
        ('extends = "a\\u0000b"\n', r"extends = 'a\\x00b': expected a file"),
    ):
        (tmp_path / "p.toml").write_text(text)
        with pytest.raises(lj.ConfigError, match=r"p\.toml: " + words):
            read_config(tmp_path / "p.toml")


# --- seeds ------------------------------------------------------------------------------------


@pytest.mark.parametrize("value", ["abc", 1.5, 3.0, True, -1, 10**70, 2**32])
@pytest.mark.parametrize(
    "base, path, shown",
    [
        (SWEEP, ("seed",), "fuzz.toml: seed = "),
        (SWEEP, ("cases", "seed"), "[cases] seed = "),
        (SPECTRAL, ("deck", "phase_seed"), "[deck] phase_seed = "),
    ],
)
def test_bad_seeds_name_the_key(base, path, shown, value):
    msg = _raises(_with(base, path, value), shown + repr(value)[:20])
    assert "2**32 - 1" in msg


def test_bad_heldout_seed_names_the_key():
    import optimize._config as cfg

    for value in ("abc", -3, 10**70, 2.0):
        with pytest.raises(lj.ConfigError, match=r"\[optimize\] heldout_seed = "):
            cfg.optimize_options({"optimize": {"heldout_seed": value}}, SRC)


# --- sizes ------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "path, value, words",
    [
        (
            ("solver", "n_output"),
            10**9,
            ["[solver] n_output = 1000000000: one landing would hold ~", "GiB", "8 GiB limit"],
        ),
        (
            ("solver", "n_output"),
            1e9,
            ["[solver] n_output = 1000000000.0: expected an integer", "write it as an integer"],
        ),
        (("solver", "max_steps"), 10**9, ["[solver] max_steps = 1000000000", "8 GiB limit"]),
        (("solver", "max_steps"), 10**70, ["[solver] max_steps", "64-bit integer"]),
        (
            ("cases", "count"),
            2**40,
            ["[cases] count = 1099511627776: 1099511627776 cases x", "8 GiB limit"],
        ),
        (("cases", "chunk_size"), 10**6, ["[cases] chunk_size = 1000000", "8 GiB limit"]),
    ],
)
def test_sizes_that_cannot_fit_are_refused(path, value, words):
    raw = _with(SWEEP, path, value)
    if path[-1] == "chunk_size":
        raw["cases"]["count"] = 10**6
    _raises(raw, *words)


def test_memory_estimates_and_their_limit():
    # exact mode keeps a row buffer per contact phase: max_contact_changes multiplies it
    raw = _with(SWEEP, ("solver", "max_steps"), 10**6)
    check(raw)  # one smooth landing's rows: 1e6 x 13 floats, 0.1 GiB
    raw["solver"].update(contact="exact", max_contact_changes=100)
    _raises(raw, "[solver] max_steps = 1000000: one landing would hold ~9.78 GiB")
    grid = _with(SWEEP, ("cases", "generator"), "grid")
    grid["cases"].pop("count")
    grid["cases"]["levels"] = {"sink_rate_ft_s": 10**5, "pitch_deg": 10**5}
    _raises(grid, "[cases] levels = ", "50000000000 cases")  # x 5 time offsets
    _raises(
        _with(SPECTRAL, ("deck", "n_components"), 10**5),
        "[deck] n_components = 100000",
        "an integer in [1, 4096]",
    )
    assert MEMORY_LIMIT_BYTES == 8 * 2**30


def test_optimize_sizes_are_refused():
    from optimize.cli import build_problem

    raw = read_config(ROOT / "experiments" / "gear_sizing_ss5.toml")
    raw["deck"] = {"model": "still"}  # the sizes are refused before any deck matters
    del raw["cases"]["sea_state"]
    for key, value in (
        ("heldout_count", 10**9),
        ("eval_samples", 10**8),
        ("rebound_samples", 10**8),
    ):
        with pytest.raises(lj.ConfigError, match=rf"\[optimize\] {key} = {value}: .*8 GiB limit"):
            with _no_drawing():
                build_problem(_with(raw, ("optimize", key), value), SRC)


def test_other_kinds_sizes_are_refused():
    raw = read_config(ROOT / "experiments" / "deck_motion_effect.toml")
    for key, value in (("cases_per_sea_state", 2**40), ("n_phases", 2**40)):
        _raises(
            _with(raw, ("deck_motion", key), value), f"[deck_motion] {key} = {value}", "8 GiB limit"
        )
    raw = read_config(ROOT / "experiments" / "kolar2003_reproduction.toml")
    _raises(
        _with(raw, ("reproduce", "modal_scan_step_s"), 1e-300),
        "[reproduce] modal_scan_step_s = 1e-300",
        "at most 1e+07 points",
    )
    _raises(_with(raw, ("reproduce", "phase_plot_points"), 10**9), "[reproduce] phase_plot_points")


# --- physics ----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "path, value, words",
    [
        (
            ("solver", "rtol"),
            0.9,
            ["[solver] rtol = 0.9: expected a tolerance in [1e-14, 1e-3]", "2.77 Mlbf"],
        ),
        (("solver", "atol"), 0.9, ["[solver] atol = 0.9: expected a number in (0, 0.001]"]),
        (("solver", "rtol"), 1e-16, ["[solver] rtol = 1e-16", "round-off"]),
        (
            ("solver", "contact_width_ft"),
            100.0,
            [
                "[solver] contact_width_ft = 100.0: expected at most 0.00761 ft, half the static "
                "deflection (0.0152 ft",
                "weight_lb",
                "stiffness_lb_ft",
            ],
        ),
        (
            ("deck", "heave_period_s"),
            1e-6,
            ["[deck] heave_period_s = 1e-06: expected a period >= 1 s", "not ship motion"],
        ),
        (
            ("touchdown", "sink_rate_ft_s"),
            1e6,
            ["[touchdown] sink_rate_ft_s = 1000000.0", "[0, 50]", "beyond any aircraft"],
        ),
        (("solver", "duration_s"), 1e-300, ["[solver] duration_s = 1e-300", "[0.001, 60]"]),
        (("solver", "duration_s"), 1e9, ["[solver] duration_s = 1000000000.0", "[0.001, 60]"]),
        (("touchdown", "pitch_rate_deg_s"), 1e4, ["[touchdown] pitch_rate_deg_s", "<= 90"]),
        (("deck", "time_offset_s"), 1e12, ["[deck] time_offset_s", "<= 1e6"]),
        (
            ("solver", "checkpoints"),
            4096,
            ["[solver] checkpoints = 4096: expected at most max_steps = 256"],
        ),
    ],
)
def test_absurd_physics_is_refused_with_the_reason(path, value, words):
    _raises(_with(SWEEP, path, value), *words)


def test_contact_width_limits_follow_the_gear():
    # the paper's gear: W / sum k = 13,700 / 900,000 ft; half of it is the limit
    check(_with(SWEEP, ("solver", "contact_width_ft"), 0.0076))
    _raises(_with(SWEEP, ("solver", "contact_width_ft"), 0.0077), "at most 0.00761 ft")
    # exact contact has no switch width
    check(_with(_with(SWEEP, ("solver", "contact_width_ft"), 1.0), ("solver", "contact"), "exact"))
    # an oleo gear: its tyres' stiffness, and a tenth of its 0.8 ft stroke
    oleo = _with(OLEO, ("solver", "contact_width_ft"), 0.05)
    with pytest.raises(
        lj.ConfigError,
        match=r"contact_width_ft = 0\.05: expected at most "
        r"0\.0151 ft.*tyre_stiffness_lb_ft",
    ):
        simulation_from_config(oleo, SRC, sections={"drop_test"})


def test_spectral_sea_limits():
    _raises(_with(SPECTRAL, ("deck", "hs_ft"), 100.0), "[deck] hs_ft = 100.0", "(0, 65]")
    _raises(_with(SPECTRAL, ("deck", "modal_period_s"), 0.1), "[deck] modal_period_s = 0.1")
    _raises(_with(SPECTRAL, ("deck", "roll_natural_period_s"), 0.5), "roll_natural_period_s")


def test_attitudes_beyond_small_angles_warn_and_point_to_rigid():
    raw = _with(SWEEP, ("touchdown", "pitch_deg"), 44.9)
    with pytest.warns(
        ConfigWarning,
        match=r"\[touchdown\] pitch_deg = 44\.9: beyond the 15 deg.*"
        r"29% here.*kinematics = \"rigid\"",
    ):
        check(raw)
    raw["solver"]["kinematics"] = "rigid"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check(raw)  # rigid kinematics: no warning
        check(SWEEP)  # 3 deg: none either
    _raises(_with(SWEEP, ("touchdown", "roll_deg"), 45.0), "[touchdown] roll_deg = 45.0")


# --- [cases.ranges] ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    "name, spec, words",
    [
        ("sink_rate_ft_s", [-5.0, 10.0], ["[cases] ranges.sink_rate_ft_s = -5.0", "[0, 50]"]),
        (
            "sink_rate_ft_s",
            [10.0, 1e6],
            ["ranges.sink_rate_ft_s = 1000000.0", "beyond any aircraft"],
        ),
        ("gap_ft", [-1.0, 0.0], ["[cases] ranges.gap_ft = -1.0: expected a number >= 0"]),
        ("pitch_deg", [80.0, 89.0], ["[cases] ranges.pitch_deg = 80.0", "|pitch| < 45"]),
        ("heave_period_s", [1e-6, 8.0], ["ranges.heave_period_s = 1e-06", "period >= 1 s"]),
        ("time_offset_s", [0.0, 1e9], ["ranges.time_offset_s = 1000000000.0", "<= 1e6"]),
        ("pitch_rate_deg_s", 500.0, ["ranges.pitch_rate_deg_s = 500.0", "<= 90"]),
        ("roll_deg", [-3.0, "x"], ["ranges.roll_deg = [-3.0, 'x']", "[lo, hi]"]),
    ],
)
def test_ranges_pass_the_scalar_keys_checks(name, spec, words):
    _raises(_with(SWEEP, ("cases", "ranges", name), spec), *words)


def test_spectral_ranges_and_range_attitudes():
    raw = _with(SWEEP, ("deck",), {"model": "spectral", "sea_state": 5})
    _raises(
        _with(raw, ("cases", "ranges", "hs_ft"), [-1.0, 3.0]),
        "[cases] ranges.hs_ft = -1.0",
        "(0, 65]",
    )
    _raises(
        _with(raw, ("cases", "ranges", "modal_period_s"), [0.01, 9.0]),
        "ranges.modal_period_s = 0.01",
    )
    with pytest.warns(ConfigWarning, match=r"\[cases\] ranges\.pitch_deg = -20\.0: beyond"):
        check(_with(SWEEP, ("cases", "ranges", "pitch_deg"), [-20.0, 5.0]))


def test_python_api_keeps_its_checks():
    """SolverSettings built in Python keep their own (wider) limits and errors."""
    assert lj.SolverSettings(rtol=0.5, atol=0.5).tolerances == (0.5, 0.5)
    with pytest.raises(ValueError, match=r"solver\.rtol = 2\.0: expected a tolerance in \(0, 1\)"):
        lj.SolverSettings(rtol=2.0)
    with pytest.raises(ValueError, match=r"solver\.max_steps = 8"):
        lj.SolverSettings(max_steps=8)


REFUSED_BY_SETTINGS = {
    "duration_s": -1.0,
    "contact": "exakt",
    "contact_width_ft": 0.0,
    "rtol": 2.0,
    "atol": 0.0,
    "max_steps": 8,
    "max_contact_changes": 0,
    "n_output": 1,
    "smooth_peak_temperature": 0.0,
    "kinematics": "bent",
    "checkpoints": 0,
    "derivatives": "sideways",
}
"""For every SolverSettings field, a value its own rule refuses."""


def test_solver_schema_takes_the_settings_defaults_and_rules():
    """One source of truth: each [solver] key defaults to the SolverSettings field's default,
    and a value the settings refuse, the config refuses too, naming the key."""
    fields = [f.name for f in dataclasses.fields(lj.SolverSettings)]
    assert sorted(fields) == sorted(REFUSED_BY_SETTINGS)
    assert sorted(fields) == sorted([*SOLVER_SCHEMA, *PYTHON_ONLY_SETTINGS])
    default = lj.SolverSettings()
    for key, bad in REFUSED_BY_SETTINGS.items():
        with pytest.raises(ValueError, match=rf"solver\.{key} = "):
            lj.SolverSettings(**{key: bad})
        if key in PYTHON_ONLY_SETTINGS:
            with pytest.raises(ConfigError, match=rf"\[solver\]: unknown key '{key}'"):
                settings_from_config({"solver": {key: bad}}, "t.toml")
            continue
        assert SOLVER_SCHEMA[key].default == getattr(default, key)
        with pytest.raises(ConfigError, match=rf"t\.toml: \[solver\] {key} = "):
            settings_from_config({"solver": {key: bad}}, "t.toml")


@pytest.mark.parametrize("value", [math.inf, -math.inf, math.nan, True])
def test_one_finite_number_rule_for_keys_lists_and_ranges(value):
    """`is_finite_number`, the one test of a config number: a scalar key, a list's entry
    (drop_test's sink rates) and a range's endpoint (the benchmark's) are refused alike;
    finite numbers pass."""
    assert not is_finite_number(value) and not is_range([0.0, value])
    assert is_finite_number(1) and is_finite_number(-2.5) and is_range([1, 2.5])
    assert not is_range([2.0, 1.0]) and not is_range([1.0]) and not is_range((0.0, 1.0))
    with pytest.raises(ConfigError, match=r"\[drop_test\] sink_rates_ft_s"):
        validate({"sink_rates_ft_s": [10.0, value]}, drop_test.SCHEMA, "t.toml", "drop_test")
    with pytest.raises(ConfigError, match=r"\[benchmark\] sink_rate_ft_s = "):
        validate({"sink_rate_ft_s": [10.0, value]}, benchmark._schema(), "t.toml", "benchmark")


def test_every_experiment_config_is_within_the_limits():
    for path in sorted((ROOT / "experiments").glob("*.toml")):
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            check(read_config(path), str(path))


# --- property-based ---------------------------------------------------------------------------

TOML_LIKE = st.one_of(
    st.integers(min_value=-(2**70), max_value=2**70),
    st.sampled_from([0, 1, -1, 2, 16, 2**31, 2**40, 2**63, 10**70]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, 1e-300, 1e-16, 1e-6, 0.9, 1.0, 44.9, 100.0, 1e9, 1e300]),
    st.booleans(),
    st.text(max_size=12),
    st.dates(),
    st.lists(
        st.one_of(st.floats(-1e3, 1e3), st.integers(-10, 10), st.text(max_size=3)), max_size=4
    ),
    st.dictionaries(st.text(max_size=6), st.integers(0, 3), max_size=2),
)
"""Values a TOML file can hold (TOML has no null)."""
BASES = (SWEEP, OLEO, SPECTRAL)


def _paths(table, prefix=()):
    """Every (path, value) of a nested config, tables included."""
    for k, v in table.items():
        yield prefix + (k,), v
        if isinstance(v, dict):
            yield from _paths(v, prefix + (k,))


def _get(raw, path):
    for k in path:
        raw = raw[k]
    return raw


@st.composite
def malformed(draw):
    """(raw, op, path): a valid base config with one thing wrong (or right by chance)."""
    base = draw(st.sampled_from(BASES))
    raw = copy.deepcopy(base)
    paths = [p for p, _ in _paths(raw) if p[0] != "name"]  # names: the runner's plan()
    tables = [()] + [p for p, v in _paths(raw) if isinstance(v, dict)]
    lists = [p for p, v in _paths(raw) if isinstance(v, list) and v]
    op = draw(
        st.sampled_from(
            ["replace", "replace", "replace", "add", "delete", "swap"] + ["item"] * bool(lists)
        )
    )
    if op == "item":  # one entry of a list (a range's endpoint, a table's point)
        path = draw(st.sampled_from(lists))
        raw = _with(raw, path, list(_get(raw, path)))
        _get(raw, path)[draw(st.integers(0, len(_get(raw, path)) - 1))] = draw(TOML_LIKE)
        return raw, op, path
    if op == "add":
        path = draw(st.sampled_from(tables)) + (draw(st.text(min_size=1, max_size=10)),)
    elif op == "swap":  # a key of one section in another
        path = draw(st.sampled_from(tables)) + (draw(st.sampled_from(paths))[-1],)
    else:
        path = draw(st.sampled_from(paths))
    if op == "delete":
        _get(raw, path[:-1]).pop(path[-1], None)
    else:
        raw = _with(raw, path, draw(TOML_LIKE))
    return raw, op, path


@settings(
    max_examples=200, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow]
)
@given(malformed())
def test_malformed_configs_fail_with_a_config_error_naming_the_key(case):
    raw, op, path = case
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigWarning)
        try:
            check(raw)
        except lj.ConfigError as e:
            msg = str(e)
            assert SRC in msg, msg
            if op != "delete":  # a deleted key may leave another one missing
                key = path[-1]
                assert key in msg or repr(key) in msg, (path, msg)


def _toml_value(v) -> str:
    """A TOML literal of a str, bool, int, float or list of them."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return (
            "nan"
            if math.isnan(v)
            else ("inf" if v == math.inf else "-inf" if v == -math.inf else repr(v))
        )
    if isinstance(v, list):
        return "[" + ", ".join(map(_toml_value, v)) + "]"
    if isinstance(v, str):
        return json.dumps(v)  # a TOML basic string
    return str(v)


_KEYS = sorted({p[-1] for base in BASES for p, v in _paths(base) if not isinstance(v, dict)})
_SCALAR = st.one_of(
    st.integers(-(2**70), 2**70),
    st.floats(),
    st.booleans(),
    st.text(max_size=8),
    st.sampled_from([0, 1, 1e-300, 0.9, 44.9, 1e9, 2**40]),
)
TOML_FILES = st.dictionaries(  # section -> key -> value, written as TOML text
    st.sampled_from(sorted({p[0] for base in BASES for p, _ in _paths(base)}) + ["cases.ranges"]),
    st.dictionaries(
        st.sampled_from(_KEYS), st.one_of(_SCALAR, st.lists(_SCALAR, max_size=3)), max_size=4
    ),
    max_size=5,
).map(
    lambda secs: "\n".join(
        f"[{sec}]\n" + "".join(f"{k} = {_toml_value(v)}\n" for k, v in t.items())
        for sec, t in secs.items()
    ).encode()
)
"""Valid TOML (mostly) with real section and key names and any values."""


@settings(
    max_examples=100,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)
@given(
    st.one_of(
        st.binary(max_size=200),
        st.text(max_size=200).map(str.encode),
        st.lists(
            st.sampled_from(
                [
                    "[solver]",
                    "[touchdown]",
                    "[cases.ranges]",
                    "[[deck]]",
                    'kind = "simulate"',
                    "seed = 1979-05-27",
                    "duration_s = inf",
                    "n_output = 1e9",
                    "a = [[[1]]]",
                    "pitch_deg = [80, 89]",
                    'extends = "fuzz.toml"',
                    "x = {y = 1}",
                    "= 1",
                    'preset = "kolar2003"',
                    "[aircraft]",
                    "sink_rate_ft_s = -1",
                    "\ufeff",
                ]
            ),
            max_size=8,
        ).map(lambda lines: "\n".join(lines).encode()),
        TOML_FILES,
    )
)
def test_random_files_fail_with_a_config_error_naming_the_file(tmp_path, data):
    path = tmp_path / SRC
    path.write_bytes(data)
    try:
        raw = read_config(path)
    except lj.ConfigError as e:
        assert str(path) in str(e), str(e)
        return
    raw.setdefault("aircraft", {}).setdefault("preset", "kolar2003")  # else few get far
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigWarning)
        try:
            check(dict(raw, kind=raw.get("kind", "simulate")), str(path))
        except lj.ConfigError as e:
            assert str(path) in str(e), str(e)

"""Batched = looped on 64 mixed cases; sharded over 2 CPU devices = one device.

All batch tests share `SETTINGS` and the case shapes (chunks of 32 cases, 64 deck components)
with test_sensitivity.py and test_sweep_cli.py, so each function compiles once per session.
"""

import os
import pickle
import re
import subprocess
import sys
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import landing_jax as lj
from landing_jax._batch import strong_floats
from landing_jax._cases import generate_cases, pad_components

SETTINGS = lj.SolverSettings(duration_s=0.3, rtol=1e-10, atol=1e-12, max_steps=512)
CHUNK = 32
N_COMPONENTS = 64
FIELDS = (
    "peak_force_lb",
    "smooth_peak_force_lb",
    "peak_stroke_ft",
    "first_contact_s",
    "time_of_peak_force_s",
    "peak_load_factor",
)


def mixed_cases() -> lj.CaseBatch:
    """64 cases: 40 sea-state-5 spectral decks, 12 sinusoidal, 8 still, 4 that touch late or
    never (a gap the aircraft cannot close in 0.3 s, or a steep nose-up, slow touchdown)."""
    spectral = lj.sea_state_cases(40, seed=4, sea_state=5)
    sinus = generate_cases(
        {
            "sink_rate_ft_s": (8.0, 24.6),
            "pitch_deg": (0.0, 6.0),
            "roll_deg": (-3.0, 3.0),
            "heave_amplitude_ft": (0.0, 3.0),
            "heave_period_s": (6.0, 10.0),
            "heave_phase_deg": (0.0, 360.0),
            "pitch_amplitude_deg": (0.0, 1.5),
            "pitch_period_s": 7.0,
            "roll_amplitude_deg": (0.0, 3.0),
            "roll_period_s": 11.0,
            "touchdown_aft_ft": 150.0,
            "time_offset_s": (0.0, 10.0),
        },
        12,
        seed=5,
        generator="latin_hypercube",
        deck_model="sinusoidal",
    )
    still = generate_cases(
        {
            "sink_rate_ft_s": (10.0, 24.6),
            "pitch_deg": (0.0, 6.0),
            "roll_deg": (-3.0, 3.0),
            "pitch_rate_deg_s": (-2.0, 2.0),
            "roll_rate_deg_s": (-2.0, 2.0),
        },
        8,
        seed=6,
        deck_model="still",
    )
    late = lj.CaseBatch.stack(
        [
            (lj.Touchdown.from_degrees(10.0, 0.0, 0.0, 0.0, 0.0, gap_ft=4.0), lj.Deck.still()),
            (lj.Touchdown.from_degrees(6.0, 8.0, 0.0, 0.0, 0.0), lj.Deck.still()),
            (lj.Touchdown.from_degrees(5.0, 10.0, 4.0, 0.0, 0.0), lj.Deck.still()),
            (
                lj.Touchdown.from_degrees(12.0, 0.0, 0.0, 0.0, 0.0, gap_ft=5.0),
                lj.Deck.sinusoidal(heave_amplitude_ft=2.0, heave_period_s=8.0),
            ),
        ]
    )
    parts = [spectral, sinus, still, late]
    parts = [lj.CaseBatch(c.touchdown, pad_components(c.deck, N_COMPONENTS)) for c in parts]
    return jax.tree.map(lambda *xs: jnp.concatenate(xs), *parts)


@pytest.fixture(scope="session")
def batch_setup():
    aircraft = strong_floats(lj.kolar2003(3000.0))  # one compile for every way of building it
    cases = strong_floats(mixed_cases())
    loads = lj.batch_loads(aircraft, cases, SETTINGS, chunk_size=CHUNK)
    return aircraft, cases, loads


UNBATCHED_TOL = {
    "peak_force_lb": 1e-7,
    "peak_stroke_ft": 1e-7,
    "first_contact_s": 1e-8,
    "time_of_peak_force_s": 1e-5,
    "peak_load_factor": 1e-5,
    "smooth_peak_force_lb": 3e-4,
}


def _assert_same(a_loads, b_loads, rows_a=slice(None), rtol=0.0, what=""):
    for f in FIELDS + ("n_steps",):
        a = np.asarray(getattr(a_loads, f))[rows_a]
        b = np.asarray(getattr(b_loads, f))
        np.testing.assert_array_equal(np.isfinite(a), np.isfinite(b), err_msg=f"{what} {f}")
        ok = np.isfinite(b)
        if rtol == 0.0 or f == "n_steps":
            np.testing.assert_array_equal(a[ok], b[ok], err_msg=f"{what} {f}")
        else:
            np.testing.assert_allclose(a[ok], b[ok], rtol=rtol, atol=0, err_msg=f"{what} {f}")


def test_batch_has_mixed_cases(batch_setup):
    _, cases, batched = batch_setup
    assert cases.n_cases == 64
    first = np.asarray(batched.first_contact_s)
    assert np.any(~np.isfinite(first).all(axis=1)), "some case must have a gear that never touches"
    assert np.any(~np.isfinite(first).any(axis=1)), "some case must never touch at all"
    assert np.any(np.asarray(cases.deck.heave_amplitude_ft).max(axis=1) > 0.5)


def test_batched_equals_looped_through_the_batch_kernel(batch_setup):
    """One case at a time through the same compiled batch function (the case alone in its
    chunk, padded with copies of itself): bitwise the result it had among 63 other cases.
    So a case's result depends neither on its neighbours nor on how long they run."""
    aircraft, cases, batched = batch_setup
    for i in (0, 41, 56, 62, 63):  # spectral, sinusoidal, still, late/never
        one = lj.batch_loads(aircraft, cases.slice(i, i + 1), SETTINGS, chunk_size=CHUNK)
        _assert_same(batched, one, slice(i, i + 1), what=f"case {i}")
    perm = np.random.default_rng(0).permutation(cases.n_cases)
    shuffled = lj.batch_loads(
        aircraft, jax.tree.map(lambda x: x[perm], cases), SETTINGS, chunk_size=CHUNK
    )
    _assert_same(batched, shuffled, perm, what="shuffled")


def test_batched_equals_unbatched_solves_to_solver_tolerance(batch_setup):
    """Against `landing_loads` of each case alone (its own, unbatched XLA kernel). XLA's scalar
    and vectorised kernels (the deck's 64-term sums, diffrax's stage dot products) differ in the
    last bit, and adaptive step control turns that into a different step sequence, so equality
    holds to the solver tolerance, not bitwise. Measured (rtol = 1e-10): peak force 8e-9, stroke
    6e-9, first contact 4e-10, time of peak 6e-7, load factor 1.4e-6 relative; the smooth
    peak, a sum over the accepted steps, moves with them: 8e-5."""
    aircraft, cases, batched = batch_setup
    for i in range(cases.n_cases):
        td, dk = cases.case(i)
        one = lj.landing_loads(aircraft, td, dk, SETTINGS)
        for f in FIELDS:
            a, b = np.asarray(getattr(batched, f))[i], np.asarray(getattr(one, f))
            np.testing.assert_array_equal(np.isfinite(a), np.isfinite(b))
            ok = np.isfinite(b)
            scale = np.abs(b[ok]).max() if ok.any() else 1.0
            np.testing.assert_allclose(
                a[ok],
                b[ok],
                rtol=0,
                atol=UNBATCHED_TOL[f] * max(scale, 1e-3),
                err_msg=f"case {i} {f}",
            )


def test_chunking_does_not_change_results(batch_setup):
    aircraft, cases, batched = batch_setup
    # the first 40 cases in one 32-chunk plus a padded one; same compiled function
    part = lj.batch_loads(aircraft, cases.slice(0, 40), SETTINGS, chunk_size=CHUNK, progress=True)
    _assert_same(batched, part, slice(0, 40), what="40 of 64")


_SHARDED = """
import sys, numpy as np, jax
jax.config.update("jax_enable_x64", True)
assert jax.device_count() == 2, jax.devices()
sys.path.insert(0, {tests!r})
import landing_jax as lj
from landing_jax._sharding import case_mesh, shard_cases
from landing_jax.io.cache import enable_compilation_cache
enable_compilation_cache()  # as conftest.py does for the suite's own processes
import pickle
import test_batch as tb
cases = pickle.load(open({cases!r}, "rb"))
mesh = case_mesh()
placed = shard_cases(lj.CaseBatch(cases.touchdown, cases.deck).slice(0, 32), mesh)
assert len(placed.touchdown.sink_rate_ft_s.sharding.device_set) == 2
assert placed.touchdown.sink_rate_ft_s.addressable_shards[0].data.shape == (16,)
# the mesh is used: every chunk's results come off the devices split over both of them, 16 of
# its 32 cases on each (without `mesh` nothing reaches this gather)
import landing_jax._sharding as sharding
placements = []
unsharded_gather = sharding.gather
def gather(tree):
    placements.append([(len(x.sharding.device_set), x.addressable_shards[0].data.shape[0])
                       for x in jax.tree.leaves(tree)])
    return unsharded_gather(tree)
sharding.gather = gather
loads = lj.batch_loads(lj.kolar2003(3000.0), cases, tb.SETTINGS, chunk_size=tb.CHUNK, mesh=mesh)
assert len(placements) == 2, placements  # 64 cases in two chunks of 32
assert all(p == (2, 16) for chunk in placements for p in chunk), placements
np.savez({out!r}, **{{f: np.asarray(getattr(loads, f)) for f in tb.FIELDS + ("n_steps",)}})
"""


def test_sharded_over_two_cpu_devices_equals_one_device(batch_setup, tmp_path):
    _, _, batched = batch_setup
    out = tmp_path / "sharded.npz"
    cases_file = tmp_path / "cases.pkl"
    cases_file.write_bytes(pickle.dumps(jax.tree.map(np.asarray, batch_setup[1])))
    tests = str(Path(__file__).resolve().parent)
    env = dict(
        os.environ, XLA_FLAGS="--xla_force_host_platform_device_count=2", JAX_PLATFORMS="cpu"
    )
    env["PYTHONPATH"] = os.pathsep.join([str(Path(tests).parent), env.get("PYTHONPATH", "")])
    r = subprocess.run(
        [sys.executable, "-c", _SHARDED.format(tests=tests, out=str(out), cases=str(cases_file))],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    sharded = np.load(out)
    # Not bitwise: the SPMD-partitioned program rounds differently in the last bit (one
    # device gives bitwise the same for chunks of 8, 16 or 32 cases), and adaptive step
    # control turns that into another step sequence: measured <= 3.6e-8 relative in peak
    # force; the batch's own tolerances against unbatched solves hold.
    for f in FIELDS:
        a, b = sharded[f], np.asarray(getattr(batched, f))
        np.testing.assert_array_equal(np.isfinite(a), np.isfinite(b), err_msg=f)
        ok = np.isfinite(b)
        np.testing.assert_allclose(a[ok], b[ok], rtol=UNBATCHED_TOL[f], atol=0, err_msg=f)


# ---------------------------------------------------------------------------------------------
# per-case status: a failed case neither raises nor touches the others


GOOD = (0, 41, 56, 62, 63)  # spectral, sinusoidal, still, late, never


def failing_cases(cases):
    """`cases[GOOD]`, then a NaN sink rate (case 41's), then case 0 on a deck with a 2 ms heave
    ripple (0.01 ft): no ship moves so, and the solve's Chebyshev fit of the deck cannot
    resolve it (its own check: relative error 2.5 against 1e-9 allowed)."""
    good = [cases.case(i) for i in GOOD]
    td, dk = cases.case(41)
    nan_td = eqx.tree_at(lambda t: t.sink_rate_ft_s, td, jnp.asarray(jnp.nan))
    td0, dk0 = cases.case(0)
    ripple = eqx.tree_at(
        lambda d: (d.heave_amplitude_ft, d.heave_period_s),
        dk0,
        (dk0.heave_amplitude_ft.at[-1].set(0.01), dk0.heave_period_s.at[-1].set(0.002)),
    )
    return lj.CaseBatch.stack(good + [(nan_td, dk), (td0, ripple)])


@pytest.fixture(scope="module")
def status_batch(batch_setup):
    aircraft, cases, _ = batch_setup
    bad = failing_cases(cases)
    return bad, lj.batch_loads(aircraft, bad, SETTINGS, chunk_size=CHUNK)


def test_failed_cases_get_a_status_and_leave_the_others_bitwise(batch_setup, status_batch):
    """Through the same compiled chunk: the five good cases are bitwise what they were among
    the 64; the NaN case and the one whose deck cannot be resolved are flagged, with NaN-free
    placeholders (0 loads and strokes, +inf times), and single-case calls still raise."""
    aircraft, _, batched = batch_setup
    bad, loads = status_batch
    S = lj.Status
    assert [S(int(s)) for s in np.asarray(loads.status)] == [S.ok] * 5 + [
        S.non_finite_touchdown,
        S.deck_unresolved,
    ]
    good = jax.tree.map(lambda x: x[: len(GOOD)], loads)
    _assert_same(batched, good, np.asarray(GOOD), what="good cases")
    for f in ("peak_force_lb", "smooth_peak_force_lb", "peak_stroke_ft", "peak_load_factor"):
        np.testing.assert_array_equal(np.asarray(getattr(loads, f))[5:], 0.0, err_msg=f)
    for f in ("time_of_peak_force_s", "first_contact_s"):
        np.testing.assert_array_equal(np.asarray(getattr(loads, f))[5:], np.inf, err_msg=f)
    with pytest.raises(Exception, match="the deck moves faster than its fit"):
        jax.block_until_ready(lj.landing_loads(aircraft, *bad.case(6), SETTINGS))
    with pytest.raises(Exception, match=r"non-finite \(NaN or inf\) touchdown parameter"):
        jax.block_until_ready(lj.landing_loads(aircraft, *bad.case(5), SETTINGS))


def test_sweep_tables_write_status_and_null_results(status_batch, tmp_path):
    """cases.csv: a `status` column, failed cases' numbers empty; metrics.json counts them and
    leaves them out of the percentiles and the worst case."""
    import csv

    from landing_jax import _status
    from landing_jax.io import files as _io
    from landing_jax.io.cli_batch import loads_columns, sweep_metrics

    bad, loads = status_batch
    names = loads.gear_names
    sink = np.asarray(bad.touchdown.sink_rate_ft_s)
    cols = {"case": np.arange(bad.n_cases), "sink_rate_ft_s": sink}
    metrics = sweep_metrics(cols, loads, names)
    status = {"status": _status.names(loads.status)}
    _io.write_csv(tmp_path / "cases.csv", {**cols, **status, **loads_columns(loads, names)})
    _io.write_json(tmp_path / "metrics.json", metrics)
    rows = list(csv.DictReader(open(tmp_path / "cases.csv")))
    assert [r["status"] for r in rows] == ["ok"] * 5 + ["non_finite_touchdown", "deck_unresolved"]
    quantities = ("peak_force_lb", "peak_stroke_ft", "first_contact_s", "time_of_peak_s")
    for r in rows[5:]:
        assert all(r[f"{g}_{q}"] == "" for g in names for q in quantities)
        assert r["peak_load_factor"] == ""
    assert metrics["failed"] == 2 and metrics["count"] == 7
    assert metrics["status"]["ok"] == 5 and metrics["status"]["deck_unresolved"] == 1
    assert metrics["status"]["non_finite_touchdown"] == 1
    force = np.asarray(loads.peak_force_lb)[:5]
    assert metrics["peak_force_lb"]["right_main"]["max"] == force[:, 1].max()
    assert metrics["worst_case"]["peak_force_lb"] == force.max()
    # case 63 never touches: force 0, no stroke, no times
    never = rows[4]
    assert never["nose_peak_force_lb"] == "0.0" and never["nose_peak_stroke_ft"] == ""
    assert never["nose_first_contact_s"] == "" and never["nose_time_of_peak_s"] == ""
    for name in ("cases.csv", "metrics.json"):
        assert not re.search(r"-0\.0(?!\d)", (tmp_path / name).read_text()), name


def test_no_load_or_time_before_touchdown(batch_setup):
    """Peaks, times and first contacts are taken over t >= 0: on 64 mixed cases every time is
    >= 0 and every gear that touched has a positive load; one that did not has none."""
    _, _, loads = batch_setup
    first, t_peak = np.asarray(loads.first_contact_s), np.asarray(loads.time_of_peak_force_s)
    touched = np.asarray(loads.touched)
    assert np.all(first[np.isfinite(first)] >= 0) and np.all(t_peak[touched] >= 0)
    assert np.all(np.asarray(loads.peak_force_lb)[touched] > 0)
    for f in ("peak_force_lb", "smooth_peak_force_lb", "peak_stroke_ft"):
        np.testing.assert_array_equal(np.asarray(getattr(loads, f))[~touched], 0.0)
    np.testing.assert_array_equal(t_peak[~touched], np.inf)
    assert (~touched).any() and touched.any()


def test_deck_falling_away_carries_no_load(batch_setup):
    """Sink 2 ft/s onto a deck falling at 3.1 ft/s: no gear ever touches (exact contact agrees).
    The smooth solve's pre-roll once started it 10 ms early with the gears in the deck (a load
    and a 0.011 ft stroke at t = -0.01 s); now nothing: 0 load, 0 stroke, +inf times."""
    aircraft, _, _ = batch_setup
    td = lj.Touchdown(2.0)
    deck = pad_components(
        lj.Deck.sinusoidal(heave_amplitude_ft=3.1 * 10 / (2 * np.pi), heave_period_s=10.0),
        N_COMPONENTS,
    )
    td, deck = strong_floats((td, deck))
    loads = lj.landing_loads(aircraft, td, deck, SETTINGS)
    assert not np.asarray(loads.touched).any() and int(loads.status) == 0
    for f in ("peak_force_lb", "smooth_peak_force_lb", "peak_stroke_ft", "peak_load_factor"):
        np.testing.assert_array_equal(np.asarray(getattr(loads, f)), 0.0, err_msg=f)
    for f in ("time_of_peak_force_s", "first_contact_s"):
        np.testing.assert_array_equal(np.asarray(getattr(loads, f)), np.inf, err_msg=f)

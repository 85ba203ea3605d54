"""Benchmark: landing_jax against what a gear engineer would use instead.

    python -m landing_jax.experiments.benchmark [--config experiments/benchmark.toml] [--out DIR]
                                                [--quick] [--workloads]
    landing-jax run experiments/benchmark.toml            (the experiment runner calls
                                                            `run_benchmark(raw, source, out_dir)`)

On one set of deck-motion cases of the paper's aircraft (dampers from the config) it measures:

- **Baseline A** (`baselines.scipy_loop`): SciPy `solve_ivp`, contact changes as events, looped
  over a subset of the cases (per-case cost reported and extrapolated, explicitly); its peaks
  are checked against landing_jax exact mode (the run fails its `checks` if they differ by more
  than `agreement_rtol`).
- **Baseline B** (`baselines.rk4_peak_loads`): the same smooth model, fixed-step RK4 in NumPy
  over the whole batch; its step is chosen in the run as the largest step of a halving ladder
  whose peak-load error against exact is within the accuracy target (and, separately, within
  twice landing_jax smooth mode's own error).
- **landing_jax** smooth and exact mode: one case, and vmapped batches; compile time apart from
  run time (compile = first call - best later call), cases/s and the peak resident memory of a
  fresh process per measurement (`ru_maxrss`; JAX's CPU device reports no `memory_stats`).
- **Gradient** of the robust objective J = T F_ref logsumexp(F_smooth / (T F_ref)) over cases and
  gears, w.r.t. the 6 gear stiffnesses and dampings, by reverse mode through `batch_loads`,
  against SciPy central differences (2 P + 1 = 13 solves per case).
- **Scaling** with cases (chunked `batch_loads` up to 100,000) and with simulated duration.
- **The floor**: FLOPs per right-hand side (XLA cost analysis) x evaluations per case, and the
  machine's attainable rate (NumPy matmul, jitted elementwise FMA).

Writes metrics.json, benchmark.csv (one row per measurement), benchmark.png into the out dir.
Timings are wall-clock and depend on the machine and its load; they are not deterministic.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import resource
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from .workloads import better_mode, workload_targets, workloads_stage

ROOT = Path(__file__).resolve().parents[2]
DEFAULT_CONFIG = ROOT / "experiments" / "benchmark.toml"

# ----------------------------------------------------------------------------------------------
# Config


def _schema():
    from landing_jax.io.schema import Key, choice, is_finite_number, is_range, positive

    def ints(default, empty=False):
        ok = lambda v: all(isinstance(x, int) and x >= 1 for x in v) and (empty or len(v) > 0)
        return Key(
            list, default, ok, "a list of positive integers" + ("" if empty else ", not empty")
        )

    def floats(default):
        ok = lambda v: all(is_finite_number(x) and x > 0 for x in v)
        return Key(list, default, ok, "a list of positive numbers ([] skips the stage)")

    def pair(default):
        return Key(list, default, is_range, "[low, high] with low <= high")

    def count(default, zero=False):
        if zero:
            return Key(int, default, lambda v: v >= 0, "an integer >= 0 (0 skips the stage)")
        return Key(int, default, lambda v: v >= 1, "a positive integer")

    return {
        "quick": Key(bool, False),
        "subprocess": Key(
            bool, True, expected="run each landing_jax measurement in a fresh process"
        ),
        "n_cases": count(10_000),
        "generator": choice("sinusoidal", ("sinusoidal", "sea_state")),
        "sea_state": Key(int, 5, lambda v: 3 <= v <= 6, "a sea state 3..6"),
        "batch_sizes": ints([1, 64, 1024, 10_000]),
        "exact_batch_sizes": ints([1, 64, 1024], empty=True),
        "exact_chunk_size": count(1024),
        "exact_chunked_cases": count(10_000, zero=True),
        "max_steps": count(384),
        "max_steps_per_s": count(768),
        "repeats": count(3),
        "scipy_cases": count(100),
        "scipy_methods": Key(list, ["DOP853", "RK45"], lambda v: len(v) > 0, "solve_ivp methods"),
        "scipy_method_cases": count(16),
        "scipy_rtol": positive(1e-8),
        "scipy_atol": positive(1e-10),
        "agreement_rtol": positive(1e-4),
        "agreement_cases": count(100),
        "accuracy_target": positive(1e-3),
        "calibration_cases": count(64),
        "rk4_steps": ints([125, 250, 500, 1000, 2000, 4000, 8000, 16000]),
        "rk4_cases": ints([64, 1024, 10_000]),
        "gradient_cases": count(1024),
        "gradient_memory_cases": count(10_000, zero=True),
        "gradient_temperature": positive(0.01),
        "reference_force_lb": positive(1e5),
        "fd_check_cases": count(8, zero=True),
        "fd_relative_step": positive(1e-4),
        "chunk_size": count(1000),
        "chunked_cases": ints([1000, 10_000, 100_000]),
        "sharded_cases": count(10_000, zero=True),  # smooth, sharded over one device per core
        "durations_s": floats([0.25, 0.5, 1.0, 2.0, 4.0]),
        "duration_cases": count(1024),
        "duration_scipy_cases": count(8),
        "profile_max_steps": ints([2048, 1024, 384], empty=True),
        "profile_cases": count(1024),
        "workload_cases": count(1024, zero=True),
        "workload_duration_s": positive(0.6),
        "workload_oleo_max_steps": count(2048),
        "workload_scipy_cases": count(16),
        "workload_scipy_rtols": floats([1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8]),
        "sink_rate_ft_s": pair([12.0, 24.6]),
        "pitch_deg": pair([0.0, 5.0]),
        "roll_deg": pair([-2.0, 2.0]),
        "heave_amplitude_ft": pair([0.0, 3.0]),
        "heave_period_s": pair([6.0, 12.0]),
        "pitch_amplitude_deg": pair([0.0, 1.5]),
        "pitch_period_s": pair([5.0, 10.0]),
        "roll_amplitude_deg": pair([0.0, 3.0]),
        "roll_period_s": pair([8.0, 14.0]),
        "touchdown_aft_ft": pair([100.0, 200.0]),
        "touchdown_starboard_ft": pair([-5.0, 5.0]),
    }


QUICK = dict(
    n_cases=64,
    batch_sizes=[16],
    exact_batch_sizes=[],
    exact_chunk_size=16,
    exact_chunked_cases=0,
    repeats=2,
    scipy_cases=4,
    scipy_methods=["DOP853"],
    scipy_method_cases=2,
    agreement_cases=4,
    calibration_cases=4,
    rk4_steps=[1000, 4000],
    rk4_cases=[16],
    gradient_cases=16,
    gradient_memory_cases=0,
    fd_check_cases=0,
    chunk_size=16,
    chunked_cases=[32],
    durations_s=[0.5],
    duration_cases=16,
    duration_scipy_cases=1,
    profile_max_steps=[],
    profile_cases=16,
    workload_cases=16,
    workload_scipy_cases=2,
    workload_scipy_rtols=[1e-6],
    subprocess=False,
    sharded_cases=0,
)
"""Overrides of `--quick` (and `quick = true`): a smoke run of the stages, in one process
(so the shapes it repeats compile once), under ~60 s on a quiet 2-core machine. Its numbers
are not the benchmark's."""


def resolve(raw: dict, source: str, quick: bool | None = None):
    """(Simulation, bench dict): validated model sections and the [benchmark] table."""
    from landing_jax.io.config import simulation_from_config
    from landing_jax.io.schema import validate

    sim = simulation_from_config(raw, source, sections={"benchmark"})
    bench = validate(raw.get("benchmark", {}), _schema(), source, "benchmark")
    if quick or (quick is None and bench["quick"]):
        bench.update(QUICK, quick=True)
    return sim, bench


# ----------------------------------------------------------------------------------------------
# Cases, designs, objective


def make_cases(bench: dict, n: int, seed: int):
    """n deck-motion cases; one NumPy stream per parameter, so a smaller n is a prefix."""
    import jax.numpy as jnp

    import landing_jax as lj

    if bench["generator"] == "sea_state":
        return lj.sea_state_cases(n, seed, sea_state=bench["sea_state"])
    keys = (
        "sink_rate_ft_s",
        "pitch_deg",
        "roll_deg",
        "heave_amplitude_ft",
        "heave_period_s",
        "heave_phase",
        "pitch_amplitude_deg",
        "pitch_period_s",
        "pitch_phase",
        "roll_amplitude_deg",
        "roll_period_s",
        "roll_phase",
        "touchdown_aft_ft",
        "touchdown_starboard_ft",
    )
    draw = {}
    for j, key in enumerate(keys):
        lo, hi = (0.0, 2 * math.pi) if key.endswith("_phase") else bench[key]
        draw[key] = np.random.default_rng([seed, j]).uniform(lo, hi, n)
    zeros = np.zeros(n)
    td = lj.Touchdown(
        draw["sink_rate_ft_s"],
        np.deg2rad(draw["pitch_deg"]),
        np.deg2rad(draw["roll_deg"]),
        zeros,
        zeros,
        zeros,
    )
    col = lambda x: jnp.asarray(x)[:, None]
    deck = lj.Deck(
        col(draw["heave_amplitude_ft"]),
        col(draw["heave_period_s"]),
        col(draw["heave_phase"]),
        col(np.deg2rad(draw["pitch_amplitude_deg"])),
        col(draw["pitch_period_s"]),
        col(draw["pitch_phase"]),
        col(np.deg2rad(draw["roll_amplitude_deg"])),
        col(draw["roll_period_s"]),
        col(draw["roll_phase"]),
        jnp.asarray(draw["touchdown_aft_ft"]),
        jnp.asarray(draw["touchdown_starboard_ft"]),
        jnp.zeros(n),
    )
    return lj.CaseBatch(td, deck)


def design_of(aircraft):
    """theta (6,) = (k_LM, k_RM, k_N, c_LM, c_RM, c_N) in lbf/ft and lbf s/ft."""
    import jax.numpy as jnp

    return jnp.concatenate([aircraft.gear.stiffness_lb_ft, aircraft.gear.damping_lb_s_ft])


def with_design(aircraft, theta):
    import equinox as eqx

    import landing_jax as lj

    g = aircraft.n_gears
    gear = lj.LinearGear(stiffness_lb_ft=theta[:g], damping_lb_s_ft=theta[g:])
    return eqx.tree_at(lambda a: a.gear, aircraft, gear)


def robust_objective(
    theta, aircraft, cases, settings, temperature, reference_lb, peak="smooth", mesh=None
):
    """J = F_ref T logsumexp(F / (F_ref T)) over cases and gears (lbf): a smooth max of the
    differentiable peaks F = `smooth_peak_force_lb` (or `peak_force_lb` with peak="exact");
    `mesh`: the cases split over its devices (`batch_loads`)."""
    import jax

    import landing_jax as lj

    loads = lj.batch_loads(with_design(aircraft, theta), cases, settings, mesh=mesh)
    f = loads.smooth_peak_force_lb if peak == "smooth" else loads.peak_force_lb
    z = f / (reference_lb * temperature)
    return reference_lb * temperature * jax.scipy.special.logsumexp(z)


def robust_objective_np(peaks, temperature, reference_lb):
    z = np.asarray(peaks).ravel() / (reference_lb * temperature)
    zmax = z.max()
    return reference_lb * temperature * (zmax + math.log(np.exp(z - zmax).sum()))


# ----------------------------------------------------------------------------------------------
# One landing_jax measurement (in a fresh process unless `subprocess = false`)


def _rss_mb() -> float:
    """Peak resident memory of this process (MB): VmHWM, which exec resets (ru_maxrss does not:
    a child forked from a big parent inherits the parent's RSS as its floor)."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # Linux: KiB


def _time_calls(fn, repeats, budget_s=60.0):
    """(first call s, best later call s, all later calls): first call includes the compile."""
    import jax

    t = time.perf_counter()
    out = jax.block_until_ready(fn())
    first = time.perf_counter() - t
    runs = []
    for _ in range(repeats):
        t = time.perf_counter()
        out = jax.block_until_ready(fn())
        runs.append(time.perf_counter() - t)
        if sum(runs) > budget_s:
            break
    return first, min(runs), runs, out


def _settings(sim, bench, mode, duration_s=None, max_steps=None):
    duration_s = sim.settings.duration_s if duration_s is None else duration_s
    if max_steps is None:
        max_steps = max(bench["max_steps"], int(math.ceil(bench["max_steps_per_s"] * duration_s)))
    return sim.settings.replace(contact=mode, duration_s=duration_s, max_steps=max_steps)


def worker(raw: dict, source: str, spec: dict, quick: bool = False) -> dict:
    """Run one measurement described by `spec`; returns a JSON-able dict of numbers."""
    import jax

    jax.config.update("jax_enable_x64", True)

    sim, bench = resolve(raw, source, quick)
    seed = int(raw.get("seed", 0))
    what, n = spec["what"], int(spec.get("n", 1))
    settings = _settings(
        sim, bench, spec.get("mode", "smooth"), spec.get("duration_s"), spec.get("max_steps")
    )
    if spec.get("cache_dir"):  # the persistent compilation cache (`workloads`: cold, warm)
        from landing_jax.io.cache import enable_compilation_cache

        enable_compilation_cache(spec["cache_dir"])
    cases = make_cases(dict(bench, generator=spec.get("generator", bench["generator"])), n, seed)
    aircraft = sim.aircraft
    if spec.get("gear") == "oleo":  # the two-mass oleo preset (`workloads`)
        import landing_jax as lj

        aircraft = lj.kolar2003_oleo()
    jax.block_until_ready(cases)
    rss0 = _rss_mb()
    res = dict(spec, duration_s=settings.duration_s, max_steps=settings.max_steps)
    if what not in _MEASUREMENTS:
        raise ValueError(f"unknown measurement {what!r}")
    first, best, runs, steps = _MEASUREMENTS[what](aircraft, cases, settings, bench, res)
    res.update(
        compile_s=max(first - best, 0.0),
        first_call_s=first,
        run_s=best,
        runs_s=runs,
        cases_per_s=n / best,
        base_rss_mb=rss0,
        peak_rss_mb=_rss_mb(),
    )
    if steps is not None:
        res.update(steps_mean=float(np.mean(steps)), steps_max=int(np.max(steps)))
    return res


def _measure_single(ac, cases, settings, bench, res):
    """One case through `landing_loads`: (first call s, best later call s, later calls,
    solver steps); at least 10 repeats."""
    import landing_jax as lj

    td, dk = cases.case(0)
    fn = lambda: lj.landing_loads(ac, td, dk, settings)
    first, best, runs, out = _time_calls(fn, max(bench["repeats"], 10))
    return first, best, runs, np.asarray(out.n_steps)


def _measure_forward(ac, cases, settings, bench, res):
    """The batch through `batch_loads`: one jitted vmap, chunked (`chunk`), or sharded over
    `devices` host devices; adds the first 256 peaks to `res` (checked against the
    reference by the caller). Returns (first, best, runs, solver steps)."""
    import equinox as eqx
    import jax

    import landing_jax as lj

    chunk = res.get("chunk")
    if res.get("devices", 1) > 1:  # both cores: the cases split over host devices
        assert jax.device_count() == res["devices"], jax.devices()
        mesh = lj.case_mesh()
        if chunk is None:  # one jit, split by XLA
            split_jit = eqx.filter_jit(lambda a, c: lj.batch_loads(a, c, settings, mesh=mesh))
            fn = lambda: split_jit(ac, cases)
        else:  # each chunk through shard_map
            fn = lambda: lj.batch_loads(ac, cases, settings, chunk_size=chunk, mesh=mesh)
    elif chunk is None:  # one vmap under one jit: the library's own batch, jitted
        batch_jit = eqx.filter_jit(lj.batch_loads)
        fn = lambda: batch_jit(ac, cases, settings)
    else:
        fn = lambda: lj.batch_loads(ac, cases, settings, chunk_size=chunk)
    first, best, runs, out = _time_calls(fn, bench["repeats"])
    res["peak_force_lb_head"] = np.asarray(out.peak_force_lb[: min(cases.n_cases, 256)]).tolist()
    return first, best, runs, np.asarray(out.n_steps)


def _measure_gradient(ac, cases, settings, bench, res):
    """The robust objective's forward pass (unless `forward = false`) and its gradient by
    reverse mode, or by forward mode (`derivatives = "forward"`:
    `jax.jacfwd`, one tangent per parameter, memory independent of the steps); adds the
    forward timings, the objective, the gradient and the memory before the gradient to `res`.
    Returns (first, best, runs, None)."""
    import jax

    import landing_jax as lj

    theta = design_of(ac)
    mode = res.get("derivatives", "reverse")
    settings = settings.replace(derivatives=mode)
    mesh = None
    if res.get("devices", 1) > 1:  # both cores: the cases split over host devices by XLA
        assert jax.device_count() == res["devices"], jax.devices()
        mesh = lj.case_mesh()
    args = (ac, cases, settings, bench["gradient_temperature"], bench["reference_force_lb"])
    fwd = jax.jit(lambda th: robust_objective(th, *args, mesh=mesh))
    differentiate = jax.grad if mode == "reverse" else jax.jacfwd
    grad = jax.jit(differentiate(lambda th: robust_objective(th, *args, mesh=mesh)))
    if res.get("forward", True):
        f_first, f_best, f_runs, value = _time_calls(lambda: fwd(theta), bench["repeats"])
        res.update(
            forward_compile_s=max(f_first - f_best, 0.0),
            forward_run_s=f_best,
            forward_runs_s=f_runs,
            objective_lb=float(value),
        )
    rss_mid = _rss_mb()
    first, best, runs, g = _time_calls(lambda: grad(theta), bench["repeats"])
    res.update(gradient=np.asarray(g).tolist(), rss_before_gradient_mb=rss_mid)
    return first, best, runs, None


def _measure_solve_only(ac, cases, settings, bench, res):
    """The integration loop alone (`_solve_only`, vmapped and jitted): no per-step rows, no
    peaks. Returns (first, best, runs, solver steps)."""
    import equinox as eqx
    import jax

    jitted = eqx.filter_jit(jax.vmap(lambda td, dk: _solve_only(ac, td, dk, settings)))
    fn = lambda: jitted(cases.touchdown, cases.deck)
    first, best, runs, out = _time_calls(fn, bench["repeats"])
    return first, best, runs, np.asarray(out)


_MEASUREMENTS = {
    "single": _measure_single,
    "forward": _measure_forward,
    "gradient": _measure_gradient,
    "solve_only": _measure_solve_only,  # profile: the integration loop alone
}
"""`worker`'s measurements by `spec["what"]`: (aircraft, cases, settings, bench, result dict
to add to) -> (first call s, best later call s, later calls, solver steps or None)."""


def _solve_only(aircraft, touchdown, deck, settings):
    """diffrax's own `diffeqsolve` of the library's smooth landing (the same `Landing`, deck
    fit, Tsit5, PID controller in the max norm and `max_steps`; from t = 0, no pre-roll)
    saving only the final state: what diffrax's loop costs bare, against the library's loop
    (`_smooth_solve`), which also carries the loads."""
    import diffrax

    import landing_jax as lj
    from landing_jax import _smooth_solve

    landing = lj.Landing.build(aircraft, touchdown, deck, settings)
    sol = diffrax.diffeqsolve(
        _smooth_solve.TERM,
        diffrax.Tsit5(),
        0.0,
        settings.duration_s,
        None,
        landing.initial_state(touchdown),
        args=landing,
        saveat=diffrax.SaveAt(t1=True),
        max_steps=settings.max_steps,
        stepsize_controller=_smooth_solve.controller(settings),
    )
    return sol.stats["num_steps"]


def measure(raw, source, spec, bench, log=print) -> dict:
    """`worker(spec)` in a fresh Python process (honest compile time and peak memory), or here."""
    t = time.perf_counter()
    if not bench["subprocess"]:
        try:
            res = worker(raw, source, spec, quick=bench["quick"])
            res["peak_rss_mb"] = None  # shared process: not attributable
        except Exception as e:  # noqa: BLE001 - a failed measurement is reported, not fatal
            res = dict(spec, error=f"{type(e).__name__}: {e}")
    else:
        env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
        if spec.get("devices", 1) > 1:  # one XLA CPU device per core (jax.sharding over cases)
            env["XLA_FLAGS"] = (
                env.get("XLA_FLAGS", "") + " --xla_force_host_platform_device_count="
                f"{spec['devices']}"
            ).strip()
        payload = json.dumps(dict(raw=raw, source=source, spec=spec, quick=bench["quick"]))
        proc = subprocess.run(
            [sys.executable, "-m", "landing_jax.experiments.benchmark", "--worker"],
            input=payload,
            capture_output=True,
            text=True,
            cwd=ROOT,
            env=env,
        )
        lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
        if proc.returncode != 0 or not lines:
            text = (proc.stderr or proc.stdout).strip().splitlines()
            why = [ln for ln in text if "Error" in ln or "max_steps" in ln or "Killed" in ln][-2:]
            res = dict(
                spec, error=f"worker exit {proc.returncode}: " + " | ".join(why or text[-3:])
            )
        else:
            res = json.loads(lines[-1])
    res["wall_s"] = time.perf_counter() - t
    log(_describe(res))
    return res


def _describe(r):
    head = f"  {r['what']:<9}{r.get('mode', 'smooth'):<7}n={r.get('n', 1):<7}"
    if r.get("chunk"):
        head += f"chunk={r['chunk']:<6}"
    if r.get("devices", 1) > 1:
        head += f"devices={r['devices']} "
    if r.get("workload"):
        head += f"{r['workload']:<26}"
    if "error" in r:
        return head + f"FAILED: {r['error'][:300]}"
    mem = r.get("peak_rss_mb")
    mem = "" if mem is None else f"  peak RSS {mem:8.0f} MB"
    return (
        head + f"T={r['duration_s']:<5} compile {r['compile_s']:7.2f} s  run {r['run_s']:9.4f} s"
        f"  {r['cases_per_s']:10.1f} cases/s" + mem
    )


# ----------------------------------------------------------------------------------------------
# The machine's attainable rate and the FLOPs of one right-hand side


def machine_rates(quick=False) -> dict:
    import jax
    import jax.numpy as jnp

    n = 800 if quick else 2000
    a = np.random.default_rng(0).standard_normal((n, n))
    a @ a
    best = math.inf
    for _ in range(3):
        t = time.perf_counter()
        a @ a
        best = min(best, time.perf_counter() - t)
    matmul = 2 * n**3 / best

    m, reps = 1 << 16, 200 if quick else 2000

    @jax.jit
    def fma(x):
        def body(_, v):
            return v * 0.999999 + 1e-7

        return jax.lax.fori_loop(0, reps, body, x)

    x = jnp.ones(m)
    fma(x).block_until_ready()
    best = math.inf
    for _ in range(3):
        t = time.perf_counter()
        fma(x).block_until_ready()
        best = min(best, time.perf_counter() - t)
    return dict(
        matmul_flop_s=matmul,
        elementwise_fma_flop_s=2 * m * reps / best,
        matmul_n=n,
        fma_elements=m,
        fma_iterations=reps,
    )


def rhs_flops(sim, cases) -> dict:
    """XLA's cost analysis of one vector-field evaluation (one case), smooth and exact."""
    import jax
    import jax.numpy as jnp

    import landing_jax as lj

    td, dk = cases.case(0)
    y = td.initial_state()
    out = {}
    for mode in ("smooth", "exact"):
        settings = sim.settings.replace(contact=mode, kinematics="linear")
        landing = lj.Landing.build(sim.aircraft, td, dk, settings)
        if mode == "exact":
            landing = landing.with_active(jnp.ones(sim.aircraft.n_gears, bool))
        f = jax.jit(lambda t, y, lnd: lnd.vector_field(t, y))
        cost = f.lower(jnp.asarray(0.1), y, landing).compile().cost_analysis()
        cost = cost[0] if isinstance(cost, list | tuple) else cost
        out[mode] = dict(
            flops=float(cost.get("flops", math.nan)),
            transcendentals=float(cost.get("transcendentals", math.nan)),
        )
    return out


# ----------------------------------------------------------------------------------------------
# The run


@dataclasses.dataclass
class _Run:
    """What every stage of one benchmark run shares: the config, the model, the cases (jax
    and NumPy), the baselines' model, the log and the rows of benchmark.csv (appended to)."""

    raw: dict
    source: str
    sim: Any
    bench: dict
    cases: Any
    model: Any
    np_cases: Any
    log: Callable
    rows: list = dataclasses.field(default_factory=list)

    @property
    def n(self) -> int:
        """Cases drawn (the largest batch of any stage)."""
        return self.bench["n_cases"]

    @property
    def duration_s(self) -> float:
        return self.sim.settings.duration_s

    @property
    def width_ft(self) -> float:
        return self.sim.settings.contact_width_ft

    @property
    def scipy_kw(self) -> dict:
        return dict(rtol=self.bench["scipy_rtol"], atol=self.bench["scipy_atol"])

    def measure(self, **spec) -> dict:
        """`measure` of one landing_jax measurement `spec`."""
        return measure(self.raw, self.source, spec, self.bench, self.log)


def _new_run(raw: dict, source: str, quick, log, n_cases=None) -> _Run:
    """The `_Run` of a config: its settings, the benchmark's cases (`n_cases` of them, default
    `[benchmark] n_cases`) and the SciPy baselines' model."""
    from . import baselines as B

    sim, bench = resolve(raw, source, quick)
    n = bench["n_cases"] if n_cases is None else min(n_cases, bench["n_cases"])
    cases = make_cases(bench, n, int(raw.get("seed", 0)))
    model = B.Model.from_aircraft(sim.aircraft)
    return _Run(raw, source, sim, bench, cases, model, B.Cases.from_batch(cases), log)


def workloads_only(raw: dict, source: str, quick=None) -> dict:
    """Stage [9/9] alone (`workloads_stage`, its SciPy loop at matched accuracy by the first of
    `[benchmark] scipy_methods`, DOP853 by default, the fastest in the full runs), and its
    targets: {"workloads", "targets"}."""
    import jax

    jax.config.update("jax_enable_x64", True)
    run = _new_run(raw, source, quick, print, n_cases=64)  # the stage makes its own cases
    w = workloads_stage(run, run.bench["scipy_methods"][0])
    return dict(workloads=w, targets=workload_targets(w))


def run_benchmark(raw: dict, source: str, out_dir, progress: bool = True, quick=None) -> dict:
    """Run the whole benchmark; write metrics.json, benchmark.csv, benchmark.png in `out_dir`.

    **Returns:** the metrics dict (also written). `quick` (or `[benchmark] quick = true`)
    shrinks every stage to a smoke run.
    """
    import jax

    jax.config.update("jax_enable_x64", True)
    from landing_jax.io import files as _io
    from landing_jax.io.units import with_units

    t_start = time.perf_counter()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    log = print if progress else (lambda *a, **k: None)
    run = _new_run(raw, source, quick, log)
    sim, bench, seed = run.sim, run.bench, int(raw.get("seed", 0))
    metrics: dict = dict(
        config=dict(
            source=str(source),
            seed=seed,
            n_cases=run.n,
            duration_s=run.duration_s,
            quick=bench["quick"],
            generator=bench["generator"],
            damping_lb_s_ft=np.asarray(sim.aircraft.gear.damping_lb_s_ft).tolist(),
            max_steps=bench["max_steps"],
            cpu_count=os.cpu_count(),
        ),
        caveat="Wall-clock timings on a shared machine; re-take on a quiet machine.",
    )
    ref = _reference_stage(run, metrics)
    scipy, checks = _scipy_stage(run, ref)
    metrics["scipy"] = scipy
    metrics["rk4"] = _rk4_stage(run, ref)
    metrics["landing_jax"] = _forward_stage(run, ref)
    metrics["gradient"] = _gradient_stage(run, scipy)
    metrics["scaling"] = _scaling_stage(run, scipy["method"], metrics["rk4"]["steps_for_target"])
    metrics["profile"] = _profile_stage(run)
    metrics["floor"] = _floor_stage(run, metrics)
    metrics["workloads"] = workloads_stage(run, scipy["method"])
    metrics["targets"] = _targets(metrics, bench)
    metrics["checks"] = checks
    metrics["elapsed_s"] = time.perf_counter() - t_start
    metrics = with_units(metrics)  # the fields whose names carry a unit (io/units.py)
    _io.write_json(out_dir / "metrics.json", metrics)
    _write_table(out_dir / "benchmark.csv", run.rows, _io)
    _figure(metrics, run.rows, out_dir / "benchmark.png", _io)
    log(_summary(metrics))
    log(
        f"wrote {out_dir}/metrics.json, benchmark.csv, benchmark.png ({metrics['elapsed_s']:.0f} s)"
    )
    return metrics


def _reference_stage(run: _Run, metrics: dict) -> dict:
    """[1/9] landing_jax exact mode one case at a time (jitted once, looped) at tight
    tolerances (the reference), at its default tolerances, and smooth mode. Adds their cost
    and accuracy to `metrics`; returns the peaks (`exact_ref` (tight), `exact_default`,
    `smooth_ref`, (n_ref, G)), `n_ref` and `smooth_err`."""
    from . import baselines as B

    sim, bench = run.sim, run.bench
    run.log(f"[1/9] exact reference, one case at a time ({bench['agreement_cases']} cases)")
    n_ref = max(
        bench["agreement_cases"],
        bench["calibration_cases"],
        bench["scipy_cases"],
        bench["fd_check_cases"],
    )
    n_ref = min(n_ref, run.n)
    s_exact = _settings(sim, bench, "exact")
    s_smooth = _settings(sim, bench, "smooth")
    # the reference is exact mode at tight tolerances; default-tolerance exact is checked against it
    s_tight = s_exact.replace(rtol=1e-12, atol=1e-14, max_steps=4 * s_exact.max_steps)

    exact_ref, _ = _one_by_one(run, s_tight, n_ref)
    exact_default, t_loop = _one_by_one(run, s_exact, n_ref)
    smooth_ref, _ = _one_by_one(run, s_smooth, n_ref)
    smooth_err = B.relative_error(smooth_ref, exact_ref)
    default_err = B.relative_error(exact_default, exact_ref)
    metrics["landing_jax_exact_loop"] = dict(
        per_case_s=t_loop, cases=n_ref, note="jitted landing_loads called in a Python loop"
    )
    metrics["reference"] = dict(
        kind="landing_jax exact, one case at a time, rtol 1e-12, atol 1e-14", cases=n_ref
    )
    metrics["landing_jax_smooth_accuracy"] = dict(max_relative_error=smooth_err, cases=n_ref)
    metrics["landing_jax_exact_default_accuracy"] = {
        "max_relative_error": default_err,
        "cases": n_ref,
        "cases_over_1e-4": np.flatnonzero(
            _per_case_error(exact_default, exact_ref) > 1e-4
        ).tolist(),
    }
    run.log(
        f"  exact one-by-one: {t_loop * 1e3:.2f} ms/case; vs tight exact: smooth {smooth_err:.2e}, "
        f"default-tolerance exact {default_err:.2e}"
    )
    return dict(
        exact_ref=exact_ref,
        exact_default=exact_default,
        smooth_ref=smooth_ref,
        n_ref=n_ref,
        smooth_err=smooth_err,
    )


def _one_by_one(run: _Run, settings, n: int, cases=None) -> tuple[np.ndarray, float]:
    """(peaks (n, G) of the first n cases (of `cases`, default the run's) by the jitted
    `landing_loads` in a Python loop, seconds per case after the first, which compiles)."""
    import landing_jax as lj

    cases = run.cases if cases is None else cases
    out = []
    t_after_compile = time.perf_counter()
    for i in range(n):
        out.append(
            np.asarray(lj.landing_loads(run.sim.aircraft, *cases.case(i), settings).peak_force_lb)
        )
        if i == 0:
            t_after_compile = time.perf_counter()
    return np.array(out), (time.perf_counter() - t_after_compile) / max(n - 1, 1)


def _scipy_stage(run: _Run, ref: dict) -> tuple[dict, dict]:
    """[2/9] baseline A, SciPy `solve_ivp` with contact events: each method on a few cases,
    then the fastest on `scipy_cases`. Returns (metrics["scipy"], the checks of its agreement
    with landing_jax exact mode, default and tight tolerances)."""
    from . import baselines as B

    bench, N, T, sc_kw = run.bench, run.n, run.duration_s, run.scipy_kw
    exact_ref = ref["exact_ref"]
    run.log(f"[2/9] baseline A: SciPy solve_ivp (methods {bench['scipy_methods']})")
    methods = _scipy_methods(run, exact_ref)
    best_method = min(methods, key=lambda k: methods[k]["per_case_s"])
    m = min(bench["scipy_cases"], N)
    t = time.perf_counter()
    scipy_a = B.scipy_loop(run.model, run.np_cases, T, idx=range(m), method=best_method, **sc_kw)
    scipy_case_s = (time.perf_counter() - t) / m
    checks = {
        name: _agreement(scipy_a["peak_force_lb"], reference[:m], bench["agreement_rtol"])
        for name, reference in (
            ("scipy_agrees_with_exact", ref["exact_default"]),
            ("scipy_agrees_with_tight_exact", exact_ref),
        )
    }
    agree_err = checks["scipy_agrees_with_exact"]["max_relative_error"]
    scipy = dict(
        method=best_method,
        methods=methods,
        per_case_s=scipy_case_s,
        cases_measured=m,
        cases_per_s=1.0 / scipy_case_s,
        n_rhs_mean=float(scipy_a["n_rhs"].mean()),
        n_steps_mean=float(scipy_a["n_steps"].mean()),
        n_phases_mean=float(scipy_a["n_phases"].mean()),
        extrapolated_10000_cases_s=1e4 * scipy_case_s,
        rtol=bench["scipy_rtol"],
        atol=bench["scipy_atol"],
        note=f"measured on the first {m} cases, per-case cost extrapolated linearly",
    )
    run.rows.append(
        dict(
            impl="scipy",
            mode="exact",
            n=m,
            run_s=scipy_case_s * m,
            compile_s=0.0,
            cases_per_s=1 / scipy_case_s,
            duration_s=T,
        )
    )
    run.log(
        f"  {best_method} on {m} cases: {scipy_case_s * 1e3:.1f} ms/case; agreement with exact "
        f"{agree_err:.1e} (tolerance {bench['agreement_rtol']:.0e})"
    )
    return scipy, checks


def _scipy_methods(run: _Run, exact_ref) -> dict:
    """{method: per-case cost, right-hand sides and error against `exact_ref`} of each of
    `scipy_methods` on the first `scipy_method_cases` cases."""
    from . import baselines as B

    methods = {}
    for meth in run.bench["scipy_methods"]:
        m = min(run.bench["scipy_method_cases"], run.n)
        t = time.perf_counter()
        a = B.scipy_loop(
            run.model, run.np_cases, run.duration_s, idx=range(m), method=meth, **run.scipy_kw
        )
        dt = (time.perf_counter() - t) / m
        methods[meth] = dict(
            per_case_s=dt,
            cases=m,
            n_rhs_mean=float(a["n_rhs"].mean()),
            error_vs_exact=B.relative_error(a["peak_force_lb"], exact_ref[:m]),
        )
        run.log(
            f"  {meth}: {dt * 1e3:.1f} ms/case, {methods[meth]['n_rhs_mean']:.0f} RHS/case, "
            f"error vs exact {methods[meth]['error_vs_exact']:.1e}"
        )
    return methods


def _agreement(peaks, reference, tolerance) -> dict:
    """The check that `peaks` agree with `reference` (n, G) to `tolerance` (relative)."""
    from . import baselines as B

    err = B.relative_error(peaks, reference)
    per = _per_case_error(peaks, reference)
    return dict(
        passed=bool(err <= tolerance),
        max_relative_error=err,
        tolerance=tolerance,
        cases=len(reference),
        cases_over_tolerance=np.flatnonzero(per > tolerance).tolist(),
    )


def _rk4_stage(run: _Run, ref: dict) -> dict:
    """[3/9] baseline B, fixed-step NumPy RK4 of the smooth model: the halving ladder of
    steps on the calibration cases, the step that meets the accuracy target (and the one
    matched to twice landing_jax smooth mode's error), each timed on its batches. Returns
    metrics["rk4"]."""
    from . import baselines as B

    bench, N, T = run.bench, run.n, run.duration_s
    run.log("[3/9] baseline B: fixed-step RK4 over the batch, step chosen by measurement")
    nc = min(bench["calibration_cases"], N)
    calib = run.np_cases.take(np.arange(nc))
    ladder = []
    for K in sorted(bench["rk4_steps"]):
        t = time.perf_counter()
        b = B.rk4_peak_loads(run.model, calib, T, K, run.width_ft)
        err = B.relative_error(b["peak_force_lb"], ref["exact_ref"][:nc])
        ladder.append(
            dict(n_steps=K, dt_s=T / K, error_vs_exact=err, calibration_s=time.perf_counter() - t)
        )
        run.log(f"  K={K:6d} dt={T / K:.2e} s: error vs exact {err:.2e}")
    target = bench["accuracy_target"]

    def pick(tol):
        ok = [r for r in ladder if r["error_vs_exact"] <= tol]
        return ok[0]["n_steps"] if ok else None

    smooth_err = ref["smooth_err"]
    k_target = pick(target)
    k_matched = pick(max(2 * smooth_err, 1e-12))
    rk4 = dict(
        ladder=ladder,
        calibration_cases=nc,
        steps_for_target=k_target,
        steps_matched_to_landing_jax=k_matched,
        accuracy_target=target,
        matched_tolerance=2 * smooth_err,
        runs=[],
    )
    for label, K in (("target", k_target), ("matched", k_matched)):
        if K is None:
            run.log(f"  no RK4 step in the ladder reaches the {label} accuracy")
            continue
        sizes = bench["rk4_cases"] if label == "target" else [min(bench["rk4_cases"][:2][-1], N)]
        for n in sizes:
            n = min(n, N)
            sub = run.np_cases.take(np.arange(n))
            t = time.perf_counter()
            B.rk4_peak_loads(run.model, sub, T, K, run.width_ft)
            dt = time.perf_counter() - t
            rk4["runs"].append(dict(accuracy=label, n_steps=K, n=n, run_s=dt, cases_per_s=n / dt))
            run.rows.append(
                dict(
                    impl=f"rk4_{label}",
                    mode="smooth",
                    n=n,
                    run_s=dt,
                    compile_s=0.0,
                    cases_per_s=n / dt,
                    duration_s=T,
                )
            )
            run.log(f"  RK4 ({label}, K={K}) on {n} cases: {dt:.2f} s, {n / dt:.0f} cases/s")
    return rk4


def _forward_stage(run: _Run, ref: dict) -> list:
    """[4/9] landing_jax forward passes: one case (smooth, exact), vmapped smooth and exact
    batches, chunked exact, and smooth sharded over one device per core; each batch's peaks
    checked against the one-by-one exact reference. Returns metrics["landing_jax"]."""
    from landing_jax.io.devices import usable_cores

    from . import baselines as B

    bench, N = run.bench, run.n
    run.log(
        "[4/9] landing_jax forward passes (fresh process each)"
        if bench["subprocess"]
        else "[4/9] landing_jax forward passes (in process)"
    )
    lj_runs = [run.measure(what="single", mode=mode, n=1) for mode in ("smooth", "exact")]
    for n in bench["batch_sizes"]:
        lj_runs.append(run.measure(what="forward", mode="smooth", n=min(n, N)))
    for n in bench["exact_batch_sizes"]:
        lj_runs.append(run.measure(what="forward", mode="exact", n=min(n, N)))
    if bench["exact_chunked_cases"]:
        lj_runs.append(
            run.measure(
                what="forward",
                mode="exact",
                n=min(bench["exact_chunked_cases"], N),
                chunk=bench["exact_chunk_size"],
            )
        )
    if bench["sharded_cases"] and bench["subprocess"]:
        lj_runs.append(
            run.measure(
                what="forward",
                mode="smooth",
                n=min(bench["sharded_cases"], N),
                chunk=bench["chunk_size"],
                devices=usable_cores(),  # as the command line counts them
            )
        )
    exact_ref = ref["exact_ref"]
    for r in lj_runs:  # correctness of the vmapped passes against the one-by-one reference
        if "peak_force_lb_head" in r:
            head = np.asarray(r["peak_force_lb_head"])[: ref["n_ref"]]
            r["error_vs_exact_one_by_one"] = B.relative_error(head, exact_ref[: len(head)])
            per = _per_case_error(head, exact_ref[: len(head)])
            r["cases_checked"], r["cases_over_1e-3"] = len(head), int(np.sum(per > 1e-3))
            r.pop("peak_force_lb_head")
    for r in lj_runs:
        if "error" not in r:
            run.rows.append(
                dict(
                    impl="landing_jax",
                    mode=r["mode"],
                    n=r["n"],
                    run_s=r["run_s"],
                    compile_s=r["compile_s"],
                    cases_per_s=r["cases_per_s"],
                    duration_s=r["duration_s"],
                    peak_rss_mb=r.get("peak_rss_mb"),
                    chunk=r.get("chunk"),
                    what=r["what"],
                    devices=r.get("devices", 1),
                )
            )
    return lj_runs


def _gradient_stage(run: _Run, scipy: dict) -> dict:
    """[5/9] the gradient of the robust objective by reverse mode, then by forward mode on
    the same cases, and, for the memory target, on `gradient_memory_cases` by forward mode
    (memory independent of the steps), against SciPy central differences (extrapolated cost;
    checked on `fd_check_cases`). Returns metrics["gradient"]."""
    bench, N = run.bench, run.n
    run.log("[5/9] gradient of the robust objective (reverse, forward mode) vs SciPy FD")
    n_grad = min(bench["gradient_cases"], N)
    grad_runs = [run.measure(what="gradient", n=n_grad)]
    grad_runs.append(run.measure(what="gradient", n=n_grad, derivatives="forward"))
    n_mem = min(bench["gradient_memory_cases"], N)
    if n_mem and n_mem != bench["gradient_cases"]:
        grad_runs.append(
            run.measure(what="gradient", n=n_mem, forward=False, derivatives="forward")
        )
    P = 2 * run.sim.aircraft.n_gears
    g0 = grad_runs[0]
    grad = dict(runs=grad_runs, n_parameters=P)
    if "error" not in g0:
        fd_s = (2 * P + 1) * g0["n"] * scipy["per_case_s"]
        grad.update(
            gradient_over_forward=g0["run_s"] / g0["forward_run_s"],
            scipy_fd_s_extrapolated=fd_s,
            scipy_fd_solves=(2 * P + 1) * g0["n"],
            speedup_vs_scipy_fd=fd_s / g0["run_s"],
        )
        g1 = grad_runs[1]
        if "error" not in g1:
            ratio = g1["run_s"] / g1["forward_run_s"]
            grad["forward_mode_gradient_over_forward"] = ratio
            run.log(f"  forward mode: gradient / forward = {ratio:.2f}")
        run.log(
            f"  gradient / forward = {grad['gradient_over_forward']:.2f}; SciPy FD "
            f"({2 * P + 1} x {g0['n']} solves, extrapolated) {fd_s:.0f} s -> "
            f"{grad['speedup_vs_scipy_fd']:.0f}x"
        )
    # FD check: SciPy central differences of the (exact-peak) objective vs the jax gradient
    nfd = min(bench["fd_check_cases"], N)
    if nfd:
        grad["fd_check"] = _fd_check(
            run.sim,
            bench,
            run.cases,
            run.model,
            run.np_cases,
            nfd,
            run.duration_s,
            scipy["method"],
            run.scipy_kw,
        )
        run.log(
            f"  FD check on {nfd} cases: SciPy FD vs jax.grad, max relative difference "
            f"{grad['fd_check']['max_relative_difference']:.2e} (exact-peak objective), "
            f"{grad['fd_check']['max_relative_difference_smooth_peak']:.2e} (smooth-peak objective)"
        )
    return grad


def _scaling_stage(run: _Run, best_method: str, k_target) -> dict:
    """[6/9] scaling: chunked smooth batches against the number of cases, and landing_jax,
    RK4 (the target step, scaled with the duration) and SciPy against the simulated
    duration. Returns metrics["scaling"]."""
    from . import baselines as B

    bench, N, T = run.bench, run.n, run.duration_s
    run.log("[6/9] scaling: chunked batches and simulated duration")
    chunked = [
        run.measure(what="forward", mode="smooth", n=n, chunk=bench["chunk_size"])
        for n in bench["chunked_cases"]
    ]
    per_case = [
        r["run_s"] / r["n"] for r in chunked if "error" not in r and r["n"] >= bench["chunk_size"]
    ]
    scaling = dict(
        chunked=chunked,
        chunk_size=bench["chunk_size"],
        per_case_ratio_max_over_min=max(per_case) / min(per_case) if per_case else None,
    )
    for r in chunked:
        if "error" not in r:
            run.rows.append(
                dict(
                    impl="landing_jax",
                    mode="smooth",
                    n=r["n"],
                    run_s=r["run_s"],
                    compile_s=r["compile_s"],
                    cases_per_s=r["cases_per_s"],
                    duration_s=T,
                    peak_rss_mb=r.get("peak_rss_mb"),
                    chunk=r["chunk"],
                    what="chunked",
                )
            )
    dur = []
    nd = min(bench["duration_cases"], N)
    ns = min(bench["duration_scipy_cases"], N)
    for d in bench["durations_s"]:
        r = run.measure(what="forward", mode="smooth", n=nd, duration_s=d)
        entry = dict(duration_s=d, landing_jax=r)
        if k_target is not None:
            K = max(int(round(k_target * d / T)), 1)
            t = time.perf_counter()
            B.rk4_peak_loads(run.model, run.np_cases.take(np.arange(nd)), d, K, run.width_ft)
            entry["rk4"] = dict(n=nd, n_steps=K, run_s=time.perf_counter() - t)
        t = time.perf_counter()
        try:
            B.scipy_loop(
                run.model, run.np_cases, d, idx=range(ns), method=best_method, **run.scipy_kw
            )
            entry["scipy"] = dict(n=ns, per_case_s=(time.perf_counter() - t) / ns)
        except RuntimeError as e:
            entry["scipy"] = dict(n=ns, error=str(e))
        dur.append(entry)
        run.log(
            f"  T={d}: RK4 {entry.get('rk4', {}).get('run_s', math.nan):.2f} s on {nd}; SciPy "
            f"{entry['scipy'].get('per_case_s', math.nan) * 1e3:.1f} ms/case"
        )
    scaling["duration"] = dur
    return scaling


def _profile_stage(run: _Run) -> list:
    """[7/9] where the batched time goes: the smooth pass against max_steps (which sizes the
    reverse-mode step store, not the forward pass, since the loop carries its loads), and
    diffrax's own loop on the same landing (`_solve_only`). Returns metrics["profile"]."""
    bench = run.bench
    run.log("[7/9] profile: batched smooth pass against max_steps, and diffrax's bare loop")
    npf = min(bench["profile_cases"], run.n)
    prof = [
        run.measure(what="forward", mode="smooth", n=npf, max_steps=ms)
        for ms in bench["profile_max_steps"]
    ]
    if bench["profile_max_steps"]:
        prof.append(run.measure(what="solve_only", mode="smooth", n=npf))
    return prof


def _floor_stage(run: _Run, metrics: dict) -> dict:
    """[8/9] the arithmetic floor of each implementation measured above (`_floor`): the
    machine's attainable rate and the FLOPs of one right-hand side. Returns metrics["floor"]."""
    run.log("[8/9] arithmetic floor")
    rates = machine_rates(run.bench["quick"])
    flops = rhs_flops(run.sim, run.cases)
    k_target = metrics["rk4"]["steps_for_target"]
    floor = _floor(metrics, rates, flops, k_target, run.duration_s)
    for k, v in floor["implementations"].items():
        run.log(
            f"  {k:<28} {v['flops_per_case']:10.3g} FLOP/case  floor {v['floor_s_per_case']:.2e} s"
            f"  measured {v['measured_s_per_case']:.2e} s  ({v['times_floor']:.0f}x floor)"
        )
    return floor


def _per_case_error(peaks, reference):
    """(n,) per case: max over gears of the relative error of `baselines.relative_error`."""
    peaks, reference = np.asarray(peaks), np.asarray(reference)
    scale = np.maximum(reference, 0.01 * reference.max(-1, keepdims=True))
    return np.max(np.abs(peaks - reference) / np.maximum(scale, 1e-30), -1)


def _fd_check(sim, bench, cases_all, model, np_cases, n, T, method, sc_kw) -> dict:
    """SciPy central differences (2 P + 1 solves per case) of the objective, vs jax.grad."""
    import jax

    from . import baselines as B

    cases = cases_all.slice(0, n)
    theta = np.asarray(design_of(sim.aircraft))
    temp, ref = bench["gradient_temperature"], bench["reference_force_lb"]
    s = _settings(sim, bench, "smooth")
    th0 = design_of(sim.aircraft)
    g_smooth = np.asarray(jax.grad(robust_objective)(th0, sim.aircraft, cases, s, temp, ref))
    g_jax = np.asarray(jax.grad(robust_objective)(th0, sim.aircraft, cases, s, temp, ref, "exact"))
    P = theta.shape[0]
    G = P // 2
    sub = np_cases.take(np.arange(n))

    def J(th):
        peaks = B.scipy_loop(model.with_gear(th[:G], th[G:]), sub, T, method=method, **sc_kw)
        return robust_objective_np(peaks["peak_force_lb"], temp, ref)

    t = time.perf_counter()
    J(theta)
    g_fd = np.zeros(P)
    for p in range(P):
        h = bench["fd_relative_step"] * theta[p]
        e = np.zeros(P)
        e[p] = h
        g_fd[p] = (J(theta + e) - J(theta - e)) / (2 * h)
    dt = time.perf_counter() - t
    scale = np.maximum(np.abs(g_fd), 1e-3 * np.max(np.abs(g_fd)))
    return dict(
        cases=n,
        jax_gradient=g_jax.tolist(),
        jax_gradient_smooth_peak=g_smooth.tolist(),
        scipy_fd_gradient=g_fd.tolist(),
        max_relative_difference=float(np.max(np.abs(g_jax - g_fd) / scale)),
        max_relative_difference_smooth_peak=float(np.max(np.abs(g_smooth - g_fd) / scale)),
        scipy_fd_s=dt,
        solves=(2 * P + 1) * n,
        note="SciPy central differences of J built on its exact peaks, against jax.grad "
        "(smooth-contact solve) of J built on peak_force_lb and on "
        "smooth_peak_force_lb (the timed objective)",
    )


def _floor(metrics, rates, flops, k_target, T) -> dict:
    from . import baselines as B

    rate = rates["elementwise_fma_flop_s"]
    impl = {}

    def add(name, flop, measured):
        if measured is None or not math.isfinite(flop):
            return
        impl[name] = dict(
            flops_per_case=flop,
            floor_s_per_case=flop / rate,
            measured_s_per_case=measured,
            times_floor=measured * rate / flop,
        )

    sc = metrics["scipy"]
    add("scipy_loop", flops["exact"]["flops"] * sc["n_rhs_mean"], sc["per_case_s"])
    best_lj = {}
    for r in metrics["landing_jax"]:
        if "error" in r or r["what"] != "forward":
            continue
        key = (r["mode"], r.get("chunk") is not None)
        if key not in best_lj or r["n"] > best_lj[key]["n"]:
            best_lj[key] = r
    for (mode, chunked), r in best_lj.items():
        # Tsit5: 6 new right-hand sides per step (FSAL); n_steps counts attempted steps
        add(
            f"landing_jax_{mode}_n{r['n']}" + ("_chunked" if chunked else ""),
            flops[mode]["flops"] * 6 * r["steps_mean"],
            r["run_s"] / r["n"],
        )
    if k_target is not None:
        big = [x for x in metrics["rk4"]["runs"] if x["accuracy"] == "target"]
        if big:
            x = max(big, key=lambda x: x["n"])
            add(
                f"rk4_n{x['n']}",
                flops["smooth"]["flops"] * (B.RK4_RHS_PER_STEP + 1) * x["n_steps"],
                x["run_s"] / x["n"],
            )
    return dict(
        rates=rates,
        rhs=flops,
        rate_used="elementwise_fma_flop_s",
        implementations=impl,
        note="floor = FLOPs per case / attainable elementwise rate; transcendentals "
        "(sin, cos of the deck) are counted by XLA apart from flops",
    )


def _targets(metrics, bench) -> dict:
    """Each target of the benchmark, met or missed: the smooth batch's rate against SciPy
    and RK4 (and on both cores), the gradient's cost and memory, flat per-case cost."""
    out = _rate_targets(metrics)
    out.update(_gradient_targets(metrics["gradient"]))
    out.update(workload_targets(metrics.get("workloads", {})))
    ratio = metrics["scaling"]["per_case_ratio_max_over_min"]
    if ratio is not None:
        out["flat_per_case"] = dict(
            ratio=ratio,
            target=2,
            met=bool(ratio <= 2),
            sizes=[r["n"] for r in metrics["scaling"]["chunked"]],
        )
    return out


def _rate_targets(metrics) -> dict:
    """The largest unchunked smooth batch: >= 300x SciPy's and >= 5x RK4's cases/s at
    <= 1e-3 error; the same rates for the largest sharded batch."""
    sc = metrics["scipy"]["cases_per_s"]
    out = {}
    big = [
        r
        for r in metrics["landing_jax"]
        if r.get("what") == "forward"
        and r.get("mode") == "smooth"
        and r.get("chunk") is None
        and "error" not in r
    ]
    if big:
        r = max(big, key=lambda r: r["n"])
        err = r.get("error_vs_exact_one_by_one", math.nan)
        rk = [x for x in metrics["rk4"]["runs"] if x["accuracy"] == "target" and x["n"] == r["n"]]
        rk = rk or [x for x in metrics["rk4"]["runs"] if x["accuracy"] == "target"]
        rk_rate = max(rk, key=lambda x: x["n"])["cases_per_s"] if rk else math.nan
        out["smooth_batch"] = dict(
            n=r["n"],
            cases_per_s=r["cases_per_s"],
            error_vs_exact=err,
            vs_scipy=r["cases_per_s"] / sc,
            vs_rk4=r["cases_per_s"] / rk_rate,
            target_vs_scipy=300,
            target_vs_rk4=5,
            met=bool(
                r["cases_per_s"] / sc >= 300 and r["cases_per_s"] / rk_rate >= 5 and err <= 1e-3
            ),
        )
    both = [r for r in metrics["landing_jax"] if r.get("devices", 1) > 1 and "error" not in r]
    if both and big:
        r = max(both, key=lambda r: r["n"])
        out["smooth_batch_both_cores"] = dict(
            n=r["n"],
            devices=r["devices"],
            cases_per_s=r["cases_per_s"],
            vs_scipy=r["cases_per_s"] / sc,
            vs_rk4=r["cases_per_s"] / rk_rate,
            target_vs_scipy=300,
            target_vs_rk4=5,
            met=bool(r["cases_per_s"] / sc >= 300 and r["cases_per_s"] / rk_rate >= 5),
        )
    return out


def _gradient_targets(g) -> dict:
    """The gradient at <= 3x the forward pass (the better of reverse and forward mode) and
    >= 500x faster than SciPy finite differences; below 2048 MB on the memory target's batch
    (the largest gradient run, forward mode)."""
    out = {}
    if "gradient_over_forward" in g:
        ratio = better_mode(g, "gradient_over_forward")
        out["gradient"] = dict(
            n=g["runs"][0]["n"],
            gradient_over_forward=ratio,
            speedup_vs_scipy_fd=g["speedup_vs_scipy_fd"],
            target_ratio=3,
            target_speedup=500,
            met=bool(ratio <= 3 and g["speedup_vs_scipy_fd"] >= 500),
        )
    n_mem = max(r["n"] for r in g["runs"]) if g["runs"] else 0  # the memory target's size
    mem = [
        r
        for r in g["runs"]
        if "error" not in r and r.get("peak_rss_mb") is not None and r["n"] == n_mem
    ]
    if mem:
        r = mem[0]
        out["gradient_memory"] = dict(
            n=r["n"],
            peak_rss_mb=r["peak_rss_mb"],
            target_mb=2048,
            derivatives=r.get("derivatives", "reverse"),
            met=bool(r["peak_rss_mb"] < 2048),
        )
    elif g["runs"] and "error" in g["runs"][-1]:
        out["gradient_memory"] = dict(n=g["runs"][-1]["n"], error=g["runs"][-1]["error"], met=False)
    return out


def _write_table(path, rows, _io):
    cols = (
        "impl",
        "mode",
        "what",
        "n",
        "chunk",
        "derivatives",
        "duration_s",
        "compile_s",
        "run_s",
        "cases_per_s",
        "peak_rss_mb",
    )

    def cell(r, c):
        v = r.get(c)
        return (
            math.nan
            if v is None and c not in ("impl", "mode", "what", "derivatives")
            else ("" if v is None else v)
        )

    _io.write_csv(path, {c: np.array([cell(r, c) for r in rows], dtype=object) for c in cols})


def _figure(metrics, rows, path, _io):
    """benchmark.png: run time against the number of cases and against simulated duration."""
    from landing_jax.io.plots import pyplot

    plt = pyplot()
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.2))
    _time_vs_cases(ax1, metrics)
    _time_vs_duration(ax2, metrics)
    fig.suptitle("landing_jax benchmark (float64, CPU; timings on a shared machine)", fontsize=9)
    fig.tight_layout()
    _io.save_figure(fig, path)
    plt.close(fig)


def _time_vs_cases(ax, metrics) -> None:
    """Run time after compile against cases: landing_jax smooth (vmap, chunked), exact, RK4,
    and the SciPy loop's per-case cost extrapolated."""
    T = metrics["config"]["duration_s"]
    lj_s = sorted(
        (r["n"], r["run_s"])
        for r in metrics["landing_jax"]
        if r.get("what") == "forward"
        and r.get("mode") == "smooth"
        and not r.get("chunk")
        and "error" not in r
        and r.get("max_steps") == metrics["config"]["max_steps"]
    )
    lj_e = sorted(
        (r["n"], r["run_s"])
        for r in metrics["landing_jax"]
        if r.get("what") == "forward" and r.get("mode") == "exact" and "error" not in r
    )
    ch = sorted((r["n"], r["run_s"]) for r in metrics["scaling"]["chunked"] if "error" not in r)
    rk = sorted((x["n"], x["run_s"]) for x in metrics["rk4"]["runs"] if x["accuracy"] == "target")
    for data, style, label in (
        (lj_s, "o-", "landing_jax smooth (vmap)"),
        (ch, "s--", f"landing_jax smooth, chunks of {metrics['scaling']['chunk_size']}"),
        (lj_e, "^-", "landing_jax exact (vmap; chunked at the top)"),
        (rk, "d-", "B: NumPy RK4 (1e-3 accuracy)"),
    ):
        if data:
            ax.loglog(*zip(*data), style, label=label)
    sc = metrics["scipy"]["per_case_s"]
    ns = np.array([1, max([n for n, _ in ch + lj_s] or [10_000])])
    ax.loglog(
        ns,
        ns * sc,
        "k:",
        label=f"A: SciPy loop ({metrics['scipy']['per_case_s'] * 1e3:.0f} ms/case, "
        f"measured on {metrics['scipy']['cases_measured']})",
    )
    ax.set_xlabel("number of cases")
    ax.set_ylabel("run time after compile (s)")
    ax.set_title(f"time vs cases (T = {T} s)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)


def _time_vs_duration(ax, metrics) -> None:
    """Run time of the duration stage's cases against simulated duration: landing_jax smooth,
    RK4 and the SciPy loop (per case, extrapolated)."""
    dur = metrics["scaling"]["duration"]
    nd = dur[0]["landing_jax"].get("n", 0) if dur else 0
    d_lj = [
        (e["duration_s"], e["landing_jax"]["run_s"]) for e in dur if "error" not in e["landing_jax"]
    ]
    d_rk = [(e["duration_s"], e["rk4"]["run_s"]) for e in dur if "rk4" in e]
    d_sc = [
        (e["duration_s"], e["scipy"]["per_case_s"] * nd) for e in dur if "per_case_s" in e["scipy"]
    ]
    for data, style, label in (
        (d_lj, "o-", "landing_jax smooth"),
        (d_rk, "d-", "B: NumPy RK4"),
        (d_sc, "k:", "A: SciPy loop (extrapolated per case)"),
    ):
        if data:
            ax.loglog(*zip(*data), style, label=label)
    durations = sorted({d for data in (d_lj, d_rk, d_sc) for d, _ in data})
    if durations:  # the durations measured as plain numbers (a log axis labels 3 x 10^-1 ...)
        from matplotlib.ticker import NullFormatter

        ax.set_xticks(durations, [f"{d:g}" for d in durations])
        ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_xlabel("simulated duration (s)")
    ax.set_ylabel(f"run time for {nd} cases (s)")
    ax.set_title("time vs simulated duration")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)


def _summary(metrics) -> str:
    lines = [
        "",
        "implementation                          mode    cases   compile s     run s     cases/s"
        "   peak RSS MB",
    ]
    sc = metrics["scipy"]
    lines.append(
        f"{'A: SciPy ' + sc['method'] + ' loop':<40}{'exact':<8}{sc['cases_measured']:<8}"
        f"{'-':>9}{sc['per_case_s'] * sc['cases_measured']:>11.3f}{sc['cases_per_s']:>12.1f}"
    )
    for x in metrics["rk4"]["runs"]:
        lines.append(
            f"{'B: NumPy RK4 K=' + str(x['n_steps']) + ' (' + x['accuracy'] + ')':<40}{'smooth':<8}"
            f"{x['n']:<8}{'-':>9}{x['run_s']:>11.3f}{x['cases_per_s']:>12.1f}"
        )

    def measured(name, mode, r):
        if "error" in r:
            return f"{name} {mode} n={r.get('n')}: FAILED"
        mem = r.get("peak_rss_mb")
        return (
            f"{name:<40}{mode:<8}{r['n']:<8}{r['compile_s']:>9.2f}{r['run_s']:>11.3f}"
            f"{r['cases_per_s']:>12.1f}{'' if mem is None else format(mem, '14.0f')}"
        )

    for r in metrics["landing_jax"] + metrics["scaling"]["chunked"]:
        name = "landing_jax " + r["what"] + (f" chunk {r['chunk']}" if r.get("chunk") else "")
        lines.append(measured(name, r.get("mode"), r))
    for name, r in metrics.get("workloads", {}).get("rows", {}).items():
        lines.append(measured("landing_jax " + name, r.get("mode", "smooth"), r))
    matched = metrics.get("workloads", {}).get("scipy_matched")
    if matched:
        label = f"A: SciPy {matched['method']} SS5 rtol {matched['rtol']:.0e}"
        lines.append(
            f"{label:<40}{'exact':<8}{matched['cases']:<8}{'-':>9}"
            f"{matched['scipy_ms_per_case'] * matched['cases'] / 1e3:>11.3f}"
            f"{1e3 / matched['scipy_ms_per_case']:>12.1f}"
        )
        lines.append(
            f"  (matched accuracy: SciPy {matched['scipy_error_vs_exact']:.2e}, landing_jax "
            f"smooth {matched['library_error_vs_exact']:.2e} against exact mode at rtol 1e-12)"
        )
    lines.append("")
    for k, v in metrics["targets"].items():
        lines.append(
            f"target {k}: {'MET' if v.get('met') else 'MISSED'}  "
            + json.dumps(
                {
                    a: (float(f"{b:.4g}") if isinstance(b, float) else b)
                    for a, b in v.items()
                    if a != "met"
                }
            )
        )
    for k, v in metrics["checks"].items():
        lines.append(
            f"check {k}: {'PASSED' if v['passed'] else 'FAILED'}  max error "
            f"{v['max_relative_error']:.2e} (tolerance {v['tolerance']:.0e}; cases over: "
            f"{v['cases_over_tolerance']})"
        )
    return "\n".join(lines)


# ----------------------------------------------------------------------------------------------


def main(argv=None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m landing_jax.experiments.benchmark", description=__doc__.split("\n")[0]
    )
    p.add_argument("--config", type=Path, default=DEFAULT_CONFIG)
    p.add_argument(
        "--out", type=Path, default=None, help="output folder (default runs/benchmark[-quick])"
    )
    p.add_argument("--quick", action="store_true", help="smoke run of every stage (< ~60 s)")
    p.add_argument(
        "--workloads",
        action="store_true",
        help="only stage [9/9], the speed issue's workloads: print its rows and targets as JSON",
    )
    p.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    import matplotlib

    matplotlib.use("Agg")  # the command line draws into files only
    if args.worker:
        job = json.loads(sys.stdin.read())
        res = worker(job["raw"], job["source"], job["spec"], job.get("quick", False))
        print(json.dumps(res))
        return 0
    from landing_jax.io.config import read_config

    raw = read_config(args.config)
    if args.workloads:
        print(json.dumps(workloads_only(raw, str(args.config), args.quick), indent=1))
        return 0
    out = args.out or ROOT / "runs" / ("benchmark-quick" if args.quick else "benchmark")
    run_benchmark(raw, str(args.config), out, quick=True if args.quick else None)
    return 0


if __name__ == "__main__":
    sys.exit(main())

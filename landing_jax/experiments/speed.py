"""Per-case cost of the batch paths on the workloads of the speed issue (a quick table).

    python -m landing_jax.experiments.speed [--cases 1024] [--duration 0.6] [--only NAME ...]

Times, after compilation, the best of three calls of one jitted `batch_loads` (one vmap over
all cases, float64, default smooth tolerances, max_steps 512) on: sea-state-5 spectral decks
(64 components per axis), sinusoidal decks, the same sinusoidal cases on oleo struts, and the
gradient of the benchmark's robust objective (a smooth max of the smooth peaks over cases and
gears) with respect to the six k and c on the spectral cases, in reverse mode (`jax.grad`)
and in forward mode (`jax.jacfwd`, `SolverSettings(derivatives="forward")`). It prints wall
and process CPU time per case (CPU time is the steadier figure on a shared machine), the
solver steps (mean and max over cases: a vmapped loop runs every case to the slowest) and the
first call's compile-and-run time. Each row runs in this process; compare rows of one run.

`--devices N` runs the table on N CPU devices (`landing_jax.io.devices`, as the command line
does with one per core), each row's cases split over them (`batch_loads(..., mesh=mesh)`);
the default, 1, is JAX's single device.

`--profile` then runs each row once more under `jax.profiler.trace` and prints where its time
goes: XLA's kernels grouped by kind (the kernel's name without its number, e.g.
`bitcast_concatenate_fusion`), with their time, share and count. `--layout` times one vector
field in the two array layouts a batch can have (`layout_probe`).
"""

from __future__ import annotations

import argparse
import collections
import glob
import gzip
import json
import re
import tempfile
import time


def _cases(kind: str, n: int):
    import landing_jax as lj
    from landing_jax._cases import DEFAULT_TOUCHDOWN_RANGES

    if kind == "spectral":
        return lj.sea_state_cases(n, 5, sea_state=5)
    ranges = dict(
        DEFAULT_TOUCHDOWN_RANGES,
        time_offset_s=(0.0, 600.0),
        touchdown_aft_ft=150.0,
        heave_amplitude_ft=(0.5, 4.0),
        heave_period_s=(6.0, 12.0),
        heave_phase_deg=(0.0, 360.0),
        pitch_amplitude_deg=(0.2, 1.5),
        pitch_period_s=(5.0, 9.0),
        pitch_phase_deg=(0.0, 360.0),
        roll_amplitude_deg=(0.5, 4.0),
        roll_period_s=(8.0, 14.0),
        roll_phase_deg=(0.0, 360.0),
    )
    return lj.generate_cases(ranges, n, 5, "monte_carlo", "sinusoidal")


def _time(fn, *args):
    import jax

    t0 = time.perf_counter()
    out = jax.block_until_ready(fn(*args))
    first = time.perf_counter() - t0
    wall = cpu = float("inf")
    for _ in range(3):
        t0, c0 = time.perf_counter(), time.process_time()
        out = jax.block_until_ready(fn(*args))
        wall = min(wall, time.perf_counter() - t0)
        cpu = min(cpu, time.process_time() - c0)
    return first, wall, cpu, out


def kernel_families(events) -> list[tuple[str, float, int]]:
    """XLA's kernels in a profiler trace's events (Chrome trace format: complete events, "ph"
    "X", with "dur" in microseconds), grouped by kind: the kernel's name without its numeric
    suffix. The runtime's own spans (`ThunkExecutor...`, `end: ...`) and Python's (`$...`)
    are left out.
    **Returns:** (kind, total ms, distinct kernels) per kind, the costliest first."""
    total = collections.Counter()
    kernels = collections.defaultdict(set)
    for e in events:
        name = e.get("name", "")
        if e.get("ph") != "X" or name.startswith(("ThunkExecutor", "$", "end: ")):
            continue
        kind = re.sub(r"\.\d+$", "", name)
        total[kind] += e.get("dur", 0) / 1e3
        kernels[kind].add(name)
    return [(k, ms, len(kernels[k])) for k, ms in total.most_common()]


def _profile(fn, *args, top: int = 12) -> None:
    """Print `kernel_families` of one call of `fn(*args)` (compiled already)."""
    import jax

    with tempfile.TemporaryDirectory() as tmp:
        with jax.profiler.trace(tmp, create_perfetto_trace=True):
            jax.block_until_ready(fn(*args))
        (path,) = glob.glob(f"{tmp}/**/*.trace.json.gz", recursive=True)
        with gzip.open(path) as f:
            trace = json.load(f)
    families = kernel_families(trace["traceEvents"] if isinstance(trace, dict) else trace)
    ms = sum(f[1] for f in families)
    n = sum(f[2] for f in families)
    print(f"  {ms:,.0f} ms in {n:,} kernels (one call, profiled)")
    for kind, t, count in families[:top]:
        print(f"  {kind:36s} {t:9.1f} ms {t / ms:6.1%} {count:5d} kernels")


def layout_probe(n_cases: int = 1024, n_steps: int = 300) -> dict:
    """ns per case and evaluation of one vector field in two layouts of the same arithmetic.

    The field is a minimal linear three-gear tricycle (smooth contact switch, still deck): the
    gear heights w_i = z - x_i theta + y_i phi, forces F_i = S(w_i) max(0, k w_i + c w_i'),
    and the accelerations from their sums over the gears, then (q', q''). It is evaluated 7
    times per step (y <- y + h f(y)) for `n_steps` steps:

    - `vmapped`: `jax.vmap` of the per-case function, so XLA's arrays are (cases, 6), the case
      axis major, as in the library's batches;
    - `component_first`: the same on arrays (6, cases), the case axis minor.

    **Returns:** both costs (ns) and their largest relative difference in the final states.
    """
    import jax
    import jax.numpy as jnp
    import numpy as np

    x_ft, y_ft = jnp.array([-3.0, -3.0, 30.0]), jnp.array([-8.0, 8.0, 0.0])
    k, c, weight, width = 3e5, 3e3, 6e4, 1e-3
    mass, iyy, ixx = 1800.0, 2e5, 1e5

    def forces(x, y, z, th, ph, zd, thd, phd):
        w = z - x * th + y * ph - 0.05
        w_dot = zd - x * thd + y * phd
        return 0.5 * (1 + jnp.tanh(w / width)) * jnp.maximum(k * w + c * w_dot, 0.0)

    def field_per_case(y):  # y (6,)
        f = forces(x_ft, y_ft, *jnp.split(y, 6))
        q_dd = jnp.stack([weight - jnp.sum(f), jnp.sum(f * x_ft), -jnp.sum(f * y_ft)])
        return jnp.concatenate([y[3:], q_dd / jnp.array([mass, iyy, ixx])])

    def field_component_first(y):  # y (6, cases)
        f = forces(x_ft[:, None], y_ft[:, None], *(row[None] for row in y))  # (3, cases)
        f0, f1, f2 = f
        q_dd = jnp.stack(
            [
                (weight - f0 - f1 - f2) / mass,
                (f0 * x_ft[0] + f1 * x_ft[1] + f2 * x_ft[2]) / iyy,
                -(f0 * y_ft[0] + f1 * y_ft[1] + f2 * y_ft[2]) / ixx,
            ]
        )
        return jnp.concatenate([y[3:], q_dd])

    def solve(field, y0):
        def step(_, y):
            for _ in range(7):
                y = y + 1e-4 * field(y)
            return y

        return jax.lax.fori_loop(0, n_steps, step, y0)

    rng = np.random.default_rng(0)
    y0 = np.zeros((n_cases, 6))
    y0[:, 0], y0[:, 3] = rng.uniform(0.0, 0.1, n_cases), rng.uniform(10.0, 20.0, n_cases)
    out = {}
    finals = {}
    for name, fn, arg in [
        ("vmapped", jax.jit(lambda y: solve(jax.vmap(field_per_case), y)), y0),
        ("component_first", jax.jit(lambda y: solve(field_component_first, y)), y0.T.copy()),
    ]:
        arg = jnp.asarray(arg)
        finals[name] = np.asarray(jax.block_until_ready(fn(arg)))
        best = float("inf")
        for _ in range(5):
            t0 = time.perf_counter()
            jax.block_until_ready(fn(arg))
            best = min(best, time.perf_counter() - t0)
        out[f"{name}_ns"] = best / (n_cases * n_steps * 7) * 1e9
    a, b = finals["vmapped"], finals["component_first"].T
    out["max_relative_difference"] = float(np.max(np.abs(a - b) / np.maximum(np.abs(a), 1e-9)))
    return out


def main(argv=None) -> list[dict]:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--cases", type=int, default=1024)
    p.add_argument("--duration", type=float, default=0.6)
    p.add_argument("--only", nargs="*", default=None)
    p.add_argument("--profile", action="store_true", help="where each row's time goes")
    p.add_argument("--layout", action="store_true", help="only the layout probe")
    p.add_argument("--devices", type=int, default=1, help="CPU devices, the cases split over them")
    a = p.parse_args(argv)

    import jax

    from landing_jax.io.devices import case_mesh_for, configure_cpu_devices

    if configure_cpu_devices(a.devices) is None and jax.device_count() != a.devices:
        raise SystemExit(f"--devices {a.devices}: JAX started with {jax.device_count()} already")
    jax.config.update("jax_enable_x64", True)
    if a.layout:
        r = layout_probe(a.cases)
        print(
            f"{a.cases} cases, ns per case and evaluation: vmapped (cases, 6) "
            f"{r['vmapped_ns']:.1f}, component-first (6, cases) {r['component_first_ns']:.1f} "
            f"({r['vmapped_ns'] / r['component_first_ns']:.1f}x); "
            f"final states agree to {r['max_relative_difference']:.1e}"
        )
        return [r]
    import equinox as eqx
    import jax.numpy as jnp

    import landing_jax as lj

    from .benchmark import design_of, robust_objective

    settings = lj.SolverSettings(duration_s=a.duration, max_steps=512)
    linear = lj.strong_floats(lj.kolar2003(3000.0))
    oleo = lj.strong_floats(lj.kolar2003_oleo())
    n = a.cases
    spectral, sinusoidal = _cases("spectral", n), _cases("sinusoidal", n)
    oleo_settings = settings.replace(max_steps=2048)  # a two-mass landing takes ~4x the steps
    mesh = case_mesh_for(n)  # None on one device
    loads = eqx.filter_jit(lambda ac, c, s: lj.batch_loads(ac, c, s, mesh=mesh))
    theta = design_of(linear)
    objective = lambda th, c: robust_objective(th, linear, c, settings, 0.01, 1e5, mesh=mesh)
    value = eqx.filter_jit(objective)
    gradient = eqx.filter_jit(jax.value_and_grad(objective))
    forward = settings.replace(derivatives="forward")  # the tangents carried with the solve
    tangents = eqx.filter_jit(
        jax.jacfwd(lambda th, c: robust_objective(th, linear, c, forward, 0.01, 1e5, mesh=mesh))
    )
    calls = {
        "spectral": (loads, linear, spectral, settings),
        "sinusoidal": (loads, linear, sinusoidal, settings),
        "oleo_sinusoidal": (loads, oleo, sinusoidal, oleo_settings),
        "objective_spectral": (value, theta, spectral),
        "gradient_spectral": (gradient, theta, spectral),
        "gradient_forward_spectral": (tangents, theta, spectral),
    }
    out = []
    print(
        f"{n} cases, {a.duration} s, float64, {jax.devices()[0].device_kind} x "
        f"{jax.device_count()} ({'cases split' if mesh else 'one device'}), jax {jax.__version__}"
    )
    print(
        f"{'row':26s} {'first s':>8s} {'wall ms/case':>13s} {'cpu ms/case':>12s} "
        f"{'steps mean/max':>15s} {'lockstep idle':>13s} {'failed':>6s}"
    )
    for name, call in calls.items():
        if a.only and name not in a.only:
            continue
        first, wall, cpu, res = _time(*call)
        steps = idle = failed = ""
        if isinstance(res, lj.Loads):
            s = jnp.asarray(res.n_steps)
            steps = f"{float(jnp.mean(s)):.0f}/{int(jnp.max(s))}"
            # the share of lane-steps a vmapped loop spends on cases that have finished
            idle = f"{1 - float(jnp.mean(s)) / int(jnp.max(s)):.0%}"
            failed = str(int(jnp.sum(res.status != 0)))
        row = dict(row=name, first_s=first, wall_ms=1e3 * wall / n, cpu_ms=1e3 * cpu / n)
        print(
            f"{name:26s} {first:8.1f} {row['wall_ms']:13.3f} {row['cpu_ms']:12.3f} "
            f"{steps:>15s} {idle:>13s} {failed:>6s}"
        )
        out.append(row)
        if a.profile:
            _profile(*call)
    return out


if __name__ == "__main__":
    main()

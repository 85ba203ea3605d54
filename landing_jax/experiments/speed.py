"""Per-case cost of the batch paths on the workloads of the speed issue (a quick table).

    python -m landing_jax.experiments.speed [--cases 1024] [--duration 0.6] [--only NAME ...]

Times, after compilation, the best of three calls of one jitted `batch_loads` (one vmap over
all cases, float64, default smooth tolerances, max_steps 512) on: sea-state-5 spectral decks
(64 components per axis), sinusoidal decks, the same sinusoidal cases on oleo struts, and the
reverse-mode gradient of the benchmark's robust objective (a smooth max of the smooth peaks
over cases and gears) with respect to the six k and c on the spectral cases. It prints wall
and process CPU time per case (CPU time is the steadier figure on a shared machine), the
solver steps (mean and max over cases: a vmapped loop runs every case to the slowest) and the
first call's compile-and-run time. Each row runs in this process; compare rows of one run.
"""

from __future__ import annotations

import argparse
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


def main(argv=None) -> list[dict]:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--cases", type=int, default=1024)
    p.add_argument("--duration", type=float, default=0.6)
    p.add_argument("--only", nargs="*", default=None)
    a = p.parse_args(argv)

    import jax

    jax.config.update("jax_enable_x64", True)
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
    loads = eqx.filter_jit(lambda ac, c, s: lj.batch_loads(ac, c, s))
    theta = design_of(linear)
    objective = lambda th, c: robust_objective(th, linear, c, settings, 0.01, 1e5)
    value = eqx.filter_jit(objective)
    gradient = eqx.filter_jit(jax.value_and_grad(objective))
    rows = {
        "spectral": lambda: _time(loads, linear, spectral, settings),
        "sinusoidal": lambda: _time(loads, linear, sinusoidal, settings),
        "oleo_sinusoidal": lambda: _time(loads, oleo, sinusoidal, oleo_settings),
        "objective_spectral": lambda: _time(value, theta, spectral),
        "gradient_spectral": lambda: _time(gradient, theta, spectral),
    }
    out = []
    print(
        f"{n} cases, {a.duration} s, float64, {jax.devices()[0].device_kind}, jax {jax.__version__}"
    )
    print(
        f"{'row':20s} {'first s':>8s} {'wall ms/case':>13s} {'cpu ms/case':>12s} "
        f"{'steps mean/max':>15s} {'lockstep idle':>13s} {'failed':>6s}"
    )
    for name, run in rows.items():
        if a.only and name not in a.only:
            continue
        first, wall, cpu, res = run()
        steps = idle = failed = ""
        if isinstance(res, lj.Loads):
            s = jnp.asarray(res.n_steps)
            steps = f"{float(jnp.mean(s)):.0f}/{int(jnp.max(s))}"
            # the share of lane-steps a vmapped loop spends on cases that have finished
            idle = f"{1 - float(jnp.mean(s)) / int(jnp.max(s)):.0%}"
            failed = str(int(jnp.sum(res.status != 0)))
        row = dict(row=name, first_s=first, wall_ms=1e3 * wall / n, cpu_ms=1e3 * cpu / n)
        print(
            f"{name:20s} {first:8.1f} {row['wall_ms']:13.3f} {row['cpu_ms']:12.3f} "
            f"{steps:>15s} {idle:>13s} {failed:>6s}"
        )
        out.append(row)
    return out


if __name__ == "__main__":
    main()

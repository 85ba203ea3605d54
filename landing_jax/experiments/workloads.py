"""The benchmark's workload stage: what users run, beside the benchmark's sinusoidal cases.

`benchmark.run_benchmark` calls `workloads_stage` last ([9/9]). Each landing_jax row is a
`benchmark.worker` measurement in a fresh process, on `workload_cases` cases simulated for
`workload_duration_s`, the library's own code and default smooth tolerances:

- **spectral**: sea-state `sea_state` spectral decks (`lj.sea_state_cases`, 64 components per
  ship axis) through `batch_loads`, twice, sharing one empty persistent compilation cache
  (`landing_jax.io.cache`): the first process compiles (*cold*), the second reads the
  executable back (*warm*); `compile_s` = first call - best later call in each;
- **sinusoidal**: the benchmark's own cases (one sinusoid per axis), for the ratio
  spectral / sinusoidal per case;
- **oleo**: the same sinusoidal cases on the `kolar2003_oleo` preset (two-mass oleo struts),
  `max_steps` `workload_oleo_max_steps`;
- **gradient**: the robust objective's gradient (6 k, c) on the spectral cases, in reverse
  mode and in forward mode (`derivatives = "forward"`), each with its forward pass (the
  ratio gradient / forward; the target takes the better mode).
- **both cores** (where the machine has more than one core): the spectral batch and both
  gradients again with the cases split over one XLA CPU device per core (`batch_loads(...,
  mesh=...)`, as the command line runs them, `landing_jax.io.devices`); the targets "on both
  cores" take the better of one device and the split.

Then **SciPy at matched accuracy**: the SciPy loop (baseline A, the benchmark's fastest
method) on the first `workload_scipy_cases` spectral cases at each of `workload_scipy_rtols`
(atol = rtol / 100). The reference is landing_jax exact mode, one case at a time, at rtol
1e-12. The matched tolerance is the loosest rtol whose peaks are within landing_jax smooth
mode's own error of the reference (`matched_tolerance`); both errors are printed. A tolerance
at which the loop fails (e.g. more contact changes than it allows, events chattering) is
reported and left out.
"""

from __future__ import annotations

import shutil
import tempfile
import time

import numpy as np


def matched_tolerance(errors: dict[float, float], library_error: float):
    """The loosest rtol of `errors` ({rtol: peak error against the reference}) whose error is
    at most `library_error`: (rtol, matched). If none is, the tightest rtol and False."""
    within = [rtol for rtol, err in errors.items() if err <= library_error]
    if within:
        return max(within), True
    return min(errors), False


def _spectral_cases(run, n: int):
    import landing_jax as lj

    return lj.sea_state_cases(n, int(run.raw.get("seed", 0)), sea_state=run.bench["sea_state"])


def workloads_stage(run, method: str) -> dict:
    """[9/9] the rows of the module docstring, SciPy by `method`. Returns
    metrics["workloads"] ({} when `workload_cases` is 0)."""
    from . import baselines as B
    from .benchmark import _one_by_one, _settings

    bench = run.bench
    n, duration = bench["workload_cases"], bench["workload_duration_s"]
    if not n:
        return {}
    run.log(f"[9/9] workloads: spectral, sinusoidal and oleo batches, gradient ({n} cases)")
    common = dict(n=n, duration_s=duration)
    rows: dict = {}
    cache = tempfile.mkdtemp(prefix="landing_jax_benchmark_cache_") if bench["subprocess"] else None
    try:
        spec = dict(what="forward", generator="sea_state", cache_dir=cache, **common)
        rows["spectral"] = run.measure(workload="spectral", **spec)
        if cache is not None:  # a second process, the same program: read from the cache
            rows["spectral_warm_cache"] = run.measure(workload="spectral_warm_cache", **spec)
    finally:
        if cache is not None:
            shutil.rmtree(cache, ignore_errors=True)
    rows["sinusoidal"] = run.measure(workload="sinusoidal", what="forward", **common)
    rows["oleo"] = run.measure(
        workload="oleo",
        what="forward",
        gear="oleo",
        max_steps=bench["workload_oleo_max_steps"],
        **common,
    )
    for name, mode in (("gradient_spectral", "reverse"), ("gradient_forward_spectral", "forward")):
        rows[name] = run.measure(
            workload=name, what="gradient", generator="sea_state", derivatives=mode, **common
        )
    from landing_jax.io.devices import usable_cores

    cores = usable_cores()  # as the command line counts them
    if cores > 1 and bench["subprocess"] and n % cores == 0:  # a fresh process per device count
        split = dict(generator="sea_state", devices=cores, **common)
        rows["spectral_both_cores"] = run.measure(
            workload="spectral_both_cores", what="forward", **split
        )
        for name, mode in (
            ("gradient_spectral_both_cores", "reverse"),
            ("gradient_forward_spectral_both_cores", "forward"),
        ):
            rows[name] = run.measure(workload=name, what="gradient", derivatives=mode, **split)
    # the spectral batch's first peaks, for its error against exact below; the rest unused
    head = rows["spectral"].get("peak_force_lb_head")
    for r in rows.values():
        r.pop("peak_force_lb_head", None)
    out: dict = dict(rows=rows, cases=n, duration_s=duration)
    ms = lambda r: 1e3 / r["cases_per_s"] if "cases_per_s" in r else None
    spectral, sinusoidal, oleo = (ms(rows[k]) for k in ("spectral", "sinusoidal", "oleo"))
    if spectral and sinusoidal:
        out["spectral_ms_per_case"] = spectral
        out["spectral_over_sinusoidal"] = spectral / sinusoidal
    if oleo and sinusoidal:
        out["oleo_over_linear"] = oleo / sinusoidal
    both = ms(rows["spectral_both_cores"]) if "spectral_both_cores" in rows else None
    if both:
        out["spectral_both_cores_ms_per_case"] = both
    for name, key in (
        ("gradient_spectral", "gradient_over_forward"),
        ("gradient_forward_spectral", "forward_mode_gradient_over_forward"),
        ("gradient_spectral_both_cores", "both_cores_gradient_over_forward"),
        ("gradient_forward_spectral_both_cores", "both_cores_forward_mode_gradient_over_forward"),
    ):
        if name in rows and "forward_run_s" in rows[name]:
            out[key] = rows[name]["run_s"] / rows[name]["forward_run_s"]
    if "spectral_warm_cache" in rows:
        out["compile_s"] = dict(
            cold=rows["spectral"].get("compile_s"),
            warm=rows["spectral_warm_cache"].get("compile_s"),
        )

    if head is None:  # the spectral batch failed: nothing to match SciPy against
        return out

    # SciPy at matched accuracy, on the first m spectral cases
    m = min(bench["workload_scipy_cases"], n)
    cases = _spectral_cases(run, m)
    s_exact = _settings(run.sim, bench, "exact", duration)
    tight = s_exact.replace(rtol=1e-12, atol=1e-14, max_steps=4 * s_exact.max_steps)
    reference, _ = _one_by_one(run, tight, m, cases=cases)
    library_error = B.relative_error(np.asarray(head)[:m], reference)
    np_cases = B.Cases.from_batch(cases)
    scipy_runs = {}
    for rtol in bench["workload_scipy_rtols"]:
        t = time.perf_counter()
        try:
            a = B.scipy_loop(
                run.model,
                np_cases,
                duration,
                idx=range(m),
                method=method,
                rtol=rtol,
                atol=rtol / 100,
            )
        except RuntimeError as e:  # e.g. events chattering at a loose tolerance
            run.log(f"  SciPy {method} rtol {rtol:.0e}: failed ({e})")
            continue
        per_case = (time.perf_counter() - t) / m
        err = B.relative_error(a["peak_force_lb"], reference)
        scipy_runs[rtol] = dict(rtol=rtol, per_case_s=per_case, error_vs_exact=err)
        run.log(f"  SciPy {method} rtol {rtol:.0e}: {per_case * 1e3:.1f} ms/case, error {err:.2e}")
    if not scipy_runs:
        return out
    rtol, matched = matched_tolerance(
        {r: v["error_vs_exact"] for r, v in scipy_runs.items()}, library_error
    )
    pick = scipy_runs[rtol]
    out["scipy_matched"] = dict(
        method=method,
        cases=m,
        runs=list(scipy_runs.values()),
        library_error_vs_exact=library_error,
        rtol=rtol,
        matched=matched,
        scipy_error_vs_exact=pick["error_vs_exact"],
        scipy_ms_per_case=1e3 * pick["per_case_s"],
        # landing_jax's faster spectral row: one device or, where measured, both cores
        speedup=pick["per_case_s"]
        * max(r.get("cases_per_s", 0.0) for k, r in rows.items() if k.startswith("spectral")),
    )
    note = "" if matched else " (no rtol within it: the tightest)"
    run.log(
        f"  matched accuracy: landing_jax smooth {library_error:.2e} vs exact; SciPy at rtol "
        f"{rtol:.0e} {pick['error_vs_exact']:.2e}{note}"
        f": landing_jax {out['scipy_matched']['speedup']:.0f}x"
    )
    return out


def better_mode(w: dict, key: str):
    """The smallest of `w[key]` (reverse mode), `w["forward_mode_" + key]` and their
    `both_cores_` rows (None if none ran): the gradient's cost in the better mode, on one
    device or split over the cores."""
    keys = (key, "forward_mode_" + key, "both_cores_" + key, "both_cores_forward_mode_" + key)
    values = [w[k] for k in keys if w.get(k) is not None]
    return min(values) if values else None


def _both_cores(w: dict, key: str):
    """The smaller of `w[key]` (one device) and `w["spectral_both_cores_ms_per_case"]`."""
    values = [v for v in (w.get(key), w.get("spectral_both_cores_ms_per_case")) if v is not None]
    return min(values) if values else None


def workload_targets(w: dict) -> dict:
    """The speed issue's targets on these rows, met or missed."""
    out = {}
    checks = [
        ("spectral_ms_per_case", _both_cores(w, "spectral_ms_per_case"), 0.15, "le"),
        ("spectral_over_sinusoidal", w.get("spectral_over_sinusoidal"), 1.5, "le"),
        ("oleo_over_linear", w.get("oleo_over_linear"), 2.0, "le"),
        ("spectral_gradient_over_forward", better_mode(w, "gradient_over_forward"), 3.0, "le"),
        ("spectral_vs_scipy_matched", w.get("scipy_matched", {}).get("speedup"), 300.0, "ge"),
    ]
    for name, value, target, sense in checks:
        if value is not None:
            met = value <= target if sense == "le" else value >= target
            out[f"workload_{name}"] = dict(value=value, target=target, met=bool(met))
    return out

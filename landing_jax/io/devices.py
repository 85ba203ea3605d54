"""One XLA device per CPU core for the command line and the runner, and the mesh over them.

JAX's CPU backend is one device by default, and a batch on it uses the other cores only
through XLA's intra-op threads, which split a kernel when it is large; a batch's while loop
mostly runs small ones. With one device per core, a batch's cases are split over the devices
(the case axis, `landing_jax._sharding`) and each device integrates its own share, every core
busy. On this project's 2-core CPU: `experiments/gear_sizing_ss5.toml` in 61.4 s against
98.5 s on one device, `gear_sizing_oleo_ss5.toml` in 295.1 s against 372.8 s, the same designs
to 1e-8 (docs/benchmark.md).

How many: `$LANDING_JAX_CPU_DEVICES`, a positive number or `auto` (the default: the cores this
process may run on); `1` keeps JAX's single device. Only the CPU backend is affected; on a GPU
the mesh is its devices. The commands that split cases: `sweep`, `sensitivity`, `optimize` (its
training batch, the evaluations and the outer loop's pool), and `run` of those kinds and of
`deck_motion`. Results depend on the count in the last digits that the solver's tolerance
allows (each device's share is compiled as a smaller batch, which rounds differently), so
`landing-jax run` records it (env.json: `jax.device_count`, `cpu_devices_env`); the same count
gives the same numbers bit for bit. The library itself never changes it: importing
`landing_jax` changes no JAX setting, and `batch_loads` splits cases only when given a `mesh`.
"""

from __future__ import annotations

import os

DEVICES_ENV = "LANDING_JAX_CPU_DEVICES"


def usable_cores() -> int:
    """The CPU cores this process may run on (its affinity mask; else `os.cpu_count()`)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def requested_cpu_devices() -> int:
    """The CPU device count `$LANDING_JAX_CPU_DEVICES` asks for (`auto`: `usable_cores()`).

    Raises ValueError naming the variable for anything but a positive integer or `auto`."""
    value = os.environ.get(DEVICES_ENV, "auto").strip().lower()
    if value in ("", "auto"):
        return usable_cores()
    try:
        n = int(value)
    except ValueError:
        n = 0
    if n < 1:
        raise ValueError(f"{DEVICES_ENV}={value!r}: a positive number of CPU devices, or 'auto'")
    return n


def configure_cpu_devices(n: int | None = None) -> int | None:
    """Ask JAX for `n` CPU devices (default `requested_cpu_devices()`), which it takes only
    before its backend starts (the first JAX operation of the process).

    **Returns:** `n`, or None when JAX had already started (the process keeps the devices it
    has: a command run inside another program, such as the test suite)."""
    import jax

    n = requested_cpu_devices() if n is None else n
    try:
        jax.config.update("jax_num_cpu_devices", n)
    except RuntimeError:  # the backend is up: "should be updated before backends are initialized"
        return None
    return n


def case_mesh_for(n_cases: int | None = None):
    """The mesh over every device (`landing_jax.case_mesh`) when there is more than one and
    `n_cases` (if given) splits evenly over them; else None (one device solves it all)."""
    import jax

    from .._sharding import case_mesh

    count = jax.device_count()
    if count < 2 or (n_cases is not None and n_cases % count):
        return None
    return case_mesh()

"""Cases across devices: a one-axis `Mesh` over every JAX device, `NamedSharding` of the
case axis, and multi-host start-up through `jax.distributed`.

    mesh = case_mesh()                                  # all devices of all hosts, axis "cases"
    loads = batch_loads(aircraft, cases, settings, chunk_size=4096, mesh=mesh)

With `chunk_size`, each device integrates its own slice of every chunk with `jax.vmap` inside
`jax.shard_map`, so there is no cross-device traffic inside the solver's loop; the design
(`aircraft`) is replicated. Without it (`batch_loads(..., mesh=mesh)`, pure), the cases are
constrained to the mesh's case axis (`split_cases`) and XLA's SPMD partitioner splits the
vmapped solve, so `jit`, `grad` and `jvp` go through it (the optimiser's objective does:
`shard_map` is not used there, since equinox's checkpointed loop fails under it in reverse
mode, equinox PR #1261). A case's result does not depend on which device solved it or on its
neighbours; against one device it agrees to the solver's tolerance, not bitwise (each device
compiles a smaller batch, which rounds differently in the last bit and then takes another step
sequence: <= 3.6e-8 relative in peak force, `tests/test_batch.py`, run with
`XLA_FLAGS=--xla_force_host_platform_device_count=2`).

Multi-host: call `initialize_multihost()` first thing in every process (before any other JAX
call); every process builds the same `CaseBatch` from the same seed, `shard_cases` hands each
device its slice (`jax.make_array_from_callback`, so a process only materialises its own
devices' shards), and `gather` brings results back to every host.
"""

from __future__ import annotations

import functools

import equinox as eqx
import jax
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec

CASE_AXIS = "cases"


def initialize_multihost(coordinator_address=None, num_processes=None, process_id=None, **kw):
    """`jax.distributed.initialize(...)` for a multi-host run; returns the process index.

    With no arguments JAX auto-detects the cluster (SLURM, Open MPI, TPU pods, or the
    `JAX_COORDINATOR_ADDRESS` / `JAX_NUM_PROCESSES` / `JAX_PROCESS_ID` environment variables).
    Must run before any other JAX computation in the process; calling it again is a no-op.
    """
    try:
        jax.distributed.initialize(coordinator_address, num_processes, process_id, **kw)
    except RuntimeError as e:  # already initialised
        if "already" not in str(e).lower():
            raise
    return jax.process_index()


def case_mesh(devices=None) -> Mesh:
    """A one-axis mesh named "cases" over `devices` (default: every device of every host)."""
    devs = np.asarray(jax.devices() if devices is None else devices)
    return Mesh(devs.reshape(-1), (CASE_AXIS,))


def case_sharding(mesh: Mesh) -> NamedSharding:
    """Leading (case) axis split over the mesh, other axes replicated."""
    return NamedSharding(mesh, PartitionSpec(CASE_AXIS))


def shard_cases(cases, mesh: Mesh):
    """Place every leaf of `cases` (a pytree with a leading case axis divisible by the device
    count) with `case_sharding(mesh)`; works across hosts (each process supplies its shards)."""
    sharding = case_sharding(mesh)

    def put(x):
        host = np.asarray(x)
        if host.shape[0] % mesh.devices.size:
            raise ValueError(
                f"{host.shape[0]} cases do not split over {mesh.devices.size} devices; pad them "
                "(landing_jax.pad_cases)"
            )
        return jax.make_array_from_callback(host.shape, sharding, lambda idx: host[idx])

    return jax.tree.map(put, cases)


def split_cases(cases, mesh: Mesh | None):
    """`cases` (a pytree with a leading case axis) split over `mesh`'s devices along that
    axis, inside or outside a traced computation (`jax.lax.with_sharding_constraint`): XLA's
    SPMD partitioner then runs each device's share of a vmapped solve on that device, a
    `jit`, `grad` or `jvp` of it included. Unchanged when `mesh` is None or one device, or
    when the case count does not split evenly over the devices."""
    if mesh is None or mesh.devices.size < 2:
        return cases
    leaves = jax.tree.leaves(cases)
    if not leaves or leaves[0].shape[0] % mesh.devices.size:
        return cases
    sharding = case_sharding(mesh)
    return jax.tree.map(lambda x: jax.lax.with_sharding_constraint(x, sharding), cases)


def gather(tree):
    """Results as host numpy arrays on every process (all-gather across hosts if needed)."""
    if jax.process_count() > 1:
        from jax.experimental import multihost_utils

        return multihost_utils.process_allgather(tree, tiled=True)
    return jax.tree.map(np.asarray, tree)


@functools.lru_cache(maxsize=16)
def _sharded_fn(per_chunk, settings, mesh):
    spec = PartitionSpec(CASE_AXIS)
    body = jax.shard_map(
        lambda ac, cs: per_chunk(ac, cs, settings),
        mesh=mesh,
        in_specs=(PartitionSpec(), spec),
        out_specs=spec,
        check_vma=False,  # diffrax's internal conds mix replicated and per-case values
    )
    return eqx.filter_jit(body)


def sharded_loads_fn(per_chunk, aircraft, settings, mesh: Mesh):
    """chunk -> `per_chunk(aircraft, chunk, settings)`, with the chunk's cases split over `mesh`
    (one compile per chunk size). `per_chunk` maps one device's slice of the cases (a pytree with
    a leading case axis) to results with that axis (`_batch` passes its vmapped `landing_loads`);
    it and `settings` are hashable and key the compiled function."""
    fn = _sharded_fn(per_chunk, settings, mesh)

    def run(chunk):
        return gather(fn(aircraft, shard_cases(chunk, mesh)))

    return run

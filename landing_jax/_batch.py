"""Batches of touchdown cases, simulated with `jax.vmap` under one `jit`.

A `CaseBatch` is a `Touchdown` and a `Deck` whose leaves carry a leading case axis (n,). The
aircraft (the design) is shared by all cases.

`batch_loads(aircraft, cases, settings)` is pure (jit/grad through it). With `chunk_size` it
runs fixed-size chunks through one compiled function (the last chunk padded), so memory is
bounded by the chunk, not the batch: a smooth case carries its loads through the solve (a few
hundred floats, whatever `max_steps`), reverse mode keeps each of its steps
(`SolverSettings.checkpoints`: a 10,000-case gradient of the linear gear at max_steps 512
peaked at 3.1 GB, 0.98 GB in forward mode, `SolverSettings.derivatives`); an exact case keeps
`max_steps` rows per contact phase
for its peaks. With `mesh` (see
`_sharding.case_mesh`) every chunk, or without chunks the whole batch, is split over the
mesh's devices.

A case that fails (the solver runs out of steps, a NaN parameter, ...) does not raise: its
`Loads.status` says why and its numbers are NaN-free placeholders (see `Loads`), so the other
cases are kept, bitwise what they are without it.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ._aircraft import Aircraft
from ._deck import Deck
from ._results import Loads
from ._settings import SolverSettings
from ._simulate import landing_loads
from ._solve_inputs import strong_floats
from ._touchdown import Touchdown


class CaseBatch(eqx.Module):
    """`touchdown` and `deck` with a leading case axis on every leaf.

    `parameters` (optional): the drawn case parameters in config units (`sink_rate_ft_s`,
    `pitch_deg`, `hs_ft`, `time_offset_s`, ...), arrays (n,), for tables and figures; the
    simulation reads only `touchdown` and `deck`.
    """

    touchdown: Touchdown
    deck: Deck
    parameters: dict | None = None

    @property
    def n_cases(self) -> int:
        return int(jnp.shape(self.touchdown.sink_rate_ft_s)[0])

    def __len__(self) -> int:
        return self.n_cases

    def case(self, i) -> tuple[Touchdown, Deck]:
        """The i-th case as an unbatched (Touchdown, Deck)."""
        take = lambda x: x[i]
        return jax.tree.map(take, self.touchdown), jax.tree.map(take, self.deck)

    def slice(self, start: int, stop: int) -> CaseBatch:
        return jax.tree.map(lambda x: x[start:stop], self)

    @classmethod
    def stack(cls, cases) -> CaseBatch:
        """From a sequence of (Touchdown, Deck) pairs (decks with equal component counts)."""
        tds, decks = zip(*cases)
        st = lambda *xs: jnp.stack(xs)
        return cls(jax.tree.map(st, *tds), jax.tree.map(st, *decks))


def _vmapped(aircraft, cases, settings):
    return jax.vmap(lambda td, dk: landing_loads(aircraft, td, dk, settings, throw=False))(
        cases.touchdown, cases.deck
    )


_vmapped_jit = eqx.filter_jit(_vmapped)


def pad_cases(cases: CaseBatch, size: int) -> CaseBatch:
    """`cases` padded to `size` with copies of its last case (same shapes: no recompilation)."""
    m = cases.n_cases
    if m == size:
        return cases
    return jax.tree.map(lambda x: jnp.concatenate([x, jnp.repeat(x[-1:], size - m, 0)]), cases)


def map_chunks(fn, cases: CaseBatch, chunk_size: int, progress: bool | str = False):
    """`fn(chunk)` over fixed-size chunks of `cases` (the last padded), outputs concatenated
    along the case axis on the host side of each chunk's result (numpy), so device memory holds
    one chunk at a time. `progress`: a tqdm bar over chunks (a string sets its label)."""
    n = cases.n_cases
    starts = range(0, n, chunk_size)
    if progress:
        from tqdm.auto import tqdm

        desc = progress if isinstance(progress, str) else "cases"
        starts = tqdm(starts, desc=desc, unit="chunk", total=-(-n // chunk_size))
    pieces = []
    for start in starts:
        chunk = cases.slice(start, start + chunk_size)
        m = chunk.n_cases
        out = fn(pad_cases(chunk, chunk_size))
        pieces.append(jax.tree.map(lambda x: np.asarray(x)[:m], out))
    return jax.tree.map(lambda *xs: jnp.asarray(np.concatenate(xs)), *pieces)


def batch_loads(
    aircraft: Aircraft,
    cases: CaseBatch,
    settings: SolverSettings = SolverSettings(),
    chunk_size: int | None = None,
    progress: bool | str = False,
    mesh=None,
) -> Loads:
    """`landing_loads` for every case, with a status per case instead of raising.

    **Arguments:** `aircraft` (shared by all cases), `cases`, `settings` (static),
    `chunk_size` (None: one vmap over all cases, pure: jit/grad through it; else fixed-size
    chunks with bounded memory), `progress` (tqdm bar over chunks), `mesh` (a
    `jax.sharding.Mesh` from `case_mesh()`: cases split over its devices; with `chunk_size`
    the chunk size is rounded up to a multiple of the device count; without it the call stays
    pure, the cases constrained to the mesh (`_sharding.split_cases`, when their count splits
    evenly) and the vmapped solve partitioned by XLA).

    **Returns:** [`Loads`][] with a leading case axis (n,) on every array; `status` (n,) is
    0 (`Status.ok`) for a solved case, else the [`Status`][] of its failure, and a failed case's
    numbers are placeholders (0 loads and strokes, +inf times), not results. Gradients flow
    through the solved cases; `status` is an integer and carries none.
    """
    cases = strong_floats(CaseBatch(cases.touchdown, cases.deck))  # all the simulation reads
    aircraft = strong_floats(aircraft)
    if mesh is not None and chunk_size is None:
        from ._sharding import split_cases

        return _vmapped(aircraft, split_cases(cases, mesh), settings)
    if mesh is not None:
        from ._sharding import sharded_loads_fn

        n_dev = mesh.devices.size
        size = chunk_size or cases.n_cases
        size = -(-size // n_dev) * n_dev
        run = sharded_loads_fn(_vmapped, aircraft, settings, mesh)
        return map_chunks(run, cases, size, progress)
    if chunk_size is None:
        return _vmapped(aircraft, cases, settings)
    return map_chunks(lambda c: _vmapped_jit(aircraft, c, settings), cases, chunk_size, progress)

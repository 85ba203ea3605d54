"""Batches of touchdown cases, simulated with `jax.vmap` under one `jit`.

A `CaseBatch` is a `Touchdown` and a `Deck` whose leaves carry a leading case axis (n,). The
aircraft (the design) is shared by all cases.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp

from ._aircraft import Aircraft
from ._deck import Deck
from ._settings import SolverSettings
from ._simulate import Loads, landing_loads
from ._touchdown import Touchdown


class CaseBatch(eqx.Module):
    """`touchdown` and `deck` with a leading case axis on every leaf."""

    touchdown: Touchdown
    deck: Deck

    @property
    def n_cases(self) -> int:
        return int(jnp.shape(self.touchdown.sink_rate_ft_s)[0])

    def __len__(self) -> int:
        return self.n_cases

    def case(self, i) -> tuple[Touchdown, Deck]:
        """The i-th case as an unbatched (Touchdown, Deck)."""
        take = lambda x: x[i]  # noqa: E731
        return jax.tree.map(take, self.touchdown), jax.tree.map(take, self.deck)

    def slice(self, start: int, stop: int) -> CaseBatch:
        return jax.tree.map(lambda x: x[start:stop], self)

    @classmethod
    def stack(cls, cases) -> CaseBatch:
        """From a sequence of (Touchdown, Deck) pairs (decks with equal component counts)."""
        tds, decks = zip(*cases)
        st = lambda *xs: jnp.stack(xs)  # noqa: E731
        return cls(jax.tree.map(st, *tds), jax.tree.map(st, *decks))


def _vmapped(aircraft, cases, settings):
    return jax.vmap(lambda td, dk: landing_loads(aircraft, td, dk, settings))(
        cases.touchdown, cases.deck
    )


_vmapped_jit = eqx.filter_jit(_vmapped)


def batch_loads(
    aircraft: Aircraft,
    cases: CaseBatch,
    settings: SolverSettings = SolverSettings(),
    chunk_size: int | None = None,
) -> Loads:
    """`landing_loads` for every case (pure when `chunk_size` is None: jit/grad through it).

    With `chunk_size`, cases run in chunks of that size (the last one padded, so one shape
    compiles) and results are concatenated: bounded memory for any number of cases.
    """
    if chunk_size is None or chunk_size >= cases.n_cases:
        return _vmapped(aircraft, cases, settings)
    n = cases.n_cases
    pieces = []
    for start in range(0, n, chunk_size):
        chunk = cases.slice(start, start + chunk_size)
        m = chunk.n_cases
        if m < chunk_size:  # pad with copies of the last case: same shape, no recompilation
            chunk = jax.tree.map(
                lambda x: jnp.concatenate([x, jnp.repeat(x[-1:], chunk_size - m, 0)]), chunk
            )
        out = _vmapped_jit(aircraft, chunk, settings)
        pieces.append(jax.tree.map(lambda x: x[:m], out))
    return jax.tree.map(lambda *xs: jnp.concatenate(xs), *pieces)

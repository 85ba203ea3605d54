"""What the compiled solves take: every float leaf strongly typed, no deck the still deck."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from ._deck import Deck


def strong_floats(tree):
    """Floating leaves (and Python floats) as strongly typed arrays of the default float dtype,
    so designs built from Python numbers or `eqx.tree_at(..., jnp.full(3, 5.0))` (weakly typed)
    and from configs share one compiled function: the compiled solves are keyed on their
    inputs' types, and `filter_jit` treats a Python float as static. A leaf already of that
    type is returned as it is (no copy). `simulate`, `landing_loads`, `batch_loads` and
    `batch_sensitivities` apply it to what they are given."""

    def fix(x):
        if isinstance(x, float) or (hasattr(x, "dtype") and jnp.issubdtype(x.dtype, jnp.floating)):
            return jnp.asarray(x, dtype=jnp.result_type(float))
        return x

    return jax.tree.map(fix, tree)


def solve_inputs(aircraft, touchdown, deck):
    """What the compiled solves take: no deck is the still deck (a one-component sinusoid of
    zero amplitude), so still and sinusoidal decks share one compiled program, and every float
    leaf is strongly typed (`strong_floats`)."""
    return strong_floats((aircraft, touchdown, Deck.still() if deck is None else deck))

"""Shared builders for the tests (small, fixed shapes so compiled functions are reused)."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import landing_jax as lj

DURATION_S = 0.3
EXACT = lj.SolverSettings(contact="exact", duration_s=DURATION_S)
SMOOTH = lj.SolverSettings(contact="smooth", duration_s=DURATION_S)


def single_gear_aircraft(k=300_000.0, c=0.0, weight_lb=13_700.0):
    """One gear under the CG (`lj.single_gear`, the paper's inertias): heave only."""
    return lj.single_gear(
        weight_lb, k, c, iyy_slug_ft2=19_000.0, ixx_slug_ft2=5_200.0, name="center"
    )


def rm_lm_n_touchdown():
    """Right main first (roll right-wing-down), then left main, then nose (pitch nose-up)."""
    return lj.Touchdown.from_degrees(24.6, pitch_deg=3.0, roll_deg=1.0)


def damped(aircraft, mains=3000.0, nose=1500.0):
    import equinox as eqx

    c = jnp.asarray([mains, mains, nose])
    return eqx.tree_at(lambda a: a.gear.damping_lb_s_ft, aircraft, c)


def moving_deck(**amplitudes):
    """A lively sinusoidal deck: heave, pitch and roll, touchdown 150 ft aft of the centre
    (the one `python -m landing_jax.experiments.gradient_accuracy` measures on); keywords
    change its amplitudes and touchdown point (`gradient_accuracy.moving_deck`)."""
    from landing_jax.experiments.gradient_accuracy import moving_deck as deck

    return deck(**amplitudes)


def rel(a, b):
    return np.max(np.abs(np.asarray(a) / np.asarray(b) - 1.0))


def to_numpy(x):
    """`x` with every JAX array (also inside dicts, lists and tuples) as a NumPy array."""
    if isinstance(x, jax.Array):
        return np.asarray(x)
    if isinstance(x, dict):
        return {k: to_numpy(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return type(x)(to_numpy(v) for v in x)
    return x


class approx:
    """`pytest.approx` over NumPy values on both sides of `==`.

    How pytest's `approx` treats array-likes changes between releases (pytest 9.2 reads `.flat`,
    which JAX arrays refuse), so the suite never hands it a JAX array: use
    `actual == approx(expected, rel=..., abs=...)` with either side a JAX or NumPy value.
    """

    __array_ufunc__ = None  # NumPy (and so JAX) defer `==` to __eq__ below, as with pytest.approx
    __array_priority__ = 100

    def __init__(self, expected, **tolerances):
        self._approx = pytest.approx(to_numpy(expected), **tolerances)

    def __eq__(self, actual):
        return self._approx == to_numpy(actual)

    def __repr__(self):
        return repr(self._approx)

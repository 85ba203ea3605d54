"""Case generators: touchdown conditions and deck motion over given ranges, seeded.

A *case parameter* is one scalar per case, named with its config unit: the touchdown's
`sink_rate_ft_s`, `pitch_deg`, `roll_deg`, `pitch_rate_deg_s`, `roll_rate_deg_s`, `gap_ft`, and
the deck's `time_offset_s` (touchdown time within the ship's motion), `touchdown_aft_ft`,
`touchdown_starboard_ft`, plus per deck model: spectral `hs_ft`, `modal_period_s`,
`heading_deg`; sinusoidal `heave_amplitude_ft`, `heave_period_s`, `heave_phase_deg` (and pitch,
roll alike). Each is fixed or drawn over a range [lo, hi] by a generator on the unit hypercube:

- `"monte_carlo"`: independent uniforms;
- `"latin_hypercube"`: one point in each of n equal strata per parameter, strata shuffled
  independently per parameter (McKay, Beckman & Conover 1979);
- `"grid"`: the full tensor grid of `levels[name]` equally spaced values per ranged parameter
  (n = product of the levels), ordered with the last parameter fastest.

Everything comes from one integer seed through JAX PRNG keys: the unit samples from one split,
the spectral decks' random phases from `fold_in(deck_key, i)` for case i, so the same seed gives
the same batch on every machine and host.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ._batch import CaseBatch
from ._deck import Deck
from ._spectral import DEFAULT_COMPONENTS, ShipRAO, sea_state_preset, spectral_deck
from ._touchdown import Touchdown

GENERATORS = ("monte_carlo", "latin_hypercube", "grid")
TOUCHDOWN_PARAMETERS = (
    "sink_rate_ft_s",
    "pitch_deg",
    "roll_deg",
    "pitch_rate_deg_s",
    "roll_rate_deg_s",
    "gap_ft",
)
DECK_COMMON_PARAMETERS = ("time_offset_s", "touchdown_aft_ft", "touchdown_starboard_ft")
SPECTRAL_PARAMETERS = ("hs_ft", "modal_period_s", "heading_deg")
SINUSOIDAL_PARAMETERS = tuple(
    f"{axis}_{what}"
    for axis, unit in (("heave", "ft"), ("pitch", "deg"), ("roll", "deg"))
    for what in (f"amplitude_{unit}", "period_s", "phase_deg")
)
DECK_PARAMETERS = {
    "still": DECK_COMMON_PARAMETERS,
    "sinusoidal": DECK_COMMON_PARAMETERS + SINUSOIDAL_PARAMETERS,
    "spectral": DECK_COMMON_PARAMETERS + SPECTRAL_PARAMETERS,
}

DEFAULT_TOUCHDOWN_RANGES = {
    "sink_rate_ft_s": (10.0, 24.6),
    "pitch_deg": (0.0, 6.0),
    "roll_deg": (-3.0, 3.0),
    "pitch_rate_deg_s": 0.0,
    "roll_rate_deg_s": 0.0,
    "gap_ft": 0.0,
}
"""Default touchdown ranges of `sea_state_cases` (sink up to the paper's 24.6 ft/s)."""
DEFAULT_TIME_OFFSET_RANGE_S = (0.0, 600.0)
DEFAULT_TOUCHDOWN_AFT_FT = 150.0


@functools.partial(jax.jit, static_argnums=(1, 2, 3))
def unit_samples(key, n: int, n_dims: int, generator: str) -> jax.Array:
    """(n, n_dims) points in [0, 1) for "monte_carlo" or "latin_hypercube"."""
    if generator == "monte_carlo":
        return jax.random.uniform(key, (n, n_dims), dtype=float)
    if generator == "latin_hypercube":
        k_perm, k_jit = jax.random.split(key)
        perms = jax.vmap(lambda k: jax.random.permutation(k, n))(jax.random.split(k_perm, n_dims))
        jitter = jax.random.uniform(k_jit, (n, n_dims), dtype=float)
        return (perms.T.astype(jitter.dtype) + jitter) / n
    raise ValueError(f"generator = {generator!r}: expected one of {GENERATORS}")


def grid_samples(levels: tuple[int, ...]) -> np.ndarray:
    """(prod(levels), len(levels)) full tensor grid in [0, 1] (a single level sits at 0.5)."""
    axes = [np.linspace(0.0, 1.0, m) if m > 1 else np.array([0.5]) for m in levels]
    mesh = np.meshgrid(*axes, indexing="ij")
    return np.stack([m.reshape(-1) for m in mesh], axis=-1).reshape(-1, len(levels))


def sample_parameters(
    ranges: dict[str, Any],
    n: int | None,
    seed: int,
    generator: str = "monte_carlo",
    levels: dict[str, int] | None = None,
) -> dict[str, jax.Array]:
    """Case parameters (n,) from `ranges`: name -> fixed number or (lo, hi).

    For "grid", n is the product of `levels` (default 5 per ranged parameter); a given n must
    match it. Returns a dict of float arrays (n,), in the order of `ranges`.
    """
    ranged = [k for k, v in ranges.items() if isinstance(v, tuple | list)]
    key = jax.random.fold_in(jax.random.key(seed), 0)
    if generator == "grid":
        levels = levels or {}
        lv = tuple(int(levels.get(k, 5)) for k in ranged)
        u = jnp.asarray(grid_samples(lv))
        if n is not None and n != u.shape[0]:
            raise ValueError(f"grid of {lv} levels has {u.shape[0]} cases, not count = {n}")
        n = u.shape[0]
    else:
        if n is None or n < 1:
            raise ValueError(f"count = {n!r}: expected a positive number of cases")
        u = unit_samples(key, n, max(len(ranged), 1), generator)
    u = np.asarray(u)
    out = {}
    for name, spec in ranges.items():
        if name in ranged:
            lo, hi = (float(x) for x in spec)
            out[name] = jnp.asarray(lo + (hi - lo) * u[:, ranged.index(name)])
        else:
            out[name] = jnp.full((n,), float(spec))
    return out


def _touchdowns(p) -> Touchdown:
    g = lambda k: p.get(k, jnp.zeros_like(p["sink_rate_ft_s"]))
    return Touchdown.from_degrees(
        p["sink_rate_ft_s"],
        g("pitch_deg"),
        g("roll_deg"),
        g("pitch_rate_deg_s"),
        g("roll_rate_deg_s"),
        g("gap_ft"),
    )


@eqx.filter_jit
def _decks(p, n, model, seed, ship: ShipRAO, n_components: int) -> Deck:
    """Decks of n cases (one compile per (n, model, N); eager vmap would compile every op)."""
    zero = jnp.zeros((n,))
    g = lambda k, d=0.0: p.get(k, zero + d)
    common = dict(
        touchdown_aft_ft=g("touchdown_aft_ft"),
        touchdown_starboard_ft=g("touchdown_starboard_ft"),
        time_offset_s=g("time_offset_s"),
    )
    if model == "spectral":
        deck_key = jax.random.fold_in(jax.random.key(seed), 1)
        keys = jax.vmap(lambda i: jax.random.fold_in(deck_key, i))(jnp.arange(n))
        heading = p.get("heading_deg", zero + ship.heading_deg)

        def one(key, hs, tp, head, aft, stbd, toff):
            s = eqx.tree_at(lambda r: r.heading_deg, ship, head)
            return spectral_deck(key, hs, tp, s, n_components, aft, stbd, toff)

        return jax.vmap(one)(
            keys,
            p["hs_ft"],
            p["modal_period_s"],
            heading,
            common["touchdown_aft_ft"],
            common["touchdown_starboard_ft"],
            common["time_offset_s"],
        )
    rad = jnp.deg2rad
    sin = dict(
        heave_amplitude_ft=g("heave_amplitude_ft"),
        heave_period_s=g("heave_period_s", 10.0),
        heave_phase_rad=rad(g("heave_phase_deg")),
        pitch_amplitude_rad=rad(g("pitch_amplitude_deg")),
        pitch_period_s=g("pitch_period_s", 10.0),
        pitch_phase_rad=rad(g("pitch_phase_deg")),
        roll_amplitude_rad=rad(g("roll_amplitude_deg")),
        roll_period_s=g("roll_period_s", 10.0),
        roll_phase_rad=rad(g("roll_phase_deg")),
    )
    return jax.vmap(lambda kw: Deck.sinusoidal(**kw))({**sin, **common})


def pad_components(deck: Deck, n_components: int) -> Deck:
    """`deck` with each axis padded to `n_components` sinusoids by zero-amplitude ones (the
    same motion), so still, sinusoidal and spectral decks stack into one batch. Works on
    batched decks (leading case axes) too."""

    def pad(x, fill):
        extra = n_components - x.shape[-1]
        if extra < 0:
            raise ValueError(f"deck has {x.shape[-1]} components, more than {n_components}")
        return jnp.concatenate([x, jnp.full(x.shape[:-1] + (extra,), fill, x.dtype)], axis=-1)

    fills = {"amplitude": 0.0, "period": 10.0, "phase": 0.0}
    changes = {}
    for axis in ("heave", "pitch", "roll"):
        for name in (
            f"{axis}_amplitude_{'ft' if axis == 'heave' else 'rad'}",
            f"{axis}_period_s",
            f"{axis}_phase_rad",
        ):
            changes[name] = pad(getattr(deck, name), fills[name.split("_")[1]])
    return dataclasses.replace(deck, **changes)


def generate_cases(
    ranges: dict[str, Any],
    n: int | None,
    seed: int,
    generator: str = "monte_carlo",
    deck_model: str = "spectral",
    levels: dict[str, int] | None = None,
    ship: ShipRAO | None = None,
    n_components: int = DEFAULT_COMPONENTS,
) -> CaseBatch:
    """A `CaseBatch` over `ranges` (see the module docstring for names and generators).

    Touchdown parameters missing from `ranges` default to 0 (`sink_rate_ft_s` is required);
    spectral decks need `hs_ft` and `modal_period_s`.
    """
    allowed = TOUCHDOWN_PARAMETERS + DECK_PARAMETERS[deck_model]
    for k in ranges:
        if k not in allowed:
            raise ValueError(
                f"unknown case parameter {k!r} for a {deck_model} deck; known: "
                + ", ".join(allowed)
            )
    need = ("sink_rate_ft_s",) + (("hs_ft", "modal_period_s") if deck_model == "spectral" else ())
    for k in need:
        if k not in ranges:
            raise ValueError(f"case parameter {k!r} is required")
    p = sample_parameters(ranges, n, seed, generator, levels)
    n = int(p["sink_rate_ft_s"].shape[0])
    ship = ShipRAO() if ship is None else ship
    ship = jax.tree.map(lambda x: jnp.asarray(x, float), ship)  # traced, not static
    deck = _decks(p, n, deck_model, seed, ship, n_components)
    return CaseBatch(_touchdowns(p), deck, p)


def sea_state_ranges(sea_state: int = 5, **overrides) -> dict[str, Any]:
    """Default case ranges of a sea state: `DEFAULT_TOUCHDOWN_RANGES`, H_s over the sea
    state's range, T_p over its band, touchdown time 0-600 s, landing spot 150 ft aft."""
    preset = sea_state_preset(sea_state)
    r = dict(DEFAULT_TOUCHDOWN_RANGES)
    r.update(
        hs_ft=preset.hs_range_ft,
        modal_period_s=preset.modal_period_range_s,
        time_offset_s=DEFAULT_TIME_OFFSET_RANGE_S,
        touchdown_aft_ft=DEFAULT_TOUCHDOWN_AFT_FT,
    )
    r.update(overrides)
    return r


def sea_state_cases(
    n: int,
    seed: int,
    sea_state: int = 5,
    generator: str = "monte_carlo",
    ship: ShipRAO | None = None,
    n_components: int = DEFAULT_COMPONENTS,
    **ranges,
) -> CaseBatch:
    """`n` touchdowns on sea-state 3-6 spectral decks, each with its own random phases.

    Defaults (`sea_state_ranges`): sink 10-24.6 ft/s, pitch 0-6 deg, roll -3..3 deg, no rates,
    H_s uniform over the sea state's range, T_p over x0.8-x1.25 its most probable modal period,
    touchdown time 0-600 s into the ship's motion, landing spot 150 ft aft of the motion centre.
    Keyword `ranges` override any of them (a number fixes it, a (lo, hi) pair ranges it).
    """
    return generate_cases(
        sea_state_ranges(sea_state, **ranges),
        n,
        seed,
        generator,
        "spectral",
        None,
        ship,
        n_components,
    )

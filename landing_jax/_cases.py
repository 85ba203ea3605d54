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
import math
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ._batch import CaseBatch
from ._deck import Deck
from .io.schema import ConfigError, Key, check_value, choice, seed, validate, where
from ._spectral import DEFAULT_COMPONENTS, ShipRAO, sea_state_preset, spectral_deck
from ._touchdown import Touchdown

GENERATORS = ("monte_carlo", "latin_hypercube", "grid")
TOUCHDOWN_PARAMETERS = (
    "sink_rate_ft_s", "pitch_deg", "roll_deg", "pitch_rate_deg_s", "roll_rate_deg_s", "gap_ft",
)  # fmt: skip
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
        return (perms.T + jitter) / n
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
    g = lambda k: p.get(k, jnp.zeros_like(p["sink_rate_ft_s"]))  # noqa: E731
    return Touchdown.from_degrees(
        p["sink_rate_ft_s"], g("pitch_deg"), g("roll_deg"), g("pitch_rate_deg_s"),
        g("roll_rate_deg_s"), g("gap_ft"),
    )  # fmt: skip


@eqx.filter_jit
def _decks(p, n, model, seed, ship: ShipRAO, n_components: int) -> Deck:
    """Decks of n cases (one compile per (n, model, N); eager vmap would compile every op)."""
    zero = jnp.zeros((n,))
    g = lambda k, d=0.0: p.get(k, zero + d)  # noqa: E731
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
            keys, p["hs_ft"], p["modal_period_s"], heading, common["touchdown_aft_ft"],
            common["touchdown_starboard_ft"], common["time_offset_s"],
        )  # fmt: skip
    rad = jnp.deg2rad
    sin = dict(
        heave_amplitude_ft=g("heave_amplitude_ft"), heave_period_s=g("heave_period_s", 10.0),
        heave_phase_rad=rad(g("heave_phase_deg")),
        pitch_amplitude_rad=rad(g("pitch_amplitude_deg")), pitch_period_s=g("pitch_period_s", 10.0),
        pitch_phase_rad=rad(g("pitch_phase_deg")),
        roll_amplitude_rad=rad(g("roll_amplitude_deg")), roll_period_s=g("roll_period_s", 10.0),
        roll_phase_rad=rad(g("roll_phase_deg")),
    )  # fmt: skip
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
        for name in (f"{axis}_amplitude_{'ft' if axis == 'heave' else 'rad'}", f"{axis}_period_s",
                     f"{axis}_phase_rad"):  # fmt: skip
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
            raise ValueError(f"unknown case parameter {k!r} for a {deck_model} deck; known: "
                             + ", ".join(allowed))  # fmt: skip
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
        sea_state_ranges(sea_state, **ranges), n, seed, generator, "spectral", None, ship,
        n_components,
    )  # fmt: skip


# --- config -----------------------------------------------------------------------------------

CASES_SCHEMA: dict[str, Key] = {
    "generator": choice("monte_carlo", GENERATORS),
    "count": Key(int, None, lambda v: v >= 1, "a positive number of cases"),
    "seed": seed(None, " (default: the top-level seed, or 0)"),
    "sea_state": Key(int, None, lambda v: 3 <= v <= 6, "a sea state 3, 4, 5 or 6"),
    "chunk_size": Key(int, 256, lambda v: v >= 1, "a positive number of cases per chunk"),
    "ranges": Key(dict, {}, None, "a table of name = [lo, hi] or name = value"),
    "levels": Key(dict, {}, None, "a table of name = number of grid levels"),
}
"""`[cases]`: generator, count, seed, sea_state (spectral decks: default H_s/T_p ranges),
chunk_size, and the tables `[cases.ranges]` (name = [lo, hi] or a fixed number) and
`[cases.levels]` (grid only: name = levels)."""


def _parameter_schema(name: str) -> Key:
    """The `[touchdown]` or `[deck]` key of a case parameter's name, so that a range's
    endpoints pass the scalar key's checks."""
    from .io.config import DECK_SCHEMA, TOUCHDOWN_SCHEMA

    return TOUCHDOWN_SCHEMA[name] if name in TOUCHDOWN_SCHEMA else DECK_SCHEMA[name]


def _ranges_from_config(c, td, dk, source):
    model = dk["model"]
    allowed = TOUCHDOWN_PARAMETERS + DECK_PARAMETERS[model]
    ranges: dict[str, Any] = {k: td[k] for k in TOUCHDOWN_PARAMETERS}
    for k in DECK_COMMON_PARAMETERS:
        ranges[k] = dk[k]
    if model == "sinusoidal":
        for k in SINUSOIDAL_PARAMETERS:
            ranges[k] = dk[k]
    if model == "spectral":
        sea_state = c["sea_state"] if c["sea_state"] is not None else dk["sea_state"]
        preset = sea_state_preset(sea_state) if sea_state is not None else None
        if c["sea_state"] is not None and preset is not None:  # [cases] sea_state: ranges
            ranges["hs_ft"] = preset.hs_range_ft
            ranges["modal_period_s"] = preset.modal_period_range_s
        for k in ("hs_ft", "modal_period_s"):
            if k not in ranges:
                if dk[k] is not None:
                    ranges[k] = dk[k]
                elif preset is not None:
                    ranges[k] = preset.hs_ft if k == "hs_ft" else preset.modal_period_s
        ranges["heading_deg"] = dk["heading_deg"]
    for name, spec in c["ranges"].items():
        key = f"ranges.{name}"
        if name not in allowed:
            from .io.schema import unknown_key_error

            raise unknown_key_error(source, "cases.ranges", name, allowed)
        number = lambda x: isinstance(x, int | float) and not isinstance(x, bool)  # noqa: E731
        ok_pair = (
            isinstance(spec, list) and len(spec) == 2 and all(number(x) for x in spec)
            and all(math.isfinite(x) for x in spec) and spec[0] <= spec[1]
        )  # fmt: skip
        ok_num = number(spec) and math.isfinite(spec)
        if not (ok_pair or ok_num):
            shown = repr(spec) if len(repr(spec)) <= 80 else repr(spec)[:60] + "..."
            raise ConfigError(
                f"{where(source, 'cases', key)} = {shown}: expected [lo, hi] with lo <= hi, "
                "or a number"
            )
        for x in spec if ok_pair else (spec,):  # the scalar key's rule, on each endpoint
            check_value(_parameter_schema(name), x, source, "cases", key)
        ranges[name] = tuple(float(x) for x in spec) if ok_pair else float(spec)
    for name in ("hs_ft", "modal_period_s") if model == "spectral" else ():
        if ranges.get(name) is None:
            raise ConfigError(
                f"{where(source, 'deck', name)}: missing; a spectral deck needs {name} (in [deck] "
                "or [cases.ranges]) or a sea_state"
            )
    for name, lv in c["levels"].items():
        if name not in allowed:
            from .io.schema import unknown_key_error

            raise unknown_key_error(source, "cases.levels", name, allowed)
        if not (isinstance(lv, int) and not isinstance(lv, bool) and lv >= 1):
            raise ConfigError(f"{where(source, 'cases', f'levels.{name}')} = {lv!r}: expected an "
                              "integer >= 1")  # fmt: skip
        if not isinstance(ranges.get(name), tuple):
            raise ConfigError(f"{where(source, 'cases', f'levels.{name}')}: {name} has no range in "
                              "[cases.ranges]")  # fmt: skip
    return ranges


@dataclasses.dataclass(frozen=True)
class CaseStudy:
    """A validated case-batch config: the model (`simulation`), the `cases`, the chunk size
    and the resolved `[cases]` table."""

    simulation: Any
    cases: CaseBatch
    chunk_size: int
    resolved: dict


def case_study_from_config(raw: dict, source: str = "<config>", sections=()) -> CaseStudy:
    """Validate `[cases]` with the model sections and build the batch (`sections`: other
    top-level sections the caller allows)."""
    from .io.config import check_attitude, simulation_from_config

    sim = simulation_from_config(raw, source, sections={"cases", *sections})
    c = validate(raw.get("cases", {}), CASES_SCHEMA, source, "cases")
    td, dk = sim.resolved["touchdown"], sim.resolved["deck"]
    if c["sea_state"] is not None and dk["model"] != "spectral":
        raise ConfigError(f"{where(source, 'cases', 'sea_state')}: needs [deck] model = \"spectral\"")
    ranges = _ranges_from_config(c, td, dk, source)
    if c["seed"] is None:
        from .io.config import config_seed

        c["seed"] = config_seed(raw, source)
    if c["generator"] != "grid" and c["count"] is None:
        raise ConfigError(f"{where(source, 'cases', 'count')}: missing; expected a positive "
                          "number of cases")  # fmt: skip
    ship, n_comp = ShipRAO(), DEFAULT_COMPONENTS
    if dk["model"] == "spectral":
        from ._spectral import ship_from_config

        ship, n_comp = ship_from_config(dk), dk["n_components"]
    for name in ("pitch_deg", "roll_deg"):
        if name in c["ranges"]:
            r = ranges[name]
            worst = max(r, key=abs) if isinstance(r, tuple) else r
            check_attitude(worst, sim.settings.kinematics, source, "cases", f"ranges.{name}")
    check_case_count(sim, ranges, c, source)
    try:
        cases = generate_cases(
            ranges, c["count"], c["seed"], c["generator"], dk["model"], c["levels"], ship, n_comp
        )
    except ValueError as e:
        raise ConfigError(f"{where(source, 'cases')}: {e}") from None
    resolved = dict(c, count=cases.n_cases, ranges={k: list(v) if isinstance(v, tuple) else v
                                                    for k, v in ranges.items()})  # fmt: skip
    return CaseStudy(sim, cases, c["chunk_size"], resolved)


def case_floats(sim, n_components: int) -> int:
    """Floats a case holds in a batch besides its solve: its deck (9 per component), touchdown
    and parameters (~20), and its outputs (~8 per gear)."""
    return 9 * n_components + 20 + 8 * sim.aircraft.n_gears


def check_case_count(sim, ranges: dict, c: dict, source: str, count_at=("cases", "count")):
    """Refuse a `[cases]` batch too large for memory (`MEMORY_LIMIT_BYTES`), before it is drawn:
    all its cases (count, or the grid's product of levels) and one chunk of solves."""
    from .io.config import check_memory, landing_floats

    ac = sim.aircraft
    dk = sim.resolved["deck"]
    n_comp = dk["n_components"] if dk["model"] == "spectral" else 1
    if c["generator"] == "grid":
        ranged = [k for k, v in ranges.items() if isinstance(v, tuple)]
        levels = tuple(int(c["levels"].get(k, 5)) for k in ranged)
        n = math.prod(levels)
        at = ("cases", "levels", c["levels"])
        if c["count"] is not None and c["count"] != n:
            raise ConfigError(f"{where(source, 'cases', 'count')} = {c['count']}: a grid of "
                              f"{levels} levels has {n} cases, not count = {c['count']}")
    else:
        n = c["count"]
        at = (*count_at, n)
    check_memory({"cases": case_floats(sim, n_comp)}, n, source, at)
    floats = landing_floats(sim.settings, ac.n_gears, ac.gear.two_mass, n_comp, grid=False)
    chunk = min(c["chunk_size"], n)
    check_memory(floats, chunk, source, ("cases", "chunk_size", c["chunk_size"]),
                 dict(sim.resolved["solver"], n_components=n_comp))  # fmt: skip


def cases_from_config(raw: dict, source: str = "<config>") -> CaseBatch:
    """The `CaseBatch` of a config's `[cases]` + `[deck]` (+ `[touchdown]` fixed values)."""
    return case_study_from_config(raw, source, sections=("sensitivity", "sweep")).cases


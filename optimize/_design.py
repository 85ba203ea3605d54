"""Design variables: the gear's design parameters per group, bounded, optimised unconstrained.

The parameters are those the gear law declares in `DESIGN_PARAMETERS`, in its order:
[`LinearGear`][] sizes stiffness k (lbf/ft) and damping c (lbf s/ft); [`OleoGear`][] sizes the
air pre-charge p0 (psia), the air volume V0 (in^3) and the compression orifice diameter d_o
(in). Gears are gathered into groups (by default the paper's tricycle has two: the main pair,
tied, and the nose); each group has one value of each parameter, `free` (optimised) or
`fixed`. A free parameter p in [lo, hi] (lo > 0) is reached from an unconstrained u by a
log-sigmoid map

    log p = log lo + (log hi - log lo) * sigmoid(u),

the same for every parameter, so every iterate is physical (positive, within its bounds) and
steps in u are relative steps in p. `DesignSpace` holds the parameter names, bounds and tying
(structure); `Design` holds u (the leaves optax updates), one (P,) array per parameter.

A parameter is named by its gear field, `<base>_<unit>` (`stiffness_lb_ft`: base `stiffness`,
unit `lb_ft`; `air_precharge_psi`: base `air_precharge`, unit `psi`); functions that take a
parameter name accept either the field or the base.

**The metering pin** (oleo gear, opt-in: `design_space(..., pin_stations=K)`, `[design]
pin_stations = K`): one more parameter, `pin_diameter_ratio` (`PIN`), the pin's diameter at K
fixed stations s_k = S k / (K - 1) (S the gear's `stroke_ft`) as a fraction r_k = d_pin / d_o
of the compression orifice's diameter, so a (P, K) value per group (`bounds_of`: (P, K, 2),
`free_of`, `start_of`: (P, K); stored, and its u held, flat in group-major order, (P K,), so
the loop sees a vector like any other parameter's). `apply` sets the gear's pin table
`pin_stroke_ft` = s_k and `pin_diameter_in` = r_k d_o (the gear interpolates it linearly in
the stroke). The ratio rather than the diameter:
with r < 1 every iterate leaves the orifice open (area pi/4 d_o^2 (1 - r^2) > 0) whatever the
orifice and pin do together, so the constraint pin < orifice needs no penalty and no coupled
bounds; the default bounds (0.05, 0.95) keep at least 10 % of the orifice's area. The same
log-sigmoid map as the other parameters; a gear without a pin starts at u = 0, the geometric
mean of the bounds (r = 0.218 by default: the area 0.95 of the orifice's, close to no pin).
"""

from __future__ import annotations

from collections.abc import Mapping

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, ArrayLike, Float

from landing_jax import ATMOSPHERE_PSI, Aircraft
from landing_jax.io.config import GEAR_MODELS, gear_model

DEFAULT_BOUNDS: dict[str, tuple[float, float]] = {
    "stiffness_lb_ft": (1e4, 1e7),
    "damping_lb_s_ft": (10.0, 1e6),
    "air_precharge_psi": (20.0, 3000.0),  # absolute: must stay above the atmosphere
    "air_volume_in3": (10.0, 2000.0),
    "orifice_diameter_in": (0.05, 3.0),
    "pin_diameter_ratio": (0.05, 0.95),
}
"""Bounds (lo, hi) of each parameter when none are given: of `design_space`, and of the
`[design]` section (`_config.py`)."""

FLOORS: dict[str, tuple[float, str]] = {
    "air_precharge_psi": (ATMOSPHERE_PSI, "above the atmosphere, 14.696 psia"),
}
"""Parameters whose lower bound must exceed a physical floor (value, words)."""

UNIT_LABELS = {
    "lb_ft": "lbf/ft",
    "lb_s_ft": "lbf s/ft",
    "psi": "psia",
    "in3": "in^3",
    "in": "in",
    "in2": "in^2",
    "ft": "ft",
    "lb": "lbf",
    "ratio": "d_pin/d_o",
}
_UNIT_TOKENS = ("lb", "ft", "s", "psi", "in", "in2", "in3", "slug", "ratio")

PIN = "pin_diameter_ratio"
"""The metering pin's design parameter: d_pin / d_o at each pin station (see the module)."""

OPTIONAL_PARAMETERS: dict[str, tuple[str, ...]] = {"oleo": (PIN,)}
"""Per gear model, parameters a design may add to its `DESIGN_PARAMETERS` (the pin: with
`pin_stations`)."""


def split_parameter(field: str) -> tuple[str, str]:
    """(base, unit) of a parameter field: trailing unit words are the unit,
    `"damping_lb_s_ft"` -> `("damping", "lb_s_ft")`."""
    words = field.split("_")
    i = len(words)
    while i > 1 and words[i - 1] in _UNIT_TOKENS:
        i -= 1
    if i == len(words):
        raise ValueError(f"design parameter {field!r} carries no unit in its name")
    return "_".join(words[:i]), "_".join(words[i:])


def model_of_parameter(name: str) -> str | None:
    """The gear model one of whose parameters (field or base) is `name`, or None."""
    for model, cls in GEAR_MODELS.items():
        for f in (*cls.DESIGN_PARAMETERS, *OPTIONAL_PARAMETERS.get(model, ())):
            if name in (f, split_parameter(f)[0]):
                return model
    return None


def _resolve(name: str, fields: tuple[str, ...], what: str = "design parameter") -> str:
    """The field of `fields` that `name` (field or base) names; a clear error otherwise."""
    for f in fields:
        if name in (f, split_parameter(f)[0]):
            return f
    other = model_of_parameter(name)
    hint = f" (a parameter of {other} gear)" if other else ""
    raise ValueError(f"unknown {what} {name!r}{hint}; this gear's are {', '.join(fields)}")


class Design(eqx.Module):
    """Unconstrained design u: one (P,) array (P = groups) per parameter, in the space's order.

    `Design({"stiffness_lb_ft": u_k, "damping_lb_s_ft": u_c})`; `design["stiffness"]` or
    `design["stiffness_lb_ft"]` reads one. The leaves are the u arrays in `names` order.
    """

    u: tuple[Array, ...]
    names: tuple[str, ...] = eqx.field(static=True)

    def __init__(self, u: Mapping[str, ArrayLike]):
        self.names = tuple(u)
        self.u = tuple(jnp.asarray(v) for v in u.values())

    def __getitem__(self, name: str) -> Array:
        return self.u[self.names.index(_resolve(name, self.names))]

    def as_mapping(self) -> dict[str, Array]:
        """field -> u."""
        return dict(zip(self.names, self.u))


S_MIN = 1e-6
"""Each free parameter's position s in its log range stays in [S_MIN, 1 - S_MIN]: `init` clips
the start there, and the L-BFGS loop (`_lbfgs.py`) projects onto that box."""


def logit(s):
    """u = logit(s) = log s - log(1 - s) (numpy): the inverse of the map's sigmoid."""
    return np.log(s) - np.log1p(-s)


class DesignSpace(eqx.Module):
    """Parameters, groups, bounds and free/fixed flags of the gear design.

    **Fields:** `parameters` (static, the gear fields sized, in the gear's `DESIGN_PARAMETERS`
    order), `group_names` (static, P names), `gear_group` (static, the group index of each of
    the aircraft's G gears), and per parameter (tuples in `parameters` order): `bounds` (P, 2)
    of (lo, hi), `free` (P,) bool, and `start` (P,) values used for fixed parameters and as the
    starting point of free ones; `pin_stations` (static): the metering pin's stations as
    fractions of the stroke, () without the pin parameter `PIN`, whose entries are flat over
    (group, station): bounds (P K, 2), free and start (P K,) (`bounds_of` etc. give them
    (P, K, ...)).
    """

    bounds: tuple[Float[Array, "P 2"], ...]
    free: tuple[Array, ...]
    start: tuple[Float[Array, " P"], ...]
    parameters: tuple[str, ...] = eqx.field(static=True)
    group_names: tuple[str, ...] = eqx.field(static=True)
    gear_group: tuple[int, ...] = eqx.field(static=True)
    pin_stations: tuple[float, ...] = eqx.field(static=True, default=())

    def __check_init__(self):
        p = len(self.group_names)
        n = len(self.parameters)
        if not (len(self.bounds) == len(self.free) == len(self.start) == n):
            raise ValueError(
                f"DesignSpace: bounds, free and start need one entry per parameter "
                f"{self.parameters}"
            )
        k = len(self.pin_stations)
        if (PIN in self.parameters) != (k > 0) or (k and k < 2):
            raise ValueError(
                f"DesignSpace: the pin parameter {PIN} needs >= 2 pin_stations and pin_stations "
                f"need it; got parameters {self.parameters}, stations {self.pin_stations}"
            )
        if k and not (
            self.pin_stations[0] == 0.0
            and all(b > a for a, b in zip(self.pin_stations, self.pin_stations[1:]))
            and self.pin_stations[-1] <= 1.0
        ):
            raise ValueError(
                f"DesignSpace.pin_stations {self.pin_stations}: fractions of the stroke, "
                "increasing from 0 to at most 1"
            )
        for name, b, free, start in zip(self.parameters, self.bounds, self.free, self.start):
            b = np.asarray(b)
            shape = (p * k,) if name == PIN else (p,)
            if b.shape != (*shape, 2) or np.shape(free) != shape or np.shape(start) != shape:
                raise ValueError(
                    f"DesignSpace bounds, free, start of {name} have shapes {b.shape}, "
                    f"{np.shape(free)}, {np.shape(start)}; expected {(*shape, 2)}, {shape}, {shape}"
                )
            if not (np.all(b[..., 0] > 0) and np.all(b[..., 1] > b[..., 0])):
                raise ValueError(
                    f"DesignSpace bounds of {name}: need 0 < lo < hi, got {b.tolist()}"
                )
            if name == PIN and not np.all(b[..., 1] < 1.0):
                raise ValueError(
                    f"DesignSpace bounds of {name}: the upper bound must be below 1 (a pin as "
                    f"wide as the orifice closes it), got {b[..., 1].tolist()}"
                )
            floor = FLOORS.get(name)
            if floor is not None and not np.all(b[..., 0] > floor[0]):
                raise ValueError(
                    f"DesignSpace bounds of {name}: the lower bound must be "
                    f"{floor[1]}, got {b[..., 0].tolist()}"
                )
        if any(not 0 <= g < p for g in self.gear_group):
            raise ValueError(
                f"DesignSpace.gear_group {self.gear_group} out of range for {p} groups"
            )

    @property
    def n_groups(self) -> int:
        return len(self.group_names)

    def index(self, name: str) -> int:
        """Position of a parameter (field or base) in `parameters`."""
        return self.parameters.index(_resolve(name, self.parameters))

    def _shaped(self, name: str, x: Array) -> Array:
        """The pin's flat (P K, ...) entry as (P, K, ...); any other as it is."""
        if self.parameters[self.index(name)] != PIN:
            return x
        return jnp.reshape(x, (self.n_groups, len(self.pin_stations), *jnp.shape(x)[1:]))

    def bounds_of(self, name: str) -> Float[Array, "P 2"] | Float[Array, "P K 2"]:
        return self._shaped(name, self.bounds[self.index(name)])

    def free_of(self, name: str) -> Array:
        return self._shaped(name, self.free[self.index(name)])

    def start_of(self, name: str) -> Float[Array, " P"] | Float[Array, "P K"]:
        return self._shaped(name, self.start[self.index(name)])

    def design(self, u: Mapping[str, ArrayLike]) -> Design:
        """A `Design` of u given per parameter (field or base names, every parameter once)."""
        given = {self.parameters[self.index(k)]: v for k, v in u.items()}
        if PIN in given:  # (P, K) or flat: the design holds it flat
            given[PIN] = jnp.ravel(jnp.asarray(given[PIN]))
        missing = [p for p in self.parameters if p not in given]
        if missing or len(given) != len(u):
            raise ValueError(f"design u: need each of {self.parameters} once, got {list(u)}")
        return Design({p: given[p] for p in self.parameters})

    def init(self) -> Design:
        """u of the start values (clipped a hair inside the bounds)."""
        out = {}
        for name, b, start in zip(self.parameters, self.bounds, self.start):
            b = np.asarray(b)
            lo, hi = np.log(b[..., 0]), np.log(b[..., 1])
            start = np.clip(np.asarray(start, float), b[..., 0], b[..., 1])  # fixed: u unused
            s = (np.log(start) - lo) / (hi - lo)
            out[name] = jnp.asarray(logit(np.clip(s, S_MIN, 1 - S_MIN)))
        return Design(out)

    def _check(self, design: Design):
        if design.names != self.parameters:
            raise ValueError(
                f"design has parameters {design.names}; the space has {self.parameters}"
            )

    def group_values(self, design: Design) -> dict[str, Float[Array, " P"]]:
        """Parameter field -> values per group (P,) (the pin's (P, K)) in the field's unit;
        fixed entries are their start values."""
        self._check(design)
        vals = {}
        for name, u, b, free, start in zip(
            self.parameters, design.u, self.bounds, self.free, self.start
        ):
            lo, hi = jnp.log(b[..., 0]), jnp.log(b[..., 1])
            p = jnp.exp(lo + (hi - lo) * jax.nn.sigmoid(u))
            vals[name] = self._shaped(name, jnp.where(free, p, start))
        return vals

    def gear_values(self, design: Design) -> dict[str, Float[Array, " G"]]:
        """Parameter field -> values per gear (G,) (the pin's (G, K)), groups broadcast to
        their member gears."""
        idx = np.asarray(self.gear_group)
        return {k: v[idx] for k, v in self.group_values(design).items()}

    def apply(self, aircraft: Aircraft, design: Design) -> Aircraft:
        """The aircraft with its gear's design parameters set from `design`; with the pin,
        its table `pin_stroke_ft` = stations x `stroke_ft`, `pin_diameter_in` = ratio x the
        (designed) orifice diameter."""
        if aircraft.n_gears != len(self.gear_group):
            raise ValueError(
                f"design has {len(self.gear_group)} gears, aircraft has {aircraft.n_gears}"
            )
        model = gear_model(aircraft.gear)
        have = (*type(aircraft.gear).DESIGN_PARAMETERS, *OPTIONAL_PARAMETERS.get(model, ()))
        if any(p not in have for p in self.parameters):
            raise ValueError(f"design of {self.parameters}; the aircraft's {model} gear has {have}")
        vals = self.gear_values(design)
        plain = tuple(p for p in self.parameters if p != PIN)
        out = eqx.tree_at(
            lambda a: tuple(getattr(a.gear, p) for p in plain),
            aircraft,
            tuple(vals[p] for p in plain),
        )
        if PIN not in vals:
            return out
        gear = out.gear
        table = (
            gear.stroke_ft[:, None] * jnp.asarray(self.pin_stations),
            vals[PIN] * gear.orifice_diameter_in[:, None],
        )
        return eqx.tree_at(
            lambda a: (a.gear.pin_stroke_ft, a.gear.pin_diameter_in),
            out,
            table,
            is_leaf=lambda x: x is None,
        )

    def as_dict(self, design: Design) -> dict:
        """Per-group values with units, bounds and flags (for design.json)."""
        vals = {k: np.asarray(v) for k, v in self.group_values(design).items()}
        groups = {}
        for i, gname in enumerate(self.group_names):
            members = [j for j, g in enumerate(self.gear_group) if g == i]
            entry: dict = {"gear_indices": members}
            for p in self.parameters:
                entry[p] = vals[p][i].tolist()
            for p in self.parameters:
                free_i = bool(np.all(np.asarray(self.free_of(p))[i]))
                entry[split_parameter(p)[0]] = "free" if free_i else "fixed"
            for p in self.parameters:
                base, unit = split_parameter(p)
                entry[f"{base}_bounds_{unit}"] = np.asarray(self.bounds_of(p))[i].tolist()
            if PIN in vals:
                entry["pin_stations_stroke_fraction"] = list(self.pin_stations)
                if "orifice_diameter_in" in vals:
                    d = vals[PIN][i] * vals["orifice_diameter_in"][i]
                    entry["pin_diameter_in"] = d.tolist()
            groups[gname] = entry
        return groups


def default_groups(gear_names) -> dict[str, list[str]]:
    """The tricycle's main pair tied and the nose alone; any other layout: one group per gear."""
    names = list(gear_names)
    if set(names) == {"left_main", "right_main", "nose"}:
        return {"main": ["left_main", "right_main"], "nose": ["nose"]}
    return {n: [n] for n in names}


def design_space(
    aircraft: Aircraft,
    groups: dict[str, list[str]] | None = None,
    bounds: dict | None = None,
    free: dict | None = None,
    start: dict | None = None,
    pin_stations: int | None = None,
) -> DesignSpace:
    """Build a [`DesignSpace`][] for `aircraft`, over its gear's `DESIGN_PARAMETERS`.

    **Arguments:** `groups` (name -> gear names; default [`default_groups`][]); `bounds` a dict
    parameter -> one (lo, hi) pair or a dict group -> pair (parameters left out get
    `DEFAULT_BOUNDS`); `free` a dict group -> {parameter: bool} (default all free); `start` a
    dict group -> {parameter: value} (default: the aircraft's values, the mean over the group's
    gears; a free one is clipped into its bounds, a fixed one is kept exactly). Parameters are
    named by field (`"stiffness_lb_ft"`) or base (`"stiffness"`).

    `pin_stations` K >= 2 (oleo gear) adds the metering pin `PIN`, d_pin / d_o at K stations
    equally spaced from s = 0 to the full stroke (the module). Its bounds may also be given per
    station (a (K, 2) list, for all groups or per group), its start a number or K numbers per
    group; its default start is the gear's own pin table at the stations over the orifice,
    or, for a gear without a pin, u = 0 (the geometric mean of the bounds).
    """
    params = tuple(type(aircraft.gear).DESIGN_PARAMETERS)
    if not params:
        raise ValueError(f"{type(aircraft.gear).__name__} declares no DESIGN_PARAMETERS")
    stations: tuple[float, ...] = ()
    if pin_stations:
        if PIN not in OPTIONAL_PARAMETERS.get(gear_model(aircraft.gear), ()):
            raise ValueError(
                f"pin_stations: the {gear_model(aircraft.gear)} gear has no metering pin"
            )
        if not (isinstance(pin_stations, int) and pin_stations >= 2):
            raise ValueError(f"pin_stations = {pin_stations!r}: need an integer >= 2")
        k = pin_stations
        stations = tuple(i / (k - 1) for i in range(k))
        params = (*params, PIN)
    names = aircraft.gear_names
    groups = default_groups(names) if groups is None else groups
    gear_group = [-1] * len(names)
    for gi, (gname, members) in enumerate(groups.items()):
        for m in members:
            j = aircraft.gear_index(m)
            if gear_group[j] != -1:
                raise ValueError(f"gear {m!r} is in two design groups")
            gear_group[j] = gi
    missing = [n for n, g in zip(names, gear_group) if g == -1]
    if missing:
        raise ValueError(f"gears {missing} are in no design group")
    gnames = tuple(groups)

    def per_group(spec, shape=(2,)):
        if isinstance(spec, dict):
            return np.asarray([np.broadcast_to(np.asarray(spec[g], float), shape) for g in gnames])
        return np.asarray([np.broadcast_to(np.asarray(spec, float), shape)] * len(gnames))

    given = {_resolve(k, params): v for k, v in (bounds or {}).items()}
    for p in params:
        if p not in given and p not in DEFAULT_BOUNDS:
            raise ValueError(f"design parameter {p!r} has no default bounds; give bounds")
    k = len(stations)
    bnd = [
        per_group(given.get(p, DEFAULT_BOUNDS.get(p)), (k, 2) if p == PIN else (2,)) for p in params
    ]
    free_in = {
        g: {_resolve(k, params): bool(v) for k, v in f.items()} for g, f in (free or {}).items()
    }
    start_in = {g: {_resolve(k, params): v for k, v in s.items()} for g, s in (start or {}).items()}
    for what, table in (("free", free_in), ("start", start_in)):
        for g in table:
            if g not in gnames:
                raise ValueError(f"design {what}: no group {g!r}; groups are {', '.join(gnames)}")
    starts, frees = [], []
    for p, b in zip(params, bnd):
        now = _pin_ratio(aircraft.gear, stations) if p == PIN else getattr(aircraft.gear, p)
        shape = (k,) if p == PIN else ()
        ss, ff = [], []
        for gi, g in enumerate(gnames):
            members = [j for j, x in enumerate(gear_group) if x == gi]
            v = start_in.get(g, {}).get(p)
            if v is None and now is None:  # no pin yet: u = 0, the middle of the log range
                v = np.sqrt(b[gi, ..., 0] * b[gi, ..., 1])
            elif v is None:
                v = np.mean(np.asarray(now, float)[members], axis=0)
            v = np.asarray(v, float)
            if np.shape(v) not in ((), shape):
                raise ValueError(f"design start of {p} for group {g!r}: need {k} values")
            v = np.broadcast_to(v, shape)
            f = bool(free_in.get(g, {}).get(p, True))
            ff.append(np.full(shape, f))
            # a free parameter starts inside its bounds; a fixed one keeps its value exactly
            ss.append(np.clip(v, b[gi, ..., 0], b[gi, ..., 1]) if f else v)
        starts.append(jnp.asarray(np.asarray(ss, float).ravel()))
        frees.append(jnp.asarray(np.asarray(ff, bool).ravel()))
    if not stations:
        _check_pin(aircraft, params, bnd, gear_group)
    return DesignSpace(
        bounds=tuple(jnp.asarray(np.reshape(b, (-1, 2))) for b in bnd),  # the pin's flat
        free=tuple(frees),
        start=tuple(starts),
        parameters=params,
        group_names=gnames,
        gear_group=tuple(gear_group),
        pin_stations=stations,
    )


def _pin_ratio(gear, stations):
    """(G, K) pin ratios of the gear's own pin table at the stations (None: no pin)."""
    if gear.pin_diameter_in is None:
        return None
    stroke, table = np.asarray(gear.pin_stroke_ft), np.asarray(gear.pin_diameter_in)
    s = np.asarray(gear.stroke_ft)[:, None] * np.asarray(stations)
    d = np.stack([np.interp(s[j], stroke[j], table[j]) for j in range(len(s))])
    return d / np.asarray(gear.orifice_diameter_in)[:, None]


def _check_pin(aircraft, params, bnd, gear_group):
    """An oleo's orifice must stay wider than its metering pin over the whole bound."""
    gear = aircraft.gear
    if "orifice_diameter_in" not in params or getattr(gear, "pin_diameter_in", None) is None:
        return
    pin = np.max(np.asarray(gear.pin_diameter_in), axis=-1)  # (G,)
    lo = bnd[params.index("orifice_diameter_in")][np.asarray(gear_group), 0]
    bad = [n for n, p, low in zip(aircraft.gear_names, pin, lo) if not low > p]
    if bad:
        raise ValueError(
            f"orifice_diameter_in lower bound must exceed the metering pin's "
            f"largest diameter for gears {bad}"
        )

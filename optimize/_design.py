"""Design variables: gear stiffness and damping per group, bounded, optimised unconstrained.

Gears are gathered into groups (by default the paper's tricycle has two: the main pair, tied,
and the nose); each group has one stiffness k (lbf/ft) and one damping c (lbf s/ft), each
`free` (optimised) or `fixed`. A free parameter p in [lo, hi] (lo > 0) is reached from an
unconstrained u by a log-sigmoid map

    log p = log lo + (log hi - log lo) * sigmoid(u),

so every iterate is physical (positive, within its bounds) and steps in u are relative steps
in p. `DesignSpace` holds the bounds and the tying (structure); `Design` holds u (the leaves
optax updates).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from landing_jax import Aircraft

PARAMETERS = ("stiffness", "damping")
UNITS = {"stiffness": "lb_ft", "damping": "lb_s_ft"}


class Design(eqx.Module):
    """Unconstrained design u, one entry per group (shape (P,)) for each parameter."""

    stiffness_u: Float[Array, " P"]
    damping_u: Float[Array, " P"]


def _logit(x):
    return np.log(x) - np.log1p(-x)


class DesignSpace(eqx.Module):
    """Groups, bounds and free/fixed flags of the gear design.

    **Fields:** `group_names` (static, P names), `gear_group` (static, the group index of each
    of the aircraft's G gears), `stiffness_lb_ft_bounds` / `damping_lb_s_ft_bounds` (P, 2) of
    (lo, hi), `stiffness_free` / `damping_free` (P,) bool, and `start` values (P,) used for
    fixed parameters and as the starting point of free ones.
    """

    stiffness_bounds_lb_ft: Float[Array, "P 2"]
    damping_bounds_lb_s_ft: Float[Array, "P 2"]
    stiffness_free: Array
    damping_free: Array
    stiffness_start_lb_ft: Float[Array, " P"]
    damping_start_lb_s_ft: Float[Array, " P"]
    group_names: tuple[str, ...] = eqx.field(static=True)
    gear_group: tuple[int, ...] = eqx.field(static=True)

    def __check_init__(self):
        p = len(self.group_names)
        for name in ("stiffness_bounds_lb_ft", "damping_bounds_lb_s_ft"):
            b = np.asarray(getattr(self, name))
            if b.shape != (p, 2):
                raise ValueError(f"DesignSpace.{name} has shape {b.shape}; expected ({p}, 2)")
            if not (np.all(b[:, 0] > 0) and np.all(b[:, 1] > b[:, 0])):
                raise ValueError(f"DesignSpace.{name}: need 0 < lo < hi, got {b.tolist()}")
        if any(not 0 <= g < p for g in self.gear_group):
            raise ValueError(f"DesignSpace.gear_group {self.gear_group} out of range for {p} groups")

    @property
    def n_groups(self) -> int:
        return len(self.group_names)

    def _bounds(self, which):
        b = self.stiffness_bounds_lb_ft if which == "stiffness" else self.damping_bounds_lb_s_ft
        return jnp.log(b[:, 0]), jnp.log(b[:, 1])

    def init(self) -> Design:
        """u of the start values (clipped a hair inside the bounds)."""
        out = {}
        for which, start in (
            ("stiffness", self.stiffness_start_lb_ft),
            ("damping", self.damping_start_lb_s_ft),
        ):
            b = np.asarray(
                self.stiffness_bounds_lb_ft if which == "stiffness" else self.damping_bounds_lb_s_ft
            )
            lo, hi = np.log(b[:, 0]), np.log(b[:, 1])
            start = np.clip(np.asarray(start, float), b[:, 0], b[:, 1])  # fixed: u unused
            s = (np.log(start) - lo) / (hi - lo)
            out[which] = jnp.asarray(_logit(np.clip(s, 1e-6, 1 - 1e-6)))
        return Design(out["stiffness"], out["damping"])

    def group_values(self, design: Design) -> tuple[Float[Array, " P"], Float[Array, " P"]]:
        """(k, c) per group in lbf/ft and lbf s/ft; fixed entries are their start values."""
        vals = []
        for which, u, free, start in (
            ("stiffness", design.stiffness_u, self.stiffness_free, self.stiffness_start_lb_ft),
            ("damping", design.damping_u, self.damping_free, self.damping_start_lb_s_ft),
        ):
            lo, hi = self._bounds(which)
            p = jnp.exp(lo + (hi - lo) * jax.nn.sigmoid(u))
            vals.append(jnp.where(free, p, start))
        return vals[0], vals[1]

    def gear_values(self, design: Design) -> tuple[Float[Array, " G"], Float[Array, " G"]]:
        """(k, c) per gear (G,), groups broadcast to their member gears."""
        k, c = self.group_values(design)
        idx = np.asarray(self.gear_group)
        return k[idx], c[idx]

    def apply(self, aircraft: Aircraft, design: Design) -> Aircraft:
        """The aircraft with its gear stiffness and damping set from `design`."""
        if aircraft.n_gears != len(self.gear_group):
            raise ValueError(
                f"design has {len(self.gear_group)} gears, aircraft has {aircraft.n_gears}"
            )
        k, c = self.gear_values(design)
        return eqx.tree_at(
            lambda a: (a.gear.stiffness_lb_ft, a.gear.damping_lb_s_ft), aircraft, (k, c)
        )

    def as_dict(self, design: Design) -> dict:
        """Per-group values with units, bounds and flags (for design.json)."""
        k, c = (np.asarray(v) for v in self.group_values(design))
        groups = {}
        for i, name in enumerate(self.group_names):
            members = [j for j, g in enumerate(self.gear_group) if g == i]
            groups[name] = {
                "gear_indices": members,
                "stiffness_lb_ft": float(k[i]),
                "damping_lb_s_ft": float(c[i]),
                "stiffness": "free" if bool(np.asarray(self.stiffness_free)[i]) else "fixed",
                "damping": "free" if bool(np.asarray(self.damping_free)[i]) else "fixed",
                "stiffness_bounds_lb_ft": np.asarray(self.stiffness_bounds_lb_ft)[i].tolist(),
                "damping_bounds_lb_s_ft": np.asarray(self.damping_bounds_lb_s_ft)[i].tolist(),
            }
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
    stiffness_bounds_lb_ft: dict | tuple = (1e3, 1e7),
    damping_bounds_lb_s_ft: dict | tuple = (1.0, 1e6),
    free: dict | None = None,
    start: dict | None = None,
) -> DesignSpace:
    """Build a [`DesignSpace`][] for `aircraft`.

    **Arguments:** `groups` (name -> gear names; default [`default_groups`][]), bounds either
    one (lo, hi) pair or a dict group -> pair, `free` a dict group -> {"stiffness": bool,
    "damping": bool} (default all free), `start` a dict group -> {"stiffness_lb_ft": v,
    "damping_lb_s_ft": v} (default: the aircraft's values, the mean over the group's gears,
    clipped into the bounds).
    """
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

    def per_group(spec):
        if isinstance(spec, dict):
            return np.asarray([spec[g] for g in gnames], float)
        return np.tile(np.asarray(spec, float), (len(gnames), 1))

    kb, cb = per_group(stiffness_bounds_lb_ft), per_group(damping_bounds_lb_s_ft)
    free = free or {}
    start = start or {}
    k0 = np.asarray(aircraft.gear.stiffness_lb_ft, float)
    c0 = np.asarray(aircraft.gear.damping_lb_s_ft, float)
    ks, cs, kf, cf = [], [], [], []
    for gi, g in enumerate(gnames):
        members = [j for j, x in enumerate(gear_group) if x == gi]
        s = start.get(g, {})
        kv = s.get("stiffness_lb_ft")
        cv = s.get("damping_lb_s_ft")
        kv = float(np.mean(k0[members])) if kv is None else float(kv)
        cv = float(np.mean(c0[members])) if cv is None else float(cv)
        f = free.get(g, {})
        kf.append(bool(f.get("stiffness", True)))
        cf.append(bool(f.get("damping", True)))
        # a free parameter starts inside its bounds; a fixed one keeps its value exactly
        ks.append(float(np.clip(kv, kb[gi, 0], kb[gi, 1])) if kf[-1] else kv)
        cs.append(float(np.clip(cv, cb[gi, 0], cb[gi, 1])) if cf[-1] else cv)
    return DesignSpace(
        stiffness_bounds_lb_ft=jnp.asarray(kb),
        damping_bounds_lb_s_ft=jnp.asarray(cb),
        stiffness_free=jnp.asarray(kf),
        damping_free=jnp.asarray(cf),
        stiffness_start_lb_ft=jnp.asarray(ks),
        damping_start_lb_s_ft=jnp.asarray(cs),
        group_names=gnames,
        gear_group=tuple(gear_group),
    )

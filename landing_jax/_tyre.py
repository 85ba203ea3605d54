"""Tyre force laws: vertical force of a tyre against its deflection (pushing only).

A tyre law gives the *ungated* force f_t(delta_t) + c_t delta_t_dot (lbf) for a deflection
delta_t (ft, positive when the tyre is squashed against the deck) and its rate, c_t a linear
hysteresis damping (lbf s/ft, default 0: the wheel hop is undamped); the contact model of
`_contact.py` gates it, as it gates the strut of a single-mass gear: F_t = f_t while delta_t > 0
and f_t > 0, else 0.

- [`LinearTyre`][]: f_t = k_t delta_t (+ c_t delta_t_dot).
- [`TableTyre`][]: f_t interpolated linearly in a load-deflection table (a manufacturer's
  curve, or a power law tabulated), extended beyond both ends with the end segments' slopes.

Units: ft, lbf (docs/conventions.md).
"""

import abc

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array, Float


class AbstractTyre(eqx.Module):
    """Interface of a tyre law; arrays have one entry per gear, shape (G,).

    **Field** a subclass provides: `damping_lb_s_ft` (c_t, lbf s/ft; (G,) or a scalar).
    """

    damping_lb_s_ft: eqx.AbstractVar[Float[Array, " G"] | float]

    @abc.abstractmethod
    def elastic_force_lb(self, deflection_ft: Float[Array, " G"]) -> Float[Array, " G"]:
        """Ungated elastic force f_t(delta_t) (lbf); negative for delta_t < 0 (gated off)."""

    def force_lb(self, deflection_ft, deflection_rate_ft_s):
        """Ungated tyre force f_t(delta_t) + c_t delta_t_dot (lbf)."""
        return self.elastic_force_lb(deflection_ft) + self.damping_lb_s_ft * deflection_rate_ft_s

    @abc.abstractmethod
    def stiffness_scale_lb_ft(self) -> Float[Array, " G"]:
        """A stiffness (lbf/ft) for the contact switch on force (f_t / k is a deflection)."""

    @abc.abstractmethod
    def potential_ft_lb(self, deflection_ft: Float[Array, " G"]) -> Float[Array, " G"]:
        """Elastic energy integral_0^delta f_t d delta (ft lbf), for the energy balance."""


class LinearTyre(AbstractTyre):
    """f_t = k_t delta_t. **Fields:** `stiffness_lb_ft` (k_t, lbf/ft), shape (G,);
    `damping_lb_s_ft` (c_t, default 0)."""

    stiffness_lb_ft: Float[Array, " G"]
    damping_lb_s_ft: Float[Array, " G"] | float = 0.0

    def elastic_force_lb(self, deflection_ft):
        return self.stiffness_lb_ft * deflection_ft

    def stiffness_scale_lb_ft(self):
        return self.stiffness_lb_ft

    def potential_ft_lb(self, deflection_ft):
        return 0.5 * self.stiffness_lb_ft * deflection_ft**2


class TableTyre(AbstractTyre):
    """f_t by linear interpolation in a table per gear.

    **Fields:** `deflection_ft` (G, K), increasing, starting at 0; `force_lb_table` (G, K),
    starting at 0 and increasing. Beyond the last point the last segment's slope continues (a
    bottomed tyre stiffens in reality: give the table far enough). `damping_lb_s_ft` (c_t,
    default 0).
    """

    deflection_ft: Float[Array, "G K"]
    force_lb_table: Float[Array, "G K"]
    damping_lb_s_ft: Float[Array, " G"] | float = 0.0

    def __check_init__(self):
        d, f = jnp.shape(self.deflection_ft), jnp.shape(self.force_lb_table)
        if d != f or len(d) < 1 or d[-1] < 2:
            raise ValueError(
                f"TableTyre: deflection {d} and force {f} tables need equal shapes "
                "with at least 2 points"
            )

    def _segments(self):
        x, f = self.deflection_ft, self.force_lb_table
        return x, f, (f[..., 1:] - f[..., :-1]) / (x[..., 1:] - x[..., :-1])

    def elastic_force_lb(self, deflection_ft):
        x, f, slope = self._segments()

        def one(d, xp, fp, sp):
            # segment index j with xp[j] <= d < xp[j+1], clamped to the end segments
            j = jnp.clip(jnp.searchsorted(xp, d, side="right") - 1, 0, xp.shape[0] - 2)
            return fp[j] + sp[j] * (d - xp[j])

        return jax.vmap(one)(deflection_ft, x, f, slope)

    def stiffness_scale_lb_ft(self):
        x, f, _ = self._segments()
        return (f[..., -1] - f[..., 0]) / (x[..., -1] - x[..., 0])

    def potential_ft_lb(self, deflection_ft):
        x, f, slope = self._segments()

        def one(d, xp, fp, sp):
            seg = 0.5 * (fp[:-1] + fp[1:]) * (xp[1:] - xp[:-1])  # trapezoids (exact: linear)
            cum = jnp.concatenate([jnp.zeros(1, fp.dtype), jnp.cumsum(seg)])
            j = jnp.clip(jnp.searchsorted(xp, d, side="right") - 1, 0, xp.shape[0] - 2)
            u = d - xp[j]
            return cum[j] + fp[j] * u + 0.5 * sp[j] * u * u

        return jax.vmap(one)(deflection_ft, x, f, slope)

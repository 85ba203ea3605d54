"""Rigid aircraft: mass properties and gear layout (docs/conventions.md, "Units and signs").

State q = (z, theta, phi) of the CG: heave down, pitch nose-up, roll right-wing-down (ft, rad).
Gear i at body position (x_i forward of the CG, y_i to starboard) moves down by
w_i = g_i . q with g_i = (1, -x_i, y_i)  (Kolar 2003, the expressions under eq. 2).

For `kinematics = "rigid"` (`_kinematics.py`) each gear also has a contact-point height h_i
below the CG along body z (ft) and a strut axis (rake and cant angles, rad), and the body has
I_zz and I_xz; the linear kinematics ignore them.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from ._gear import AbstractGear, LinearGear

GRAVITY_FT_S2 = 32.174
"""Standard gravity, ft/s^2."""

TRICYCLE = ("left_main", "right_main", "nose")
"""The paper's gear names, in the order used for its tricycle layout."""


def perpendicular_axis_izz(ixx_slug_ft2, iyy_slug_ft2):
    """The default yaw inertia I_zz = I_xx + I_yy (slug ft^2): the perpendicular-axis theorem of
    a flat body (mass in the x-y plane), used where no I_zz is given (the paper gives none)."""
    return ixx_slug_ft2 + iyy_slug_ft2


class Aircraft(eqx.Module):
    """A rigid aircraft (heave, pitch, roll) on any number of gears.

    Every number is a differentiable leaf; only the gear names are static.

    **Fields:**

    - `weight_lb`: weight W (lbf); mass m = W / g (slug).
    - `iyy_slug_ft2`, `ixx_slug_ft2`: pitch and roll inertias about the CG (slug ft^2).
    - `lift_ratio`: wing lift / weight during the landing (1 = the paper: gravity balanced).
    - `gear_x_ft`, `gear_y_ft`: gear positions, forward of and starboard of the CG (ft), shape (G,).
    - `gear`: the gear force law (an [`AbstractGear`][]), with per-gear arrays of shape (G,).
    - `gear_names`: static tuple of G names.
    - `gear_height_ft`: contact point (tyre on the deck, strut extended) below the CG along body
      z (ft), shape (G,); default 0 (the paper's linear model has no height).
    - `strut_rake_rad`, `strut_cant_rad`: strut axis tilt from body z, wheel end forward (rake)
      and to starboard (cant), shape (G,); default 0 (strut vertical in the body).
    - `izz_slug_ft2`: yaw inertia (slug ft^2); default [`perpendicular_axis_izz`][].
    - `ixz_slug_ft2`: product of inertia I_xz = integral of x z dm (slug ft^2, body x forward,
      z down); default 0.

    The last five are used by the rigid kinematics only; `None` takes the default.
    """

    weight_lb: Float[Array, ""]
    iyy_slug_ft2: Float[Array, ""]
    ixx_slug_ft2: Float[Array, ""]
    lift_ratio: Float[Array, ""]
    gear_x_ft: Float[Array, " G"]
    gear_y_ft: Float[Array, " G"]
    gear: AbstractGear
    gear_names: tuple[str, ...] = eqx.field(static=True)
    gear_height_ft: Float[Array, " G"] = None
    strut_rake_rad: Float[Array, " G"] = None
    strut_cant_rad: Float[Array, " G"] = None
    izz_slug_ft2: Float[Array, ""] = None
    ixz_slug_ft2: Float[Array, ""] = None

    def __post_init__(self):
        zeros = lambda: jnp.zeros_like(jnp.asarray(self.gear_x_ft, float))
        for name in ("gear_height_ft", "strut_rake_rad", "strut_cant_rad"):
            if getattr(self, name) is None:
                setattr(self, name, zeros())
        if self.izz_slug_ft2 is None:
            self.izz_slug_ft2 = perpendicular_axis_izz(
                jnp.asarray(self.ixx_slug_ft2, float), self.iyy_slug_ft2
            )
        if self.ixz_slug_ft2 is None:
            self.ixz_slug_ft2 = jnp.zeros_like(jnp.asarray(self.ixx_slug_ft2, float))

    def __check_init__(self):
        n = len(self.gear_names)
        if n == 0:
            raise ValueError("Aircraft needs at least one gear")
        if len(set(self.gear_names)) != n:
            raise ValueError(f"duplicate gear names in {self.gear_names}")
        per_gear = ("gear_x_ft", "gear_y_ft", "gear_height_ft", "strut_rake_rad", "strut_cant_rad")
        for name in per_gear:
            shape = jnp.shape(getattr(self, name))
            if shape[-1:] != (n,):
                raise ValueError(f"Aircraft.{name} has shape {shape}; expected ({n},)")

    @property
    def mass_slug(self) -> Float[Array, ""]:
        """m = W / g (slug)."""
        return self.weight_lb / GRAVITY_FT_S2

    @property
    def n_gears(self) -> int:
        return len(self.gear_names)

    def mass_matrix(self) -> Float[Array, "3 3"]:
        """M = diag(m, I_yy, I_xx) for q = (z, theta, phi) (the paper's eq. 9)."""
        return jnp.diag(jnp.stack([self.mass_slug, self.iyy_slug_ft2, self.ixx_slug_ft2]))

    def gear_matrix(self) -> Float[Array, "G 3"]:
        """Rows g_i = (1, -x_i, y_i): gear i's downward displacement is w_i = g_i . q."""
        ones = jnp.ones_like(self.gear_x_ft)
        return jnp.stack([ones, -self.gear_x_ft, self.gear_y_ft], axis=-1)

    def gear_index(self, name: str) -> int:
        try:
            return self.gear_names.index(name)
        except ValueError:
            raise ValueError(f"no gear named {name!r}; gears are {self.gear_names}") from None


def tricycle_layout(nose_arm_ft, main_arm_ft, track_ft):
    """Gear positions (x, y) of the paper's tricycle, ordered as `TRICYCLE`.

    nose (x = a, y = 0), left main (x = -b, y = -c/2), right main (x = -b, y = c/2).
    Traced arms (under jit, grad) give traced positions; numbers give host arrays, the same
    numbers without dispatching six small programs (~0.1 s in a fresh process).
    """
    arms = (nose_arm_ft, main_arm_ft, track_ft)
    xp = jnp if any(isinstance(v, jax.core.Tracer) for v in arms) else np
    a, b, c = (xp.asarray(v, float) for v in arms)
    x = xp.stack([-b, -b, a])
    y = xp.stack([-c / 2, c / 2, xp.zeros_like(a)])
    return x, y


def single_gear(
    weight_lb: float,
    stiffness_lb_ft: float,
    damping_lb_s_ft: float = 0.0,
    *,
    iyy_slug_ft2: float = 1000.0,
    ixx_slug_ft2: float = 1000.0,
    name: str = "gear",
) -> Aircraft:
    """One linear gear under the CG, lift = weight: a drop test. Only heave moves (the gear
    at x = y = 0 exerts no pitch or roll moment, so the inertias do not enter the loads), so
    the landing is the one-DOF mass on a spring-damper of the closed forms (m = W / g)."""
    f = lambda v: jnp.asarray(v, dtype=float)  # strongly typed, as kolar2003's
    return Aircraft(
        weight_lb=f(weight_lb),
        iyy_slug_ft2=f(iyy_slug_ft2),
        ixx_slug_ft2=f(ixx_slug_ft2),
        lift_ratio=f(1.0),
        gear_x_ft=f([0.0]),
        gear_y_ft=f([0.0]),
        gear=LinearGear(f([stiffness_lb_ft]), f([damping_lb_s_ft])),
        gear_names=(name,),
    )


KOLAR2003_LAYOUT_FT = {"nose_arm_ft": 12.2867, "main_arm_ft": 1.6167, "track_ft": 12.7933}
"""The paper's tricycle layout a, b, c (ft), as [`tricycle_layout`][] takes them."""


def kolar2003(damping_lb_s_ft=0.0, gear_height_ft: float = 0.0) -> Aircraft:
    """The paper's aircraft and gear (Kolar 2003, section 3).

    W = 13,700 lb; a = 12.2867 ft; b = 1.6167 ft; c = 12.7933 ft; I_xx = 5,200 slug ft^2;
    I_yy = 19,000 slug ft^2; k = 300,000 lb/ft on each gear. The paper gives no damping; pass
    `damping_lb_s_ft` (lbf s/ft) to give every gear the same damper, or one per gear in
    `TRICYCLE` order (left main, right main, nose). Lift equals weight.

    For the rigid kinematics: every gear's contact point `gear_height_ft` below the CG (the
    paper gives none; default 0), struts vertical in the body, I_zz = I_xx + I_yy (not in the
    paper), I_xz = 0.
    """
    x, y = tricycle_layout(**KOLAR2003_LAYOUT_FT)
    n = len(TRICYCLE)
    # strongly typed leaves (dtype given), as a config-built aircraft has: one compiled
    # simulation serves both
    f = lambda v: jnp.asarray(v, dtype=float)
    damping = np.broadcast_to(np.asarray(damping_lb_s_ft, dtype=float), (n,))
    gear = LinearGear(stiffness_lb_ft=f([300_000.0] * n), damping_lb_s_ft=f(damping))
    return Aircraft(
        weight_lb=f(13_700.0),
        iyy_slug_ft2=f(19_000.0),
        ixx_slug_ft2=f(5_200.0),
        lift_ratio=f(1.0),
        gear_x_ft=f(x),
        gear_y_ft=f(y),
        gear=gear,
        gear_names=TRICYCLE,
        gear_height_ft=f([float(gear_height_ft)] * n),
        strut_rake_rad=f([0.0] * n),
        strut_cant_rad=f([0.0] * n),
        izz_slug_ft2=None,  # perpendicular_axis_izz(I_xx, I_yy)
        ixz_slug_ft2=f(0.0),
    )

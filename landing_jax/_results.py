"""What a landing's solve returns: its `Loads` (peaks, first contacts, status) and, from
`simulate`, its `Trajectory` (histories on the output grid). Plain pytrees of arrays, defined
apart from the solver (`_simulate`), so that reading results back (a stored program's
outputs, `io/saved_programs.py`) does not import diffrax."""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
from jaxtyping import Array, Float


class Loads(eqx.Module):
    """Peak loads of one landing (arrays of shape (G,) unless stated), over t >= 0 only: the
    smooth mode's free-flight pre-roll (t < 0) is not part of the answer.

    - `peak_force_lb`: max_t F_i(t) of the deck's reaction, the true maximum of the continuous
      solution (a two-mass gear's tyre force, which includes the wheel's inertia).
    - `time_of_peak_force_s`.
    - `smooth_peak_force_lb`: differentiable peak, (1 + 1/(2p)) x the mean of F weighted by
      (F / F*)^p, p = round(1 / `smooth_peak_temperature`): within -T .. +O(T^2) of the
      exact one F* (T = F* / p; see `_peaks.smooth_peak`).
    - `peak_stroke_ft`: max_t of the strut's stroke.
    - `first_contact_s`: first time the deck-contact deflection (the strut's, or a two-mass
      gear's tyre's) is positive (the paper's tau1, tau2).
    - `peak_load_factor`: max_t sum_i F_i / W, scalar.
    - `n_steps`: accepted solver steps, scalar.
    - `status`: int32 scalar, a [`Status`][] code (0 = `ok`); single-case calls raise instead.

    A gear that never touches (no positive force and no positive contact deflection for
    t >= 0, `touched` False) has 0 peak force, smooth peak and stroke, and +inf times (no
    stroke, no time; the writers print null). A failed case (`status` != 0) has the same
    placeholders for every gear and a load factor of 0: NaN-free, so it cannot poison sums,
    maxima or gradients over a batch, but not a result. Check `status`; the CLI writes its
    numbers as null and optimisation refuses it.
    """

    peak_force_lb: Float[Array, " G"]
    time_of_peak_force_s: Float[Array, " G"]
    smooth_peak_force_lb: Float[Array, " G"]
    peak_stroke_ft: Float[Array, " G"]
    first_contact_s: Float[Array, " G"]
    peak_load_factor: Float[Array, ""]
    n_steps: Array
    gear_names: tuple[str, ...] = eqx.field(static=True)
    status: Array | None = None  # None only in Loads built by hand

    @property
    def touched(self):
        """(..., G) bool: the gear carried load or was compressed at some t >= 0."""
        return (self.peak_force_lb > 0) | jnp.isfinite(self.first_contact_s)


class Trajectory(eqx.Module):
    """Histories on the regular grid `time_s` (n,), plus the `loads` of the landing.

    `q`, `q_dot` (n, 3): (z ft, theta rad, phi rad) and rates. `stroke_ft`, `stroke_rate_ft_s`
    (the strut's), `force_lb` (the deck's reaction), `in_contact` (n, G). `strut_force_lb`
    (n, G): the force each strut puts on the airframe, and `tyre_deflection_ft` (n, G): both
    differ from `force_lb` and `stroke_ft` only for a two-mass (oleo) gear.
    `load_factor` (n,) = sum F / W. `contact_change_s` (S,): event times of exact mode (+inf
    unused; empty in smooth mode), with the state just after each in `contact_change_state`
    (S, 6, or 6 + 2G for a two-mass gear), the pushing set after it in
    `contact_change_active` and, for a two-mass gear, the struts still rigid at top-out after
    it in `contact_change_locked` (S, G; an event that changes this set and not the other is
    a break-out, `_top_out.py`).
    """

    time_s: Float[Array, " n"]
    q: Float[Array, "n 3"]
    q_dot: Float[Array, "n 3"]
    stroke_ft: Float[Array, "n G"]
    stroke_rate_ft_s: Float[Array, "n G"]
    force_lb: Float[Array, "n G"]
    in_contact: Array
    strut_force_lb: Float[Array, "n G"]
    tyre_deflection_ft: Float[Array, "n G"]
    load_factor: Float[Array, " n"]
    contact_change_s: Float[Array, " S"]
    contact_change_state: Float[Array, "S Y"]
    contact_change_active: Array
    contact_change_locked: Array
    loads: Loads
    gear_names: tuple[str, ...] = eqx.field(static=True)

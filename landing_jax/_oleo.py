"""Oleo-pneumatic strut on a tyre: the two-mass gear of Milwitzky & Cook (NACA Report 1154, 1953).

Each gear has an unsprung mass m_u (wheel, axle, piston; weight `unsprung_weight_lb`) with its
own vertical coordinate, between the strut above and the tyre below. With s the strut stroke
(ft, compression positive, 0 at top-out) and s_dot its rate:

    strut force   F_s = F_air(s) + F_oil(s, s_dot) + F_seal(s_dot) + F_stop(s) + lambda
    air spring    F_air = p0 A (V0 / (V0 - A s))^n - p_atm A                  (polytropic)
    orifice       F_oil = rho A^3 / (2 (C_d A_o)^2) s_dot |s_dot|
                  A_o = A_c(s) in compression (s_dot > 0), A_r in rebound (s_dot < 0);
                  A_c(s) = pi/4 (d_o^2 - d_pin(s)^2) with an optional metering pin table
    seal          F_seal = F_f tanh(s_dot / v_f)       (Coulomb friction, smoothed over v_f)
    bottoming     F_stop = k_stop r(s - S - w),  r = C^2 smooth ramp of half-width w: the
                  metal-to-metal stop starts to act at the end of the stroke, s = S, and is
                  fully linear 2w beyond it; k_stop is the strut's axial stiffness there
                  (default 2e6 lbf/ft; docs/oleo.md, "Bottoming")
    top-out       lambda <= 0, the pull of the top-out stop (`_top_out.py`): the strut is
                  rigid at s = 0 until the force across it exceeds the air pre-load (NACA
                  1154's break-out), and a critically damped stop of `top_out_stop_hz` catches
                  it when it comes back on the rebound

with p0 the pre-charge (absolute, psia), V0 the air volume at full extension, A the piston
area (the same area is taken as pneumatic and hydraulic: a single-chamber strut), n the
polytropic exponent (1 isothermal, 1.4 adiabatic; drop tests fit ~1.1), rho the oil density,
C_d the discharge coefficient, S the stroke available (bottoming) and p_atm = 14.696 psi.

The tyre (a law of `_tyre.py`) carries the deck's reaction F_t; the strut force acts on the
airframe (up) and on the unsprung mass (down):

    m_u u_ddot = m_u g + F_s - F_t

Top-out: in free flight the pre-charge force p0 A - p_atm A holds the strut against its
top-out stop at s = 0, the stop's pull lambda = -(p0 A - p_atm A) - lift_ratio m_u g also
carrying the unsprung weight the wing lifts; the landing starts there, and the strut moves once
lambda reaches 0 (break-out).

The two-mass layout (state, trim, unsprung accelerations, energy) is `AbstractTwoMassGear`'s,
shared by any strut on a tyre; [`OleoGear`][] is its oleo-pneumatic law.

Units: config keys carry psi and inches, as gear data sheets do; everything is converted to
ft, lbf, slug, s inside (docs/conventions.md). The per-gear arrays have shape (G,).
"""

from typing import ClassVar

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array, Float

from ._aircraft import GRAVITY_FT_S2
from ._contact import smooth_ramp, smooth_ramp_integral
from ._gear import AbstractGear, GearState
from ._tyre import AbstractTyre, LinearTyre

ATMOSPHERE_PSI = 14.696
"""Standard atmosphere (psia)."""
_PSI = 144.0  # lbf/ft^2 per psi
_IN2 = 1.0 / 144.0  # ft^2 per in^2
_IN3 = 1.0 / 1728.0  # ft^3 per in^3
_IN = 1.0 / 12.0  # ft per in
OIL_DENSITY_SLUG_FT3 = 1.65
"""Hydraulic oil (MIL-PRF-5606, ~850 kg/m^3), slug/ft^3."""
_MIN_VOLUME_FRACTION = 0.02  # air volume floor (V >= 2% V0): the bottoming stop acts first


def air_spring_potential_ft_lb(stroke_ft, p0_psi, volume_in3, area_in2, exponent):
    """Closed-form compression energy of the air spring, integral_0^s F_air ds (ft lbf):

    n != 1:  p0 V0 / (n - 1) [(V0 / V)^(n - 1) - 1] - p_atm A s
    n == 1:  p0 V0 ln(V0 / V) - p_atm A s,            V = V0 - A s.
    """
    p0, v0, a = p0_psi * _PSI, volume_in3 * _IN3, area_in2 * _IN2
    ratio = v0 / (v0 - a * stroke_ft)
    m = exponent - 1.0
    safe_m = jnp.where(jnp.abs(m) < 1e-9, 1.0, m)
    poly = jnp.where(jnp.abs(m) < 1e-9, jnp.log(ratio), (ratio**safe_m - 1.0) / safe_m)
    return p0 * v0 * poly - ATMOSPHERE_PSI * _PSI * a * stroke_ft


class AbstractTwoMassGear(AbstractGear):
    """A strut between the airframe and an unsprung mass per gear, on a tyre (`_dynamics.py`).

    State y = (q, q_dot, u, u_dot): u_i (ft, down) is gear i's unsprung mass. With delta_i
    the geometric stroke (`landing.geometric_strokes`) and d_i the deck, the tyre deflection is
    delta_t,i = u_i - d_i and the strut stroke s_i = delta_i - delta_t,i, 0 at top-out, where
    the strut rests in free flight (`_top_out.py`).

    **Fields** a subclass provides: `unsprung_weight_lb` (G,) (lbf), `tyre` (an
    [`AbstractTyre`][]), `stop_width_ft` (w: the top-out stop acts over s < 2w) and
    `top_out_stop_hz` (the top-out stop's natural frequency on the rebound).
    """

    two_mass: ClassVar[bool] = True
    unsprung_weight_lb: eqx.AbstractVar[Float[Array, " G"]]
    tyre: eqx.AbstractVar[AbstractTyre]
    stop_width_ft: eqx.AbstractVar[float]
    top_out_stop_hz: eqx.AbstractVar[float]

    @property
    def unsprung_mass_slug(self):
        return self.unsprung_weight_lb / GRAVITY_FT_S2

    def tyre_force_lb(self, deflection_ft, deflection_rate_ft_s):
        """Ungated tyre force (lbf): elastic plus the tyre's damping."""
        return self.tyre.force_lb(deflection_ft, deflection_rate_ft_s)

    def stiffness_scale_lb_ft(self):
        """The tyre's stiffness: the contact switch acts on the tyre."""
        return self.tyre.stiffness_scale_lb_ft()

    # -- the mass model -------------------------------------------------------------------------

    def n_unsprung(self):
        return jnp.shape(self.unsprung_weight_lb)[-1]

    def body_force_lb(self, aircraft, stroke_jacobian):
        """(g (m_s - lift_ratio m), trim): the wing lifts the whole weight, the struts carry
        the wheels; the trim moment -lift_ratio sum_i W_u,i d delta_i / dq cancels the struts'
        pull, so that free flight is an equilibrium."""
        lifted = aircraft.lift_ratio * self.unsprung_weight_lb  # carried by each strut
        trim = -jnp.sum(lifted[:, None] * stroke_jacobian, axis=0)
        heave = (
            aircraft.weight_lb
            - jnp.sum(self.unsprung_weight_lb)
            - aircraft.lift_ratio * aircraft.weight_lb
        )
        return jnp.stack([heave, trim[1], trim[2]])

    def sprung_body(self, aircraft):
        return eqx.tree_at(
            lambda a: a.weight_lb, aircraft, aircraft.weight_lb - jnp.sum(self.unsprung_weight_lb)
        )

    def initial_state(self, landing, y0):
        """Each tyre at the geometric stroke (the lowest touching at -gap), the struts at
        top-out, s = 0."""
        delta, delta_dot, _ = landing.geometric_strokes(0.0, y0)
        d, d_dot = landing.deck_surface_ft(0.0)
        return jnp.concatenate([y0, delta + d, delta_dot + d_dot])

    def gear_state(self, landing, t, y):
        delta, delta_dot, jac = landing.geometric_strokes(t, y)
        d, d_dot = landing.deck_surface_ft(t)
        g = self.n_unsprung()
        tyre, tyre_rate = y[6 : 6 + g] - d, y[6 + g :] - d_dot
        stroke = delta - tyre
        rate = delta_dot - tyre_rate
        strut = self.strut_force_lb(stroke, rate)
        return GearState(
            stroke,
            rate,
            tyre,
            tyre_rate,
            strut,
            self.tyre_force_lb(tyre, tyre_rate),
            self.stiffness_scale_lb_ft(),
            jac,
        )

    def damping_rate_per_s(self, state):
        """|dF_s / d s_dot| / m_u (1/s): the rate at which the strut's damping brings the wheel
        to the airframe's speed, the fastest mode of a two-mass gear, which bounds the explicit
        solver's stable step (`_smooth_solve._stability_cap`). An oil damper's slope is
        2 K |s_dot| (K = rho A^3 / (2 (C_d A_o)^2)), so a small orifice makes it large: a 0.15 in
        orifice on a 6 in^2 piston at 3 ft/s gives ~2e4 1/s on a 60 lb wheel."""
        ones = jnp.ones_like(state.stroke_rate_ft_s)
        _, slope = jax.jvp(
            lambda rate: self.strut_force_lb(state.stroke_ft, rate),
            (state.stroke_rate_ft_s,),
            (ones,),
        )
        return jnp.abs(slope) / self.unsprung_mass_slug

    def airframe_forces_lb(self, state, deck_lb):
        """The (ungated) strut force."""
        return state.strut_force_lb

    def unsprung_accelerations(self, state, deck_lb):
        """m_u u_ddot = m_u g + F_s - F_t."""
        return GRAVITY_FT_S2 + (state.strut_force_lb - deck_lb) / self.unsprung_mass_slug

    def energy_ft_lb(self, y, state, pushing):
        """1/2 m_u u_dot^2 + tyre energy (pushing) + strut air spring and bottoming stop
        - W_u u (the top-out stop stores none: it is rigid, then damped)."""
        g = self.n_unsprung()
        u, u_dot = y[6 : 6 + g], y[6 + g :]
        kinetic = jnp.sum(0.5 * self.unsprung_mass_slug * u_dot**2)
        tyre = jnp.sum(jnp.where(pushing, self.tyre.potential_ft_lb(state.contact_ft), 0.0))
        strut = jnp.sum(self.strut_potential_ft_lb(state.stroke_ft))
        return kinetic + tyre + strut - jnp.sum(self.unsprung_weight_lb * u)


class OleoGear(AbstractTwoMassGear):
    """Oleo-pneumatic strut and tyre, per gear (module docstring for the equations).

    **Fields** (each (G,) unless stated):

    - `air_precharge_psi`: p0, absolute pressure of the air at full extension (psia).
    - `air_volume_in3`: V0, air volume at full extension (in^3).
    - `piston_area_in2`: A, pneumatic and hydraulic area (in^2).
    - `orifice_diameter_in`: d_o, compression orifice (in).
    - `rebound_orifice_diameter_in`: rebound orifice (in).
    - `discharge_coefficient`: C_d of both orifices.
    - `polytropic_exponent`: n.
    - `oil_density_slug_ft3`: rho.
    - `seal_friction_lb`: F_f, Coulomb friction of the seals (lbf).
    - `stroke_ft`: S, the stroke available; beyond it the bottoming stop acts (ft).
    - `unsprung_weight_lb`: weight of the unsprung mass (lbf), > 0.
    - `tyre`: an [`AbstractTyre`][].
    - `pin_stroke_ft`, `pin_diameter_in`: metering pin table (G, K), diameter against stroke,
      linearly interpolated; `None`: no pin.
    - `stop_stiffness_lb_ft`: k_stop of the bottoming stop (lbf/ft); `stop_width_ft`: w, the
      half-width of the bottoming stop's onset and the reach of the top-out stop (ft).
    - `top_out_stop_hz`: natural frequency of the critically damped top-out stop that meets
      a strut coming back on the rebound (Hz; at rest on it the strut is rigid, whatever it is).
    - `friction_velocity_ft_s`: v_f of the smoothed friction.
    """

    DESIGN_PARAMETERS: ClassVar[tuple[str, ...]] = (
        "air_precharge_psi",
        "air_volume_in3",
        "orifice_diameter_in",
    )

    air_precharge_psi: Float[Array, " G"]
    air_volume_in3: Float[Array, " G"]
    piston_area_in2: Float[Array, " G"]
    orifice_diameter_in: Float[Array, " G"]
    rebound_orifice_diameter_in: Float[Array, " G"]
    discharge_coefficient: Float[Array, " G"]
    polytropic_exponent: Float[Array, " G"]
    oil_density_slug_ft3: Float[Array, " G"]
    seal_friction_lb: Float[Array, " G"]
    stroke_ft: Float[Array, " G"]
    unsprung_weight_lb: Float[Array, " G"]
    tyre: AbstractTyre
    pin_stroke_ft: Float[Array, "G K"] | None = None
    pin_diameter_in: Float[Array, "G K"] | None = None
    stop_stiffness_lb_ft: Float[Array, " G"] | float = 2.0e6
    stop_width_ft: float = eqx.field(static=True, default=1e-3)
    friction_velocity_ft_s: float = eqx.field(static=True, default=0.05)
    top_out_stop_hz: float = eqx.field(static=True, default=50.0)
    air_spring: str = eqx.field(static=True, default="polytropic")

    def __check_init__(self):
        if self.air_spring not in ("polytropic", "linear"):
            raise ValueError(
                f"OleoGear.air_spring = {self.air_spring!r}: expected 'polytropic' or 'linear'"
            )
        if (self.pin_stroke_ft is None) != (self.pin_diameter_in is None):
            raise ValueError("OleoGear: give both pin_stroke_ft and pin_diameter_in, or neither")

    # -- the strut ----------------------------------------------------------------------------

    def air_stiffness_lb_ft(self):
        """dF_air/ds at full extension, n p0 A^2 / V0 (lbf/ft)."""
        a = self.piston_area_in2 * _IN2
        return (
            self.polytropic_exponent
            * self.air_precharge_psi
            * _PSI
            * a
            * a
            / (self.air_volume_in3 * _IN3)
        )

    def air_force_lb(self, stroke_ft):
        """F_air(s) = p0 A (V0 / (V0 - A s))^n - p_atm A (lbf); `air_spring = "linear"`:
        (p0 - p_atm) A + (n p0 A^2 / V0) s, its tangent at full extension."""
        p0, v0 = self.air_precharge_psi * _PSI, self.air_volume_in3 * _IN3
        a = self.piston_area_in2 * _IN2
        if self.air_spring == "linear":
            return (p0 - ATMOSPHERE_PSI * _PSI) * a + self.air_stiffness_lb_ft() * stroke_ft
        volume = jnp.maximum(v0 - a * stroke_ft, _MIN_VOLUME_FRACTION * v0)
        return p0 * a * (v0 / volume) ** self.polytropic_exponent - ATMOSPHERE_PSI * _PSI * a

    def compression_orifice_area_ft2(self, stroke_ft):
        d = self.orifice_diameter_in
        if self.pin_stroke_ft is not None:
            pin = jax.vmap(jnp.interp)(stroke_ft, self.pin_stroke_ft, self.pin_diameter_in)
            return jnp.pi / 4 * (d * d - pin * pin) * _IN**2
        return jnp.pi / 4 * d * d * _IN**2

    def orifice_coefficients_lb_s2_ft2(self, stroke_ft):
        """(K_c, K_r) = rho A^3 / (2 (C_d A_o)^2) for compression and rebound (lbf s^2/ft^2)."""
        a = self.piston_area_in2 * _IN2
        num = 0.5 * self.oil_density_slug_ft3 * a**3
        cd = self.discharge_coefficient
        a_r = jnp.pi / 4 * self.rebound_orifice_diameter_in**2 * _IN**2
        a_c = self.compression_orifice_area_ft2(stroke_ft)
        return num / (cd * a_c) ** 2, num / (cd * a_r) ** 2

    def stop_force_lb(self, stroke_ft):
        """k_stop r(s - S - w): the bottoming stop (lbf)."""
        w = self.stop_width_ft
        return self.stop_stiffness_lb_ft * smooth_ramp(stroke_ft - self.stroke_ft - w, w)

    def static_force_lb(self, stroke_ft):
        """Rate-independent part F_air + F_stop (lbf), without the top-out stop's pull."""
        return self.air_force_lb(stroke_ft) + self.stop_force_lb(stroke_ft)

    def strut_force_lb(self, stroke_ft, stroke_rate_ft_s):
        """F_s(s, s_dot) (lbf) without the top-out stop's pull, positive pushing the airframe
        up and the wheel down."""
        k_c, k_r = self.orifice_coefficients_lb_s2_ft2(stroke_ft)
        v = stroke_rate_ft_s
        oil = jnp.where(v > 0, k_c, k_r) * v * jnp.abs(v)
        seal = self.seal_friction_lb * jnp.tanh(v / self.friction_velocity_ft_s)
        return self.static_force_lb(stroke_ft) + oil + seal

    def strut_potential_ft_lb(self, stroke_ft):
        """Elastic energy of air spring and bottoming stop from s = 0 (ft lbf), closed form."""
        w = self.stop_width_ft
        if self.air_spring == "linear":
            pre = (self.air_precharge_psi - ATMOSPHERE_PSI) * _PSI * self.piston_area_in2 * _IN2
            air = pre * stroke_ft + 0.5 * self.air_stiffness_lb_ft() * stroke_ft**2
        else:
            air = air_spring_potential_ft_lb(
                stroke_ft,
                self.air_precharge_psi,
                self.air_volume_in3,
                self.piston_area_in2,
                self.polytropic_exponent,
            )
        ramp = lambda s: smooth_ramp_integral(s - self.stroke_ft - w, w)
        return air + self.stop_stiffness_lb_ft * (ramp(stroke_ft) - ramp(jnp.zeros_like(stroke_ft)))


KOLAR2003_OLEO = {
    # main pair, nose: a plausible single-chamber oleo for the paper's 13,700 lb aircraft
    # (static load ~6,050 lb per main, ~1,590 lb nose); not from the paper, which has none
    "air_precharge_psi": (250.0, 150.0),
    "air_volume_in3": (180.0, 80.0),
    "piston_area_in2": (15.0, 6.0),
    "orifice_diameter_in": (0.75, 0.5),  # mains: drop-test efficiency 0.83 at 10 ft/s
    "rebound_orifice_diameter_in": (0.5, 0.3),
    "discharge_coefficient": (0.8, 0.8),
    "polytropic_exponent": (1.1, 1.1),
    "oil_density_slug_ft3": (OIL_DENSITY_SLUG_FT3, OIL_DENSITY_SLUG_FT3),
    "seal_friction_lb": (100.0, 50.0),
    "stroke_ft": (0.8, 0.8),
    "unsprung_weight_lb": (150.0, 60.0),
    "tyre_stiffness_lb_ft": (2.0e5, 1.0e5),
    "tyre_damping_lb_s_ft": (200.0, 100.0),  # ~10% of critical for the wheel hop
}
"""The `kolar2003_oleo` preset's gear values, (main, nose)."""


def kolar2003_oleo():
    """The paper's aircraft (Kolar 2003) on oleo-pneumatic struts and linear tyres.

    The paper's gear is a linear spring; these struts are a plausible design for its weight
    (`KOLAR2003_OLEO`), the starting point of `experiments/gear_sizing_oleo_ss5.toml`.
    """
    from ._aircraft import kolar2003

    base = kolar2003()
    f = lambda v: jnp.asarray(v, dtype=float)
    per_gear = {k: f([m, m, n]) for k, (m, n) in KOLAR2003_OLEO.items()}  # LM, RM, N
    tyre = LinearTyre(per_gear.pop("tyre_stiffness_lb_ft"), per_gear.pop("tyre_damping_lb_s_ft"))
    gear = OleoGear(**per_gear, tyre=tyre, stop_stiffness_lb_ft=f([2.0e6] * 3))
    return eqx.tree_at(lambda a: a.gear, base, gear)

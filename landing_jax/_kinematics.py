"""Kinematics: how the generalised coordinates move the gears, and the airframe's inertia.

The two variants of a landing (`_dynamics.Landing.kinematics`), chosen once when it is built
from `SolverSettings.kinematics`, implement `AbstractKinematics`:

- `LinearKinematics` (`"linear"`, the paper's, Kolar 2003 eqs. 2 and 9): small angles,
  w_i = z - x_i theta + y_i phi, delta_i = w_i - d_i(t) - D0, M = diag(m, I_yy, I_xx).
- `RigidKinematics` (`"rigid"`): the exact rigid-body kinematics below.

Choices of the rigid kinematics:

- Free coordinates stay q = (z, theta, phi): heave of the CG (ft, down), pitch (rad, nose-up),
  roll (rad, right-wing-down). Attitude by aerospace 3-2-1 Euler angles with yaw held at 0, so
  the body-to-world rotation (world x forward, y starboard, z down) is

      R = R_y(theta) R_x(phi) = [[ ct,  st sp,  st cp],
                                 [  0,     cp,    -sp],
                                 [-st,  ct sp,  ct cp]]      (ct = cos theta, ...)

  No surge, sway or yaw: the CG does not move horizontally and the heading is fixed (ideal,
  workless constraints; on a still deck the gear forces are vertical and the surge/sway
  constraints carry nothing, the yaw constraint carries the world-vertical torque that the
  rotating body's gyroscopic coupling would otherwise turn into yaw).
- Body rates from the Euler rates (yaw rate 0): p = phi_dot, q = theta_dot cos phi,
  r = -theta_dot sin phi. Kinetic energy, exact:

      T = 1/2 m z_dot^2 + 1/2 (I_xx p^2 + I_yy q^2 + I_zz r^2) - I_xz p r

  (I_xz = integral x z dm, body axes). Lagrange's equations d/dt dT/dq_dot - dT/dq = Q give
  M(q) q_ddot = Q + dT/dq - (d^2 T / dq_dot dq) q_dot, with M = d^2 T / dq_dot^2; all three
  terms by JAX autodiff of T (the Coriolis/gyroscopic term as a jvp). For small angles
  M -> diag(m, I_yy, I_xx) and the velocity terms vanish at second order: the paper's eq. 9.
- Gear i: contact point (tyre on the deck, strut extended) at body r_i = (x_i, y_i, h_i), h_i
  below the CG; strut axis u_i (body, pointing down to the wheel) = (tan rake, tan cant, 1)
  normalised. The wheel slides frictionlessly on the deck; when the strut is compressed by
  delta_i the wheel is at r_i - delta_i u_i.
- Deck: a plane through c(t) = (L, -S, h(t) + D0) (the ship's motion centre, L ft forward and S
  ft to port of the CG's horizontal position, on the deck) with downward normal
  n(t) = R_s(t) e_z = (sin theta_s cos phi_s, -sin phi_s, cos theta_s cos phi_s), R_s the ship's
  attitude by the same 3-2-1 rule. For small ship angles this is `_deck.py`'s
  d_i = h - X_i theta_s + Y_i phi_s.
- Stroke (along the strut axis): the wheel point lies on the deck plane,

      delta_i = A_i / B_i,   A_i = n . (p_CG + R r_i - c),   B_i = n . (R u_i),

  exact for any attitude; delta_dot_i is its total time derivative (deck motion included).
  With h_i = 0, vertical struts and small angles, delta_i = z - x_i theta + y_i phi - d_i - D0,
  the linear stroke.
- Force: strut force f_i = f(delta_i, delta_dot_i) (the gear law, along the strut; this is the
  gear load reported as `force_lb`); the deck's reaction is normal to the deck with magnitude
  f_i / B_i, acting at the wheel. Its generalised force, by virtual work, is
  Q_i = -f_i d delta_i / dq (the moment of the normal force about the CG with its true lever
  arm, r_i - delta_i u_i rotated); gravity less lift adds (m g (1 - lift_ratio), 0, 0).
- D0 puts the lowest contact point `gap_ft` vertically above the deck at t = 0.

Units: ft, slug, lbf, s, rad (docs/conventions.md).
"""

from __future__ import annotations

import abc

import equinox as eqx
import jax
import jax.numpy as jnp

from ._aircraft import Aircraft


def rotate(theta, phi, vx, vy, vz):
    """R(theta, phi) v for body vectors v given by components (arrays broadcast): world x, y, z."""
    ct, st, cp, sp = jnp.cos(theta), jnp.sin(theta), jnp.cos(phi), jnp.sin(phi)
    return (
        ct * vx + st * sp * vy + st * cp * vz,
        cp * vy - sp * vz,
        -st * vx + ct * sp * vy + ct * cp * vz,
    )


def strut_axis_body(aircraft: Aircraft):
    """u_i = (tan rake, tan cant, 1) / norm, body axes, each (G,)."""
    ux, uy = jnp.tan(aircraft.strut_rake_rad), jnp.tan(aircraft.strut_cant_rad)
    norm = jnp.sqrt(ux * ux + uy * uy + 1.0)
    return ux / norm, uy / norm, 1.0 / norm


def deck_plane(deck, t):
    """Downward unit normal n (3 scalars) and the ship motion centre (L, -S, h) (D0 not added)."""
    (h, ths, phs), _ = deck.ship_motion(t)
    n = (jnp.sin(ths) * jnp.cos(phs), -jnp.sin(phs), jnp.cos(ths) * jnp.cos(phs))
    return n, (deck.touchdown_aft_ft, -deck.touchdown_starboard_ft, h)


def penetration(aircraft: Aircraft, deck, t, q):
    """(A_i, B_i, n_z): A_i = n . (p_i - (L, -S, h)) (ft; D0 not subtracted), B_i = n . R u_i."""
    z, theta, phi = q[0], q[1], q[2]
    px, py, pz = rotate(theta, phi, aircraft.gear_x_ft, aircraft.gear_y_ft, aircraft.gear_height_ft)
    pz = pz + z
    ux, uy, uz = rotate(theta, phi, *strut_axis_body(aircraft))
    (nx, ny, nz), (cx, cy, cz) = deck_plane(deck, t)
    a = nx * (px - cx) + ny * (py - cy) + nz * (pz - cz)
    b = nx * ux + ny * uy + nz * uz
    return a, b, nz


def stroke(aircraft: Aircraft, deck, datum_ft, t, q):
    """delta_i = (A_i - D0 n_z) / B_i (ft), along the strut axis."""
    a, b, nz = penetration(aircraft, deck, t, q)
    return (a - datum_ft * nz) / b


def stroke_datum(aircraft: Aircraft, deck, q0, gap_ft):
    """D0 such that the lowest contact point is `gap_ft` vertically above the deck at t = 0."""
    a, _, nz = penetration(aircraft, deck, jnp.zeros_like(q0[0]), q0)
    return jnp.max(a / nz) + gap_ft


def stroke_kinematics(aircraft: Aircraft, deck, datum_ft, t, y):
    """(delta, delta_dot, d delta / dq): strokes (ft), rates (ft/s), Jacobian (G, 3) in ft/rad."""
    q, q_dot = y[:3], y[3:6]
    s = jnp.concatenate([jnp.reshape(jnp.asarray(t, y.dtype), (1,)), q])
    f = lambda s: stroke(aircraft, deck, datum_ft, s[0], s[1:])
    delta = f(s)
    jac = jax.jacfwd(f)(s)  # (G, 4): d/dt, d/dz, d/dtheta, d/dphi
    rate = jac[:, 0] + jac[:, 1] * q_dot[0] + jac[:, 2] * q_dot[1] + jac[:, 3] * q_dot[2]
    return delta, rate, jac[:, 1:]


def kinetic_energy(aircraft: Aircraft, q, q_dot):
    """T(q, q_dot) (ft lbf): heave plus the rotation's exact 1/2 w^T I w (yaw rate 0)."""
    phi = q[2]
    p = q_dot[2]
    qq = q_dot[1] * jnp.cos(phi)
    r = -q_dot[1] * jnp.sin(phi)
    rot = (
        aircraft.ixx_slug_ft2 * p * p
        + aircraft.iyy_slug_ft2 * qq * qq
        + aircraft.izz_slug_ft2 * r * r
    )
    return 0.5 * aircraft.mass_slug * q_dot[0] ** 2 + 0.5 * rot - aircraft.ixz_slug_ft2 * p * r


def acceleration(aircraft: Aircraft, q, q_dot, generalised_force):
    """q_ddot from Lagrange's equations: M q_ddot = Q + dT/dq - (d^2 T / dq_dot dq) q_dot.

    T separates heave from rotation (M[0, 1:] = 0), so the 2x2 rotation block is solved by
    Cramer's rule, elementwise (batch-invariant arithmetic, as the linear model's)."""
    t_fn = lambda qq, vv: kinetic_energy(aircraft, qq, vv)
    grad_v = jax.grad(t_fn, argnums=1)
    mass = jax.jacfwd(grad_v, argnums=1)(q, q_dot)
    _, coriolis = jax.jvp(lambda qq: grad_v(qq, q_dot), (q,), (q_dot,))
    rhs = generalised_force + jax.grad(t_fn, argnums=0)(q, q_dot) - coriolis
    a, b, c, d = mass[1, 1], mass[1, 2], mass[2, 1], mass[2, 2]
    det = a * d - b * c
    theta_dd = (d * rhs[1] - b * rhs[2]) / det
    phi_dd = (a * rhs[2] - c * rhs[1]) / det
    return jnp.stack([rhs[0] / mass[0, 0], theta_dd, phi_dd])


class AbstractKinematics(eqx.Module):
    """How q = (z, theta, phi) moves the gears and what inertia it has; arrays (G,) per gear.

    `aircraft` is the whole aircraft, `body` the airframe whose inertia moves with q (the
    aircraft less any unsprung masses); `datum_ft` is D0, `y` the state (q, q_dot, ...)."""

    @abc.abstractmethod
    def stroke_datum(self, aircraft: Aircraft, deck, q0, gap_ft):
        """D0 (ft): the lowest gear `gap_ft` above the deck at t = 0."""

    @abc.abstractmethod
    def strokes(self, aircraft: Aircraft, deck, datum_ft, t, y):
        """(delta, delta_dot, d delta / dq (G, 3) or None): geometric strokes (ft) and rates
        (ft/s) of a rigid tyre on a strut at top-out, the deck's motion included."""

    @abc.abstractmethod
    def stroke_jacobian(self, aircraft: Aircraft, deck, datum_ft, y0):
        """d delta / dq (G, 3) at the touchdown state `y0` (ft/ft, ft/rad)."""

    @abc.abstractmethod
    def acceleration(self, body: Aircraft, body_force, y, forces_lb, jacobian):
        """q_ddot (3,) under the constant generalised force `body_force` (3,) and the gear
        forces `forces_lb` (G,) on the airframe; `jacobian` as `strokes` returns it."""

    @abc.abstractmethod
    def kinetic_energy(self, body: Aircraft, q, q_dot):
        """T(q, q_dot) of the airframe (ft lbf)."""

    def deck_relative_stroke_acceleration(self, aircraft: Aircraft, q_ddot):
        """d^2 (delta_i + d_i) / dt^2 (G,) where it is a function of q_ddot alone (the top-out
        solve of `_dynamics.Landing.top_out_pull_lb` then needs no derivative of the strokes),
        else None: the caller differentiates the stroke rate along the vector field."""
        return None


class LinearKinematics(AbstractKinematics):
    """The paper's small-angle kinematics: g_i = (1, -x_i, y_i), M = diag(m, I_yy, I_xx);
    gear heights, strut axes, I_zz and I_xz play no part."""

    def stroke_datum(self, aircraft, deck, q0, gap_ft):
        w0 = aircraft.gear_matrix() @ q0
        d0, _ = deck.surface_ft(0.0, aircraft.gear_x_ft, aircraft.gear_y_ft)
        return jnp.max(w0 - d0) + gap_ft

    def strokes(self, aircraft, deck, datum_ft, t, y):
        d, d_dot = deck.surface_ft(t, aircraft.gear_x_ft, aircraft.gear_y_ft)
        # w_i = z - x_i theta + y_i phi, written elementwise (not as a matmul) so that a batched
        # (vmapped) solve performs bit-for-bit the same arithmetic as a single one, from one
        # split of the state: a slice's transpose (reverse mode) is a pad to the state's
        # length, and six slices' pads summed were the gradient's costliest kernel
        x, yy = aircraft.gear_x_ft, aircraft.gear_y_ft
        z, theta, phi, z_dot, theta_dot, phi_dot = jnp.split(y[:6], 6)
        w = z - x * theta + yy * phi
        w_dot = z_dot - x * theta_dot + yy * phi_dot
        return w - d - datum_ft, w_dot - d_dot, None

    def stroke_jacobian(self, aircraft, deck, datum_ft, y0):
        return aircraft.gear_matrix()

    def acceleration(self, body, body_force, y, forces_lb, jacobian):
        """q_ddot = M^-1 (-G^T F + Q_0)."""
        # -sum_i F_i g_i, summed gear by gear in a fixed order (batch-invariant arithmetic)
        heave, pitch, roll = body_force[0], body_force[1], body_force[2]
        for i in range(body.n_gears):
            f = forces_lb[..., i]
            heave = heave - f
            pitch = pitch + f * body.gear_x_ft[i]
            roll = roll - f * body.gear_y_ft[i]
        return jnp.stack(
            [heave / body.mass_slug, pitch / body.iyy_slug_ft2, roll / body.ixx_slug_ft2]
        )

    def deck_relative_stroke_acceleration(self, aircraft, q_ddot):
        """delta_i + d_i = w_i - D0, so its second derivative is w_ddot_i = z_ddot - x_i
        theta_ddot + y_i phi_ddot: the deck's motion cancels (elementwise, as `strokes`)."""
        x, y = aircraft.gear_x_ft, aircraft.gear_y_ft
        return q_ddot[0] - x * q_ddot[1] + y * q_ddot[2]

    def kinetic_energy(self, body, q, q_dot):
        """T = 1/2 (m z_dot^2 + I_yy theta_dot^2 + I_xx phi_dot^2)."""
        m = jnp.stack([body.mass_slug, body.iyy_slug_ft2, body.ixx_slug_ft2])
        return 0.5 * jnp.sum(m * q_dot**2)


class RigidKinematics(AbstractKinematics):
    """The exact rigid-body kinematics of this module's docstring."""

    def stroke_datum(self, aircraft, deck, q0, gap_ft):
        return stroke_datum(aircraft, deck, q0, gap_ft)

    def strokes(self, aircraft, deck, datum_ft, t, y):
        return stroke_kinematics(aircraft, deck, datum_ft, t, y)

    def stroke_jacobian(self, aircraft, deck, datum_ft, y0):
        return stroke_kinematics(aircraft, deck, datum_ft, 0.0, y0)[2]

    def acceleration(self, body, body_force, y, forces_lb, jacobian):
        """Lagrange's equations with the exact T; Q = Q_0 - sum_i F_i d delta_i / dq."""
        q_force = [body_force[0], body_force[1], body_force[2]]
        for i in range(body.n_gears):  # fixed order (batch-invariant arithmetic)
            for j in range(3):
                q_force[j] = q_force[j] - forces_lb[..., i] * jacobian[i, j]
        return acceleration(body, y[:3], y[3:6], jnp.stack(q_force))

    def kinetic_energy(self, body, q, q_dot):
        return kinetic_energy(body, q, q_dot)

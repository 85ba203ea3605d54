"""What a gear engineer would write instead of landing_jax: the benchmark's two baselines.

Both implement the model of docs/conventions.md from scratch in NumPy/SciPy (nothing from
`landing_jax` but the input numbers is used, so they are independent checks of the library):

    M q_ddot = -sum_i F_i g_i + (m g (1 - lift_ratio), 0, 0),   M = diag(m, I_yy, I_xx),
    g_i = (1, -x_i, y_i),   delta_i = g_i . q - d_i(t) - D0,
    D0 = max_j (g_j . q(0) - d_j(0)) + gap,
    d_i(t) = h(t) - (x_i - L) theta_s(t) + (y_i + S) phi_s(t),
    each ship axis a sum of sinusoids A_k sin(2 pi (t + t_off) / T_k + psi_k),
    f_i = k_i delta_i + c_i delta_dot_i  (linear strut),
    exact contact: F_i = f_i while gear i pushes (delta_i > 0 and f_i > 0), else 0.

- **Baseline A** (`scipy_peak_loads`, `scipy_loop`): one case at a time with
  `scipy.integrate.solve_ivp`, tight tolerances, contact changes located as terminal events
  (the indicator c_i = min(delta_i, f_i / k_i) crosses 0) and the integration restarted with the
  new set of pushing gears, so the integrator never steps across a kink. The peak of each gear's
  force is refined on the dense output around the largest step sample (bounded Brent search), so
  it is the maximum of the continuous solution, not of the samples.
- **Baseline B** (`rk4_peak_loads`): the *smooth* contact model of `landing_jax/_contact.py`
  (F = S(delta) f S(f / k), S the quintic smoothstep over [-eps, eps]) with the same free-flight
  pre-roll, integrated by classical fixed-step RK4 over the whole batch at once with NumPy arrays
  of shape (n_cases, ...); the peak is the running maximum of the step samples refined by a
  parabola through each local maximum and its two neighbours.

Units: ft, slug, lbf, s, rad.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import scipy.integrate
import scipy.optimize

GRAVITY_FT_S2 = 32.174
_LOOKAHEAD_S = 1e-8  # pushing set just after a restart: sign of c(t + tau, y + tau y')


@dataclasses.dataclass(frozen=True)
class Model:
    """Aircraft and linear gear as plain NumPy numbers (arrays of shape (G,) per gear)."""

    mass_slug: float
    iyy_slug_ft2: float
    ixx_slug_ft2: float
    lift_ratio: float
    gear_x_ft: np.ndarray
    gear_y_ft: np.ndarray
    stiffness_lb_ft: np.ndarray
    damping_lb_s_ft: np.ndarray

    @classmethod
    def from_aircraft(cls, aircraft) -> Model:
        """From a `landing_jax.Aircraft` with a `LinearGear` (numbers only)."""
        f = lambda x: float(np.asarray(x))
        a = lambda x: np.asarray(x, dtype=np.float64).copy()
        return cls(
            mass_slug=f(aircraft.weight_lb) / GRAVITY_FT_S2,
            iyy_slug_ft2=f(aircraft.iyy_slug_ft2),
            ixx_slug_ft2=f(aircraft.ixx_slug_ft2),
            lift_ratio=f(aircraft.lift_ratio),
            gear_x_ft=a(aircraft.gear_x_ft),
            gear_y_ft=a(aircraft.gear_y_ft),
            stiffness_lb_ft=a(aircraft.gear.stiffness_lb_ft),
            damping_lb_s_ft=a(aircraft.gear.damping_lb_s_ft),
        )

    def with_gear(self, stiffness_lb_ft, damping_lb_s_ft) -> Model:
        return dataclasses.replace(
            self,
            stiffness_lb_ft=np.asarray(stiffness_lb_ft, float),
            damping_lb_s_ft=np.asarray(damping_lb_s_ft, float),
        )

    @property
    def gear_matrix(self) -> np.ndarray:
        """(G, 3) rows g_i = (1, -x_i, y_i)."""
        return np.stack([np.ones_like(self.gear_x_ft), -self.gear_x_ft, self.gear_y_ft], -1)

    @property
    def inverse_mass(self) -> np.ndarray:
        return 1.0 / np.array([self.mass_slug, self.iyy_slug_ft2, self.ixx_slug_ft2])

    @property
    def gravity_lb(self) -> float:
        return self.mass_slug * GRAVITY_FT_S2 * (1.0 - self.lift_ratio)


@dataclasses.dataclass(frozen=True)
class Cases:
    """Touchdown and deck of n cases as NumPy arrays (leading case axis).

    `y0` (n, 6) = (z, theta, phi, z_dot, theta_dot, phi_dot) at t = 0 with z = 0; `gap_ft` (n,);
    per ship axis `amp`, `omega` (2 pi / T), `phase` (n, 3, N) stacked (heave, pitch, roll) (the
    component count N padded with zero amplitudes if the axes differ); `aft_ft`, `starboard_ft`,
    `time_offset_s` (n,).
    """

    y0: np.ndarray
    gap_ft: np.ndarray
    amp: np.ndarray
    omega: np.ndarray
    phase: np.ndarray
    aft_ft: np.ndarray
    starboard_ft: np.ndarray
    time_offset_s: np.ndarray

    @classmethod
    def from_batch(cls, batch) -> Cases:
        """From a `landing_jax.CaseBatch` (numbers only)."""
        td, dk = batch.touchdown, batch.deck
        a = lambda x: np.asarray(x, dtype=np.float64)
        zero = np.zeros_like(a(td.sink_rate_ft_s))
        y0 = np.stack(
            [
                zero,
                a(td.pitch_rad),
                a(td.roll_rad),
                a(td.sink_rate_ft_s),
                a(td.pitch_rate_rad_s),
                a(td.roll_rate_rad_s),
            ],
            -1,
        )
        axes = [
            (dk.heave_amplitude_ft, dk.heave_period_s, dk.heave_phase_rad),
            (dk.pitch_amplitude_rad, dk.pitch_period_s, dk.pitch_phase_rad),
            (dk.roll_amplitude_rad, dk.roll_period_s, dk.roll_phase_rad),
        ]
        width = max(a(x[0]).shape[-1] for x in axes)

        def pad(x, fill):
            x = a(x)
            return np.concatenate([x, np.full(x.shape[:-1] + (width - x.shape[-1],), fill)], -1)

        amp = np.stack([pad(A, 0.0) for A, _, _ in axes], 1)
        omega = np.stack([2 * np.pi / pad(T, 1.0) for _, T, _ in axes], 1)
        phase = np.stack([pad(p, 0.0) for _, _, p in axes], 1)
        return cls(
            y0,
            a(td.gap_ft),
            amp,
            omega,
            phase,
            a(dk.touchdown_aft_ft),
            a(dk.touchdown_starboard_ft),
            a(dk.time_offset_s),
        )

    @property
    def n_cases(self) -> int:
        return self.y0.shape[0]

    def take(self, idx) -> Cases:
        return Cases(*(np.asarray(getattr(self, f.name))[idx] for f in dataclasses.fields(self)))


# ----------------------------------------------------------------------------------------------
# Deck kinematics (shared by both baselines; vectorised over a leading axis of cases)


def _lever_arms(model: Model, cases: Cases):
    """(X, Y) (n, G): gear positions relative to the ship's motion centre."""
    x = model.gear_x_ft[None, :] - cases.aft_ft[:, None]
    y = model.gear_y_ft[None, :] + cases.starboard_ft[:, None]
    return x, y


def _ship(t, amp, omega, phase, offset):
    """Ship motion (..., 3) and its first two time derivatives; t broadcast with `offset`."""
    arg = omega * (np.asarray(t) + offset)[..., None, None] + phase
    s, c = np.sin(arg), np.cos(arg)
    aw = amp * omega
    return (amp * s).sum(-1), (aw * c).sum(-1), -(aw * omega * s).sum(-1)


def _surface(motion, x, y):
    """d_i = h - X_i theta_s + Y_i phi_s for motion (..., 3) and arms (..., G)."""
    return motion[..., :1] - x * motion[..., 1:2] + y * motion[..., 2:3]


def stroke_datum_ft(model: Model, cases: Cases) -> np.ndarray:
    """D0 (n,) = max_j (w_j(0) - d_j(0)) + gap."""
    x, y = _lever_arms(model, cases)
    h, _, _ = _ship(0.0, cases.amp, cases.omega, cases.phase, cases.time_offset_s)
    w0 = cases.y0[:, :3] @ model.gear_matrix.T
    return np.max(w0 - _surface(h, x, y), -1) + cases.gap_ft


# ----------------------------------------------------------------------------------------------
# Baseline A: SciPy solve_ivp with contact events, one case at a time


class _OneCase:
    """Vector field, strokes, forces and contact indicators of one case (exact contact)."""

    def __init__(self, model: Model, cases: Cases, i: int):
        self.gmat = model.gear_matrix
        self.gmat_t = self.gmat.T.copy()
        self.minv = model.inverse_mass
        self.gravity = np.array([model.gravity_lb, 0.0, 0.0])
        self.k, self.c = model.stiffness_lb_ft, model.damping_lb_s_ft
        x, y = _lever_arms(model, cases.take([i]))
        self.x, self.y = x[0], y[0]
        self.amp, self.omega, self.phase = cases.amp[i], cases.omega[i], cases.phase[i]
        self.aw = self.amp * self.omega
        self.offset = float(cases.time_offset_s[i])
        self.datum = float(stroke_datum_ft(model, cases.take([i]))[0])
        self.y0 = cases.y0[i].copy()

    def surface(self, t):
        """(d, d_dot) (G,) at scalar t."""
        arg = self.omega * (t + self.offset) + self.phase
        m = (self.amp * np.sin(arg)).sum(-1)
        md = (self.aw * np.cos(arg)).sum(-1)
        d = m[0] - self.x * m[1] + self.y * m[2]
        dd = md[0] - self.x * md[1] + self.y * md[2]
        return d, dd

    def strut(self, t, y):
        """(delta, f) (G,): stroke and ungated strut force."""
        d, dd = self.surface(t)
        stroke = self.gmat @ y[:3] - d - self.datum
        rate = self.gmat @ y[3:] - dd
        return stroke, self.k * stroke + self.c * rate

    def rhs(self, t, y, active):
        _, f = self.strut(t, y)
        acc = (self.gravity - self.gmat_t @ (f * active)) * self.minv
        return np.concatenate([y[3:], acc])

    def indicator(self, t, y):
        stroke, f = self.strut(t, y)
        return np.minimum(stroke, f / self.k)

    def forces_at(self, ts, ys, active):
        """F (len(ts), G) on rows of states ys (6, len(ts)) with a fixed pushing set."""
        arg = self.omega[None] * (ts[:, None, None] + self.offset) + self.phase[None]
        m = (self.amp[None] * np.sin(arg)).sum(-1)
        md = (self.aw[None] * np.cos(arg)).sum(-1)
        d = m[:, :1] - self.x * m[:, 1:2] + self.y * m[:, 2:3]
        dd = md[:, :1] - self.x * md[:, 1:2] + self.y * md[:, 2:3]
        stroke = ys[:3].T @ self.gmat_t - d - self.datum
        rate = ys[3:].T @ self.gmat_t - dd
        return (self.k * stroke + self.c * rate) * active


def scipy_peak_loads(
    model: Model,
    cases: Cases,
    i: int,
    duration_s: float,
    rtol: float = 1e-8,
    atol: float = 1e-10,
    method: str = "DOP853",
    max_contact_changes: int = 32,
) -> dict:
    """Peak gear forces of case `i` by `solve_ivp` with event-located contact changes.

    **Returns:** dict with `peak_force_lb` (G,), `n_steps`, `n_rhs` (right-hand-side
    evaluations, events' evaluations of the indicator not counted) and `n_phases`.
    """
    case = _OneCase(model, cases, i)
    n_gears = case.k.shape[0]

    def pushing(t, y, active_before):
        y_dot = case.rhs(t, y, active_before)
        return case.indicator(t + _LOOKAHEAD_S, y + _LOOKAHEAD_S * y_dot) > 0

    def event(j, active_j):
        def fn(t, y, active):
            return case.indicator(t, y)[j]

        fn.terminal = True
        fn.direction = -1.0 if active_j else 1.0
        return fn

    t0, y = 0.0, case.y0
    active = pushing(t0, y, np.zeros(n_gears, bool)).astype(float)
    peaks = np.zeros(n_gears)
    n_steps = n_rhs = n_phases = 0
    while True:
        n_phases += 1
        if n_phases > max_contact_changes + 1:
            raise RuntimeError(f"case {i}: more than {max_contact_changes} contact changes")
        events = [event(j, active[j] > 0) for j in range(n_gears)]
        sol = scipy.integrate.solve_ivp(
            case.rhs,
            (t0, duration_s),
            y,
            method=method,
            rtol=rtol,
            atol=atol,
            events=events,
            dense_output=True,
            args=(active,),
        )
        if sol.status < 0:
            raise RuntimeError(f"case {i}: solve_ivp failed: {sol.message}")
        n_steps += len(sol.t) - 1
        n_rhs += sol.nfev
        if np.any(active > 0):
            force = case.forces_at(sol.t, sol.y, active)
            for j in np.flatnonzero(active):
                peaks[j] = max(peaks[j], _refine_peak(case, sol, force[:, j], j, active))
        if sol.status != 1:
            break
        t0, y = float(sol.t[-1]), sol.y[:, -1].copy()
        active = pushing(t0, y, active).astype(float)
    return dict(peak_force_lb=peaks, n_steps=n_steps, n_rhs=n_rhs, n_phases=n_phases)


def _refine_peak(case, sol, force_j, j, active):
    """Max of F_j on the dense output: bounded Brent search around the largest step sample."""
    m = int(np.argmax(force_j))
    best = float(force_j[m])
    lo, hi = sol.t[max(m - 1, 0)], sol.t[min(m + 1, len(sol.t) - 1)]
    if hi <= lo:
        return best

    def neg(t):
        return -float(case.forces_at(np.array([t]), sol.sol(t)[:, None], active)[0, j])

    r = scipy.optimize.minimize_scalar(
        neg, bounds=(lo, hi), method="bounded", options=dict(xatol=1e-10)
    )
    return max(best, -float(r.fun))


def scipy_loop(model, cases, duration_s, idx=None, **kwargs) -> dict:
    """Baseline A over cases `idx` (default all), one after another.

    **Returns:** `peak_force_lb` (n, G), `n_steps` (n,), `n_rhs` (n,), `n_phases` (n,).
    """
    idx = range(cases.n_cases) if idx is None else idx
    out = [scipy_peak_loads(model, cases, int(i), duration_s, **kwargs) for i in idx]
    return {k: np.array([o[k] for o in out]) for k in out[0]}


# ----------------------------------------------------------------------------------------------
# Baseline B: the smooth contact model, fixed-step RK4, NumPy over the whole batch


def smoothstep(x, width):
    """Quintic smoothstep over [-width, width] (0 below, 1 above, C^2, S(0) = 1/2)."""
    s = np.clip((x + width) / (2.0 * width), 0.0, 1.0)
    return s * s * s * (s * (6.0 * s - 15.0) + 10.0)


def preroll_s(model: Model, cases: Cases, width_ft: float) -> np.ndarray:
    """tau (n,): the smooth model starts at -tau in free flight so that a gear touching at t = 0
    crosses its whole switch: tau = min((2 eps + delta_low) / closing, 1e-2) if delta_low > -2 eps.
    """
    x, y = _lever_arms(model, cases)
    h, hd, _ = _ship(0.0, cases.amp, cases.omega, cases.phase, cases.time_offset_s)
    gmat = model.gear_matrix
    stroke = cases.y0[:, :3] @ gmat.T - _surface(h, x, y) - stroke_datum_ft(model, cases)[:, None]
    rate = cases.y0[:, 3:] @ gmat.T - _surface(hd, x, y)
    low = np.argmax(stroke, -1)
    s_low = np.take_along_axis(stroke, low[:, None], -1)[:, 0]
    closing = np.maximum(np.take_along_axis(rate, low[:, None], -1)[:, 0], 1e-6)
    near = s_low > -2 * width_ft
    return np.where(near, np.minimum((2 * width_ft + s_low) / closing, 1e-2), 0.0)


def rk4_peak_loads(
    model: Model, cases: Cases, duration_s: float, n_steps: int, width_ft: float = 1e-3
) -> dict:
    """Baseline B: peak forces (n, G) of the smooth model by fixed-step RK4 over all cases.

    Each case runs from its pre-roll start -tau_n to `duration_s` in `n_steps` equal steps
    (dt_n = (T + tau_n) / n_steps). **Returns:** `peak_force_lb` (n, G), `dt_s` (n,).
    """
    gmat = model.gear_matrix
    gmat_t = gmat.T.copy()
    minv = model.inverse_mass
    gravity = np.array([model.gravity_lb, 0.0, 0.0])
    k, c = model.stiffness_lb_ft, model.damping_lb_s_ft
    x, y_arm = _lever_arms(model, cases)
    datum = stroke_datum_ft(model, cases)[:, None]
    amp, omega, phase, offset = cases.amp, cases.omega, cases.phase, cases.time_offset_s
    aw = amp * omega

    def forces(t, y):
        arg = omega * (t + offset)[:, None, None] + phase
        m = (amp * np.sin(arg)).sum(-1)
        md = (aw * np.cos(arg)).sum(-1)
        d = m[:, :1] - x * m[:, 1:2] + y_arm * m[:, 2:3]
        dd = md[:, :1] - x * md[:, 1:2] + y_arm * md[:, 2:3]
        stroke = y[:, :3] @ gmat_t - d - datum
        f = k * stroke + c * (y[:, 3:] @ gmat_t - dd)
        return smoothstep(stroke, width_ft) * f * smoothstep(f / k, width_ft)

    def rhs(t, y):
        acc = (gravity - forces(t, y) @ gmat) * minv
        return np.concatenate([y[:, 3:], acc], -1)

    # free-flight pre-roll, in closed form (constant acceleration)
    tau = preroll_s(model, cases, width_ft)
    acc0 = gravity * minv
    y = cases.y0.copy()
    y[:, :3] = y[:, :3] - y[:, 3:] * tau[:, None] + 0.5 * acc0 * tau[:, None] ** 2
    y[:, 3:] = y[:, 3:] - acc0 * tau[:, None]
    t = -tau
    dt = (duration_s + tau) / n_steps
    h2, h6 = (0.5 * dt)[:, None], (dt / 6.0)[:, None]
    f_prev2 = None
    f_prev = forces(t, y)
    peak = f_prev.copy()
    for step in range(1, n_steps + 1):
        k1 = rhs(t, y)
        k2 = rhs(t + h2[:, 0], y + h2 * k1)
        k3 = rhs(t + h2[:, 0], y + h2 * k2)
        k4 = rhs(t + dt, y + 2 * h2 * k3)
        y = y + h6 * (k1 + 2 * k2 + 2 * k3 + k4)
        t = -tau + step * dt
        f_now = forces(t, y)
        np.maximum(peak, f_now, out=peak)
        if f_prev2 is not None:  # parabola through a local maximum and its neighbours
            curv = f_prev2 - 2 * f_prev + f_now
            is_max = (f_prev >= f_prev2) & (f_prev >= f_now) & (curv < 0)
            safe = np.where(is_max, curv, -1.0)
            vertex = f_prev - 0.125 * (f_prev2 - f_now) ** 2 / safe
            np.maximum(peak, np.where(is_max, vertex, peak), out=peak)
        f_prev2, f_prev = f_prev, f_now
    return dict(peak_force_lb=peak, dt_s=dt)


RK4_RHS_PER_STEP = 4
"""Right-hand-side evaluations per RK4 step (plus one force evaluation for the peak)."""


def relative_error(peaks, reference, floor_fraction: float = 0.01) -> float:
    """max over cases and gears of |F - F_ref| / max(F_ref, floor_fraction * max_gears F_ref).

    Relative per gear; the floor (1% of the case's largest gear load) keeps a gear that barely
    touches from dividing by ~0.
    """
    peaks, reference = np.asarray(peaks, float), np.asarray(reference, float)
    floor = floor_fraction * np.max(np.abs(reference), -1, keepdims=True)
    scale = np.maximum(np.maximum(np.abs(reference), floor), 1e-30)
    return float(np.max(np.abs(peaks - reference) / scale))

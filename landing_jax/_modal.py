"""The paper's method: phase-by-phase mode superposition (Kolar 2003, section 2-3).

In each phase the set A of gears in contact is fixed and the motion is linear,

    M q_ddot + K_A q = Q_A,   K_A = sum_{i in A} k_i g_i g_i^T,
    Q_A = Q_g + sum_{i in A} k_i D_i g_i,

with D_i the stroke datum of gear i. With M-orthonormal modes K_A phi_r = omega_r^2 M phi_r the
modal coordinates decouple: eta_r = eta0 cos(w t) + eta0'/w sin(w t) + Q_r/w^2 (1 - cos w t), and
eta_r = eta0 + eta0' t + Q_r t^2 / 2 for rigid-body modes (omega = 0). A phase ends when a gear's
stroke changes sign; the state there starts the next phase. Still deck, undamped linear gear
(the paper's case); NumPy only, independent of the diffrax path, so it cross-checks it.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from ._aircraft import GRAVITY_FT_S2, Aircraft
from ._gear import LinearGear
from ._touchdown import Touchdown


def _numbers(aircraft: Aircraft):
    if not isinstance(aircraft.gear, LinearGear):
        raise ValueError("the modal solution needs LinearGear")
    m = float(aircraft.weight_lb) / GRAVITY_FT_S2
    mass = np.diag([m, float(aircraft.iyy_slug_ft2), float(aircraft.ixx_slug_ft2)])
    gmat = np.asarray(aircraft.gear_matrix(), float)
    k = np.asarray(aircraft.gear.stiffness_lb_ft, float)
    c = np.asarray(aircraft.gear.damping_lb_s_ft, float)
    return mass, gmat, k, c


def _stiffness(gmat, k, active):
    return (gmat[active].T * k[active]) @ gmat[active]


def phase_eigenvalues(aircraft: Aircraft, in_contact: Sequence[str]) -> np.ndarray:
    """Eigenvalues of M^-1 K with only the gears `in_contact` (names) engaged, (rad/s)^2.

    Sorted ascending; zeros are rigid-body modes. For `kolar2003()` and `("right_main",)` the
    one non-zero eigenvalue is k (1/m + b^2/I_yy + (c/2)^2/I_xx) = 3106 (rad/s)^2, printed in
    the paper as "omega1 = 3106 rad/sec" (it is omega^2).
    """
    mass, gmat, k, _ = _numbers(aircraft)
    active = np.zeros(len(k), bool)
    for name in in_contact:
        active[aircraft.gear_index(name)] = True
    lam, _ = _modes(mass, _stiffness(gmat, k, active))
    return lam


def _modes(mass, stiff):
    """M-orthonormal modes: (omega^2 ascending, Phi with Phi^T M Phi = I)."""
    m_isqrt = np.diag(1.0 / np.sqrt(np.diag(mass)))
    lam, v = np.linalg.eigh(m_isqrt @ stiff @ m_isqrt)
    lam = np.where(np.abs(lam) < 1e-9 * max(1.0, np.max(np.abs(lam))), 0.0, lam)
    return lam, m_isqrt @ v


@dataclasses.dataclass(frozen=True)
class ModalPhase:
    """One linear phase: [t_start_s, t_end_s], gears in contact, eigenvalues (rad/s)^2, and the
    modal solution's data (modes `phi`, initial modal coordinates, modal loads)."""

    t_start_s: float
    t_end_s: float
    in_contact: tuple[str, ...]
    eigenvalues: np.ndarray
    state_start: np.ndarray  # (z, theta, phi, z_dot, theta_dot, phi_dot)
    phi: np.ndarray
    eta0: np.ndarray
    eta_dot0: np.ndarray
    modal_load: np.ndarray

    def state(self, t) -> np.ndarray:
        """(len(t), 6) state at absolute times t within the phase (closed form)."""
        tau = np.asarray(t, float)[:, None] - self.t_start_s
        lam = self.eigenvalues[None, :]
        w = np.sqrt(np.maximum(lam, 0.0))
        rigid = lam == 0.0
        ws = np.where(rigid, 1.0, w)
        cos, sin = np.cos(ws * tau), np.sin(ws * tau)
        e0, ed0, p = self.eta0[None], self.eta_dot0[None], self.modal_load[None]
        eta = np.where(
            rigid,
            e0 + ed0 * tau + 0.5 * p * tau**2,
            e0 * cos + ed0 / ws * sin + p / ws**2 * (1 - cos),
        )
        eta_dot = np.where(rigid, ed0 + p * tau, -e0 * ws * sin + ed0 * cos + p / ws * sin)
        return np.concatenate([eta @ self.phi.T, eta_dot @ self.phi.T], axis=1)


@dataclasses.dataclass(frozen=True)
class ModalSolution:
    """Phase-by-phase solution: phases, per-gear peak force (lbf), peak stroke (ft) and first
    contact time (s, inf = never), in the aircraft's gear order."""

    phases: tuple[ModalPhase, ...]
    gear_names: tuple[str, ...]
    peak_force_lb: np.ndarray
    peak_stroke_ft: np.ndarray
    first_contact_s: np.ndarray
    stroke_datum_ft: float


def bisect_root(fn, lo, hi, n=200):
    """Root of scalar fn in [lo, hi] (fn(lo), fn(hi) of opposite signs), to machine precision."""
    flo = fn(lo)
    for _ in range(n):
        mid = 0.5 * (lo + hi)
        if mid in (lo, hi):
            break
        fm = fn(mid)
        if (fm > 0) == (flo > 0):
            lo, flo = mid, fm
        else:
            hi = mid
    return 0.5 * (lo + hi)


def modal_landing(
    aircraft: Aircraft,
    touchdown: Touchdown,
    duration_s: float = 1.0,
    scan_step_s: float = 2e-5,
    max_phases: int = 20,
) -> ModalSolution:
    """The paper's phase-by-phase solution of a touchdown on a still deck (undamped gear).

    Contact changes are found by scanning each phase's closed-form strokes on a `scan_step_s`
    grid and bisecting to machine precision; peaks by bisecting on the closed-form force rate.
    """
    mass, gmat, k, c = _numbers(aircraft)
    if np.any(c != 0):
        raise ValueError("modal_landing: the paper's modal solution is for undamped gear")
    names = aircraft.gear_names
    y = np.asarray(touchdown.initial_state(), float)
    datum = float(np.max(gmat @ y[:3]) + float(touchdown.gap_ft))
    gravity = np.array([mass[0, 0] * GRAVITY_FT_S2 * (1 - float(aircraft.lift_ratio)), 0, 0])
    stroke = lambda s: s[..., :3] @ gmat.T - datum
    rate = lambda s: s[..., 3:] @ gmat.T
    # which gears push at t = 0: stroke > 0, or at 0 and closing
    s0, r0 = stroke(y), rate(y)
    active = (s0 > 0) | ((s0 == 0) & (r0 > 0))
    t = 0.0
    phases = []
    peak_force = np.zeros(len(k))
    peak_stroke = s0.copy()
    first = np.where(active, 0.0, np.inf)
    while t < duration_s and len(phases) < max_phases:
        stiff = _stiffness(gmat, k, active)
        lam, phi = _modes(mass, stiff)
        load = gravity + (gmat[active].T * k[active]) @ np.full(active.sum(), datum)
        eta0 = phi.T @ mass @ y[:3]
        eta_dot0 = phi.T @ mass @ y[3:]
        phase = ModalPhase(
            t,
            duration_s,
            tuple(n for n, a in zip(names, active) if a),
            lam,
            y.copy(),
            phi,
            eta0,
            eta_dot0,
            phi.T @ load,
        )
        # find the first sign change of stroke for any gear (signed so that pushing gears > 0)
        sign = np.where(active, 1.0, -1.0)
        grid = np.arange(t, duration_s + scan_step_s, scan_step_s)
        grid = np.minimum(grid, duration_s)
        # the phase's start sits on the previous boundary, so look from the first grid step on
        bad = stroke(phase.state(grid[1:])) * sign <= 0
        t_end, who = duration_s, None
        if bad.any():
            j = int(np.argmax(bad.any(axis=1)))
            for i in np.flatnonzero(bad[j]):
                fn = lambda tt, i=i: stroke(phase.state([tt]))[0, i] * sign[i]
                te = bisect_root(fn, grid[j], grid[j + 1])
                if te < t_end:
                    t_end, who = te, i
        phase = dataclasses.replace(phase, t_end_s=t_end)
        phases.append(phase)
        # peaks within the phase
        dense = phase.state(np.linspace(t, t_end, 2001))
        strokes = stroke(dense)
        for i in range(len(k)):
            if active[i]:
                j = int(np.argmax(strokes[:, i]))
                tt = np.linspace(t, t_end, 2001)
                lo, hi = tt[max(j - 1, 0)], tt[min(j + 1, 2000)]
                dfn = lambda x, i=i: rate(phase.state([x]))[0, i]
                if dfn(lo) > 0 > dfn(hi):
                    tp = bisect_root(dfn, lo, hi)
                    sp = stroke(phase.state([tp]))[0, i]
                else:
                    sp = strokes[j, i]
                peak_force[i] = max(peak_force[i], k[i] * sp)
            peak_stroke[i] = max(peak_stroke[i], strokes[:, i].max())
        y = phase.state([t_end])[0]
        t = t_end
        if who is not None:
            active = active.copy()
            active[who] = not active[who]
            if active[who] and not np.isfinite(first[who]):
                first[who] = t_end
    return ModalSolution(tuple(phases), names, peak_force, peak_stroke, first, datum)

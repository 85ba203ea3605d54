"""Honest evaluation of a design: train and held-out batches, stroke margins, efficiency.

Shock-absorber efficiency of gear i in one landing (Currey 1988, "Aircraft Landing Gear Design:
Principles and Practices", ch. 5):

    eta_i = E_i / (F_peak,i * S_i),   E_i = integral_0^{t*} F_i(t) delta_dot_i(t) dt,

with E_i the work the deck does on gear i up to its maximum stroke (t*), F_peak its peak load and
S_i = delta_max,i the stroke it uses. A constant force E/S absorbs E within S with the smallest
peak, so eta <= 1. eta_available (`efficiency_available`) uses the available stroke
`stroke_ft` instead of the used one.
A gear's efficiency is reported in its design case: the case of the batch where its peak load is
largest.

For an oleo-pneumatic gear (two masses) the efficiency is the strut's: F_i is the strut force
on the airframe and delta_i the strut stroke (`efficiencies(..., two_mass=True)`).

The best a linear spring-damper can do, for a mass dropped at sink speed v onto it (lift =
weight), follows from the one-DOF solution (see `linear_drop_optimum`): eta* = 0.9604 at damping
ratio zeta* = 0.4040. It is reported for linear gear only.
"""

from __future__ import annotations

import math

import numpy as np


def _drop_factors(zeta: float) -> tuple[float, float]:
    """(g, h): delta_max = (v / omega) g(zeta), F_peak = m v omega h(zeta), 0 < zeta < 1.

    delta(t) = (v / omega_d) e^{-zeta omega t} sin(omega_d t), omega_d = omega sqrt(1 - zeta^2).
    In tau = omega_d t, with r = zeta / sqrt(1 - zeta^2): the stroke peaks at tan tau = 1/r;
    F / (m v omega) = e^{-r tau} (A sin tau + B cos tau), A = 1/sqrt(1-zeta^2) - 2 zeta r,
    B = 2 zeta, peaks where tan tau = (A - r B) / (B + r A) if zeta < 1/2, else at tau = 0
    (dF/dt(0) = v (k - c^2/m) <= 0 iff zeta >= 1/2).
    """
    wd = math.sqrt(1.0 - zeta * zeta)
    r = zeta / wd
    tau_s = math.atan2(wd, zeta)
    g = math.exp(-r * tau_s) * math.sin(tau_s) / wd
    if zeta < 0.5:
        a, b = 1.0 / wd - 2.0 * zeta * r, 2.0 * zeta
        tau_f = math.atan2(a - r * b, b + r * a)
        h = math.exp(-r * tau_f) * (a * math.sin(tau_f) + b * math.cos(tau_f))
    else:
        h = 2.0 * zeta
    return g, h


def linear_drop_optimum() -> dict:
    """The linear spring-damper minimising peak force for a given drop energy and stroke.

    eta = (m v^2 / 2) / (F_peak delta_max) = 1 / (2 g h); maximised over zeta by golden
    section. Returns {"damping_ratio", "efficiency", "force_factor" (g h: F_peak = m v^2 g h / S)}.
    """
    lo, hi = 0.05, 0.95
    phi = (math.sqrt(5) - 1) / 2
    f = lambda z: math.prod(_drop_factors(z))
    a, b = hi - phi * (hi - lo), lo + phi * (hi - lo)
    for _ in range(200):
        if f(a) < f(b):
            hi, b = b, a
            a = hi - phi * (hi - lo)
        else:
            lo, a = a, b
            b = lo + phi * (hi - lo)
    z = 0.5 * (lo + hi)
    gh = f(z)
    return {"damping_ratio": z, "efficiency": 1.0 / (2.0 * gh), "force_factor": gh}


def efficiencies(traj, stroke_ft, two_mass: bool = False) -> dict:
    """eta (used stroke) and eta_available per (case, gear) of a batch of trajectories, and E.

    E_i by the trapezoidal rule on the output grid up to the sample of maximum stroke.
    Single-mass (linear) gear: F is the deck's force and F_peak its exact peak. Two-mass
    (`two_mass`, oleo) gear: the strut's, F = `strut_force_lb` (the force on the airframe) over
    the strut stroke `stroke_ft`, F_peak its largest value on the output grid (a hair below
    the continuous peak); the tyre's deflection is not part of the stroke.
    """
    t = np.asarray(traj.time_s)  # (K, n)
    f = np.asarray(traj.strut_force_lb if two_mass else traj.force_lb)  # (K, n, G)
    d = np.asarray(traj.stroke_ft)
    v = np.asarray(traj.stroke_rate_ft_s)
    power = f * v
    dt = np.diff(t, axis=1)[:, :, None]
    seg = 0.5 * (power[:, 1:] + power[:, :-1]) * dt  # (K, n-1, G)
    imax = np.argmax(d, axis=1)  # (K, G)
    n = seg.shape[1]
    mask = np.arange(n)[None, :, None] < imax[:, None, :]
    energy = np.sum(np.where(mask, seg, 0.0), axis=1)
    fpk = np.max(f, axis=1) if two_mass else np.asarray(traj.loads.peak_force_lb)
    dmax = np.asarray(traj.loads.peak_stroke_ft)
    with np.errstate(divide="ignore", invalid="ignore"):
        eta = energy / (fpk * dmax)
        eta_av = energy / (fpk * np.asarray(stroke_ft)[None, :])
    ok = dmax > 0
    return {
        "energy_ft_lb": np.where(ok, energy, np.nan),
        "efficiency": np.where(ok, eta, np.nan),
        "efficiency_available": np.where(ok, eta_av, np.nan),
    }


def summarize(names, peaks: dict, reference_lb, stroke_ft, constraint_tol: float) -> dict:
    """Per-gear worst peak load, max stroke, its margin, and the worst normalised load."""
    pf, ps = peaks["peak_force_lb"], peaks["peak_stroke_ft"]
    ref, s = np.asarray(reference_lb), np.asarray(stroke_ft)
    worst = pf.max(axis=0)
    smax = ps.max(axis=0)
    by = lambda arr: {n: float(x) for n, x in zip(names, arr)}
    ratio = pf / ref
    return {
        "n_cases": int(pf.shape[0]),
        "worst_peak_force_lb": by(worst),
        "worst_peak_force_lb_overall": float(worst.max()),
        "worst_normalised_load": float(ratio.max()),
        "p95_peak_force_lb": by(np.percentile(pf, 95, axis=0)),
        "mean_peak_force_lb": by(pf.mean(axis=0)),
        "worst_case": {n: int(i) for n, i in zip(names, pf.argmax(axis=0))},
        "max_stroke_ft": by(smax),
        "stroke_ft": by(s),
        "stroke_violation": by(smax / s - 1.0),
        "meets_stroke": bool(np.all(smax / s - 1.0 <= constraint_tol)),
        "cases_over_stroke": int(np.sum(np.any(ps / s - 1.0 > constraint_tol, axis=1))),
        # on the stop: the stroke used up (infeasible under any stroke margin)
        "cases_bottomed": int(np.sum(np.any(ps >= s, axis=1))),
        "max_load_factor": float(peaks["peak_load_factor"].max()),
    }

"""Reverse-mode gradients of the peaks against central finite differences, at a solver tolerance.

    python -m landing_jax.experiments.gradient_accuracy [--rtol 1e-7] [--atol RTOL/100]

The case of tests/test_smooth_contact.py: the paper's aircraft with dampers 3,000 (mains) and
1,500 lb s/ft (nose), 20 ft/s, pitch 4 deg, roll -1.5 deg, onto its lively sinusoidal deck
(3 ft heave, 1.5 deg pitch, 3 deg roll, 150 ft aft and 5 ft to starboard), 0.3 s, smooth contact
at the default width. `jax.jacrev` of every gear's peak and smooth (Boltzmann) peak with respect
to every gear's stiffness and damping, solved at `--rtol`, is compared with central differences
(steps 300 lb/ft and 10 lb s/ft) of solves at rtol 1e-10, the true gradient to ~1e-5. Prints
two largest differences and where they are: `normwise`, |jacrev - fd| over the largest |fd| of
the same output (the gradient's own scale), and `entrywise`, |jacrev - fd| / |fd| over the
entries with |fd| at least 0.1 of that (a derivative that is ~0 has no relative error). Two
programs compile (~40 s on 2 cores).

Measured (2026-12-20, commit 668ac24): at rtol 1e-7 (the default) normwise 2.4e-3, the right
main's smooth peak to the left main's damping (-3.017 against -3.010 lbf per lb s/ft); at
rtol 1e-10 normwise 2.0e-5 (the left main's peak).
"""

from __future__ import annotations

import argparse
import json


def moving_deck(heave_ft=3.0, pitch_deg=1.5, roll_deg=3.0, aft_ft=150.0):
    """The suite's lively sinusoidal deck (tests/helpers.moving_deck): by default 3 ft heave,
    1.5 deg pitch and 3 deg roll, the touchdown point 150 ft aft of the motion centre and 5 ft
    to starboard; periods 8, 6 and 9 s and phases 0.4, -0.7 and 1.0 rad whatever the
    amplitudes (test_claims' mild deck is `moving_deck(0.5, 0.5, 1.0, 50.0)`)."""
    import numpy as np

    import landing_jax as lj

    return lj.Deck.sinusoidal(
        heave_amplitude_ft=heave_ft,
        heave_period_s=8.0,
        heave_phase_rad=0.4,
        pitch_amplitude_rad=np.deg2rad(pitch_deg),
        pitch_period_s=6.0,
        pitch_phase_rad=-0.7,
        roll_amplitude_rad=np.deg2rad(roll_deg),
        roll_period_s=9.0,
        roll_phase_rad=1.0,
        touchdown_aft_ft=aft_ft,
        touchdown_starboard_ft=5.0,
    )


def _case():
    import landing_jax as lj

    ac = lj.kolar2003((3000.0, 3000.0, 1500.0))
    td = lj.Touchdown.from_degrees(20.0, pitch_deg=4.0, roll_deg=-1.5)
    return ac, td, moving_deck()


def measure(rtol: float, atol: float | None = None) -> dict:
    """The largest relative difference between `jacrev` at `rtol` and finite differences."""
    import equinox as eqx
    import jax
    import jax.numpy as jnp
    import numpy as np

    import landing_jax as lj

    ac, td, deck = _case()

    def peaks(params, settings):
        k, c = params[:3], params[3:]
        a = eqx.tree_at(lambda x: (x.gear.stiffness_lb_ft, x.gear.damping_lb_s_ft), ac, (k, c))
        loads = lj.landing_loads(a, td, deck, settings)
        return jnp.concatenate([loads.peak_force_lb, loads.smooth_peak_force_lb])

    p0 = jnp.concatenate([ac.gear.stiffness_lb_ft, ac.gear.damping_lb_s_ft])
    settings = lj.SolverSettings(duration_s=0.3, rtol=rtol, atol=atol or rtol / 100)
    tight = lj.SolverSettings(duration_s=0.3, rtol=1e-10, atol=1e-12)
    ad = np.asarray(jax.jit(jax.jacrev(lambda p: peaks(p, settings)))(p0))
    forward = jax.jit(lambda p: peaks(p, tight))
    fd = np.zeros_like(ad)
    for j, step in enumerate([300.0] * 3 + [10.0] * 3):
        e = jnp.zeros(6).at[j].set(step)
        fd[:, j] = (np.asarray(forward(p0 + e)) - np.asarray(forward(p0 - e))) / (2 * step)
    scale = np.max(np.abs(fd), axis=1, keepdims=True)  # each output's largest derivative
    normwise = np.abs(ad - fd) / scale
    counted = np.abs(fd) >= 0.1 * scale
    entrywise = np.where(counted, np.abs(ad - fd) / np.where(counted, np.abs(fd), 1.0), 0.0)
    gears = ac.gear_names
    outputs = [f"peak.{g}" for g in gears] + [f"smooth_peak.{g}" for g in gears]
    params = [f"stiffness.{g}" for g in gears] + [f"damping.{g}" for g in gears]

    def where(err):
        i, j = np.unravel_index(np.argmax(err), err.shape)
        return dict(
            value=float(err[i, j]),
            output=outputs[i],
            parameter=params[j],
            jacrev=float(ad[i, j]),
            fd=float(fd[i, j]),
        )

    return dict(
        rtol=rtol,
        atol=settings.atol,
        normwise=where(normwise),
        entrywise=where(entrywise),
        entries_counted=int(counted.sum()),
    )


def main(argv=None) -> int:
    import jax

    jax.config.update("jax_enable_x64", True)
    from ..io.cache import enable_compilation_cache

    enable_compilation_cache()
    p = argparse.ArgumentParser(
        prog="python -m landing_jax.experiments.gradient_accuracy", description=__doc__
    )
    p.add_argument("--rtol", type=float, default=1e-7)
    p.add_argument("--atol", type=float, default=None, help="default: rtol / 100")
    args = p.parse_args(argv)
    print(json.dumps(measure(args.rtol, args.atol)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

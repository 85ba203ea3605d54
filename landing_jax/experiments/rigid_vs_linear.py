"""Numbers and figure for the README's rigid-kinematics section.

Paper's aircraft (kolar2003), damping 3000/3000/1500 lbf s/ft (mains/nose), 24.6 ft/s, 3 deg pitch
nose-up, 2 deg roll right-wing-down, still deck, exact contact, 1.0 s: linear kinematics vs
rigid with contact points 0 ft and 5 ft below the CG.
Run from the repository root:  python -m landing_jax.experiments.rigid_vs_linear
"""

import json
import sys

import jax

jax.config.update("jax_enable_x64", True)
import matplotlib  # noqa: E402

matplotlib.use("Agg")  # a script: it only writes files
import equinox as eqx  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

import landing_jax as lj  # noqa: E402
from landing_jax.io.files import save_figure  # noqa: E402
from landing_jax.io.plots import pyplot as _plt  # noqa: E402

ac0 = lj.kolar2003((3000.0, 3000.0, 1500.0))
td = lj.Touchdown.from_degrees(24.6, 3.0, 2.0)
st = lj.SolverSettings(contact="exact", duration_s=1.0, max_contact_changes=16)
runs = {}
for label, h, kin in (
    ("linear", 0.0, "linear"),
    ("rigid_h0", 0.0, "rigid"),
    ("rigid_h5", 5.0, "rigid"),
):
    ac = eqx.tree_at(lambda a: a.gear_height_ft, ac0, jnp.full(3, h))
    runs[label] = lj.simulate(ac, td, None, st.replace(kinematics=kin))
# the linear model ignores the height: check it
lin5 = lj.landing_loads(
    eqx.tree_at(lambda a: a.gear_height_ft, ac0, jnp.full(3, 5.0)), td, None, st
)
assert np.array_equal(
    np.asarray(lin5.peak_force_lb), np.asarray(runs["linear"].loads.peak_force_lb)
)

out = {}
for label, tr in runs.items():
    L = tr.loads
    out[label] = dict(
        peak_force_lb=np.asarray(L.peak_force_lb).tolist(),
        time_of_peak_s=np.asarray(L.time_of_peak_force_s).tolist(),
        peak_stroke_in=(12 * np.asarray(L.peak_stroke_ft)).tolist(),
        first_contact_s=np.asarray(L.first_contact_s).tolist(),
        peak_load_factor=float(L.peak_load_factor),
    )
json.dump(out, sys.stdout, indent=1)
print()
names = runs["linear"].gear_names
for i, n in enumerate(names):
    a, b, c = (out[k]["peak_force_lb"][i] for k in ("linear", "rigid_h0", "rigid_h5"))
    print(
        f"{n:11s} {a:10.0f} {b:10.0f} ({100 * (b / a - 1):+.2f}%)"
        f" {c:10.0f} ({100 * (c / a - 1):+.2f}%)"
    )

plt = _plt()
fig, ax = plt.subplots(1, 1, figsize=(7.5, 4.2))
colors = dict(left_main="C0", right_main="C1", nose="C2")
for label, style in (("linear", "--"), ("rigid_h5", "-")):
    tr = runs[label]
    t, f = np.asarray(tr.time_s), np.asarray(tr.force_lb)
    for i, n in enumerate(names):
        ax.plot(
            t,
            f[:, i] / 1000,
            style,
            color=colors[n],
            label=f"{n} ({'linear' if label == 'linear' else 'rigid, gear 5 ft below CG'})",
        )
ax.set_xlim(0.0, 0.15)
ax.set_xlabel("time from touchdown (s); all gears off the deck after 0.1 s, 1 s simulated")
ax.set_ylabel("gear load (1000 lbf)")
ax.set_title(
    "Kolar (2003) aircraft, damped (c 3000/3000/1500 lbf s/ft), exact contact, still deck\n"
    "sink 24.6 ft/s, pitch 3°, roll 2°: linear vs rigid kinematics",
    fontsize=10,
)
ax.grid(alpha=0.3)
ax.legend(fontsize=7, ncol=2)
fig.tight_layout()
save_figure(fig, "docs/figures/rigid_vs_linear_loads.png")
for k in out:
    print(
        k,
        "stroke_in",
        np.round(out[k]["peak_stroke_in"], 3).tolist(),
        "t_peak_s",
        np.round(out[k]["time_of_peak_s"], 4).tolist(),
        "first_contact_s",
        np.round(out[k]["first_contact_s"], 4).tolist(),
        "nz",
        round(out[k]["peak_load_factor"], 3),
    )

"""The `units` block of every metrics.json: each numeric field's unit, and its sign where a
sign matters (docs/conventions.md, "Units and signs in the outputs").

A field's unit comes from its name, as for config keys (`peak_force_lb` -> lbf, `t_s` -> s):
`SUFFIXES`, longest first, or `NAMED` for names that carry no unit suffix (counts, ratios,
load factors). A number takes the unit of the innermost key on its path that has one, so
`peak_force_lb.left_main.p95` is in lbf and `peak_force_lb.left_main.phase_of_max_deg` in deg;
under a field keyed by parameter names (`BY_PARAMETER`) the field's unit holds, so
`spearman_worst_load_vs_parameter.sink_rate_ft_s` is a correlation, not a speed; a design
parameter `stiffness_lb_ft.nose` has the unit of `stiffness_lb_ft`. `units_block(metrics)`
maps each such key to its unit (with the sign convention in `SIGNS`); `missing_units(metrics)`
lists the paths of numbers it cannot place (the tests require none).

Every result length in files is in ft (inches appear only on the console and in figures,
labelled); an oleo strut's design parameters keep their config keys' units (in, in², in³).
"""

from __future__ import annotations

SUFFIXES = (
    ("_lb_s2_ft2", "lbf·s²/ft²"),
    ("_lb_s_ft", "lbf·s/ft"),
    ("_rad2_s2", "rad²/s²"),
    ("_slug_ft2", "slug·ft²"),
    ("_ft_lb", "ft·lbf"),
    ("_lb_ft", "lbf/ft"),
    ("_ft_s2", "ft/s²"),
    ("_ft_s", "ft/s"),
    ("_rad_s", "rad/s"),
    ("_deg_s", "deg/s"),
    ("_per_s", "1/s"),
    ("_in3", "in³"),
    ("_in2", "in²"),
    ("_ft2", "ft²"),
    ("_psia", "psia (absolute)"),
    ("_psi", "psia (absolute)"),
    ("_rad", "rad"),
    ("_deg", "deg"),
    ("_ft", "ft"),
    ("_lb", "lbf"),
    ("_in", "in"),
    ("_lb_s", "lbf·s"),
    ("_s", "s"),
)
"""Field-name suffix -> unit (the project's rule: a name carries its unit)."""

NAMED = {
    "peak_load_factor": "g: n_z = ΣF / W (deck reaction over weight), dimensionless",
    "load_factor": "g: n_z = ΣF / W (deck reaction over weight), dimensionless",
    "count": "cases",
    "failed": "cases",
    "status": "cases per status",
    "never_touched": "cases",
    "cases_at_full_stroke": "cases",
    "sensitivity_cases": "cases",
    "n_cases": "cases",
    "case": "case index (row of cases.csv, from 0)",
    "solver_steps": "solver steps",
    "max_solver_steps": "solver steps",
    "steps": "optimizer steps",
    "selected_step": "optimizer step (from 0)",
    "rtol": "1 (relative tolerance)",
    "atol": "state units (absolute tolerance)",
    "spearman_worst_load_vs_parameter": "1 (Spearman rank correlation, -1 to 1)",
    "mean_force_elasticity": "1 (d ln F_peak / d ln p)",
    "mean_stroke_elasticity": "1 (d ln stroke_peak / d ln p)",
    "p95_abs_force_elasticity": "1 (|d ln F_peak / d ln p|, 95th percentile over cases)",
    "efficiency": "1 (E / (F_peak × stroke_peak))",
    "strut_efficiency": "1 (E / (F_strut,max × stroke_max), strut efficiency)",
    "peak_n_z": "g: n_z = ΣF / W (deck reaction over weight), dimensionless",
    "lift_ratio": "1 (lift / weight)",
}
"""Fields whose names carry no unit suffix."""

BY_PARAMETER = {
    "spearman_worst_load_vs_parameter",
    "mean_force_elasticity",
    "mean_stroke_elasticity",
    "p95_abs_force_elasticity",
}
"""Fields whose entries are keyed by parameter names (`sink_rate_ft_s`, `weight_lb`): their
unit is the field's, not the parameter's."""

SIGNS = {
    "z_ft": "positive down (CG heave)",
    "z_dot_ft_s": "positive down (CG heave rate)",
    "theta_rad": "positive nose-up",
    "theta_dot_rad_s": "positive nose-up",
    "phi_rad": "positive right-wing-down",
    "phi_dot_rad_s": "positive right-wing-down",
    "pitch_deg": "positive nose-up",
    "roll_deg": "positive right-wing-down",
    "sink_rate_ft_s": "positive down",
    "deck_velocity_down_ft_s": "the deck's vertical velocity at the touchdown spot at t = 0, "
    "positive DOWN (a rising deck is negative)",
    "relative_sink_ft_s": "sink_rate_ft_s - deck_velocity_down_ft_s, positive closing",
    "max_stroke_ft": "compression positive",
    "peak_stroke_ft": "compression positive",
    "peak_force_lb": "the deck's reaction on the gear, >= 0 (the gear only pushes)",
    "smooth_peak_force_lb": "the deck's reaction on the gear, >= 0",
}
"""The sign convention of the fields where a sign matters (docs/conventions.md)."""


def unit_of(name: str, named: dict | None = None) -> str | None:
    """The unit a field's name gives (with its sign convention, if any), or None. `named`:
    a writer's own names for fields without a unit suffix (they take precedence)."""
    unit = (named or {}).get(name, NAMED.get(name))
    if unit is None:
        unit = next((u for s, u in SUFFIXES if name.endswith(s)), None)
    if unit is not None and name in SIGNS:
        unit = f"{unit}, {SIGNS[name]}"
    return unit


def _is_number(v) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _walk(x, path, named, found, missing):
    if isinstance(x, dict):
        for k, v in x.items():
            if not path and k == "units":
                continue
            _walk(v, (*path, str(k)), named, found, missing)
    elif isinstance(x, list | tuple):
        for i, v in enumerate(x):
            _walk(v, (*path, f"[{i}]"), named, found, missing)
    elif _is_number(x):
        keys = [k.split(".")[0] for k in path if k[0] != "["]  # `field.gear`: the field's unit
        forcing = [k for k in keys if k in BY_PARAMETER]
        for key in forcing[:1] or reversed(keys):
            unit = unit_of(key, named)
            if unit is not None:
                found.setdefault(key, unit)
                return
        missing.append(".".join(path))


def units_block(metrics: dict, named: dict | None = None) -> dict[str, str]:
    """{field: unit} for every key that gives the numbers of `metrics` their unit, in the
    order they first appear."""
    found: dict[str, str] = {}
    _walk(metrics, (), named, found, [])
    return found


def missing_units(metrics: dict, named: dict | None = None) -> list[str]:
    """Paths (`a.b.[0].c`) of the numbers in `metrics` that no key gives a unit: by its name
    (`unit_of`), `named`, or the `units` block at the top of `metrics` (a metrics.json read
    back: each number must have its unit there)."""
    named = {**metrics.get("units", {}), **(named or {})}
    missing: list[str] = []
    _walk(metrics, (), named, {}, missing)
    return missing


def with_units(metrics: dict, named: dict | None = None) -> dict:
    """`metrics` with its `units` block first (the dict that goes into metrics.json);
    `named`: the writer's own units for fields without a unit suffix (`unit_of`)."""
    body = {k: v for k, v in metrics.items() if k != "units"}
    return {"units": units_block(body, named), **body}

"""`[compare]`: a second gear, evaluated beside the baseline and the optimised design.

    [compare]
    label = "optimised linear gear (gear_sizing_ss5.toml)"
    [compare.aircraft]               # replaces [aircraft] (default: the run's)
    preset = "kolar2003"
    [compare.gear.left_main]         # replaces the run's [gear.*] tables (default: the run's)
    stiffness_lb_ft = 73886.0

The comparison aircraft is built from the run's config with those tables swapped in, so it is
validated like any config (keys named as `[compare.gear.left_main] ...`), and it must have the
run's gears. It meets the same training and held-out cases, solver settings and reference
loads; its metrics appear in metrics.json under `compare`, beside `baseline` and `optimized`.
"""

from __future__ import annotations

import copy

from landing_jax.io.schema import ConfigError, Key, validate

COMPARE_SCHEMA = {
    "label": Key(str, "compare", None, "a name for the compared design"),
    "aircraft": Key(dict, None, None, "an [aircraft] table"),
    "gear": Key(dict, None, None, "[compare.gear.NAME] tables"),
}


def compare_from_config(raw: dict, source: str, names: tuple[str, ...]):
    """(label, Aircraft, resolved table), or None without a `[compare]` section."""
    from landing_jax.io.config import simulation_from_config

    if "compare" not in raw:
        return None
    c = validate(raw["compare"], COMPARE_SCHEMA, source, "compare")
    if c["aircraft"] is None and c["gear"] is None:
        raise ConfigError(
            f"{source}: [compare]: give [compare.aircraft] or [compare.gear.NAME] "
            "tables (the design to compare)"
        )
    other = {
        k: copy.deepcopy(v)
        for k, v in raw.items()
        if k not in ("compare", "cases", "optimize", "design")
    }
    if c["aircraft"] is not None:
        other["aircraft"] = c["aircraft"]
    if c["gear"] is not None:
        other["gear"] = c["gear"]
    try:
        sim = simulation_from_config(other, source)
    except ConfigError as e:  # name the section the user wrote
        msg = str(e).replace("[aircraft]", "[compare.aircraft]").replace("[gear.", "[compare.gear.")
        raise ConfigError(msg) from None
    if sim.aircraft.gear_names != tuple(names):
        raise ConfigError(
            f"{source}: [compare]: gears {list(sim.aircraft.gear_names)}, the run has "
            f"{list(names)}; the compared aircraft needs the same gears"
        )
    resolved = dict(label=c["label"], aircraft=sim.resolved["aircraft"], gear=sim.resolved["gear"])
    return c["label"], sim.aircraft, resolved

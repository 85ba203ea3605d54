"""The config reference, `docs/config-reference.md`, generated from the schemas.

    python -m landing_jax.experiments.reference            # print it
    python -m landing_jax.experiments.reference --write    # write docs/config-reference.md

It walks the `Key` objects every config section is validated with (`landing_jax.io.config`,
`cases_config`, `deck_config`, `cli_batch`, `optimize._config.OPTIMIZE_SECTIONS`, the experiment
kinds' own sections) and writes one table per section: each key's type, unit, default, what it
accepts (the key's `expected` words and the reason for its limits) and the model it belongs to.
The unit comes from the key name's suffix (`sink_rate_ft_s`: ft/s; `UNITS`). It lives here, in
the top layer, because only this layer sees every section (the io layer knows neither the
experiment kinds nor `optimize`). Nothing here solves a landing.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib
import sys
from collections.abc import Callable
from pathlib import Path

from landing_jax.io.schema import Key

DOC = Path(__file__).resolve().parents[2] / "docs" / "config-reference.md"
COMMAND = "python -m landing_jax.experiments.reference --write"

UNITS = (
    ("_per_s", "1/s"),
    ("_lb_s_ft", "lbf·s/ft"),
    ("_slug_ft2", "slug·ft²"),
    ("_slug_ft3", "slug/ft³"),
    ("_lb_ft", "lbf/ft"),
    ("_ft_s", "ft/s"),
    ("_deg_s", "deg/s"),
    ("_in3", "in³"),
    ("_in2", "in²"),
    ("_psi", "psia (absolute)"),
    ("_ft", "ft"),
    ("_lb", "lbf"),
    ("_in", "in"),
    ("_deg", "deg"),
    ("_kn", "knots"),
    ("_mb", "MB"),
    ("_s", "s"),
)
"""Key-name suffix -> unit, longest suffixes first (the project's rule: keys carry their unit)."""

_TYPES = {"number": "number", int: "integer", str: "string", bool: "boolean", list: "list"}
_TYPES[dict] = "table"
_TYPES[object] = "number or list"  # optimize's metering-pin keys


def unit(key: str) -> str:
    """The unit a key's name carries (`"sink_rate_ft_s"` -> `"ft/s"`), or `""` for none."""
    for suffix, name in UNITS:
        if key.endswith(suffix):
            return name
    return ""


@dataclasses.dataclass(frozen=True)
class Section:
    """One config table: its TOML header (`gear.NAME`: any name), its keys, what it is for, and
    `model(key)`, the model a key belongs to (`""`: every model)."""

    path: str
    schema: dict[str, Key]
    about: str
    model: Callable[[str], str] = lambda key: ""
    defaults: dict[str, str] = dataclasses.field(default_factory=dict)
    """Words for a default that the key's `default` does not hold (None: set elsewhere)."""
    units: bool = True
    """False where the keys name parameters, not quantities (`[cases.levels]`)."""
    type_words: str = ""
    """The type of every key, where it is not the schema's (`[cases.ranges]`: a pair)."""


def _attr(module: str, *names: str):
    """The first of `names` that `module` defines (schemas may be renamed; say which is gone)."""
    mod = importlib.import_module(module)
    for name in names:
        if hasattr(mod, name):
            value = getattr(mod, name)
            return value() if callable(value) else value
    raise AttributeError(f"{module} has none of {names}: update landing_jax/experiments/reference")


def sections() -> list[Section]:
    """Every config section, in the order the reference lists them."""
    from landing_jax import _cases, _settings
    from landing_jax.io import cases_config, cli_batch, config, deck_config
    from optimize import _config as opt
    from optimize import _design

    oleo = config.OLEO_GEAR_SCHEMA
    linear = config.LINEAR_GEAR_SCHEMA
    rigid = {"height_ft", "strut_rake_deg", "strut_cant_deg", "izz_slug_ft2", "ixz_slug_ft2"}
    spectral = deck_config.SPECTRAL_DECK_SCHEMA
    moving = {"touchdown_aft_ft", "touchdown_starboard_ft", "time_offset_s"}

    def deck_model(key):
        if key in spectral:
            return "spectral deck"
        if key.startswith(("heave_", "pitch_", "roll_")):
            return "sinusoidal deck"
        return "sinusoidal, spectral deck" if key in moving else ""

    def case_model(key):
        return "" if key in config.TOUCHDOWN_SCHEMA else deck_model(key)

    def gear_model(key):
        if key in rigid:
            return "rigid kinematics"
        return "linear gear" if key in linear else "oleo gear" if key in oleo else ""

    solver_model = {
        "contact_width_ft": "smooth contact",
        "max_contact_changes": "exact contact",
        "checkpoints": "gradients (reverse mode)",
    }
    tol = lambda d: ", ".join(f"{v:g} ({mode})" for mode, v in d.items())
    preset = "the preset's (table below)"
    oleo_defaults = {k: repr(v) for k, v in config.OLEO_DEFAULTS.items()}
    oleo_required = getattr(config, "_OLEO_REQUIRED", ())
    gear_defaults = {k: preset for k in config.GEAR_SCHEMA if config.GEAR_SCHEMA[k].default is None}
    gear_defaults.update({k: f"the preset's, else {v}" for k, v in oleo_defaults.items()})
    gear_defaults.update(
        model="the preset's, else linear",
        damping_lb_s_ft="the preset's, else 0.0",
        rebound_orifice_diameter_in="orifice_diameter_in",
        height_ft="the preset's, else 0.0",
        x_ft="from [aircraft]'s nose_arm_ft, main_arm_ft, track_ft (tricycle names)",
        y_ft="from [aircraft]'s nose_arm_ft, main_arm_ft, track_ft (tricycle names)",
        pin_stroke_ft="no metering pin",
        pin_diameter_in="no metering pin",
    )
    gear_defaults.update({k: "the preset's, else required" for k in oleo_required})
    gear_defaults.update(
        tyre_stiffness_lb_ft="the preset's, else required (or a tyre table)",
        tyre_deflection_ft="none (a linear tyre)",
        tyre_force_lb="none (a linear tyre)",
        stroke_ft="the oleo preset's; else required (oleo), optional (linear; the kolar2003 "
        "preset has none): without it `bottomed` and `cases_at_full_stroke` are null",
    )
    ranges = (
        *_cases.TOUCHDOWN_PARAMETERS,
        *dict.fromkeys(sum(_cases.DECK_PARAMETERS.values(), ())),
    )
    range_schema = {k: _case_parameter(config, k) for k in ranges}
    optimize = opt.OPTIMIZE_SECTIONS
    bounds = getattr(opt, "CONFIG_DEFAULT_BOUNDS", None) or _design.DEFAULT_BOUNDS
    design_defaults = {}
    for field, (lo, hi) in bounds.items():
        lo_key, hi_key = opt.bound_keys(field)
        design_defaults.update({lo_key: f"`{lo!r}`", hi_key: f"`{hi!r}`"})
    groups = _design.default_groups(("left_main", "right_main", "nose"))
    design_defaults["groups"] = ", ".join(f"{g} = {list(m)}" for g, m in groups.items()).replace(
        "'", '"'
    )
    return [
        Section(
            "aircraft",
            config.AIRCRAFT_SCHEMA,
            "the airframe: weight, inertias, the gear layout (a, b, c of the paper), lift",
            lambda k: "rigid kinematics" if k in rigid else "",
            {k: preset for k in config.AIRCRAFT_SCHEMA if k not in ("preset", "lift_ratio")}
            | {
                "izz_slug_ft2": "the preset's, else ixx + iyy",
                "ixz_slug_ft2": "the preset's, else 0.0",
            },
        ),
        Section(
            "gear.NAME",
            config.GEAR_SCHEMA,
            "one gear (NAME: left_main, right_main, nose, or "
            "any name with x_ft, y_ft); every gear of an aircraft has the same model",
            gear_model,
            gear_defaults,
        ),
        Section(
            "touchdown",
            config.TOUCHDOWN_SCHEMA,
            "the aircraft's state at t = 0: sink, "
            "attitude, rates, gap (the attitude decides which gear touches first)",
        ),
        Section(
            "deck",
            config.DECK_SCHEMA,
            "the deck: still, sinusoidal heave/pitch/roll, or a "
            "spectral sea state through ship RAOs; the touchdown spot on the ship",
            deck_model,
            {
                "hs_ft": "the sea_state's",
                "modal_period_s": "the sea_state's",
                "phase_seed": "the top-level seed",
            },
        ),
        Section(
            "solver",
            config.SOLVER_SCHEMA,
            "how a landing is integrated (diffrax)",
            lambda k: solver_model.get(k, ""),
            {
                "rtol": tol(_settings.DEFAULT_RTOL),
                "atol": tol(_settings.DEFAULT_ATOL),
                "checkpoints": "smooth: every step; exact: diffrax's (~log2 max_steps)",
            },
        ),
        Section(
            "cases",
            cases_config.CASES_SCHEMA,
            "a batch of touchdown and deck cases (sweep, sensitivity, optimize)",
            lambda k: "spectral deck" if k == "sea_state" else "",
            defaults={
                "seed": "the top-level seed",
                "count": "required (grid: the product of its levels)",
            },
        ),
        Section(
            "cases.ranges",
            range_schema,
            "each parameter a case draws: name = [lo, hi] (drawn or gridded) or name = "
            "value (fixed); each endpoint passes the [touchdown] or [deck] key's check; "
            "unnamed parameters keep their [touchdown]/[deck] value",
            case_model,
            {
                k: (
                    "[cases] sea_state's range, else [deck]'s"
                    if k in ("hs_ft", "modal_period_s")
                    else "[touchdown]'s value"
                    if k in config.TOUCHDOWN_SCHEMA
                    else "[deck]'s value"
                )
                for k in ranges
            },
            type_words="[lo, hi] or number",
        ),
        Section(
            "cases.levels",
            {k: Key(int, 5, None, "an integer >= 1 (grid levels)") for k in ranges},
            'only for generator = "grid": levels per ranged parameter',
            case_model,
            units=False,
        ),
        Section("sweep", cli_batch.SWEEP_SCHEMA, "kind sweep: the batch's outputs"),
        Section(
            "sensitivity",
            cli_batch.SENSITIVITY_SCHEMA,
            "kind sensitivity: which cases are differentiated",
            defaults={"count": "all the [cases]"},
        ),
        Section(
            "optimize",
            optimize["optimize"],
            "kind optimize: objective, constraints, the loop (L-BFGS or optax) and its stop, "
            "held-out evaluation. "
            + ", ".join(f"`{k}`" for k in opt.LBFGS_KEYS)
            + ' are L-BFGS\'s (`optimizer = "lbfgs"`), '
            + ", ".join(f"`{k}`" for k in opt.FIRST_ORDER_KEYS)
            + " the first-order optimizers'. A key of the other optimizer is an error, unless "
            "it is only inherited (`extends`) from a file further up than the one that sets "
            "`optimizer`: then it is dropped, with a note in resolved.json (`notes`)",
            defaults={"heldout_count": "[cases] count"},
        ),
        Section(
            "optimize.outer",
            opt.OUTER_SCHEMA,
            "kind optimize: the outer loop. After the optimisation, the selected design is "
            "judged on a candidate pool (`pool_count` cases of [cases] drawn with `pool_seed`; "
            "the held-out cases stay unseen); while a pool case exceeds its stroke, the "
            "`add_per_round` worst are added to the training cases and the design is "
            "re-optimised from where it is, `rounds` times at most",
            defaults={"pool_seed": "required with rounds >= 1", "pool_count": "4 x [cases] count"},
        ),
        Section(
            "optimize.drop_test",
            opt.DROP_TEST_SCHEMA,
            "kind optimize: the drop test of one oleo gear's strut as a constraint "
            "(optimize/_drop.py). The gear `gear`, its design that of its group, is dropped "
            "under `weight_lb` with lift `lift_ratio` x weight onto a still platform at "
            "`sink_rate_ft_s`; its strut efficiency eta_s = W_s / (F_s,max s_max), to the "
            "sample of maximum stroke on the drop's output grid (the drop test's own "
            "definition), must be at least `min_strut_efficiency` (g = 1 - eta_s / eta_min "
            "<= 0), and its maximum stroke at most (1 - `stroke_margin`) x the strut's stroke. "
            "metrics.json's `drop_test` gives both for the baseline and the sized design",
            defaults={
                "gear": "required",
                "min_strut_efficiency": "required",
                "sink_rate_ft_s": "the training cases' largest",
                "weight_lb": "the gear's static share of the aircraft's weight",
                "stroke_margin": "[optimize] stroke_margin",
            },
        ),
        Section(
            "design",
            optimize["design"],
            "kind optimize: the design space (bounds for "
            "every group; a gear model's keys only for an aircraft on that gear)",
            _design_model,
            design_defaults,
        ),
        Section(
            "design.group.NAME",
            opt.GROUP_SCHEMA,
            "kind optimize: one group's parameters (free or fixed), bounds and start",
            _design_model,
        ),
        Section(
            "compare",
            optimize["compare"],
            "kind optimize: a second gear evaluated beside "
            "the baseline and the optimum ([compare.aircraft], [compare.gear.NAME] tables "
            "take the keys of [aircraft] and [gear.NAME])",
        ),
        Section(
            "reproduce",
            _attr("landing_jax.experiments.reproduce", "SCHEMA"),
            "kind reproduce_paper: Kolar (2003) phase by phase",
        ),
        Section(
            "deck_motion",
            _attr("landing_jax.experiments.deck_motion", "DECK_MOTION_SCHEMA"),
            "kind deck_motion: still vs sinusoidal (phase sweep) vs sea states",
            defaults={
                "seed": "the top-level seed",
                "sweep_period_s": "the moving axes' common period",
            },
        ),
        Section(
            "deck_motion.sinusoid",
            _attr("landing_jax.experiments.deck_motion", "SINUSOID_SCHEMA"),
            "kind deck_motion: the sinusoidal deck of the phase sweep",
            defaults={"touchdown_aft_ft": "[deck]'s", "touchdown_starboard_ft": "[deck]'s"},
        ),
        Section(
            "drop_test",
            _attr("landing_jax.experiments.drop_test", "SCHEMA"),
            "kind drop_test: one oleo gear dropped (FAR 25.723)",
        ),
        Section(
            "benchmark",
            _attr("landing_jax.experiments.benchmark", "SCHEMA", "_schema"),
            "kind benchmark: landing_jax vs SciPy / NumPy",
        ),
    ]


def _case_parameter(config, name: str) -> Key:
    """The `[touchdown]` or `[deck]` key a `[cases.ranges]` parameter is checked with."""
    return config.TOUCHDOWN_SCHEMA.get(name) or config.DECK_SCHEMA[name]


def _design_model(key: str) -> str:
    from optimize import _design

    if key == "pin_stations":
        return "oleo gear"
    for model, cls in _design.GEAR_MODELS.items():
        for field in (*cls.DESIGN_PARAMETERS, *_design.OPTIONAL_PARAMETERS.get(model, ())):
            base, unit_ = _design.split_parameter(field)
            if key in (base, field, f"{base}_min_{unit_}", f"{base}_max_{unit_}"):
                return f"{model} gear"
    return ""


KIND_SECTIONS = {
    "simulate": (),
    "sweep": ("cases", "sweep", "sensitivity"),
    "sensitivity": ("cases", "sensitivity", "sweep"),
    "optimize": ("cases", "optimize", "design", "compare"),
    "reproduce_paper": ("reproduce",),
    "deck_motion": ("deck_motion",),
    "drop_test": ("drop_test",),
    "benchmark": ("benchmark",),
}
"""The sections each experiment kind reads besides the model's (a sweep config may carry
`[sensitivity]` and the other way round, so that one extends the other)."""

MODEL_SECTIONS = ("aircraft", "gear.NAME", "touchdown", "deck", "solver")


def _cell(text) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _value(v) -> str:
    """A default as TOML writes it."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{}" if not v else repr(v)
    return repr(v)


def default_words(section: Section, key: str, spec: Key) -> str:
    if spec.default is not None and spec.default != {} and key not in section.defaults:
        return f"`{_value(spec.default)}`"
    if key in section.defaults:
        return section.defaults[key]
    if spec.required:
        return "required"
    return "`{}`" if spec.default == {} else "none"


def accepts(spec: Key, why_at: str | None = None) -> str:
    """What a key accepts and why; `why_at`: the key above whose reason this one shares."""
    words = spec.expected or _TYPES.get(spec.kind, str(spec.kind))
    if not spec.why:
        return words
    return words + (f". Why: as for `{why_at}`" if why_at else f". Why: {spec.why}")


def table(section: Section) -> list[str]:
    """The section's keys as a markdown table (a reason given once, then referred to)."""
    lines = [
        "| key | type | unit | default | accepts | model |",
        "|---|---|---|---|---|---|",
    ]
    said: dict[str, str] = {}
    for key, spec in section.schema.items():
        cells = (
            f"`{key}`",
            section.type_words or _TYPES.get(spec.kind, str(spec.kind)),
            (unit(key) if section.units else "") or "—",
            default_words(section, key, spec),
            accepts(spec, said.get(spec.why)),
            section.model(key) or "all",
        )
        said.setdefault(spec.why, key)
        lines.append("| " + " | ".join(_cell(c) for c in cells) + " |")
    return lines


def _number(v) -> str:
    """A resolved preset value, to 6 significant digits (float32 presets print as such)."""
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_number(x) for x in v) + "]"
    return _value(v)


def _preset_table() -> list[str]:
    """Every preset's resolved [aircraft] and [gear.NAME] values (a config of only the preset)."""
    from landing_jax.io.config import PRESETS, simulation_from_config

    out = []
    for name in PRESETS:
        r = simulation_from_config({"aircraft": {"preset": name}}, f"<preset {name}>").resolved
        ac = {k: v for k, v in r["aircraft"].items() if k != "preset"}
        gears = list(r["gear"])
        out += [
            f'`preset = "{name}"`: `[aircraft]` '
            + ", ".join(f"`{k} = {_number(v)}`" for k, v in ac.items())
            + "; its gear:",
            "",
            "| `[gear.NAME]` key | " + " | ".join(gears) + " |",
            "|---|" + "---|" * len(gears),
        ]
        keys = [k for k in r["gear"][gears[0]] if any(r["gear"][g][k] is not None for g in gears)]
        for k in keys:
            row = [_number(r["gear"][g][k]) if r["gear"][g][k] is not None else "—" for g in gears]
            out.append(f"| `{k}` | " + " | ".join(_cell(c) for c in row) + " |")
        out.append("")
    return out


def left_out() -> list[str]:
    """What a config that leaves out [touchdown], [deck] or [solver] runs: their defaults."""
    from landing_jax.io import config

    out = []
    for name in ("touchdown", "deck", "solver"):
        given = {k: s.default for k, s in config.SECTIONS[name].items() if s.default is not None}
        if name == "deck":
            given = {"model": given["model"]}
        words = ", ".join(f"`{k} = {_value(v)}`" for k, v in given.items())
        if name == "touchdown":
            level = given.get("pitch_deg") == 0 and given.get("roll_deg") == 0
            words += (
                f": a {given['sink_rate_ft_s']:g} ft/s sink"
                + (", level (pitch and roll 0)" if level else "")
                + ", without a warning; give `[touchdown]` for any other touchdown"
            )
        out.append(f"- `[{name}]` left out: {words}.")
    return out


def render() -> str:
    from landing_jax.experiments.runner import KINDS, NAME_RULE
    from landing_jax.io import config

    secs = sections()
    lines = [
        "# Config reference",
        "",
        f"Generated from the schemas by `{COMMAND}`",
        "(`landing_jax/experiments/reference.py`); do not edit by hand: `tests/test_docs.py` fails",
        "when this page and the schemas differ. Units, signs and the model are in",
        "[conventions.md](conventions.md); the limits' reasons are the validators' own words.",
        "",
        "A config is one TOML file. Every key is checked before anything is solved; an unknown",
        "key, a wrong type or a value outside what a key accepts stops with a `ConfigError`",
        "naming the file, section and key. Keys carry their unit in their name (`_ft`, `_lb`,",
        "`_s`, `_deg`, `_ft_s`, `_lb_ft`, ...); numbers are US customary (ft, lbf, slug, s, deg",
        "in configs, rad inside). *model* says which model a key belongs to (`all`: every one);",
        "a key of the other gear or deck model is refused.",
        "",
        "## Top level and experiment kinds",
        "",
        "| key | type | default | accepts |",
        "|---|---|---|---|",
        "| `kind` | string | required by `landing-jax run` | one of "
        + ", ".join(f"`{k}`" for k in KINDS)
        + " |",
        f"| `name` | string | the file's stem | {_cell(NAME_RULE)}; the run folder is "
        "runs/NAME-HASH |",
        f"| `extends` | string | none | a config file (relative to this one) merged under this "
        f"one; at most {config.MAX_EXTENDS} files, no cycles |",
    ]
    for key, spec in config.TOP_LEVEL_SCHEMA.items():
        d = f"`{_value(spec.default)}`" if spec.default is not None else "none"
        lines.append(f"| `{key}` | {_TYPES.get(spec.kind)} | {d} | {_cell(accepts(spec))} |")
    lines += [
        "",
        "Every kind reads the model sections "
        + ", ".join(f"[`[{s}]`](#{_anchor(s)})" for s in MODEL_SECTIONS)
        + " and, besides them:",
        "",
        "| kind | its sections |",
        "|---|---|",
    ]
    for kind, extra in KIND_SECTIONS.items():
        names = ", ".join(f"`[{s}]`" for s in extra) or "none"
        lines.append(f"| `{kind}` | {names} |")
    lines += ["", "## Sections left out", "", *left_out(), ""]
    for s in secs:
        lines += [f"## [{s.path}]", "", s.about[0].upper() + s.about[1:] + ".", ""]
        for line in left_out():
            if line.startswith(f"- `[{s.path}]`"):
                lines += [line[2:], ""]
        lines += [*table(s), ""]
        if s.path == "gear.NAME":
            lines += [
                "### Preset values",
                "",
                "What `[aircraft] preset` fills in for every key a config leaves out:",
                "",
                *_preset_table(),
            ]
    return "\n".join(lines).rstrip() + "\n"


def _anchor(section: str) -> str:
    return section.lower().replace(".", "")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m landing_jax.experiments.reference", description=__doc__.splitlines()[0]
    )
    p.add_argument("--write", action="store_true", help=f"write {DOC.relative_to(DOC.parents[1])}")
    args = p.parse_args(argv)
    import jax

    jax.config.update("jax_enable_x64", True)  # as the command line: the presets in float64
    text = render()
    if args.write:
        DOC.write_text(text, encoding="utf-8")
        print(f"wrote {DOC}")
    else:
        sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())

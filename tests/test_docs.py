"""The documentation against the code: the generated config reference is current, and every
config path, TOML section and key, and relative link quoted in README.md and docs/ exists.
Nothing here solves a landing."""

import re
import tomllib
from pathlib import Path

import pytest

from landing_jax.experiments import reference
from landing_jax.experiments.runner import KINDS, experiment_kind
from landing_jax.io.config import read_config, simulation_from_config
from landing_jax.io.schema import validate

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", ROOT / "experiments" / "README.md", *sorted(ROOT.glob("docs/*.md"))]
REGENERATE = f"regenerate it: {reference.COMMAND}"


def _text(page: Path) -> str:
    return page.read_text(encoding="utf-8")


def test_config_reference_is_generated_from_the_schemas():
    doc = reference.DOC
    assert doc.exists(), f"{doc.relative_to(ROOT)} is missing; {REGENERATE}"
    assert _text(doc) == reference.render(), (
        f"{doc.relative_to(ROOT)} differs from the schemas; {REGENERATE}"
    )


def test_reference_covers_every_section_and_kind():
    from landing_jax.io.config import SECTIONS
    from optimize._config import OPTIMIZE_SECTIONS

    paths = {s.path for s in reference.sections()}
    for name in [*SECTIONS, *OPTIMIZE_SECTIONS, "cases", "sweep", "sensitivity"]:
        assert (name if name != "gear" else "gear.NAME") in paths, name
    assert set(reference.KIND_SECTIONS) == set(KINDS)
    for kind, extra in reference.KIND_SECTIONS.items():
        assert set(extra) <= paths, kind


def test_units_follow_the_key_suffix():
    cases = {
        "sink_rate_ft_s": "ft/s",
        "damping_lb_s_ft": "lbf·s/ft",
        "stiffness_min_lb_ft": "lbf/ft",
        "iyy_slug_ft2": "slug·ft²",
        "air_volume_in3": "in³",
        "orifice_diameter_in": "in",
        "roll_rate_deg_s": "deg/s",
        "weight_lb": "lbf",
        "duration_s": "s",
        "max_steps_per_s": "1/s",
        "max_steps": "",
        "lift_ratio": "",
    }
    assert {k: reference.unit(k) for k in cases} == cases


def test_touchdown_left_out_runs_what_the_reference_says():
    sim = simulation_from_config({"aircraft": {"preset": "kolar2003"}}, "<no touchdown>")
    td = sim.resolved["touchdown"]
    assert (td["sink_rate_ft_s"], td["pitch_deg"], td["roll_deg"]) == (24.6, 0.0, 0.0)
    line = next(x for x in reference.left_out() if x.startswith("- `[touchdown]`"))
    assert "`sink_rate_ft_s = 24.6`" in line and "level (pitch and roll 0)" in line
    assert float(sim.touchdown.pitch_rad) == 0.0 and float(sim.touchdown.roll_rad) == 0.0


def test_readme_stays_short():
    size = len((ROOT / "README.md").read_bytes())
    assert size <= 8192, f"README.md is {size} bytes; move detail into docs/ (limit 8 KB)"


# --- what the pages quote -------------------------------------------------------------------

_CONFIG = re.compile(r"experiments/[A-Za-z0-9_.-]+\.toml")
_BARE = re.compile(r"`([A-Za-z0-9_.-]+\.toml)`")


def quoted_configs() -> list[str]:
    """Every config path the pages quote (experiments/README.md: names relative to its folder)."""
    found = set()
    for page in PAGES:
        text = _text(page)
        found.update(_CONFIG.findall(text))
        if page.parent.name == "experiments":
            found.update(f"experiments/{m}" for m in _BARE.findall(text))
    return sorted(found)


def _check_sections(raw: dict, source: str, kind: str):
    """Validate every extra section the kind reads with its schema, and the names in its
    sub-tables (`[cases.ranges]`, `[deck_motion.sinusoid]`)."""
    schemas = {s.path: s.schema for s in reference.sections()}
    for name in reference.KIND_SECTIONS[kind]:
        table = validate(raw.get(name, {}), schemas[name], source, name)
        for key, sub in table.items():
            if f"{name}.{key}" in schemas and isinstance(sub, dict):
                unknown = set(sub) - set(schemas[f"{name}.{key}"])
                assert not unknown, f"{source}: [{name}.{key}] has unknown keys {sorted(unknown)}"


@pytest.mark.parametrize("path", quoted_configs())
def test_quoted_config_exists_and_validates(path):
    file = ROOT / path
    assert file.is_file(), f"{path} is quoted in the docs but does not exist"
    raw = read_config(file)
    kind = experiment_kind(raw, path)
    simulation_from_config(raw, path, sections=reference.KIND_SECTIONS[kind])
    _check_sections(raw, path, kind)


def _toml_blocks():
    for page in PAGES:
        for block in re.findall(r"```toml\n(.*?)```", _text(page), flags=re.S):
            yield page.relative_to(ROOT), block


NAMED = {("gear",), ("compare", "gear"), ("design", "group")}
"""Tables whose sub-tables are named by the user (`[gear.nose]`, `[design.group.main]`)."""
FREE = {("design", "groups"), ("optimize", "allowable_lb")}
"""Tables of user names = values (`main = ["left_main", "right_main"]`)."""


def _section(path: tuple[str, ...]) -> str:
    """The reference's section of a TOML table path: `("gear", "nose")` -> `gear.NAME`."""
    if path[0] == "compare" and path[1:2] in (("aircraft",), ("gear",)):
        path = path[1:]  # the model's own tables, swapped in
    if path[:-1] in (("gear",), ("design", "group")):
        path = (*path[:-1], "NAME")
    return ".".join(path)


def _walk(table: dict, path: tuple[str, ...], schemas: dict, where: str):
    """Assert that every table and key of `table` (at `path`) is one the schemas have."""
    if path in FREE:
        return
    if path in NAMED:
        for name, sub in table.items():
            assert isinstance(sub, dict), f"{where}: [{'.'.join(path)}] {name} is not a table"
            _walk(sub, (*path, name), schemas, where)
        return
    top = {"kind", "name", "extends", "seed", "description"}
    if path:
        assert _section(path) in schemas, f"{where}: [{'.'.join(path)}] is not a config section"
    known = schemas[_section(path)] if path else top
    for key, value in table.items():
        sub = (*path, key)
        is_table = isinstance(value, dict) and (sub in NAMED or _section(sub) in schemas)
        assert key in known or is_table, (
            f"{where}: [{'.'.join(path) or 'top level'}] has no {key!r}"
        )
        if isinstance(value, dict):
            _walk(value, sub, schemas, where)


def test_toml_blocks_quote_known_sections_and_keys():
    schemas = {s.path: s.schema for s in reference.sections()}
    blocks = list(_toml_blocks())
    assert blocks, "no ```toml blocks found in README.md or docs/"
    for page, block in blocks:
        _walk(tomllib.loads(block), (), schemas, str(page))


_LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_relative_links_resolve_inside_the_repository(page):
    for target in _LINK.findall(_text(page)):
        if target.startswith(("http://", "https://", "mailto:", "#")):
            continue
        file = (page.parent / target.split("#")[0]).resolve()
        assert file.is_relative_to(ROOT), f"{page.name}: {target} leaves the repository"
        assert file.exists(), f"{page.name}: {target} does not exist"


FIGURES = ROOT / "docs" / "figures"


def _linked_figures() -> dict[str, str]:
    """Each file of docs/figures that a Markdown link or image of README.md or a docs page
    names: {file name: the first page that links it}."""
    linked = {}
    for page in PAGES:
        for target in _LINK.findall(_text(page)):
            file = (page.parent / target.split("#")[0]).resolve()
            if file.parent == FIGURES:
                linked.setdefault(file.name, str(page.relative_to(ROOT)))
    return linked


def test_every_figure_is_linked_and_every_linked_figure_exists():
    linked = _linked_figures()
    present = {f.name for f in FIGURES.iterdir() if not f.name.startswith(".")}
    assert sorted(present - set(linked)) == [], "docs/figures: files no page links"
    missing = {name: linked[name] for name in set(linked) - present}
    assert missing == {}, "figures linked that docs/figures does not hold"
    assert len(linked) >= 15  # the check finds the pages' figures (19 on 2026-12-20)


@pytest.mark.parametrize(
    "block, ok",
    [
        ("[gear.nose]\nstiffness_lb_ft = 1.0\n[cases.ranges]\nroll_deg = [0, 1]", True),
        ("[compare.gear.nose]\ndamping_lb_s_ft = 1.0\n[design.group.main]\ndamping = 'free'", True),
        ("[touchdown]\nsink_rate = 20.0", False),
        ("[decks]\nmodel = 'still'", False),
        ("[cases.ranges]\nsink = [1, 2]", False),
        ("[gear.nose.extra]\nx = 1", False),
    ],
)
def test_the_toml_check_tells_known_from_unknown(block, ok):
    schemas = {s.path: s.schema for s in reference.sections()}
    if ok:
        _walk(tomllib.loads(block), (), schemas, "block")
    else:
        with pytest.raises(AssertionError, match="block: "):
            _walk(tomllib.loads(block), (), schemas, "block")


def test_layout_names_every_module():
    text = _text(ROOT / "docs" / "layout.md")
    tables = {part.split("`")[1]: part for part in text.split("\n## ")[1:]}
    for package in ("landing_jax/", "landing_jax/io/", "landing_jax/experiments/", "optimize/"):
        assert package in tables, f"docs/layout.md has no section for {package}"
        for file in sorted((ROOT / package).glob("*.py")):
            row = f"| `{file.stem}` |"
            assert row in tables[package], f"docs/layout.md: {package} lists no {row}"


def test_readme_example_config_is_the_file_it_names():
    text = _text(ROOT / "README.md")
    name = re.search(r"## Worked example\s+`(experiments/[\w.-]+\.toml)`", text).group(1)
    block = re.search(r"```toml\n(.*?)```", text, flags=re.S).group(1)
    assert tomllib.loads(block) == read_config(ROOT / name), f"README's example is not {name}"

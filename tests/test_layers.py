"""The package's layers, read from the source with `ast` (every import, at module level or
inside a function): the numerical core (`landing_jax/_*.py`) knows nothing of the edge
(`landing_jax.io`), the experiments or `optimize`, nor of TOML; the edge knows nothing of the
experiments or `optimize`, except the command line's one composition point; code outside the
package uses only public names; and `import landing_jax` loads no plotting or TOML code."""

import ast
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "landing_jax"
# `__main__.py` is `python -m landing_jax`: the command line's entry, which belongs to the edge
CORE = sorted(p for p in PACKAGE.glob("_*.py") if p.name not in ("__init__.py", "__main__.py"))
EDGE = sorted((PACKAGE / "io").glob("*.py"))
OUTSIDE = sorted(
    p
    for d in ROOT.iterdir()
    if d.name not in ("landing_jax", "tests") and (d / "__init__.py").is_file()
    for p in d.rglob("*.py")
)
"""The packages beside `landing_jax` (`optimize`)."""

COMPOSITION = {PACKAGE / "io" / "cli.py": {"optimize", "landing_jax.experiments"}}
"""The `landing-jax` command line gathers every command's `register` (sweep, optimize, run):
the one edge module allowed to import the packages above it."""


def imported_modules(path: Path, root: Path = ROOT) -> set[str]:
    """Absolute names of the modules `path` imports (relative imports resolved), each with
    the names it takes from them (`from a import b` gives `a` and `a.b`)."""
    package = path.relative_to(root).parts[:-1]
    out = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package[: len(package) - node.level + 1]
                base = ".".join([*up, base] if base else up)
            out.add(base)
            out.update(f"{base}.{a.name}" for a in node.names)
    return out


def reaches(modules: set[str], target: str) -> list[str]:
    return sorted(m for m in modules if m == target or m.startswith(target + "."))


def test_the_sets_of_files_are_what_the_layers_name():
    names = {p.name for p in CORE}
    assert {"_simulate.py", "_dynamics.py", "_settings.py", "_aircraft.py"} <= names
    assert {"config.py", "schema.py", "cli.py", "plots.py"} <= {p.name for p in EDGE}
    assert ROOT / "optimize" / "cli.py" in OUTSIDE


@pytest.mark.parametrize("path", CORE, ids=lambda p: p.name)
def test_the_core_imports_no_edge_experiment_optimizer_or_toml(path):
    modules = imported_modules(path)
    for target in ("landing_jax.io", "landing_jax.experiments", "optimize", "tomllib"):
        assert reaches(modules, target) == [], f"{path.name} imports {target}"


@pytest.mark.parametrize("path", EDGE, ids=lambda p: p.name)
def test_the_edge_imports_no_experiment_or_optimizer(path):
    modules = imported_modules(path)
    for target in ("landing_jax.experiments", "optimize"):
        if target not in COMPOSITION.get(path, ()):
            assert reaches(modules, target) == [], f"io/{path.name} imports {target}"


@pytest.mark.parametrize("path", OUTSIDE, ids=lambda p: str(p.relative_to(ROOT)))
def test_code_outside_the_package_uses_only_public_names(path):
    private = [
        m
        for m in imported_modules(path)
        if m.startswith("landing_jax")
        and any(w.startswith("_") and not w.startswith("__") for w in m.split("."))
    ]
    assert private == [], f"{path.relative_to(ROOT)} imports private {private}"


def test_the_rule_reader_sees_private_and_relative_imports(tmp_path):
    """The parser above, on a file that breaks every rule: it must see each break."""
    pkg = tmp_path / "landing_jax"
    pkg.mkdir()
    f = pkg / "_bad.py"
    f.write_text(
        "from .io.config import read_config\n"
        "def g():\n    import tomllib\n    from landing_jax._oleo import _helper\n"
    )
    m = imported_modules(f, tmp_path)
    assert reaches(m, "landing_jax.io") == [
        "landing_jax.io.config",
        "landing_jax.io.config.read_config",
    ]
    assert reaches(m, "tomllib") == ["tomllib"]
    assert "landing_jax._oleo._helper" in m


def test_import_landing_jax_loads_no_plotting_or_toml():
    code = (
        "import json, sys; import landing_jax; "
        "print(json.dumps(sorted(m for m in sys.modules if m.split('.')[0] in "
        "('matplotlib', 'tomllib', 'optimize') or m.startswith(('landing_jax.experiments', "
        "'landing_jax.io.config', 'landing_jax.io.plots')))))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT
    )
    assert json.loads(out.stdout.strip().splitlines()[-1]) == []

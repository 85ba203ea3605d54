"""`simulate`'s compiled program saved whole, so a second identical `landing-jax simulate`
neither traces nor lowers it.

JAX's persistent compilation cache (`cache`) stores XLA executables, but it is looked up only
after the program has been traced and lowered: for one landing that is about 1 s on this
machine's 2 cores, ten times the solve itself. Here the executable is stored
(`jax.experimental.serialize_executable`) under a key made of everything its trace depends on,
and read back directly, skipping the trace, the lowering and the cache lookup:

- the inputs' structure (the aircraft's, touchdown's and deck's classes and static fields, as
  `jax.tree.structure` prints them) and every array's shape and dtype;
- the solver settings (static: their `repr`);
- the source of every `landing_jax` module, and the jax, jaxlib, equinox and diffrax versions;
- the float width (`jax_enable_x64`), `XLA_FLAGS`, the backend, its device count and this
  CPU's model and instruction-set flags (an executable is compiled for the machine it runs on).

A stored program is the same computation as `simulate`'s, compiled once more from an outer
`jax.jit`: its results are bitwise those of `simulate` (`tests/test_saved_programs.py`).
Nothing here is a reason to fail: a program that cannot be stored, read or run is traced and
compiled as usual. The files live in `programs/` inside the compilation cache's folder (on
when it is on, off when it is off), one file of about 2 MB per distinct key, the oldest
removed beyond `MAX_PROGRAMS`. Like JAX's cache they hold executables: they are trusted as the
cache folder is.
"""

from __future__ import annotations

import hashlib
import io
import os
import pickle
import platform
from functools import lru_cache
from pathlib import Path
from typing import Any, NamedTuple

FORMAT = 1
"""Bumped when what a stored file holds changes."""

MAX_PROGRAMS = 64
"""Stored programs kept; the least recently written beyond this are removed."""

_PACKAGE = Path(__file__).resolve().parents[1]


@lru_cache(maxsize=1)
def _source_digest() -> str:
    """sha256 of every `landing_jax/**/*.py` (names and contents): any edit is a new key."""
    h = hashlib.sha256()
    for path in sorted(_PACKAGE.rglob("*.py")):
        h.update(str(path.relative_to(_PACKAGE)).encode())
        h.update(path.read_bytes())
    return h.hexdigest()


@lru_cache(maxsize=1)
def _machine() -> str:
    """This CPU's model name and instruction-set flags (Linux), else what `platform` knows."""
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        text = ""
    lines = [ln for ln in text.splitlines() if ln.startswith(("model name", "flags", "Features"))]
    return "\n".join(sorted(set(lines))) or f"{platform.machine()} {platform.processor()}"


def program_key(inputs, settings) -> str:
    """The stored program's name for `simulate(*inputs, settings)` (see the module's list)."""
    from importlib.metadata import version

    import equinox as eqx
    import jax

    leaves = jax.tree.leaves(inputs)
    parts = [
        f"format {FORMAT}",
        str(jax.tree.structure(inputs)),
        repr([(tuple(x.shape), str(x.dtype)) if eqx.is_array(x) else repr(x) for x in leaves]),
        repr(settings),
        _source_digest(),
        " ".join(f"{lib} {version(lib)}" for lib in ("jax", "jaxlib", "equinox", "diffrax")),
        f"x64 {jax.config.jax_enable_x64} XLA_FLAGS {os.environ.get('XLA_FLAGS', '')}",
        f"{jax.default_backend()} {jax.device_count()}",
        _machine(),
    ]
    return hashlib.sha256("\n".join(parts).encode()).hexdigest()[:32]


def _missing():
    """equinox's `MISSING` sentinel, which module tree definitions hold and compare by
    identity: a pickled copy must come back as the same object."""
    from equinox._module._flatten import MISSING

    return MISSING


class _Pickler(pickle.Pickler):
    def reducer_override(self, obj):
        if obj is _missing():
            return (_missing, ())
        return NotImplemented


def _dumps(obj) -> bytes:
    buf = io.BytesIO()
    _Pickler(buf, protocol=pickle.HIGHEST_PROTOCOL).dump(obj)
    return buf.getvalue()


class Landed(NamedTuple):
    """What `landing-jax simulate` writes, computed in one program: the `Trajectory`, its
    `StrutEnergy`, the deck's displacement under each gear on the output grid (n, G; ft, down
    +) and its vertical velocity at the touchdown spot at t = 0 (ft/s, down +)."""

    trajectory: Any
    energy: Any
    deck_ft: Any
    deck_velocity_ft_s: Any


def _flat_landing(inputs, settings, name: str):
    """The landing's program (`Landed`) as a function `name` of the inputs' array leaves."""
    import equinox as eqx
    import jax

    dynamic, static = eqx.partition(inputs, eqx.is_array)
    treedef = jax.tree.structure(dynamic)

    def run(*arrays):  # the solver is imported when the program is traced, not to read it back
        from .._energy import strut_energy
        from .._simulate import _trajectory
        from .outputs import deck_under_gears_ft, deck_velocity_at_spot

        aircraft, touchdown, deck = eqx.combine(jax.tree.unflatten(treedef, arrays), static)
        traj = _trajectory(aircraft, touchdown, deck, settings)
        return Landed(
            trajectory=traj,
            energy=strut_energy(traj),
            deck_ft=deck_under_gears_ft(deck, aircraft, traj.time_s),
            deck_velocity_ft_s=deck_velocity_at_spot(deck),
        )

    run.__name__ = run.__qualname__ = name
    return run, jax.tree.leaves(dynamic)


def _bitwise_equal(a, b) -> bool:
    import jax
    import numpy as np

    la, lb = jax.tree.leaves(a), jax.tree.leaves(b)
    return jax.tree.structure(a) == jax.tree.structure(b) and all(
        np.asarray(x).dtype == np.asarray(y).dtype
        and np.asarray(x).tobytes() == np.asarray(y).tobytes()
        for x, y in zip(la, lb)
    )


def _run_stored(data: bytes, arrays):
    """Run the stored program `data` on `arrays` (on the first device), to completion: an
    executable that cannot run fails here, not later when its outputs are read."""
    import jax
    from jax.experimental.serialize_executable import deserialize_and_load

    fmt, payload, in_tree, out_tree, out_text = pickle.loads(data)
    if fmt != FORMAT or str(out_tree) != out_text:
        raise ValueError(f"not a stored program of format {FORMAT}")
    compiled = deserialize_and_load(payload, in_tree, out_tree, execution_devices=jax.devices()[:1])
    return jax.block_until_ready(compiled(*arrays))


def _store(path: Path, compiled, arrays, out) -> bool:
    """Store `compiled` at `path` if it reads back and reproduces `out` bit for bit (an
    executable that XLA read from the compilation cache may not: it can serialize without
    the code of its fusions); return whether it was stored."""
    from jax.experimental.serialize_executable import serialize

    payload, in_tree, out_tree = serialize(compiled)
    data = _dumps((FORMAT, payload, in_tree, out_tree, str(out_tree)))
    if not _bitwise_equal(_run_stored(data, arrays), out):
        return False
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(f".tmp{os.getpid()}")
    tmp.write_bytes(data)
    os.replace(tmp, path)
    stored = sorted(path.parent.glob("simulate-*.bin"), key=lambda p: p.stat().st_mtime)
    for old in stored[:-MAX_PROGRAMS]:
        old.unlink(missing_ok=True)
    return True


def _compile_fresh(run, arrays):
    """`jax.jit(run)` compiled for `arrays`, neither read from nor written to JAX's
    compilation cache: `run`'s name is its key (no earlier program of that name was written
    there) and, while it compiles, the cache's minimum compile time is out of reach."""
    import jax

    before = jax.config.jax_persistent_cache_min_compile_time_secs
    jax.config.update("jax_persistent_cache_min_compile_time_secs", float("inf"))
    try:
        return jax.jit(run).lower(*arrays).compile()
    finally:
        jax.config.update("jax_persistent_cache_min_compile_time_secs", before)


def programs_dir() -> Path | None:
    """`programs/` in the folder of the persistent compilation cache JAX was given
    (`cache.enable_compilation_cache`), or None when that cache is off."""
    import jax

    cache_dir = jax.config.jax_compilation_cache_dir
    return Path(cache_dir) / "programs" if cache_dir else None


def landing_saved(aircraft, touchdown, deck, settings) -> Landed:
    """`simulate(aircraft, touchdown, deck, settings)` and what is written of it (`Landed`),
    raising on a failed solve as `simulate` does, compiled as one program: read from
    `programs_dir()` when stored there, else compiled (and stored when the compilation cache is
    on). Both ways run the same program, so the cache changes no number.

    The program is compiled afresh, never read from JAX's compilation cache: an executable
    XLA read back from that cache serializes without the code of some of its fusions (jaxlib
    0.10.2 on CPU: 1.80 MB instead of 2.15 MB, and "Function wrapped_broadcast.7 not found"
    when run), so `_compile_fresh` keeps these programs out of it."""

    from .. import _status
    from .._results import Trajectory
    from .._solve_inputs import solve_inputs

    inputs = solve_inputs(aircraft, touchdown, deck)
    key = program_key(inputs, settings)
    run, arrays = _flat_landing(inputs, settings, f"landing_{key[:16]}")
    folder = programs_dir()
    path = None if folder is None else folder / f"simulate-{key}.bin"
    out = None
    if path is not None and path.is_file():
        try:
            out = _run_stored(path.read_bytes(), arrays)
        except Exception:  # unreadable, stale or foreign: removed, then compiled as usual
            path.unlink(missing_ok=True)
            out = None
    if not (isinstance(out, Landed) and isinstance(out.trajectory, Trajectory)):
        compiled = _compile_fresh(run, arrays)
        out = compiled(*arrays)
        if path is not None:
            try:
                _store(path, compiled, arrays, out)
            except Exception:  # a read-only or full disk, an unpicklable field: not stored
                pass
    _status.raise_if_failed(out, out.trajectory.loads.status)
    return out

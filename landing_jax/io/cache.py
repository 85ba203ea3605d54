"""JAX's persistent compilation cache, on by default for the command line, runner and tests.

A compiled landing (XLA executable) is stored on disk keyed by its program, shapes, flags and
the jax/jaxlib versions, so a second process that builds the same program loads it instead of
compiling it again (seconds saved per distinct shape). Results are those of the same executable:
the cache changes no number.

Where: `$LANDING_JAX_CACHE_DIR` if set, else `$XDG_CACHE_HOME/landing_jax/jax`, else
`~/.cache/landing_jax/jax`. `LANDING_JAX_CACHE_DIR=off` (or an empty value) disables it.
The library itself never turns it on: importing `landing_jax` changes no JAX setting.
"""

from __future__ import annotations

import os
from pathlib import Path

CACHE_ENV = "LANDING_JAX_CACHE_DIR"
MIN_COMPILE_TIME_S = 0.0
"""Every program is stored, the small ones too: a command's many sub-second programs (case
generation, unit conversions) add up to seconds, and reading one back takes milliseconds."""


def default_cache_dir() -> Path | None:
    """The cache folder the environment asks for, or None when it is switched off."""
    if CACHE_ENV in os.environ:
        value = os.environ[CACHE_ENV].strip()
        return None if value.lower() in ("", "off", "0", "none", "false") else Path(value)
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "landing_jax" / "jax"


def enable_compilation_cache(path: str | Path | None = None) -> Path | None:
    """Turn on JAX's persistent compilation cache in `path` (default: `default_cache_dir()`).

    Returns the folder used, or None when the cache is off or its folder cannot be made (the
    run then compiles as usual: the cache is an optimisation, never a reason to fail).
    """
    import jax

    folder = Path(path) if path is not None else default_cache_dir()
    if folder is None:
        return None
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None
    if not os.access(folder, os.W_OK):
        return None
    jax.config.update("jax_compilation_cache_dir", str(folder))
    jax.config.update("jax_persistent_cache_min_compile_time_secs", MIN_COMPILE_TIME_S)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
    return folder

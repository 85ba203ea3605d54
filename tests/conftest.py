import jax
import pytest

from landing_jax.io.cache import enable_compilation_cache

jax.config.update("jax_enable_x64", True)
# Strict dtype promotion: mixing dtypes of different kinds or widths (int with float arrays, a
# complex scalar with a real array, float32 with float64) is an error at trace time, so every
# such mix in the library and the tests is an explicit cast (a Python float or int next to an
# array of its kind or wider, e.g. 2.0 * float64 or 2 * float64, needs none).
jax.config.update("jax_numpy_dtype_promotion", "strict")
# The command line's persistent compilation cache (landing_jax/io/cache.py): pytest-xdist's workers
# share what either compiled, and a second run loads it. LANDING_JAX_CACHE_DIR moves it (an empty
# folder gives a cold run) or, set to "off", disables it.
enable_compilation_cache()


@pytest.fixture(scope="session")
def kolar():
    import landing_jax as lj

    return lj.kolar2003()


def pytest_configure(config):
    """`LANDING_JAX_COMPILE_PROFILE=FILE`: record each test's tracing/lowering/compile seconds."""
    import os

    path = os.environ.get("LANDING_JAX_COMPILE_PROFILE")
    if path:
        from compile_profile import CompileProfile

        config.pluginmanager.register(CompileProfile(path), "landing_jax_compile_profile")

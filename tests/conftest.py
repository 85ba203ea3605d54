import jax
import pytest

from landing_jax.io.cache import enable_compilation_cache

jax.config.update("jax_enable_x64", True)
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

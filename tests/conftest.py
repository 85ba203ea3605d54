import jax
import pytest

jax.config.update("jax_enable_x64", True)


@pytest.fixture(scope="session")
def kolar():
    import landing_jax as lj

    return lj.kolar2003()

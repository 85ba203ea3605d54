"""`python -m landing_jax ...`: the `landing-jax` command line."""

from .io.cli import entry

if __name__ == "__main__":
    entry()

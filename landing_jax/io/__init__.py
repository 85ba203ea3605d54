"""The edge of landing_jax: the only code that knows files and formats.

Config schema and validation (`schema`, `config`, `cases_config`, `deck_config`), run folders
(`runs`), CSV/JSON (`files`, `outputs`), figures (`plots`, `plots_batch`), the compilation cache
(`cache`) and the `landing-jax` command line (`cli`, `cli_batch`). It builds the core's pytrees
from configs and writes their results; the core (`landing_jax._*`) never imports it.
"""

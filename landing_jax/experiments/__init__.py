"""The experiment runner (`runner`, behind `landing-jax run`) and the experiment kinds
(`reproduce`, `deck_motion`, `drop_test`, `benchmark`); their configs are the TOML files in the
repository's `experiments/` folder."""

"""The models, each a strategy over the same step (pseudo-code 1): `paper` (the paper as
published) and `physical` (conservative, heat release as input, bounded flame temperature,
ghost air). Each module provides `advance_steps` with the same signature."""

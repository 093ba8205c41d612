"""Model-based controllers in plain numpy (no gymnasium, SB3 or exo_gym imports)."""

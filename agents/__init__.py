"""RL on top of exo_gym: the residual layer and SB3 training/evaluation helpers."""

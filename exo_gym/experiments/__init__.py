"""Experiments on the envs: metrics, tables and plots, the baseline evaluation and the paper's reproduction.

The env modules of ``exo_gym`` never import this subpackage; it imports nothing of ``agents`` (a trained agent
comes in as a policy object with ``predict``). Heavy imports (matplotlib, rich, tqdm) stay inside functions.
"""

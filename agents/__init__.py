"""RL on top of exo_gym: the residual layer and SB3 training/evaluation helpers.

``agents.load_agent(run_dir)`` gives a trained agent (``agents.loading.LoadedAgent``, SB3-style ``predict``);
imported on first use, so ``import agents`` stays light.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from agents.loading import LoadedAgent, load_agent

__all__ = ["LoadedAgent", "load_agent"]


def __getattr__(name: str) -> Any:
    if name in __all__:
        from agents import loading

        return getattr(loading, name)
    raise AttributeError(f"module 'agents' has no attribute {name!r}")

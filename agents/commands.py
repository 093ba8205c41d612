"""Entry points of the user-facing commands that need trained agents (thin scripts call these).

``evaluate_baseline``: the baseline evaluation of ``exo_gym.experiments.evaluation`` with ``--agent RUN_DIR``
rows. The path runs one way: the script parses, ``agents`` loads each policy, the experiments evaluate.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

from agents.loading import load_agent


def evaluate_baseline(argv: Sequence[str] | None = None) -> dict[str, Any]:
    """``scripts/evaluate_baseline.py`` / ``exo-gym-evaluate``."""
    from exo_gym.experiments.evaluation import build_parser, run

    parser = build_parser()
    args = parser.parse_args(argv)
    agents = {}
    for run_dir in args.agent:
        try:
            agents[f"agent:{os.path.basename(os.path.normpath(run_dir))}"] = load_agent(run_dir)
        except ValueError as exc:
            parser.error(f"--agent {run_dir}: {exc}")
    return run(args, agents)

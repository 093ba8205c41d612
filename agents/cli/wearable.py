"""``exo-gym wearable``: the wearer's benchmark, 2: Pareto fronts, wearable points, held-out episodes with intervals.

Its parser; the experiment is ``exo_gym.experiments.wearable``.
"""

from __future__ import annotations

import argparse
from typing import Any

from agents.cli import options
from exo_gym.experiments import delay_margin as dm

DESCRIPTION = (
    "The wearer's benchmark, part 2: from the fronts reports (exo-gym fronts), each family's Pareto "
    "front and wearable point (the best tracking within the paper's gains' interaction force, saturation and "
    "stability constraints met), every sampler seed's point on the held-out episodes, IQM with 95 % intervals "
    "over seeds and episodes, each point's delay margin on an env with drives, and the plots."
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``exo-gym wearable``."""
    p.add_argument("--fronts", required=True, help="folder of the fronts reports (FAMILY.json)")
    options.episodes(p, 30, "held-out episodes per row (seeds seed, seed+1, …)")
    options.seed(p, "first held-out seed", default=0)
    options.duration(p, 10.0, "episode duration (simulated s)")
    p.add_argument("--force-budget", type=float, default=None, help="N (None: the paper's gains' tuning force)")
    p.add_argument(
        "--no-eval", action="store_true", help="only the fronts and points: no held-out episodes, no delay margins"
    )
    p.add_argument(
        "--no-delay-margin",
        action="store_true",
        help="skip the delay margins (on an env with drives, ExoArm-v2: every point's and default's, "
        "exo_gym.experiments.delay_margin)",
    )
    p.add_argument("--max-delay", type=int, default=dm.MAX_DELAY, help="the largest delay a margin tries (periods)")
    p.add_argument(
        "--margin-episodes",
        type=int,
        default=dm.POINT_EPISODES,
        help="a margin's episodes per delay (more than exo-gym delay-margin's default: a tuned point may limit-cycle "
        "in some episodes only, and the exported point is the best one without a limit cycle at the nominal delay)",
    )
    p.add_argument("--margin-duration", type=float, default=dm.POINT_DURATION_S, help="a margin's episode duration (s)")
    options.out(p, "wearable", "results.json, pareto.png, best_so_far.png")
    options.no_progress(p, "no progress bars")


def run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> Any:
    """``exo_gym.experiments.wearable.from_args``."""
    from exo_gym.experiments.wearable import from_args

    return from_args(args, parser)

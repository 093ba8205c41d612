"""``exo-gym delay-margin``: the largest loop delay each controller at its gains survives on ExoArm-v2 without
a limit cycle.

Its parser; the experiment is ``exo_gym.experiments.delay_margin``.
"""

from __future__ import annotations

import argparse
import json
from typing import Any

from agents.cli import options
from exo_gym.experiments import delay_margin

DESCRIPTION = delay_margin.__doc__.split("\n\n")[0]


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``exo-gym delay-margin``."""
    p.add_argument("--controller", default="vdc-nal", help="a controller of exo_gym.control.CONTROLLER_NAMES")
    p.add_argument("--controller-kwargs", type=json.loads, default=None, help="its gains as JSON")
    p.add_argument("--max-delay", type=int, default=8, help="the largest delay tried (periods; default 8)")
    options.episodes(p, 2, "episodes per delay (default 2)")
    options.duration(p, 5.0, "episode duration (s; default 5)")
    p.add_argument(
        "--points",
        nargs="*",
        default=None,
        help="wearable points' files (points/*.json of exo-gym wearable): every family's margin into --out "
        "(None: one controller, printed)",
    )
    p.add_argument(
        "--fresh",
        action="store_true",
        help="with --points: measure every row again (without it, the rows already in --out are kept: a run that "
        "stopped resumes)",
    )
    p.add_argument(
        "--out",
        default="results/delay_margin_v2/results.json",
        help="with --points: the results file (default: results/delay_margin_v2/results.json)",
    )


def run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> Any:
    """``exo_gym.experiments.delay_margin.from_args``."""
    from exo_gym.experiments.delay_margin import from_args

    return from_args(args, parser)

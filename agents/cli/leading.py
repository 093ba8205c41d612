"""``exo-gym leading``: every controller of ``controllers.leading`` on the wearer-leads tasks (transparency,
assistance), on the same held-out episodes, each metric against the free arm with intervals.

Its parser; the experiment is ``exo_gym.experiments.leading``.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from agents.cli import options
from controllers.leading import LEADING_CONTROLLERS
from exo_gym.experiments.leading import LEADING_ENVS, TASKS

DESCRIPTION = (
    "The wearer leads (issue 29): every leading controller (zero torque, gravity+friction compensation, gravity "
    "assistance at the task's level, handle admittance, joint admittance, admittance+VDC) on the transparency and "
    "assistance tasks, the same held-out episodes for every row; hand and joint deviation from the free arm, effort "
    "ratio, movement time, force above the misalignment floor, the return and each reward term as IQM [95 % "
    "bootstrap interval]. Writes OUT/results.json (after every seed; --resume continues a killed run)."
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``exo-gym leading``."""
    p.add_argument(
        "--env",
        choices=LEADING_ENVS,
        default="ExoArm-v2",
        help="the exo: ExoArm-v2 as built (drives, encoders; ExoArm{Task}-v2), ExoArm-v1 the ideal exo (-v1 ids)",
    )
    p.add_argument(
        "--task",
        nargs="+",
        choices=TASKS,
        default=list(TASKS),
        metavar="TASK",
        help="tasks, of transparency, assistance (default: both)",
    )
    p.add_argument(
        "--controllers",
        nargs="+",
        default=list(LEADING_CONTROLLERS),
        choices=LEADING_CONTROLLERS,
        metavar="NAME",
        help=f"rows, of {', '.join(LEADING_CONTROLLERS)} (default: all)",
    )
    options.episodes(p, 30, "held-out episodes per row (seeds seed, seed+1, …; the same for every row)")
    options.seed(p, "first seed", default=0)
    options.duration(p, 10.0, "episode duration (simulated s)")
    p.add_argument(
        "--assistance-level",
        type=float,
        default=0.5,
        help="the tasks' assistance level a in [0, 1] (the share of the free arm's effort the exo should carry) and "
        "the gravity-assistance row's fraction",
    )
    p.add_argument(
        "--condition", choices=("healthy", "weak", "spastic"), default="healthy", help="the person's condition"
    )
    options.out(p, "leading", "results.json")
    again = p.add_mutually_exclusive_group()
    again.add_argument(
        "--resume",
        action="store_true",
        help="continue OUT/results.json of a run with the same duration, first seed, level and condition: its saved "
        "episodes are kept, the missing ones run",
    )
    again.add_argument("--force", action="store_true", help="replace an OUT/results.json that exists")
    options.json_flag(p, "also print results.json to stdout")
    options.no_progress(p, "no progress bar")


def run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> dict[str, Any]:
    """The arguments checked (``--episodes``, ``--duration``, ``--out`` writable and, without ``--resume`` or
    ``--force``, holding no results.json; ``--assistance-level`` in [0, 1]) before any episode, then
    ``exo_gym.experiments.leading.run``."""
    from exo_gym.experiments.leading import resume_from, settings_of
    from exo_gym.experiments.leading import run as evaluate

    options.check_evaluating(parser, args, "leading")
    if not 0.0 <= args.assistance_level <= 1.0:
        parser.error(f"--assistance-level must be in [0, 1], got {args.assistance_level}")
    saved = Path(args.out) / "results.json"
    if saved.exists() and not (args.resume or args.force):
        parser.error(f"--out {args.out} holds a results.json: --resume to continue it, --force to replace it")
    try:
        settings = settings_of(args)
        if args.resume and saved.is_file():
            resume_from(saved, settings)
    except ValueError as exc:
        parser.error(str(exc))
    return evaluate(args)

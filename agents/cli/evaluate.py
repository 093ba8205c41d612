"""``exo-gym evaluate``: the main job: the classical controllers (and saved agents, --agent) on the held-out episodes.

Its parser; the experiment is ``exo_gym.experiments.evaluation``.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from agents.cli import options
from exo_gym.control import CONTROLLER_NAMES
from exo_gym.experiments.rollout import ENV_IDS

DESCRIPTION = (
    "Evaluate the classical controllers on ExoArm-v1 (the strapped wearer; --env ExoArm-v0: the "
    "paper's payload wearer, Sec. V): "
    "a table, OUT/results.json and PNG plots."
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``exo-gym evaluate``."""
    options.episodes(p, 6, "episodes per controller (held-out seeds seed, seed+1, …)")
    options.seed(p, "first seed", default=0)
    p.add_argument(
        "--env",
        choices=ENV_IDS,
        default="ExoArm-v1",
        help="ExoArm-v1: the strapped wearer (cuff and handle forces, the person's torque); ExoArm-v0: the payload "
        "wearer of the paper's setting; ExoArm-v2: v1 on the exo as it is built (drives, encoders; the Python path)",
    )
    p.add_argument(
        "--human", choices=("intent", "passive", "none"), default="intent", help="wearer model (v0; v1: intent)"
    )
    p.add_argument(
        "--intent",
        default=None,
        metavar="NAME",
        help="the person's intent (v0: follow, lead, reach, random; v1 also relaxed, spastic; default: the env's)",
    )
    p.add_argument(
        "--controllers",
        nargs="+",
        default=list(CONTROLLER_NAMES),
        choices=CONTROLLER_NAMES,
        metavar="NAME",
        help=f"controllers to evaluate, of {', '.join(CONTROLLER_NAMES)} (default: all)",
    )
    options.duration(p, 10.0, "episode duration (simulated s)")
    p.add_argument(
        "--xml-file",
        default=None,
        metavar="PATH",
        help="another arm's MJCF (any serial hinge chain with torque motors and a 'handle' site; default: the bundled "
        "7-DoF exo)",
    )
    p.add_argument(
        "--backend",
        choices=("auto", "fast", "reference"),
        default="auto",
        help="VDC backend: the numba kernel where it implements the law (auto), always numba, or numpy",
    )
    options.out(p, "baseline", "results.json, PNGs")
    options.json_flag(p, "also print results.json to stdout")
    p.add_argument(
        "--wide",
        action="store_true",
        help="print every column of the table, however wide (default: the main columns within 120 characters; "
        "results.json holds them all)",
    )
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    margin = p.add_mutually_exclusive_group()
    margin.add_argument(
        "--delay-margin",
        action="store_true",
        help="each controller's delay margin on an env without drives too (measured on ExoArm-v2; on ExoArm-v2 "
        "it is on by default: exo_gym.experiments.delay_margin, 2 episodes of 5 s per delay, 0…8 periods)",
    )
    margin.add_argument(
        "--no-delay-margin", action="store_true", help="no delay-margin column on ExoArm-v2 (the env with drives)"
    )
    p.add_argument(
        "--plot-controllers",
        nargs="+",
        default=None,
        metavar="NAME",
        help="controllers/agent rows in the per-controller plots (default: all evaluated)",
    )
    p.add_argument(
        "--video",
        metavar="DIR",
        default=None,
        help="also record the first episode of each controller and agent as an MP4 in DIR (headless, EGL)",
    )
    options.no_progress(p, "no progress bar")
    p.add_argument(
        "--agent",
        nargs="*",
        default=[],
        metavar="RUN_DIR",
        help="also evaluate saved SB3 agents (directories written by scripts/train_residual.py) on the same seeds",
    )
    p.add_argument(
        "--trust",
        action="store_true",
        help="load the --agent runs even if their model or normaliser files changed after training "
        "(those are pickles: pass it only for runs you trust)",
    )


def run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> dict[str, Any]:
    """Every argument checked (``--episodes``, ``--duration``, ``--out`` writable, ``--xml-file`` loadable, each
    ``--agent`` loadable: the rl extra) before the evaluation starts, then ``exo_gym.experiments.evaluation.run``."""
    import os

    from agents.cli.options import check_evaluating, load_agents
    from exo_gym.experiments.commandline import check_build
    from exo_gym.experiments.evaluation import run as evaluate

    check_evaluating(parser, args, "baseline")
    if args.delay_margin and args.xml_file is not None:
        parser.error("--delay-margin measures the bundled arm on ExoArm-v2: not with --xml-file")
    options.check_video_dir(parser, args.video)
    if args.xml_file is not None:
        from exo_gym.experiments.rollout import make_env
        from exo_gym.model import resolve_xml

        try:
            args.xml_file = resolve_xml(args.xml_file)
        except ValueError as exc:
            parser.error(f"--xml-file: {exc}")
        for name in args.controllers:  # the arm as each controller's env reads it, before any episode
            build = lambda n=name: make_env(n, env_id=args.env, xml_file=args.xml_file, episode_duration=0.1)[0]
            if (why := check_build(build, f"--xml-file {args.xml_file}: {name} on {args.env}")) is not None:
                parser.error(why)
    labels = [f"agent:{os.path.basename(os.path.normpath(run_dir))}" for run_dir in args.agent]
    for k, label in enumerate(labels):
        if label in labels[:k]:
            parser.error(f"--agent {args.agent[k]}: another --agent has the same directory name ({label})")
    agents = load_agents(parser, "exo-gym evaluate --agent", args.agent, labels, args.trust)
    return evaluate(args, agents)


def console_main(argv: list[str] | None = None) -> int:
    """The ``exo-gym-evaluate`` console script: ``exo-gym evaluate`` with exit status 0 on success."""
    from agents.cli import run_command

    return run_command("evaluate", sys.argv[1:] if argv is None else argv, prog="exo-gym-evaluate")

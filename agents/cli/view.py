"""``exo-gym view``: MuJoCo's viewer on a controller or a saved agent, or a headless MP4.

Its parser; the experiment is ``exo_gym.experiments.view``.
"""

from __future__ import annotations

import argparse

from agents.cli import options
from exo_gym.control import CONTROLLER_NAMES
from exo_gym.experiments.view import KEY_HELP
from exo_gym.human import HUMAN_MODES, INTENT_KINDS

DESCRIPTION = (
    "Watch a controller or a trained agent on ExoArm in MuJoCo's viewer (real time), or record an "
    "MP4 headless with --video. The scene shows the target pose (green ghost with frame axes), the person's "
    "force at the handle (yellow arrow, 1 cm per N) and the person's intended position (magenta dot)."
)

EPILOG = KEY_HELP


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``exo-gym view``."""
    p.add_argument(
        "--controller",
        choices=CONTROLLER_NAMES,
        default="vdc-nal",
        help="classical controller (ExoArmResidual-v1 with a zero residual; v0 with --env ExoArm-v0); ignored "
        "with --agent",
    )
    p.add_argument(
        "--agent", metavar="RUN_DIR", default=None, help="a saved agent (a training run directory, exo-gym train)"
    )
    p.add_argument(
        "--trust",
        action="store_true",
        help="load the --agent runs even if their model or normaliser files changed after training "
        "(those are pickles: pass it only for runs you trust)",
    )
    options.seed(p, "episode seed (the baseline evaluation's are 0, 1, …)", default=0)
    p.add_argument(
        "--env",
        choices=("ExoArm-v1", "ExoArm-v0", "ExoArm-v2"),
        default="ExoArm-v1",
        help="v1: the strapped wearer; v2: on the exo's drives and encoders",
    )
    p.add_argument("--human", choices=HUMAN_MODES, default="intent", help="wearer model (v0; v1: intent)")
    p.add_argument(
        "--intent",
        choices=("random", *INTENT_KINDS),
        default=None,
        help="the person's intent (human_options={'intent': …}; default: the env's, follow)",
    )
    options.duration(p, 10.0, "episode duration (simulated s)")
    p.add_argument("--speed", type=float, default=1.0, help="viewer speed as a multiple of real time (> 0)")
    p.add_argument(
        "--video",
        metavar="DIR",
        default=None,
        help="no window: record the episode headless to DIR/<controller|agent>_seed<seed>.mp4",
    )
    p.add_argument("--width", type=int, default=640, help="video width (px)")
    p.add_argument("--height", type=int, default=480, help="video height (px)")
    p.add_argument("--max-steps", type=int, default=None, help="stop the video after this many agent steps")


def run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """``exo_gym.experiments.view.from_args`` with the ``--agent`` run loaded (the rl extra)."""
    from agents.cli.options import load_agents
    from exo_gym.experiments.view import from_args

    agent = None
    if args.agent is not None:
        agent = load_agents(parser, "exo-gym view --agent", [args.agent], ["agent"], args.trust)["agent"]
    return from_args(args, parser, agent=agent)

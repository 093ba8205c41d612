"""``exo-gym headline``: residual RL vs VDC-NAL alone vs RL from scratch, the same budget.

Its parser; the experiment is ``agents.headline``.
"""

from __future__ import annotations

import argparse

from agents.algorithms import ALGOS
from agents.cli import options
from agents.config import DEFAULT_BASE
from agents.convergence import add_flat_options
from controllers.registry import CONTROLLER_NAMES

DESCRIPTION = """\
The headline residual-RL experiment: a residual agent on VDC-NAL (ExoArmResidual-v1; v0 with --env ExoArm-v0)
vs VDC-NAL alone vs the same algorithm from scratch (ExoArm-v1), with the same training budget and seed, evaluated
on the baseline evaluation's held-out episodes and human. Writes OUT/results.json and OUT/learning_curves.png,
trains in OUT/runs/ and prints the table.

example: exo-gym headline --timesteps 30000      (or python scripts/headline_residual.py; writes runs/headline_NNN)
         exo-gym headline --seeds 0 1 2 3 4 --base-gains results/tuning/vdc-nal.json   # on the tuned gains
"""


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``exo-gym headline``."""
    p.add_argument("--algo", default="sac", choices=tuple(ALGOS), help="RL algorithm of both agents")
    p.add_argument(
        "--env",
        choices=("ExoArm-v1", "ExoArm-v0", "ExoArm-v2"),
        default="ExoArm-v1",
        help="the wearer and exo the agents train on and every row runs on (v1 strapped in, v2 the same on the exo's "
        "drives and encoders, v0 the paper's payload wearer)",
    )
    p.add_argument(
        "--base",
        choices=CONTROLLER_NAMES,
        default=None,
        metavar="CONTROLLER",
        help=f"the controller under the residual agents, one of {', '.join(CONTROLLER_NAMES)} (None: the "
        f"controller of --base-gains, else {DEFAULT_BASE})",
    )
    p.add_argument(
        "--base-gains",
        default=None,
        metavar="FILE",
        help="the base's gains from a tuning report (JSON: its wearable_point, or an older report's target and "
        "best_params), also those of the base's row (None: the base's default gains)",
    )
    p.add_argument(
        "--controller-kwargs",
        default=None,
        metavar="JSON",
        help="the base's gains as a JSON object; its keys replace those of --base-gains (None: the gains of "
        "--base-gains, else the default ones)",
    )
    p.add_argument(
        "--agent-tuning",
        default=None,
        metavar="FILE",
        help="the residual agents' residual scale and hyperparameters from a residual-sac tuning report (exo-gym tune "
        "--target residual-sac; its --algo and env must be this headline's); the scratch agents keep the YAML's "
        "(None: the env's residual scale and the YAML's hyperparameters)",
    )
    p.add_argument("--timesteps", type=int, default=40000, help="training env steps of each agent")
    p.add_argument(
        "--interaction-weight",
        type=float,
        default=None,
        help="every agent's reward weight of the interaction-force term (interaction_force_weight, >= 0; None: "
        "the env's default, 0)",
    )
    add_flat_options(
        p,
        "each agent stops training once its learning curve is flat (--flat-pct, --flat-evals; at most --timesteps)",
    )
    options.seed(p, "training seed (models and training episodes)", default=0)
    options.episodes(p, 6, "held-out evaluation episodes per row")
    p.add_argument("--eval-seed", type=int, default=0, help="first held-out evaluation seed (the baseline's first)")
    p.add_argument("--human", choices=("intent", "passive", "none"), default="intent", help="wearer model")
    options.out(p, "headline", "results.json, plots, the training runs in OUT/runs/")
    p.add_argument("--skip-train", action="store_true", help="re-evaluate the agents already in OUT/runs/")
    p.add_argument("--force", action="store_true", help="retrain over agents already in OUT/runs/")
    p.add_argument(
        "--reference",
        default=None,
        metavar="ROW",
        help="with --seeds: the row the claim is against, e.g. 'vdc-nal (tuned)' for the wearable point of "
        "--tuned's vdc-nal.json (None: the VDC-NAL row with the lowest position RMSE among the wearable ones)",
    )
    p.add_argument(
        "--resume",
        action="store_true",
        help="with --seeds: continue the training runs already in OUT/runs/ to --timesteps (a killed headline "
        "loses at most the steps since each run's last checkpoint), train the missing ones",
    )
    p.add_argument("--eval-freq", type=int, default=5000, help="env steps between periodic evaluations")
    p.add_argument(
        "--seeds",
        type=int,
        nargs="+",
        default=None,
        help="several training seeds: one residual agent each (OUT/runs/seed<s>/), the improvement's IQM "
        "with a 95%% CI of a two-level bootstrap (seeds and episodes) against the better of paper-gain and tuned "
        "VDC-NAL (agents.headline_seeds); replaces --seed",
    )
    p.add_argument("--no-scratch", action="store_true", help="with --seeds: train no from-scratch agents")
    p.add_argument("--tuned", default="results/tuning", help="with --seeds: directory of the tuned gains (TARGET.json)")
    options.no_progress(p, "no progress bar")


def run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """The arguments checked (``agents.headline.check_args``), then the headline of one seed
    (``agents.headline.from_args``) or of every seed of ``--seeds`` (``agents.headline_seeds.run``)."""
    from agents import headline, headline_seeds

    headline.check_args(args, parser)
    if args.seeds is not None:
        return headline_seeds.run(parser, args)
    return headline.from_args(args, parser)

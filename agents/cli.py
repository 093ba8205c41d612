"""The ``exo-gym`` console command: one program with subcommands, in the shape of ``rl_zoo3 train``.

    exo-gym evaluate                   # the main job: writes runs/baseline_001/
    exo-gym train --timesteps 20000    # a residual SAC agent in runs/residual
    exo-gym COMMAND --help             # every option of a command, with its one default

Each subcommand is a command of the project (``COMMANDS``: module, function, summary); ``exo-gym NAME ARGS``
calls ``function(ARGS)`` with the program name ``exo-gym NAME`` in its usage and error lines. The scripts in
``scripts/`` are aliases: ``python scripts/tune.py ARGS`` is ``exo-gym tune ARGS``. The options shared by the
commands mean the same everywhere: ``--seed`` (first seed), ``--episodes`` (episodes per row or cell), ``--out``
(output directory, default ``runs/``: a new numbered ``runs/<name>_NNN``, never the repository's ``results/``),
``--json`` (also print the results as JSON), ``--no-progress`` (no progress bar).
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Callable, Sequence
from typing import Any

COMMANDS: dict[str, tuple[str, str, str]] = {
    "evaluate": (
        "agents.commands",
        "evaluate_baseline_cli",
        "the main job: the classical controllers (and saved agents, --agent) on the held-out episodes",
    ),
    "train": ("agents.train_cli", "main", "train a residual (or from-scratch) SB3 agent on ExoArm"),
    "tune": ("agents.tuning", "main", "Optuna search of a controller's gains or the residual SAC's hyperparameters"),
    "fronts": (
        "exo_gym.experiments.fronts",
        "main",
        "the wearer's benchmark, 1: two-objective gain search per family (tracking, interaction force)",
    ),
    "wearable": (
        "exo_gym.experiments.wearable",
        "main",
        "the wearer's benchmark, 2: Pareto fronts, wearable points, held-out episodes with intervals",
    ),
    "sag": ("exo_gym.experiments.sag", "main", "why the handle sits below the target: four wearers, signed errors"),
    "view": ("agents.commands", "view", "MuJoCo's viewer on a controller or a saved agent, or a headless MP4"),
    "soak": ("exo_gym.experiments.soak", "main", "the adaptation under a person who resists, many episodes"),
    "verify": ("exo_gym.experiments.verify_model", "main", "check that VDC models an MJCF arm (against mj_inverse)"),
    "benchmark": (
        "agents.train_benchmark",
        "main",
        "timings: controller step ÷ mj_step, env ÷ Pusher-v5, training speed and time to improvement per algorithm",
    ),
    "reproduce": ("exo_gym.experiments.reproduction", "main", "the paper's Sec. V in simulation (Fig. 3, the exo)"),
    "headline": ("agents.headline", "main", "residual RL vs VDC-NAL alone vs RL from scratch, the same budget"),
    "generalise": ("agents.commands", "generalise", "trained agents on people they were not trained with"),
    "handle-force": ("exo_gym.experiments.handle_force", "main", "VDC with a simulated F/T sensor at the handle"),
    "myoarm-effort": (
        "agents.commands",
        "myoarm_effort",
        "the muscled wearer's effort under a passive exo, gravity compensation, VDC-NAL and agents (needs myo-sim)",
    ),
    "calibrate": (
        "exo_gym.experiments.calibration",
        "main",
        "ExoArm-v2's drives fitted to the paper's hardware (two values), then held-out episodes beside v1",
    ),
    "delay-margin": (
        "exo_gym.experiments.delay_margin",
        "main",
        "the largest loop delay each controller at its gains survives on ExoArm-v2 without a limit cycle",
    ),
    "readme": ("exo_gym.experiments.readme_tables", "main", "rewrite the README's tables from results/"),
    "results": (
        "agents.results",
        "main",
        "regenerate results/ and the README's tables (the one command that writes results/)",
    ),
}
"""Subcommand → (module, function taking argv, one-line summary)."""

DESCRIPTION = """\
exo-gym: a Gymnasium/MuJoCo upper-limb exoskeleton worn by a simulated person, VDC-NAL adaptive control and
residual RL. Every command writes into --out (default runs/: a new numbered directory such as
runs/baseline_001), never into the repository's results/ unless told --out results/...; `exo-gym results`
regenerates results/ and the README's tables. `exo-gym COMMAND --help` lists a command's options.
"""


def command(name: str) -> Callable[[list[str]], Any]:
    """The function behind subcommand ``name``."""
    module, function, _ = COMMANDS[name]
    return getattr(importlib.import_module(module), function)


def run_command(name: str, argv: Sequence[str], prog: str | None = None) -> int:
    """Run subcommand ``name`` on ``argv``; its exit status (0 when the command returns results, not a status).

    ``prog``: the program name its help and errors show (argparse takes it from ``sys.argv[0]``, which is set for
    the call); None keeps the caller's (a script's file name)."""
    if name not in COMMANDS:
        raise ValueError(f"unknown command {name!r}; choose one of {', '.join(COMMANDS)}")
    fn = command(name)
    saved = sys.argv[0] if sys.argv else ""
    if prog is not None:
        if sys.argv:
            sys.argv[0] = prog
        else:
            sys.argv.append(prog)
    try:
        result = fn(list(argv))
    finally:
        if prog is not None:
            sys.argv[0] = saved
    return result if isinstance(result, int) else 0


def build_parser() -> argparse.ArgumentParser:
    """The top-level parser (its help lists every subcommand; each subcommand parses its own arguments)."""
    from importlib.metadata import PackageNotFoundError, version

    p = argparse.ArgumentParser(
        prog="exo-gym", description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    try:
        v = version("exo-gym")
    except PackageNotFoundError:
        v = "unknown (not installed)"
    p.add_argument("--version", action="version", version=f"exo-gym {v}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", title="commands")
    for name, (_, _, summary) in COMMANDS.items():
        sub.add_parser(name, help=summary, add_help=False)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """``exo-gym [--help | --version | COMMAND [ARGS ...]]``."""
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    if not argv or argv[0].startswith("-"):
        parser.parse_args(argv)  # --help, --version, or an error
        parser.print_help()
        return 2
    name = argv[0]
    if name not in COMMANDS:
        parser.error(f"unknown command {name!r}; choose one of: {', '.join(COMMANDS)}")
    return run_command(name, argv[1:], prog=f"exo-gym {name}")


if __name__ == "__main__":
    raise SystemExit(main())

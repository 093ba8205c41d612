"""The ``exo-gym`` console command: one program with subcommands, in the shape of ``rl_zoo3 train``.

    exo-gym evaluate                   # the main job: writes runs/baseline_001/
    exo-gym train --timesteps 20000    # a residual SAC agent in runs/residual_001
    exo-gym COMMAND --help             # every option of a command, with its one default

Each subcommand is one module of this package (``COMMANDS``: module, the extras it needs, summary) holding its
parser and its run: ``DESCRIPTION`` (and an optional ``EPILOG``), ``add_arguments(parser)`` and
``run(args, parser)``, which calls the library
(``agents``, ``exo_gym.experiments``: functions that take values, never argv). A new command is one module and
one line of ``COMMANDS``. The options the commands share are defined once, in ``agents.cli.options``: ``--seed``
(first seed), ``--episodes`` (episodes per row or cell), ``--out`` (output directory, default ``runs/``: a new
numbered ``runs/<name>_NNN``, never the repository's ``results/``), ``--json`` (also print the results as JSON),
``--no-progress`` (no progress bar). The scripts in ``scripts/`` are aliases: ``python scripts/tune.py ARGS`` is
``exo-gym tune ARGS``.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from types import ModuleType
from typing import Any


@dataclass(frozen=True)
class Command:
    """A subcommand: its module in ``agents.cli``, the extras of ``pip install 'exo-gym[EXTRA]'`` it needs, and
    its one-line summary (``exo-gym --help``, the README's command list)."""

    module: str
    extras: tuple[str, ...]
    summary: str


def _c(module: str, summary: str, *extras: str) -> Command:
    return Command(f"agents.cli.{module}", extras, summary)


COMMANDS: dict[str, Command] = {
    "evaluate": _c(
        "evaluate", "the main job: the classical controllers (and saved agents, --agent) on the held-out episodes"
    ),
    "train": _c("train", "train a residual (or from-scratch) SB3 agent on ExoArm", "rl"),
    "tune": _c("tune", "Optuna search of a controller's gains or the residual SAC's hyperparameters", "sweep"),
    "fronts": _c(
        "fronts",
        "the wearer's benchmark, 1: two-objective gain search per family (tracking, interaction force)",
        "sweep",
    ),
    "wearable": _c(
        "wearable",
        "the wearer's benchmark, 2: Pareto fronts, wearable points, held-out episodes with intervals",
        "sweep",
    ),
    "sag": _c("sag", "why the handle sits below the target: four wearers, signed errors"),
    "view": _c("view", "MuJoCo's viewer on a controller or a saved agent, or a headless MP4"),
    "soak": _c("soak", "the adaptation under a person who resists, many episodes"),
    "verify": _c("verify", "check that VDC models an MJCF arm (against mj_inverse)"),
    "benchmark": _c(
        "benchmark",
        "timings: controller step ÷ mj_step, env ÷ Pusher-v5, training speed and time to improvement per algorithm",
    ),
    "reproduce": _c("reproduce", "the paper's Sec. V in simulation (Fig. 3, the exo)"),
    "headline": _c("headline", "residual RL vs VDC-NAL alone vs RL from scratch, the same budget", "rl"),
    "generalise": _c("generalise", "trained agents on people they were not trained with", "rl"),
    "handle-force": _c("handle_force", "VDC with a simulated F/T sensor at the handle"),
    "myoarm-effort": _c(
        "myoarm_effort",
        "the muscled wearer's effort under a passive exo, gravity compensation, VDC-NAL and agents (needs myo-sim)",
        "myo",
    ),
    "calibrate": _c(
        "calibrate", "ExoArm-v2's drives fitted to the paper's hardware (two values), then held-out episodes beside v1"
    ),
    "delay-margin": _c(
        "delay_margin",
        "the largest loop delay each controller at its gains survives on ExoArm-v2 without a limit cycle",
    ),
    "leading": _c(
        "leading", "the wearer leads: every leading controller on transparency and assistance, against the free arm"
    ),
    "readme": _c("readme", "rewrite the README's tables from results/"),
    "results": _c(
        "results", "regenerate results/ and the README's tables (the one command that writes results/)", "rl", "sweep"
    ),
}
"""Subcommand → its ``Command`` (module in this package, extras, one-line summary)."""

EXTRAS: dict[str, tuple[str, ...]] = {
    "rl": ("stable_baselines3", "torch", "yaml"),
    "sweep": ("optuna",),
    "myo": ("myo_sim",),
    "fast": ("sbx",),
}
"""Each extra of pyproject.toml → the modules it installs that a command imports (checked before it runs)."""

DESCRIPTION = """\
exo-gym: a Gymnasium/MuJoCo upper-limb exoskeleton worn by a simulated person, VDC-NAL adaptive control and
residual RL. Every command writes into --out (default runs/: a new numbered directory such as
runs/baseline_001), never into the repository's results/ unless told --out results/...; `exo-gym results`
regenerates results/ and the README's tables. `exo-gym COMMAND --help` lists a command's options.
"""


def missing_extra(extras: Sequence[str]) -> str | None:
    """The first of ``extras`` whose modules are not installed (None if all are)."""
    for extra in extras:
        if any(importlib.util.find_spec(m) is None for m in EXTRAS[extra]):
            return extra
    return None


def require_extra(what: str, extra: str) -> None:
    """Exit with one line (status 2) saying that ``what`` needs ``extra`` when its modules are not installed."""
    if missing_extra([extra]) is not None:
        print(f"error: {what} needs the {extra} extra: pip install 'exo-gym[{extra}]'", file=sys.stderr)
        raise SystemExit(2)


def module(name: str) -> ModuleType:
    """The module of subcommand ``name``; a usage error (one line, status 2) when an extra it needs is missing."""
    if name not in COMMANDS:
        raise ValueError(f"unknown command {name!r}; choose one of {', '.join(COMMANDS)}")
    for extra in COMMANDS[name].extras:
        require_extra(f"exo-gym {name}", extra)
    return importlib.import_module(COMMANDS[name].module)


def parser(name: str, prog: str | None = None) -> argparse.ArgumentParser:
    """The argument parser of subcommand ``name`` (``prog``: the program name in its usage and error lines; None:
    ``exo-gym NAME``)."""
    from exo_gym.experiments.commandline import HelpFormatter

    mod = module(name)
    p = argparse.ArgumentParser(
        prog=prog or f"exo-gym {name}",
        description=mod.DESCRIPTION,
        epilog=getattr(mod, "EPILOG", None),
        formatter_class=HelpFormatter,
    )
    mod.add_arguments(p)
    return p


def invoke(name: str, argv: Sequence[str] | None = None, prog: str | None = None) -> Any:
    """Parse ``argv`` with subcommand ``name``'s parser and run it: what its ``run`` returns (the results, or an
    exit status)."""
    p = parser(name, prog)
    return module(name).run(p.parse_args(list(argv or [])), p)


def command_main(name: str) -> Callable[[Sequence[str] | None], Any]:
    """``invoke`` of subcommand ``name`` as a function of argv (the command's ``main``)."""
    return lambda argv=None: invoke(name, argv)


def run_command(name: str, argv: Sequence[str], prog: str | None = None) -> int:
    """Run subcommand ``name`` on ``argv``; its exit status (0 when the command returns results, not a status).

    ``prog``: the program name its help and errors show; None: the caller's (a script's file name, as argparse
    takes it from ``sys.argv[0]``)."""
    if name not in COMMANDS:
        raise ValueError(f"unknown command {name!r}; choose one of {', '.join(COMMANDS)}")
    import os

    result = invoke(name, argv, prog or os.path.basename(sys.argv[0] if sys.argv and sys.argv[0] else name))
    return result if isinstance(result, int) and not isinstance(result, bool) else 0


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
    for name, entry in COMMANDS.items():
        sub.add_parser(name, help=entry.summary, add_help=False)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """``exo-gym [--help | --version | COMMAND [ARGS ...]]``."""
    argv = list(sys.argv[1:] if argv is None else argv)
    top = build_parser()
    if not argv or argv[0].startswith("-"):
        top.parse_args(argv)  # --help, --version, or an error
        top.print_help()
        return 2
    name = argv[0]
    if name not in COMMANDS:
        top.error(f"unknown command {name!r}; choose one of: {', '.join(COMMANDS)}")
    return run_command(name, argv[1:], prog=f"exo-gym {name}")

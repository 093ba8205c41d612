"""Entry points of the user-facing commands that need trained agents (``exo-gym`` and the thin scripts call these).

``evaluate_baseline``: the baseline evaluation of ``exo_gym.experiments.evaluation`` with ``--agent RUN_DIR``
rows; ``generalise``: ``exo_gym.experiments.generalisation`` on loaded agents; ``view``:
``exo_gym.experiments.view`` with ``--agent`` loaded. The path runs one way: the script parses, ``agents`` loads
each policy, the experiments evaluate. Every argument is checked (``--episodes``, ``--duration``, ``--out``
writable, each ``--agent`` loadable) before the evaluation starts, so a bad one costs no evaluation time.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from agents.loading import load_agent


def check_output_dir(out: str) -> str | None:
    """Why ``out`` cannot be the output directory (None if it can: it exists or was created, and is writable)."""
    path = Path(out)
    if path.exists() and not path.is_dir():
        return f"{out} exists and is not a directory"
    try:
        path.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=path):
            pass
    except OSError as exc:
        return f"{out} is not a writable directory ({exc.strerror or exc})"
    return None


def _parse_checked(build_parser: Any, argv: Sequence[str] | None, name: str) -> tuple[Any, Any]:
    """(parser, args) of an evaluating command: ``--episodes`` >= 1, ``--duration`` > 0, and ``--out`` resolved
    (numbered ``runs/<name>_NNN`` by default), each a usage error otherwise."""
    from exo_gym.experiments.commandline import resolve_out

    parser = build_parser()
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error(f"--episodes must be >= 1, got {args.episodes}")
    if not args.duration > 0:
        parser.error(f"--duration must be > 0 s, got {args.duration}")
    try:
        args.out = str(resolve_out(args.out, name))
    except ValueError as exc:
        parser.error(str(exc))
    return parser, args


def evaluate_baseline(argv: Sequence[str] | None = None) -> dict[str, Any]:
    """``exo-gym evaluate`` / ``scripts/evaluate_baseline.py`` / ``exo-gym-evaluate``."""
    from exo_gym.experiments.evaluation import build_parser, run

    parser, args = _parse_checked(build_parser, argv, "baseline")
    if (why := check_output_dir(args.out)) is not None:
        parser.error(f"--out {why}")
    agents = {}
    for run_dir in args.agent:
        label = f"agent:{os.path.basename(os.path.normpath(run_dir))}"
        if label in agents:
            parser.error(f"--agent {run_dir}: another --agent has the same directory name ({label})")
        try:
            agents[label] = load_agent(run_dir, trust=args.trust)
        except ValueError as exc:
            parser.error(f"--agent {run_dir}: {exc}")
    return run(args, agents)


def evaluate_baseline_cli(argv: Sequence[str] | None = None) -> int:
    """The ``exo-gym-evaluate`` console script: ``evaluate_baseline`` with exit status 0 on success."""
    evaluate_baseline(argv)
    return 0


def generalise(argv: Sequence[str] | None = None) -> int:
    """``exo-gym generalise`` / ``scripts/generalise.py``: every ``--agent`` loaded (and checked) before any
    evaluation, then ``exo_gym.experiments.generalisation.run``."""
    from exo_gym.experiments.generalisation import agent_label, build_parser, prepare, run

    parser, args = _parse_checked(build_parser, argv, "generalisation")
    agents = {}
    for run_dir in args.agent:
        try:
            agents[agent_label(run_dir)] = load_agent(run_dir, trust=args.trust)
        except ValueError as exc:
            parser.error(f"--agent {run_dir}: {exc}")
    try:
        prepare(args, agents)  # the conditions of the agents' wearer and the --tuned points, before any episode
    except ValueError as exc:
        parser.error(str(exc))
    run(args, agents)
    return 0


def myoarm_effort(argv: Sequence[str] | None = None) -> int:
    """``exo-gym myoarm-effort``: every ``--agent`` loaded before any episode, then
    ``exo_gym.experiments.myoarm_effort.main`` with them as rows."""
    from exo_gym.experiments.generalisation import agent_label
    from exo_gym.experiments.myoarm_effort import build_parser, main

    args, _ = build_parser().parse_known_args(argv)
    agents = {}
    for run_dir in args.agent:
        try:
            agents[agent_label(run_dir)] = load_agent(run_dir, trust=args.trust)
        except ValueError as exc:
            build_parser().error(f"--agent {run_dir}: {exc}")
    main(argv, agents=agents)
    return 0


def view(argv: Sequence[str] | None = None) -> int:
    """``exo-gym view`` / ``scripts/view.py``: ``exo_gym.experiments.view`` with the ``--agent`` run loaded."""
    from exo_gym.experiments.view import build_parser, main

    args, _ = build_parser().parse_known_args(argv)
    agent = None
    if args.agent is not None:
        try:
            agent = load_agent(args.agent, trust=args.trust)
        except ValueError as exc:
            build_parser().error(f"--agent {args.agent}: {exc}")
    return main(argv, agent=agent)

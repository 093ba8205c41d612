"""Entry points of the user-facing commands that need trained agents (``exo-gym`` and the thin scripts call these).

``evaluate_baseline``: the baseline evaluation of ``exo_gym.experiments.evaluation`` with ``--agent RUN_DIR``
rows; ``generalise``: ``exo_gym.experiments.generalisation`` on loaded agents; ``view``:
``exo_gym.experiments.view`` with ``--agent`` loaded. The path runs one way: the script parses, ``agents`` loads
each policy, the experiments evaluate. Every argument is checked (``--episodes``, ``--duration``, ``--out``
writable, each ``--agent`` loadable) before the evaluation starts, so a bad one costs no evaluation time.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

from agents.loading import load_agent
from exo_gym.experiments.commandline import check_build, check_duration, check_output_dir


def _parse_checked(build_parser: Any, argv: Sequence[str] | None, name: str) -> tuple[Any, Any]:
    """(parser, args) of an evaluating command: ``--episodes`` >= 1, ``--duration`` an episode length
    (``check_duration``), and ``--out`` resolved (numbered ``runs/<name>_NNN`` by default) and writable
    (``check_output_dir``, which creates nothing), each a usage error otherwise."""
    from exo_gym.experiments.commandline import checked_out

    parser = build_parser()
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error(f"--episodes must be >= 1, got {args.episodes}")
    if (why := check_duration(args.duration)) is not None:
        parser.error(why)
    args.out = checked_out(parser, args.out, name)
    return parser, args


def _check_video_dir(parser: Any, video: str | None) -> None:
    if video is not None and (why := check_output_dir(video)) is not None:
        parser.error(f"--video {why}")


def evaluate_baseline(argv: Sequence[str] | None = None) -> dict[str, Any]:
    """``exo-gym evaluate`` / ``scripts/evaluate_baseline.py`` / ``exo-gym-evaluate``."""
    from exo_gym.experiments.evaluation import build_parser, run

    parser, args = _parse_checked(build_parser, argv, "baseline")
    _check_video_dir(parser, args.video)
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

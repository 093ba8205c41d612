"""Baseline evaluation: classical controllers (and any policy with ``predict``) tracking poses on ExoArm-v0
under the simulated wearer, summarised in a table, ``results.json`` and plots like the paper's Figs. 4–5.

The classical controllers run exactly as the residual env with a zero residual: the controller is the env's
low-level layer at 1 kHz (``ControllerAdapter``), ``residual_scale=0.1``, ``frame_skip=10`` and the action
is zero, so an RL agent evaluated with ``evaluate_policy`` on the same seeds is comparable row by row.

    results = evaluate_controllers(["vdc-nal", "pd-gravity"], episodes=6, seed=0)
    print_table(results)

On an env with drives (``ExoArm-v2``) each controller's delay margin at its default gains joins the table and its
summary (``add_delay_margins``: ``exo_gym.experiments.delay_margin.delay_margin``, 2 episodes of 5 s per delay, on
the margin's own seeds; about 20 s for every controller here); the ideal exo's envs (v0, v1) have none.

A trained agent comes in as a policy object (``agents.load_agent`` builds one): this module imports nothing of
``agents``. ``scripts/evaluate_baseline.py`` (console script ``exo-gym-evaluate``) is the command.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from exo_gym.control import CONTROLLER_NAMES
from exo_gym.experiments.commandline import resolve_out
from exo_gym.experiments.metrics import EpisodeLog, summarize
from exo_gym.experiments.plots import plot_results
from exo_gym.experiments.reporting import json_default, print_table, write_json
from exo_gym.experiments.rollout import make_env, run_episode, wearer_of

WARMUP_STEPS = 2
"""Agent steps run (and discarded) before the timed episodes of each row, so that ``step_time_ms`` does not
include the numba compilation or cache load of the first step."""


def warm_up(env: Any, act: Any, seed: int) -> None:
    """A few untimed, unrecorded steps of episode ``seed``: the kernels compile (or load from numba's cache) here,
    not in the first timed episode. Every episode starts from ``reset(seed=…)``, which resets the simulation, the
    person, the task and the controller's estimates, so the recorded episodes are the same with or without it."""
    run_episode(env, act, seed, max_steps=WARMUP_STEPS)


COMPILING_NOTICE = "numba is compiling the env's kernels (the first run only, about a minute; cached afterwards)"
"""The line shown while the first warm-up compiles (``kernels_cached`` False); the progress bar's ETA excludes it."""


def kernels_cached() -> bool:
    """Whether numba's cache holds the compiled loop's kernels for its current source (an index file newer than
    ``exo_gym/compiled/substep_loop.py``, next to it or under ``NUMBA_CACHE_DIR``): False on a fresh install or
    after the kernels changed, when the first step compiles them."""
    from exo_gym.compiled import substep_loop

    source = Path(substep_loop.__file__)
    where = [source.parent / "__pycache__"]
    if os.environ.get("NUMBA_CACHE_DIR"):
        where.append(Path(os.environ["NUMBA_CACHE_DIR"]))
    stamp = source.stat().st_mtime
    for folder in where:
        found = folder.glob("substep_loop.*.nbi") if folder == where[0] else folder.rglob("substep_loop.*.nbi")
        if any(index.stat().st_mtime >= stamp for index in found):
            return True
    return False


def evaluate_controllers(  # noqa: PLR0913  (the env's keyword options, passed on to make_env)
    names: Sequence[str] = CONTROLLER_NAMES,
    episodes: int = 6,
    seed: int = 0,
    human: str = "intent",
    *,
    episode_duration: float = 10.0,
    human_options: dict[str, Any] | None = None,
    backend: str | None = None,
    progress: bool = True,
    logs_out: dict[str, list[EpisodeLog]] | None = None,
    controller_kwargs: dict[str, Any] | None = None,
    env_kwargs: dict[str, Any] | None = None,
    env_id: str = "ExoArm-v1",
) -> dict[str, dict[str, Any]]:
    """Evaluate each controller on the held-out seeds seed, seed+1, …, seed+episodes−1 (the same for all).

    Returns {name: summary} (see ``summarize``); ``logs_out`` (a dict) receives {name: [EpisodeLog, …]}.
    ``env_kwargs``: more ExoArmResidual arguments (e.g. ``xml_file`` for another arm, ``task_options``);
    ``env_id``: ``ExoArm-v1`` (the strapped wearer: every coupling's force and the person's torque are measured
    too) or ``ExoArm-v0`` (the payload wearer).
    """
    if episodes < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes}")
    for name in names:
        if name not in CONTROLLER_NAMES:
            raise ValueError(f"unknown controller {name!r}; choose from {CONTROLLER_NAMES}")
    from tqdm.auto import tqdm

    results: dict[str, dict[str, Any]] = {}
    bar = tqdm(total=len(names) * episodes, desc="evaluate", unit="ep", disable=not progress)
    if progress and not kernels_cached():
        bar.write(COMPILING_NOTICE, file=sys.stderr)
    for name in names:
        env, ctrl = make_env(
            name,
            human=human,
            episode_duration=episode_duration,
            human_options=human_options,
            backend=backend,
            controller_kwargs=controller_kwargs,
            env_id=env_id,
            **(env_kwargs or {}),
        )
        zero = np.zeros(env.action_space.shape, dtype=env.action_space.dtype)

        def no_residual(o: np.ndarray, z: np.ndarray = zero) -> np.ndarray:
            return z

        def min_eig(c: Any = ctrl) -> float:
            return c.min_eig_L

        warm_up(env, no_residual, seed)
        bar.unpause()  # the rate, hence the ETA, without the warm-up (numba's compilation)
        logs = []
        for k in range(episodes):
            bar.set_postfix_str(f"{name} seed {seed + k}")
            logs.append(run_episode(env, no_residual, seed + k, min_eig=min_eig))
            bar.update(1)
        env.close()
        results[name] = summarize(logs, ctrl)
        if logs_out is not None:
            logs_out[name] = logs
    bar.close()
    return results


class Agent(Protocol):
    """A trained agent as the evaluation sees it (``agents.load_agent`` returns one): an SB3-style policy plus
    the env it was trained on."""

    @property
    def env_id(self) -> str:
        """The id of the env it was trained on."""

    @property
    def env_kwargs(self) -> dict[str, Any]:
        """The env's keyword arguments it was trained with."""

    @property
    def info(self) -> dict[str, Any]:
        """What its run recorded (the training configuration)."""

    def predict(
        self, observation: np.ndarray, state: Any = None, episode_start: Any = None, deterministic: bool = True
    ) -> tuple[np.ndarray, Any]: ...


def evaluate_policy(
    agent: Agent,
    episodes: int = 6,
    seed: int = 0,
    human: str | None = None,
    episode_duration: float | None = None,
    logs_out: list[EpisodeLog] | None = None,
) -> dict[str, Any]:
    """Summary metrics of a trained agent over the held-out seeds seed, seed+1, … (same keys as the classical
    controllers'), on its own env (``agent.env_id``/``env_kwargs``) with ``human``/``episode_duration`` set as
    for the controllers."""
    import gymnasium as gym

    import exo_gym  # noqa: F401  (registers the envs)

    if episodes < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes}")
    env_kwargs = dict(agent.env_kwargs)
    if human is not None:
        env_kwargs["human"] = human
    if episode_duration is not None:
        env_kwargs["episode_duration"] = episode_duration
    env = gym.make(agent.env_id, **env_kwargs).unwrapped
    controller = getattr(env, "controller", None)

    def act(obs: np.ndarray) -> np.ndarray:
        return agent.predict(obs, deterministic=True)[0]

    warm_up(env, act, seed)
    logs = [
        run_episode(env, act, seed + k, min_eig=(lambda: controller.min_eig_L) if controller is not None else None)
        for k in range(episodes)
    ]
    env.close()
    if logs_out is not None:
        logs_out.extend(logs)
    return {**summarize(logs), **agent.info}


def margin_env_of(args: argparse.Namespace) -> str | None:
    """The env on which ``exo-gym evaluate`` measures the controllers' delay margins, None for none: by default the
    evaluated env when it has drives (ExoArm-v2) and the bundled arm; ``--delay-margin`` on an env without drives
    measures them on ``delay_margin.MARGIN_ENV``; ``--no-delay-margin`` never."""
    from exo_gym.experiments import delay_margin as dm

    env = getattr(args, "env", "ExoArm-v1")
    if getattr(args, "no_delay_margin", False):
        return None
    if dm.has_drives(env) and getattr(args, "xml_file", None) is None:
        return env
    return dm.MARGIN_ENV if getattr(args, "delay_margin", False) else None


def add_delay_margins(args: argparse.Namespace, results: dict[str, dict[str, Any]]) -> str | None:
    """Each classical controller's delay margin at its default gains (``delay_margin.delay_margin``, its default
    budget) into its summary (``delay_margin``, ``delay_margin_ms``) on ``margin_env_of(args)``; returns that env."""
    env = margin_env_of(args)
    if env is None:
        return None
    from exo_gym.experiments.delay_margin import delay_margin

    for name in args.controllers:
        m = delay_margin(name, env_id=env)
        results[name]["delay_margin_ms"] = m["delay_margin_ms"]
        results[name]["delay_margin"] = m
    return env


def run(args: argparse.Namespace, agents: Mapping[str, Agent]) -> dict[str, Any]:
    """The evaluation for parsed ``build_parser()`` arguments; writes into ``resolve_out(args.out, "baseline")``."""
    if wearer_of(getattr(args, "env", "ExoArm-v1")) == "strapped" and args.human != "intent":
        raise SystemExit(
            f"--human {args.human}: {args.env}'s wearer is strapped in (use --intent relaxed for a passive one)"
        )
    human_options = {"intent": args.intent} if getattr(args, "intent", None) else None
    args.out = str(resolve_out(args.out, "baseline"))
    t0 = time.perf_counter()
    logs: dict[str, list[EpisodeLog]] = {}
    backend = args.backend
    results = evaluate_controllers(
        args.controllers,
        episodes=args.episodes,
        seed=args.seed,
        human=args.human,
        episode_duration=args.duration,
        human_options=human_options,
        backend=backend,
        env_kwargs={"xml_file": args.xml_file} if getattr(args, "xml_file", None) else None,
        env_id=getattr(args, "env", "ExoArm-v1"),
        progress=not args.no_progress,
        logs_out=logs,
    )
    for label, agent in agents.items():
        logs[label] = []
        results[label] = evaluate_policy(
            agent,
            episodes=args.episodes,
            seed=args.seed,
            human=args.human,
            episode_duration=args.duration,
            logs_out=logs[label],
        )
    margin_env = add_delay_margins(args, results)
    wall = time.perf_counter() - t0
    config = {
        "env": getattr(args, "env", "ExoArm-v1"),
        "episodes": args.episodes,
        "seed": args.seed,
        "human": args.human,
        "intent": getattr(args, "intent", None),
        "duration_s": args.duration,
        "xml_file": getattr(args, "xml_file", None),
        "backend": backend,
        "wall_time_s": wall,
        "controllers": list(args.controllers),
        "agents": list(getattr(args, "agent", [])),
    }
    if margin_env is not None:  # the margins' env and budget (each row's delay_margin holds its delays' runs)
        config["delay_margin_env"] = margin_env
    data = {**results, "config": config}
    print_table(
        results,
        title=f"Pose tracking on {args.env}, human={args.human}, {args.episodes} episodes × {args.duration:g} s",
        wide=getattr(args, "wide", False),
    )
    print(f"wall time {wall:.1f} s")
    write_json(os.path.join(args.out, "results.json"), data)
    if not args.no_plots:
        for path in plot_results(logs, args.out, controllers=getattr(args, "plot_controllers", None)):
            print(f"wrote {path}")
        if wearer_of(args.env) == "strapped":  # a picture of the couplings (needs an OpenGL backend; EGL when headless)
            from exo_gym.experiments.video import couplings_picture

            try:
                print("wrote " + couplings_picture(os.path.join(args.out, "couplings.png"), seed=args.seed))
            except Exception as exc:  # noqa: BLE001 - no GL on this machine: the results stand without the picture
                print(f"no couplings picture: {type(exc).__name__}: {exc}")
    if getattr(args, "video", None):
        from exo_gym.experiments.video import record_controller, record_policy

        for name in args.controllers:
            print(
                "wrote "
                + record_controller(
                    name,
                    args.video,
                    args.seed,
                    human=args.human,
                    episode_duration=args.duration,
                    backend=backend,
                    human_options=human_options,
                    env_id=args.env,
                )
            )
        for label, agent in agents.items():
            print(
                "wrote "
                + record_policy(agent, label, args.video, args.seed, human=args.human, episode_duration=args.duration)
            )
    print(f"wrote {os.path.join(args.out, 'results.json')}")
    if args.json:
        print(json.dumps(data, indent=2, default=json_default))
    return data

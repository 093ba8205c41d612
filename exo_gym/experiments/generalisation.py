"""Generalisation: a residual agent trained on the default person, evaluated on people it was not trained with,
against its low-level controller alone (and VDC-NAL at the paper's gains) on the same episodes.

``CONDITIONS`` are the held-out people: the other intent models (lead, reach, random), body masses and arm
stiffnesses outside the training ranges (``exo_gym.human.config.HumanConfig``: body mass 47–100 kg, K_h
100–1000 N/m), and the payload only (``human="passive"``). Every row of one condition runs the same held-out
seeds (0, 1, …), so the person and the task of episode k are the same for the agent and the controllers.

A trained agent comes in as a policy with ``env_id``/``env_kwargs`` (``agents.load_agent``); this module imports
nothing of ``agents``. ``scripts/generalise.py`` is the command.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from exo_gym.experiments.commandline import HelpFormatter, add_out, resolve_out

CONDITIONS: dict[str, dict[str, Any]] = {
    "default (follow, trained on)": {"human": "intent", "human_options": None},
    "lead intent": {"human": "intent", "human_options": {"intent": "lead"}},
    "reach intent": {"human": "intent", "human_options": {"intent": "reach"}},
    "random intent": {"human": "intent", "human_options": {"intent": "random"}},
    "light person (30–47 kg)": {"human": "intent", "human_options": {"body_mass_range": (30.0, 47.0)}},
    "heavy person (100–130 kg)": {"human": "intent", "human_options": {"body_mass_range": (100.0, 130.0)}},
    "compliant arm (K_h 30–100 N/m)": {"human": "intent", "human_options": {"stiffness_range": (30.0, 100.0)}},
    "stiff arm (K_h 1000–2000 N/m)": {"human": "intent", "human_options": {"stiffness_range": (1000.0, 2000.0)}},
    "payload only (passive)": {"human": "passive", "human_options": None},
}
"""Condition label → the env's ``human`` and ``human_options``."""


@dataclass
class _Rehomed:
    """An agent evaluated on its own env with other env kwargs (the person of a condition)."""

    agent: Any
    env_kwargs: dict[str, Any]

    @property
    def env_id(self) -> str:
        return self.agent.env_id

    @property
    def info(self) -> dict[str, Any]:
        return self.agent.info

    def predict(
        self, observation: np.ndarray, state: Any = None, episode_start: Any = None, deterministic: bool = True
    ) -> tuple[np.ndarray, Any]:
        return self.agent.predict(observation, state, episode_start, deterministic)


def evaluate_conditions(
    agents: Mapping[str, Any],
    controllers: Sequence[str] = ("vdc-nal-robust", "vdc-nal"),
    conditions: Mapping[str, Mapping[str, Any]] | None = None,
    episodes: int = 6,
    seed: int = 0,
    episode_duration: float = 10.0,
    progress: bool = False,
) -> dict[str, dict[str, dict[str, Any]]]:
    """{condition: {row: summary}}: every agent (label → policy) and controller on every condition's episodes
    (``progress``: a bar over the conditions)."""
    from exo_gym.experiments.evaluation import evaluate_controllers, evaluate_policy

    if episodes < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes}")
    conditions = CONDITIONS if conditions is None else conditions
    from tqdm.auto import tqdm

    out: dict[str, dict[str, dict[str, Any]]] = {}
    # the controller rows run on the agents' wearer (their env: ExoArmResidual-v0 or -v1)
    env_ids = {agent.env_id for agent in agents.values()} or {"ExoArm-v1"}
    if len(env_ids) > 1:
        raise ValueError(f"the agents were trained on different envs {sorted(env_ids)}; compare agents of one env")
    agent_env = env_ids.pop()
    for label, cond in tqdm(conditions.items(), desc="generalise", unit="condition", disable=not progress):
        human, options = cond["human"], cond.get("human_options")
        rows = evaluate_controllers(
            env_id=agent_env,
            names=list(controllers),
            episodes=episodes,
            seed=seed,
            human=human,
            human_options=options,
            episode_duration=episode_duration,
            progress=False,
        )
        for name, agent in agents.items():
            kw = {**agent.env_kwargs, "human": human, "human_options": options}
            rows[name] = evaluate_policy(
                _Rehomed(agent, kw), episodes=episodes, seed=seed, episode_duration=episode_duration
            )
        out[label] = rows
    return out


def improvement_over(
    rows: Mapping[str, Mapping[str, Any]], row: str, reference: str, key: str = "pos_rmse_mm"
) -> float:
    """Improvement of the mean ``key`` of ``row`` over ``reference`` in % (``statistics.improvement_pct``: positive
    = ``row`` is better)."""
    from exo_gym.experiments.statistics import improvement_pct

    return improvement_pct(rows[row][f"{key}_mean"], rows[reference][f"{key}_mean"])


def agent_label(run_dir: str) -> str:
    """ "residual (seed3)" for …/seed3/sac_residual, else "residual (<run dir name>)"."""
    parts = [x for x in run_dir.replace("\\", "/").split("/") if x]
    tag = parts[-2] if len(parts) >= 2 and parts[-2].startswith("seed") else parts[-1]
    return f"residual ({tag})"


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        description="A residual agent trained on the default person on people it was not trained with (other "
        "intents, body masses and arm stiffnesses outside the training ranges, payload only), against its "
        "controller alone on the same held-out episodes. Writes OUT/results.json.",
        formatter_class=HelpFormatter,
    )
    p.add_argument(
        "--agent",
        nargs="+",
        required=True,
        metavar="RUN_DIR",
        help="trained agents (directories of scripts/train_residual.py runs)",
    )
    p.add_argument(
        "--trust",
        action="store_true",
        help="load the --agent runs even if their model or normaliser files changed after training "
        "(those are pickles: pass it only for runs you trust)",
    )
    p.add_argument("--episodes", type=int, default=6, help="held-out episodes per condition and row")
    p.add_argument("--seed", type=int, default=0, help="first held-out seed")
    p.add_argument("--duration", type=float, default=10.0, help="episode duration (simulated s)")
    p.add_argument(
        "--conditions",
        nargs="+",
        default=list(CONDITIONS),
        choices=list(CONDITIONS),
        metavar="LABEL",
        help="conditions to run",
    )
    p.add_argument(
        "--controllers",
        nargs="+",
        default=["vdc-nal-robust", "vdc-nal"],
        metavar="NAME",
        help="controller rows (alone, zero residual); the agents' own is vdc-nal-robust",
    )
    add_out(p, "generalisation", "results.json")
    p.add_argument("--json", action="store_true", help="also print results.json to stdout")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p


def run(args: argparse.Namespace, agents: Mapping[str, Any]) -> dict[str, Any]:
    """The generalisation table for parsed arguments and loaded agents ({label: agent})."""
    from exo_gym.experiments.reporting import write_json

    args.out = str(resolve_out(args.out, "generalisation"))
    t0 = time.time()
    conds = {k: CONDITIONS[k] for k in args.conditions}
    results = evaluate_conditions(
        agents,
        controllers=args.controllers,
        conditions=conds,
        episodes=args.episodes,
        seed=args.seed,
        episode_duration=args.duration,
        progress=not getattr(args, "no_progress", True),
    )
    data = {
        "config": {
            **vars(args),
            "conditions": {k: {"human": v["human"], "human_options": v["human_options"]} for k, v in conds.items()},
        },
        "agents": list(agents),
        "results": results,
        "wall_s": time.time() - t0,
    }
    import os

    write_json(os.path.join(args.out, "results.json"), data)
    for label, rows in results.items():
        cells = ", ".join(
            f"{k} {v['pos_rmse_mm_mean']:.2f} mm / {v['ori_rmse_deg_mean']:.2f}°" for k, v in rows.items()
        )
        print(f"{label}: {cells}")
    print(f"wrote {os.path.join(args.out, 'results.json')}")
    if getattr(args, "json", False):
        import json

        from exo_gym.experiments.reporting import json_default

        print(json.dumps(data, indent=2, default=json_default))
    return data

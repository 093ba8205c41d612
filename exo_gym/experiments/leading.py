"""The wearer leads (issue 29, item 7 on the strapped wearer): every controller of ``controllers.leading`` on the
transparency and assistance tasks (``exo_gym.leading``), on the same held-out episodes, each metric against the same
person's free arm, as IQM with a 95 % bootstrap interval over the episodes.

    exo-gym leading --env ExoArm-v2 --task transparency assistance --episodes 30      # runs/leading_NNN/results.json

Every row is a controller of ``controllers.leading.LEADING_CONTROLLERS`` run by the env itself at every physics
substep (``controller=<name>``, ``LeadingControllerAdapter``) with a zero residual action, so a residual agent
evaluated on the same env and seeds is comparable row by row; ``gravity-assistance`` carries ``fraction`` = the
task's ``assistance_level`` (``controller_options``). Every row of every task runs the episodes of seeds
``seed``, ``seed + 1``, … (``reset(seed=…)``: the same person, intent, free arm and misalignment floor in every row;
the tests hold the free arm's effort and the floor equal across the rows).

Per episode (``per_episode``, saved as the env reported them): the env's ``episode_metrics`` of the last step
(``ExoArmLeadingEnv.episode_metrics``: hand deviation from the free arm, RMS and max (mm); RMS joint deviation
(deg); the person's RMS torque with the exo and on the free arm (N·m) and the effort ratio; the couplings' RMS force,
the floor's and the excess above it (N); the hand's distance from the intended path with the exo and free (mm);
each movement's time with the exo and free (s) and their mean ratio), the mean movement time with the exo and free
(``movement_time_mean_s``, ``free_movement_time_mean_s``: the mean over the movements the env timed), the return
(Σ reward) and each reward term's part (``return_<term>`` = Σ ``info["reward_<term>"]``), the wall time. A value the
env reports as NaN (a movement the episode's end cut) is saved as null.

Per row (``summary``): every metric of ``SUMMARY_METRICS`` as ``statistics.iqm_interval`` of its finite per-episode
values, a (1, episodes) matrix: the IQM, the 95 % percentile interval of 2000 bootstrap replicates (seed 0) and the
mean, with ``n`` the episodes it holds. With one run the two-level bootstrap resamples the episodes only
(Agarwal et al. 2021, NeurIPS, "Deep RL at the edge of the statistical precipice").

``OUT/results.json`` is rewritten after every seed (every row of every task), so a killed run keeps what it did;
``--resume`` continues it (the episodes already saved are kept, not run again). The tasks of one exo differ only in
the reward, so one rollout per (seed, controller) serves both (``rollout_groups``): the other task is scored from the
same steps' quantities by ``rewards.leading_reward``, which the tests hold equal to that task's env, exactly. The
Python path only (the leading wearer has no compiled twin): on ExoArm-v2 here (2 cores shared) a 10 s episode took
7–12 s of wall time and 40–90 s under ``admittance-vdc`` when it runs a whole episode (its VDC-NAL is the numpy
reference, ≈ 40 ms per agent step).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time
import warnings
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from exo_gym.experiments.statistics import iqm_interval

LEADING_ENVS: tuple[str, ...] = ("ExoArm-v1", "ExoArm-v2")
"""The exos a leading task runs on (``--env``): v1 the ideal exo, v2 the exo as built (drives, encoders)."""

TASKS: tuple[str, ...] = ("transparency", "assistance")
"""The leading tasks (``exo_gym.leading.rewards.TASK_TERMS``, in that order)."""

EPISODE_METRICS: tuple[str, ...] = (
    "hand_deviation_mm",
    "hand_deviation_max_mm",
    "joint_deviation_deg",
    "effort_nm",
    "free_effort_nm",
    "effort_ratio",
    "force_n",
    "floor_force_n",
    "force_above_floor_n",
    "intent_deviation_mm",
    "free_intent_deviation_mm",
    "movement_time_ratio",
)
"""The scalar metrics of the env's ``episode_metrics`` that every row summarises."""

SUMMARY_METRICS: tuple[str, ...] = (*EPISODE_METRICS, "movement_time_mean_s", "free_movement_time_mean_s", "return")
"""Every row's summarised metrics; each task's ``return_<term>`` follow (``summary_metrics``)."""

STAT_SEED = 0
"""The bootstrap's seed (``statistics.iqm_interval``): the same replicates for every metric and row."""


def leading_env_id(env: str, task: str) -> str:
    """The id of ``task`` on exo ``env``: ``ExoArmTransparency-v2`` for (``ExoArm-v2``, ``transparency``)."""
    from exo_gym.leading import LEADING_ENV_IDS

    if env not in LEADING_ENVS:
        raise ValueError(f"env must be one of {LEADING_ENVS}, got {env!r}")
    if task not in TASKS:
        raise ValueError(f"task must be one of {TASKS}, got {task!r}")
    env_id = f"ExoArm{task.capitalize()}-{env.rsplit('-', 1)[1]}"
    assert env_id in LEADING_ENV_IDS, env_id
    return env_id


def task_terms(env_id: str) -> tuple[str, ...]:
    """The reward terms of the task of ``env_id`` (``exo_gym.leading.rewards.TASK_TERMS``)."""
    from exo_gym.leading import LEADING_ENV_IDS
    from exo_gym.leading.rewards import TASK_TERMS

    return tuple(t.name for t in TASK_TERMS[LEADING_ENV_IDS[env_id]["task"]])


def summary_metrics(env_id: str) -> tuple[str, ...]:
    """``SUMMARY_METRICS`` and the return of each of the task's reward terms."""
    return (*SUMMARY_METRICS, *(f"return_{t}" for t in task_terms(env_id)))


def check_controllers(names: Sequence[str]) -> None:
    """A ValueError naming the choices if a name is not one of ``controllers.leading.LEADING_CONTROLLERS``."""
    from controllers.leading import LEADING_CONTROLLERS

    bad = [n for n in names if n not in LEADING_CONTROLLERS]
    if bad or not names:
        raise ValueError(
            f"unknown leading controller {', '.join(map(repr, bad)) or '(none given)'}; choose from "
            f"{', '.join(LEADING_CONTROLLERS)}"
        )


@dataclass(frozen=True)
class LeadingSettings:
    """What a leading evaluation runs: the env ids, the controllers (rows), the held-out seeds ``seed`` …
    ``seed + episodes − 1``, the episode length, the assistance level a (every env's ``assistance_level``, the
    ``gravity-assistance`` row's ``fraction``) and the person's condition (``healthy``, ``weak``, ``spastic``)."""

    env_ids: tuple[str, ...]
    controllers: tuple[str, ...]
    episodes: int = 30
    seed: int = 0
    duration: float = 10.0
    assistance_level: float = 0.5
    condition: str = "healthy"

    def __post_init__(self) -> None:
        from exo_gym.leading import LEADING_ENV_IDS

        for env_id in self.env_ids:
            if env_id not in LEADING_ENV_IDS:
                raise ValueError(f"env id must be one of {tuple(LEADING_ENV_IDS)}, got {env_id!r}")
        if not self.env_ids:
            raise ValueError("give at least one env id")
        check_controllers(self.controllers)
        if self.episodes < 1:
            raise ValueError(f"episodes must be >= 1, got {self.episodes}")
        if not 0.0 <= self.assistance_level <= 1.0:
            raise ValueError(f"assistance_level must be in [0, 1], got {self.assistance_level}")

    @property
    def seeds(self) -> list[int]:
        return [self.seed + k for k in range(self.episodes)]

    def config(self) -> dict[str, Any]:
        """The settings as JSON (lists for tuples)."""
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}


def controller_options(name: str, assistance_level: float) -> dict[str, Any]:
    """The ``controller_options`` of a row: ``gravity-assistance`` carries the task's assistance level as its
    ``fraction``; every other controller its defaults (``controllers.leading``)."""
    return {"fraction": float(assistance_level)} if name == "gravity-assistance" else {}


def make_leading_env(env_id: str, controller: str, settings: LeadingSettings) -> Any:
    """The row's env: ``gym.make(env_id, controller=…, controller_options=…)`` (unwrapped) at the settings'
    duration, assistance level and condition."""
    import gymnasium as gym

    import exo_gym  # noqa: F401  (registers the ids)

    kwargs: dict[str, Any] = {
        "controller": controller,
        "controller_options": controller_options(controller, settings.assistance_level),
        "episode_duration": float(settings.duration),
        "assistance_level": float(settings.assistance_level),
    }
    if settings.condition != "healthy":
        kwargs["human_options"] = {"condition": settings.condition}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # gymnasium: "-v1 is out of date" (v2 exists)
        return gym.make(env_id, **kwargs).unwrapped


def _finite(x: Any) -> Any:
    """``x`` with every non-finite float (NaN: a movement the episode's end cut) as None, lists element-wise."""
    if isinstance(x, list | tuple):
        return [_finite(v) for v in x]
    if isinstance(x, float | np.floating):
        return float(x) if math.isfinite(x) else None
    if isinstance(x, np.integer):
        return int(x)
    return x


def _nanmean(values: Sequence[float]) -> float:
    v = np.asarray(values, dtype=float)
    return float(np.mean(v[np.isfinite(v)])) if np.any(np.isfinite(v)) else float("nan")


def run_leading_episode(env: Any, seed: int, also: Sequence[str] = ()) -> dict[str, dict[str, Any]]:
    """One episode of a leading env from ``reset(seed=seed)`` with a zero residual action, keyed by task: the env's
    ``episode_metrics`` (of the last step's ``info``; of ``env.episode_metrics()`` when the episode ended unstable
    before it), the mean movement times, the return and each reward term's sum, whether it ended unstable, the
    wall time (s) and the mean wall time per step (ms); NaN values are None (``_finite``). The env's own task is
    scored from its ``info``; each task of ``also`` from the same steps, by ``rewards.leading_reward`` on the step's
    quantities (``info["leading"]``) with the env's weights and settings, which is what that task's env reports on
    the episode: the tasks differ only in the reward, so with the same controller, options and zero action the two
    envs run the same episode (``tests/test_leading_evaluation.py`` holds the two equal, exactly)."""
    from exo_gym.leading.rewards import TASK_TERMS, leading_reward

    t0 = time.perf_counter()
    env.reset(seed=int(seed))
    zero = np.zeros(env.action_space.shape, dtype=env.action_space.dtype)
    tasks = (env.task_name, *(t for t in dict.fromkeys(also) if t != env.task_name))
    sums = {t: {f"reward_{term.name}": 0.0 for term in TASK_TERMS[t]} for t in tasks}
    totals = dict.fromkeys(tasks, 0.0)
    steps, step_time = 0, 0.0
    info: dict[str, Any] = {}
    while True:
        ts = time.perf_counter()
        _, reward, terminated, truncated, info = env.step(zero)
        step_time += time.perf_counter() - ts
        totals[tasks[0]] += float(reward)
        for k in sums[tasks[0]]:
            sums[tasks[0]][k] += float(info[k])
        for t in tasks[1:]:
            r, terms = leading_reward(t, info["leading"], env.leading_weights, env.settings)
            totals[t] += float(r)
            for k in sums[t]:
                sums[t][k] += float(terms[k])
        steps += 1
        if terminated or truncated:
            break
    metrics = info.get("episode_metrics") or env.episode_metrics()
    common: dict[str, Any] = {"seed": int(seed), **metrics}
    common["movement_time_mean_s"] = _nanmean(metrics.get("movement_time_s", []))
    common["free_movement_time_mean_s"] = _nanmean(metrics.get("free_movement_time_s", []))
    episodes = {}
    for t in tasks:
        out = {**common, "return": totals[t]}
        out.update({f"return_{k.removeprefix('reward_')}": v for k, v in sums[t].items()})
        out["unstable"] = bool(info.get("unstable", False) or terminated)
        out["failure"] = str(info.get("failure", "") or "")
        out["agent_steps"] = steps
        out["scored_from"] = "info" if t == tasks[0] else f"info['leading'] of the {tasks[0]} env"
        out["wall_s"] = time.perf_counter() - t0
        out["step_time_ms"] = 1e3 * step_time / steps
        episodes[t] = {k: _finite(v) for k, v in out.items()}
    return episodes


def task_terms_of(env: Any) -> tuple[str, ...]:
    """The reward terms of a leading env's task."""
    from exo_gym.leading.rewards import TASK_TERMS

    return tuple(t.name for t in TASK_TERMS[env.task_name])


def metric_interval(values: Sequence[Any]) -> dict[str, Any]:
    """``statistics.iqm_interval`` of the finite values (a (1, k) matrix, seed ``STAT_SEED``) with ``n`` = k; every
    value None when none is finite."""
    v = np.array([np.nan if x is None else x for x in values], dtype=float)
    v = v[np.isfinite(v)]
    if not v.size:
        return {"iqm": None, "ci95": [None, None], "mean": None, "n": 0}
    out = iqm_interval(v[None, :], seed=STAT_SEED)
    out.pop("bootstrap")
    return {**out, "n": int(v.size)}


def summarize_row(env_id: str, per_episode: list[dict[str, Any]]) -> dict[str, Any]:
    """A row's summary: every metric of ``summary_metrics(env_id)`` as ``metric_interval`` over its episodes, the
    episodes, their seeds, the unstable count and the mean wall times."""
    return {
        "metrics": {m: metric_interval([e.get(m) for e in per_episode]) for m in summary_metrics(env_id)},
        "episodes": len(per_episode),
        "seeds": [e["seed"] for e in per_episode],
        "unstable": int(sum(bool(e["unstable"]) for e in per_episode)),
        "failures": [e["failure"] for e in per_episode if e["failure"]],
        "wall_s_per_episode": float(np.mean([e["wall_s"] for e in per_episode])),
        "step_time_ms": float(np.mean([e["step_time_ms"] for e in per_episode])),
    }


@dataclass
class LeadingRun:
    """The per-episode records {env id: {controller: [episode, …]}} of a run, and where it is saved."""

    settings: LeadingSettings
    per_episode: dict[str, dict[str, list[dict[str, Any]]]] = field(default_factory=dict)
    out: Path | None = None
    wall_s: float = 0.0

    def done(self, env_id: str, controller: str, seed: int) -> bool:
        return any(e["seed"] == seed for e in self.per_episode.get(env_id, {}).get(controller, []))

    def add(self, env_id: str, controller: str, episode: dict[str, Any]) -> None:
        rows = self.per_episode.setdefault(env_id, {}).setdefault(controller, [])
        rows.append(episode)
        rows.sort(key=lambda e: e["seed"])

    def complete(self) -> bool:
        s = self.settings
        return all(self.done(e, c, k) for e in s.env_ids for c in s.controllers for k in s.seeds)

    def data(self) -> dict[str, Any]:
        """results.json: the config, whether every episode is in, and per env id its task, reward terms and rows
        (each controller's options, summary and per-episode values)."""
        from exo_gym.leading import LEADING_ENV_IDS

        s = self.settings
        tasks: dict[str, Any] = {}
        for env_id in s.env_ids:
            rows = {}
            for c in s.controllers:
                eps = self.per_episode.get(env_id, {}).get(c, [])
                if eps:
                    options = controller_options(c, s.assistance_level)
                    rows[c] = {"controller_options": options, **summarize_row(env_id, eps), "per_episode": eps}
            tasks[env_id] = {"task": LEADING_ENV_IDS[env_id]["task"], "terms": list(task_terms(env_id)), "rows": rows}
        return {
            "config": {**s.config(), "wall_time_s": self.wall_s, "statistics": STATISTICS_TEXT},
            "complete": self.complete(),
            "tasks": tasks,
        }

    def save(self) -> None:
        """results.json written whole (a temporary file renamed over it: a kill never leaves half a file)."""
        if self.out is None:
            return
        from exo_gym.experiments.reporting import write_json

        path = self.out / "results.json"
        tmp = self.out / "results.json.tmp"
        write_json(str(tmp), self.data())
        os.replace(tmp, path)


STATISTICS_TEXT = (
    "IQM over the episodes with the 95 % percentile interval of 2000 two-level bootstrap replicates "
    "(statistics.iqm_interval, seed 0; one run: the episodes resampled)"
)


def resume_from(path: Path, settings: LeadingSettings) -> dict[str, dict[str, list[dict[str, Any]]]]:
    """The per-episode records of a saved run to continue: its episodes of the settings' env ids, controllers and
    seeds. A ValueError when it was run with another duration, first seed, assistance level or condition (its
    episodes would not be these)."""
    data = json.loads(path.read_text())
    cfg = data.get("config", {})
    for key in ("duration", "seed", "assistance_level", "condition"):
        if cfg.get(key) != getattr(settings, key):
            raise ValueError(f"{path} was run with {key}={cfg.get(key)!r}, not {getattr(settings, key)!r}")
    seeds = set(settings.seeds)
    out: dict[str, dict[str, list[dict[str, Any]]]] = {}
    for env_id, task in data.get("tasks", {}).items():
        if env_id not in settings.env_ids:
            continue
        for c, row in task.get("rows", {}).items():
            if c in settings.controllers:
                kept = [e for e in row["per_episode"] if e["seed"] in seeds]
                out.setdefault(env_id, {})[c] = kept
    return out


def rollout_groups(env_ids: Sequence[str]) -> dict[str, tuple[str, ...]]:
    """{the env id that runs the episodes: the env ids of the same exo (``hardware``) scored from them}: the first
    task's id of each exo, in order (``run_leading_episode``'s ``also``)."""
    from exo_gym.leading import LEADING_ENV_IDS

    groups: dict[str, tuple[str, ...]] = {}
    for env_id in env_ids:
        hardware = LEADING_ENV_IDS[env_id].get("hardware")
        lead = next((g for g in groups if LEADING_ENV_IDS[g].get("hardware") == hardware), None)
        if lead is None:
            groups[env_id] = (env_id,)
        else:
            groups[lead] = (*groups[lead], env_id)
    return groups


def evaluate_leading(
    settings: LeadingSettings,
    *,
    out: Path | None = None,
    resume: dict[str, dict[str, list[dict[str, Any]]]] | None = None,
    progress: bool = True,
    share_rollouts: bool = True,
) -> LeadingRun:
    """Every controller on every env id of ``settings`` on the same seeds; seed by seed (the free arm and the floor
    of a seed, cached per process, then serve every row), ``out/results.json`` saved after every seed. With
    ``share_rollouts`` the tasks of one exo score the same episodes (``rollout_groups``, ``run_leading_episode``'s
    ``also``: half the work for two tasks); without, every env id runs its own. ``resume``: per-episode records
    already done (``resume_from``), kept and not run again."""
    from tqdm.auto import tqdm

    from exo_gym.leading import LEADING_ENV_IDS

    run = LeadingRun(settings, out=out)
    for env_id, rows in (resume or {}).items():
        for c, eps in rows.items():
            for e in eps:
                run.add(env_id, c, e)
    groups = rollout_groups(settings.env_ids) if share_rollouts else {e: (e,) for e in settings.env_ids}
    todo = [
        (k, lead, c, tuple(e for e in members if not run.done(e, c, k)))
        for k in settings.seeds
        for lead, members in groups.items()
        for c in settings.controllers
        if any(not run.done(e, c, k) for e in members)
    ]
    envs: dict[tuple[str, str], Any] = {}
    t0 = time.perf_counter()
    bar = tqdm(total=len(todo), desc="leading", unit="ep", disable=not progress)
    try:
        for i, (seed, lead, c, wanted) in enumerate(todo):
            bar.set_postfix_str(f"{lead} {c} seed {seed}")
            if (lead, c) not in envs:
                envs[lead, c] = make_leading_env(lead, c, settings)
            task_of = {LEADING_ENV_IDS[e]["task"]: e for e in wanted}
            episodes = run_leading_episode(envs[lead, c], seed, also=tuple(task_of))
            for task, env_id in task_of.items():
                run.add(env_id, c, episodes[task])
            bar.update(1)
            if i + 1 == len(todo) or todo[i + 1][0] != seed:  # a seed done on every row: saved
                run.wall_s += time.perf_counter() - t0
                t0 = time.perf_counter()
                run.save()
    finally:
        bar.close()
        for env in envs.values():
            env.close()
    run.wall_s += time.perf_counter() - t0
    run.save()
    return run


# -- the console --------------------------------------------------------------------------------------------------

CONSOLE_COLUMNS: tuple[tuple[str, str, str], ...] = (
    ("hand dev.\n(mm)", "hand_deviation_mm", ".0f"),
    ("joint dev.\n(deg)", "joint_deviation_deg", ".1f"),
    ("effort\nratio", "effort_ratio", ".2f"),
    ("move time\nratio", "movement_time_ratio", ".2f"),
    ("force −\nfloor (N)", "force_above_floor_n", ".1f"),
    ("return", "return", ".0f"),
)
"""(header, metric, format) of the console table's columns: each cell the IQM over its 95 % interval."""


def interval_cell(c: dict[str, Any], spec: str, sep: str = "\n") -> str:
    """'IQM' and '[lo, hi]' of a ``metric_interval`` (on two lines by default), '–' without finite values."""
    if c.get("iqm") is None:
        return "–"
    return f"{format(c['iqm'], spec)}{sep}[{format(c['ci95'][0], spec)}, {format(c['ci95'][1], spec)}]"


def console_tables(data: dict[str, Any]) -> list[Any]:
    """One rich ``Table`` per env id of a results.json: a row per controller, ``CONSOLE_COLUMNS`` and the unstable
    episodes, every cell on its lines (no wrap): within ``reporting.CONSOLE_WIDTH`` columns at these formats (the
    tests measure it). The wall time per step is in results.json (``step_time_ms``) and under each table."""
    from rich import box
    from rich.table import Table

    cfg = data["config"]
    tables = []
    for env_id, task in data["tasks"].items():
        any_row = next(iter(task["rows"].values()), None)
        n = any_row["episodes"] if any_row else 0
        table = Table(
            title=f"{env_id}: IQM [95 % interval] over {n} episodes (seeds {cfg['seed']}…), against the free arm",
            caption="effort ratio: the person's RMS torque ÷ on the free arm; force − floor: above the misalignment "
            "floor; return: Σ reward; ms/step: "
            + ", ".join(f"{c} {r['step_time_ms']:.1f}" for c, r in task["rows"].items()),
            box=box.SIMPLE_HEAD,
            show_edge=False,
            pad_edge=False,
            collapse_padding=True,
        )
        table.add_column("controller", justify="left", no_wrap=True)
        for header, _, _ in CONSOLE_COLUMNS:
            table.add_column(header, justify="right", no_wrap=True)
        table.add_column("unstable", justify="right", no_wrap=True)
        for c, row in task["rows"].items():
            cells = [interval_cell(row["metrics"][m], spec) for _, m, spec in CONSOLE_COLUMNS]
            table.add_row(c, *cells, f"{row['unstable']}/{row['episodes']}")
        tables.append(table)
    return tables


def print_tables(data: dict[str, Any]) -> None:
    """``console_tables`` printed within ``reporting.CONSOLE_WIDTH`` columns."""
    from rich.console import Console

    from exo_gym.experiments.reporting import CONSOLE_WIDTH

    console = Console(width=CONSOLE_WIDTH)
    for table in console_tables(data):
        console.print(table)


# -- the command ----------------------------------------------------------------------------------------------------


def settings_of(args: argparse.Namespace) -> LeadingSettings:
    """The settings of parsed ``exo-gym leading`` arguments (a ValueError for a bad value)."""
    return LeadingSettings(
        env_ids=tuple(leading_env_id(args.env, t) for t in dict.fromkeys(args.task)),
        controllers=tuple(dict.fromkeys(args.controllers)),
        episodes=int(args.episodes),
        seed=int(args.seed),
        duration=float(args.duration),
        assistance_level=float(args.assistance_level),
        condition=str(args.condition),
    )


def run(args: argparse.Namespace) -> dict[str, Any]:
    """``exo-gym leading`` on checked arguments (``agents.cli.leading``: ``args.out`` the resolved directory, its
    results.json absent, or continued with ``--resume``, or replaced with ``--force``): the evaluation, the console
    tables, ``OUT/results.json``."""
    from exo_gym.experiments.reporting import json_default

    settings = settings_of(args)
    out = Path(args.out)
    path = out / "results.json"
    resume = resume_from(path, settings) if args.resume and path.is_file() else None
    out.mkdir(parents=True, exist_ok=True)
    result = evaluate_leading(settings, out=out, resume=resume, progress=not args.no_progress)
    data = result.data()
    print_tables(data)
    print(f"wall time {result.wall_s:.1f} s")
    print(f"wrote {path}")
    if args.json:
        print(json.dumps(data, indent=2, default=json_default))
    return data

"""The headline over N training seeds (``scripts/headline_residual.py --seeds 0 1 2 3 4``): residual agents, one
per seed, against VDC-NAL at the paper's gains, the robust law, and the tuned classical baselines
(``results/tuning/*.json``), on the same held-out episodes; the improvement's interquartile mean with a 95 %
confidence interval of a two-level bootstrap over seeds and episodes (``exo_gym.experiments.statistics``) and a
performance profile.

Scores: for training seed s and held-out episode e, the position-RMSE improvement of the residual agent over the
reference row, 100 (b_e − r_se) / b_e in %, b_e the reference's RMSE on the same episode. The reference is the
better (lower mean position RMSE) of the wearable VDC-NAL rows (no unstable episode, saturation within
``MAX_REFERENCE_SATURATION``): paper gains (``vdc-nal``, ``vdc-nal-robust``) and tuned gains (every study in
``--tuned``), or the row ``--reference`` names. Every replicate of the bootstrap resamples the seeds and the episodes
(runs × tasks = seeds × episodes; ``two_level_bootstrap_ci``).

The agents train on ``--base`` at the gains of ``--base-gains``/``--controller-kwargs`` (``agents.headline.
resolve_base``); that base at those gains is a row (``base_row``), and ``claim_vs_base`` is the improvement over it.
The tuned rows are read from every tuning report in ``--tuned`` (``agents.base_gains.gains_of_report``: its
wearable point, or an older report's best parameters).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from agents.config import env_id_of


def agent_env(args: argparse.Namespace) -> str:
    """The residual agents' env (``--env``'s version of agents.config.ENV_IDS); the classical rows run on it too."""
    return env_id_of("vdc-nal-robust", args.env[-2:])


VDC_NAL_TARGETS = ("vdc-nal", "vdc-nal-robust", "vdc-nal-fc")
"""The controllers of the rows the claim's reference is chosen from (the better of paper-gain and tuned VDC-NAL,
either law, with or without the friction feed-forward)."""

CLASSICAL = ("vdc-nal", "vdc-nal-robust", "vdc-nal-fc", "pd-gravity", "computed-torque")
TUNED = ("vdc-nal", "vdc-nal-robust", "vdc-nal-fc", "pd-gravity", "computed-torque")

ENCODER_BITS = 17
"""The joint encoders' resolution of the paper's hardware (``exo_gym.drives.hardware``: ExoArm-v2's nominal)."""

HANDLE_LEVER_M = 0.6
"""m: the handle's distance from the shoulder, the lever one encoder count moves it by."""

EQUIVALENCE_MARGINS: dict[str, tuple[float, str]] = {
    "pos_rmse_mm": (
        1e3 * 2.0 * np.pi / 2**ENCODER_BITS * HANDLE_LEVER_M,
        f"one count of a {ENCODER_BITS}-bit joint encoder at the handle ({HANDLE_LEVER_M} m): what the exo can resolve",
    ),
    "ori_rmse_deg": (float(np.degrees(2.0 * np.pi / 2**ENCODER_BITS)), f"one count of a {ENCODER_BITS}-bit encoder"),
    "rms_interaction_force": (0.5, "0.5 N: below what a person tells apart at the arm and a cuff sensor resolves"),
}
"""Metric → (margin of practical equivalence in its unit, why): a difference inside ±margin is no difference a
wearer or the exo's own sensors could tell."""


def seed_runs(out: Path, algo: str, seeds: list[int], scratch: bool) -> dict[tuple[int, str], Path]:
    """{(seed, kind): run dir}, kind "residual" or "scratch": OUT/runs/seed<s>/<algo>_<kind>."""
    kinds = ("residual", "scratch") if scratch else ("residual",)
    return {(s, k): out / "runs" / f"seed{s}" / f"{algo}_{k}" for s in seeds for k in kinds}


def reward_env_kwargs(args: argparse.Namespace) -> dict[str, Any]:
    """The reward weights the agents train with (``--interaction-weight``), for the classical rows' env too."""
    weight = getattr(args, "interaction_weight", None)
    return {} if weight is None else {"interaction_force_weight": weight}


def classical_rows(args: argparse.Namespace) -> dict[str, dict[str, Any]]:
    """The classical controllers at their default gains and, where ``TUNING_DIR/<target>.json`` exists, tuned."""
    import sys

    from agents.base_gains import gains_of_report
    from agents.headline import base_row_label
    from exo_gym.experiments.evaluation import evaluate_controllers

    reward = reward_env_kwargs(args)  # the agents' reward, so that every row's return and shares compare
    rows = evaluate_controllers(
        env_id=agent_env(args),
        names=list(CLASSICAL),
        episodes=args.episodes,
        seed=args.eval_seed,
        human=args.human,
        progress=False,
        env_kwargs=reward,
    )
    base_kwargs = getattr(args, "base_kwargs", None)
    if base_kwargs is not None or args.base not in CLASSICAL:  # the agents' base at their gains
        r = evaluate_controllers(
            env_id=agent_env(args),
            names=[args.base],
            episodes=args.episodes,
            seed=args.eval_seed,
            human=args.human,
            progress=False,
            controller_kwargs=base_kwargs,
            env_kwargs=reward,
        )[args.base]
        rows[base_row_label(args)] = {**r, "tuned_gains": base_kwargs, "target": args.base}
    for f in sorted(Path(args.tuned).glob("*.json")):
        try:
            report = json.loads(f.read_text())
            target, kw = gains_of_report(report, str(f))
        except ValueError as exc:  # another kind of report (e.g. the residual agent's tuning): not a row
            print(f"note: {f} is not a row of the table: {exc}", file=sys.stderr)
            continue
        if target not in TUNED:
            continue
        r = evaluate_controllers(
            env_id=agent_env(args),
            names=[target],
            episodes=args.episodes,
            seed=args.eval_seed,
            human=args.human,
            progress=False,
            controller_kwargs=kw,
            env_kwargs=reward,
        )[target]
        r["tuned_gains"] = kw
        r["tuning_report"] = str(f)
        r["target"] = target
        rows[f"{report.get('study', f.stem)} (tuned)"] = r
    return rows


MAX_REFERENCE_SATURATION = 0.01
"""A reference row may have a joint at its torque limit in at most this fraction of substeps."""


def reference_candidates(rows: dict[str, dict[str, Any]]) -> list[str]:
    """The VDC-NAL rows (paper or tuned gains, either law) that a person could wear: no unstable held-out episode
    (a row whose episode ended early has an RMSE over a shorter, easier stretch) and the torques at a limit in at
    most ``MAX_REFERENCE_SATURATION`` of the substeps (gains tuned for tracking alone drive them to their limits
    nearly all the time; those rows stay in the table, with the agents' standing against them)."""
    return [
        k
        for k, r in rows.items()
        if r.get("target", k) in VDC_NAL_TARGETS
        and r["unstable"] == 0
        and not r.get("saturation", 0.0) > MAX_REFERENCE_SATURATION
    ]


def per_episode(summary: dict[str, Any], key: str = "pos_rmse_mm") -> np.ndarray:
    return np.array([m[key] for m in summary["per_episode"]], dtype=float)


def improvement_scores(agents: dict[int, dict[str, Any]], ref: dict[str, Any], key: str) -> np.ndarray:
    """(seeds, episodes) improvement in % of each agent over ``ref`` on each episode (positive: lower error)."""
    from exo_gym.experiments.statistics import improvement_pct

    b = per_episode(ref, key)
    return np.array([improvement_pct(per_episode(agents[s], key), b) for s in sorted(agents)])


def absolute_differences(agents: dict[int, dict[str, Any]], ref: dict[str, Any], key: str) -> np.ndarray:
    """(seeds, episodes) agent − ``ref`` on each episode in the metric's own unit (negative: lower than ``ref``)."""
    b = per_episode(ref, key)
    return np.array([per_episode(agents[s], key) - b for s in sorted(agents)])


def equivalence(diff: dict[str, Any], margin: float) -> str:
    """The verdict of an interval of differences (lower is better) against ±``margin``: "better" or "worse" when
    the whole interval lies beyond the margin, "equivalent" when it lies inside it, else "inconclusive"."""
    lo, hi = diff["ci95"]
    if lo is None or hi is None:
        return "inconclusive"
    if hi < -margin:
        return "better"
    if lo > margin:
        return "worse"
    if -margin <= lo and hi <= margin:
        return "equivalent"
    return "inconclusive"


def absolute_comparison(agents: dict[int, dict[str, Any]], ref: dict[str, Any]) -> dict[str, Any]:
    """Each metric of ``EQUIVALENCE_MARGINS`` the rows share: the agents' difference from ``ref`` in absolute units
    (IQM and interval over seeds and episodes), its margin and the verdict."""
    out: dict[str, Any] = {}
    for key, (margin, why) in EQUIVALENCE_MARGINS.items():
        if not all(key in m for r in (ref, *agents.values()) for m in r["per_episode"]):
            continue
        d = interval(absolute_differences(agents, ref, key))
        out[key] = {**d, "margin": margin, "margin_reason": why, "verdict": equivalence(d, margin)}
    return out


def reward_shares(summary: dict[str, Any]) -> dict[str, Any] | None:
    """The mean return over the episodes and each reward term's share of it (``exo_gym.experiments.metrics``)."""
    if "reward_shares" not in summary:
        return None
    return {"return_mean": summary["return_mean"], "shares": summary["reward_shares"]}


def interval(scores: np.ndarray, seed: int = 0) -> dict[str, Any]:
    from exo_gym.experiments.statistics import iqm_interval

    return {
        **iqm_interval(scores, seed, reps=5000),
        "per_seed_mean": np.mean(scores, axis=1).tolist(),
        "scores": scores.tolist(),
    }


def profile_plot(rows: dict[str, dict[str, Any]], agents: dict[int, dict[str, Any]], path: Path) -> None:
    """Performance profile: fraction of episodes (all seeds pooled for the agent) with position RMSE below τ."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from exo_gym.experiments.statistics import performance_profile

    agent = np.concatenate([per_episode(agents[s]) for s in sorted(agents)])[None, :]
    series = {f"residual SAC ({len(agents)} seeds)": agent}
    series.update({k: per_episode(v)[None, :] for k, v in rows.items()})
    hi = max(float(np.max(v)) for v in series.values())
    tau = np.linspace(0.0, 1.05 * hi, 300)
    fig, ax = plt.subplots(figsize=(6.5, 4))
    for label, x in series.items():
        ax.plot(tau, performance_profile(-x, -tau), lw=2.2 if label.startswith("residual") else 1.2, label=label)
    ax.set_xlabel("position RMSE τ (mm)")
    ax.set_ylabel("fraction of held-out episodes with RMSE < τ")
    ax.set_title("Performance profile (held-out episodes)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def print_claim(data: dict[str, Any], rows: dict[str, Any], improvement: dict[str, Any], reference: str) -> None:
    """The claim on the console: the relative improvement over the reference and the difference in absolute units
    beside its margin of practical equivalence."""
    c = improvement[reference]["pos"]
    print(
        f"reference {reference}: {rows[reference]['pos_rmse_mm_mean']:.2f} mm; "
        f"residual over {len(data['agents'])} seeds: "
        f"IQM improvement {c['iqm']:+.1f} % (95 % CI {c['ci95'][0]:+.1f} … {c['ci95'][1]:+.1f} %)"
    )
    a = data["absolute_vs"][reference].get("pos_rmse_mm")
    if a is not None and a["iqm"] is not None:
        print(
            f"  in absolute units: {a['iqm']:+.4f} mm (95 % CI {a['ci95'][0]:+.4f} … {a['ci95'][1]:+.4f} mm) against a "
            f"margin of practical equivalence of ±{a['margin']:.4f} mm: {a['verdict']}"
        )


def run(p: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    """Train (unless --skip-train) one residual agent per seed in ``args.seeds`` (two at a time), evaluate every
    row on the held-out episodes and write OUT/results.json, OUT/performance_profile.png, OUT/learning_curves.png."""
    from agents.headline import (
        agent_env_kwargs,
        base_env_kwargs,
        base_row_label,
        check_runs_base,
        flat_options,
        learning_curves,
        residual_overrides,
    )
    from agents.rundir import MARKER, holds_run

    out = Path(args.out)
    runs = seed_runs(out, args.algo, args.seeds, not args.no_scratch)
    for run_dir in runs.values():
        if args.skip_train and not (run_dir / "model.zip").exists():
            p.error(f"--skip-train: {run_dir} holds no trained agent; train first (without --skip-train)")
        if not args.skip_train and holds_run(run_dir) and not (args.force or getattr(args, "resume", False)):
            p.error(
                f"{run_dir} already holds a training run; pass --resume to continue it to --timesteps, --force to "
                "retrain or --skip-train to re-evaluate"
            )
        if not args.skip_train and not holds_run(run_dir) and run_dir.is_dir() and any(run_dir.iterdir()):
            p.error(f"{run_dir} exists and is not a training run (no {MARKER}): move it away or choose another --out")
    if args.skip_train:
        check_runs_base(p, args, [d for (_, kind), d in runs.items() if kind == "residual"])
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.time()
    if not args.skip_train:
        from concurrent.futures import ProcessPoolExecutor
        from multiprocessing import get_context

        from agents.config import check_hyperparams_file
        from agents.training import TrainConfig, train

        configs = [
            TrainConfig(
                algo=args.algo,
                base=args.base if kind == "residual" else "none",
                timesteps=args.timesteps,
                seed=s,
                out=str(d),
                eval_freq=args.eval_freq,
                env_kwargs=base_env_kwargs(args) if kind == "residual" else agent_env_kwargs(args),
                hyperparams_overrides=residual_overrides(args) if kind == "residual" else {},
                progress_bar=False,
                **flat_options(args),
                force=args.force,
                resume=bool(getattr(args, "resume", False))
                and holds_run(d)
                and any((d / "checkpoints").glob("step_*")),
                numbered=False,
                version=args.env[-2:],
            )
            for (s, kind), d in runs.items()
        ]
        for c in configs:
            try:
                check_hyperparams_file(c.env_id, c.algo, c.hyperparams, c.timesteps, c.n_envs, c.hyperparams_overrides)
            except ValueError as exc:
                p.error(str(exc))
        with ProcessPoolExecutor(max_workers=2, mp_context=get_context("spawn")) as pool:
            for summary in pool.map(train, configs):
                print(f"trained {summary['env_id']} seed {summary['config']['seed']}: {summary['num_timesteps']} steps")
    wall = time.time() - t0
    from agents.loading import load_agent
    from exo_gym.experiments.evaluation import evaluate_policy
    from exo_gym.experiments.reporting import write_json

    t_eval = time.time()
    rows = classical_rows(args)
    agents: dict[int, dict[str, Any]] = {}
    best: dict[int, dict[str, Any]] = {}  # each residual agent at its best periodic-evaluation checkpoint
    scratch: dict[int, dict[str, Any]] = {}
    train_s: dict[int, float] = {}
    curves: dict[int, dict[str, Any]] = {}  # per seed: steps trained and the flattening criterion (agents.convergence)
    for (s, kind), d in runs.items():
        r = evaluate_policy(load_agent(d), episodes=args.episodes, seed=args.eval_seed, human=args.human)
        (agents if kind == "residual" else scratch)[s] = r
        if kind == "residual":
            if (d / "best" / "best_model.zip").exists():
                at_best = load_agent(d / "best" / "best_model.zip")
                best[s] = evaluate_policy(at_best, episodes=args.episodes, seed=args.eval_seed, human=args.human)
            run_summary = json.loads((d / "config.json").read_text())
            total = run_summary.get(
                "train_wall_s_total",
                run_summary.get("train_wall_s") if run_summary.get("resumed_from") is None else None,
            )
            train_s[s] = float("nan") if total is None else float(total)  # over every session of the run
            curves[s] = {"num_timesteps": run_summary.get("num_timesteps"), **(run_summary.get("learning_curve") or {})}
    candidates = reference_candidates(rows)
    if getattr(args, "reference", None):
        if args.reference not in rows:
            raise ValueError(f"--reference {args.reference!r} is not a row; the rows are {sorted(rows)}")
        reference = args.reference
    else:
        reference = min(candidates, key=lambda k: rows[k]["pos_rmse_mm_mean"])
    improvement = {
        k: {
            "pos": interval(improvement_scores(agents, rows[k], "pos_rmse_mm")),
            "ori": interval(improvement_scores(agents, rows[k], "ori_rmse_deg")),
            **(
                {"force": interval(improvement_scores(agents, rows[k], "rms_interaction_force"))}
                if all("rms_interaction_force" in m for m in rows[k]["per_episode"])
                else {}
            ),
        }
        for k in rows
    }
    pooled = np.array([per_episode(agents[s]) for s in sorted(agents)])
    data = {
        "config": {**vars(args), "seeds": list(args.seeds)},
        "timesteps_default": p.get_default("timesteps"),
        "train_wall_s_per_seed": train_s,
        "learning_curve_per_seed": curves,
        "train_wall_s_this_run": wall if not args.skip_train else None,
        "eval_wall_s": time.time() - t_eval,
        "reference": reference,
        "reference_candidates": candidates,
        "max_reference_saturation": MAX_REFERENCE_SATURATION,
        "claim": improvement[reference],
        "base_row": base_row_label(args) if base_row_label(args) in rows else args.base,
        "base_gains": getattr(args, "base_gains_record", None),
        "agent_tuning": getattr(args, "agent_tuning_record", None),
        "claim_vs_base": improvement.get(base_row_label(args), improvement.get(args.base)),
        "improvement_vs": improvement,
        "residual_pos_rmse_mm": interval(pooled),
        "absolute_vs": {k: absolute_comparison(agents, rows[k]) for k in rows},
        "reward_shares": {
            **{k: reward_shares(r) for k, r in rows.items()},
            **{f"residual seed {s}": reward_shares(r) for s, r in agents.items()},
        },
        "rows": rows,
        "agents": {str(s): v for s, v in agents.items()},
        "agents_best_checkpoint": {str(s): v for s, v in best.items()},
        "claim_best_checkpoint": None
        if len(best) != len(agents)
        else {
            key: interval(improvement_scores(best, rows[reference], metric))
            for key, metric in (("pos", "pos_rmse_mm"), ("ori", "ori_rmse_deg"), ("force", "rms_interaction_force"))
            if all(metric in m for r in (rows[reference], *best.values()) for m in r["per_episode"])
        },
        "scratch": {str(s): v for s, v in scratch.items()},
    }
    write_json(str(out / "results.json"), data)
    profile_plot(rows, agents, out / "performance_profile.png")
    learning_curves(
        {f"residual seed {s}": d for (s, kind), d in runs.items() if kind == "residual"}, out / "learning_curves.png"
    )
    print_claim(data, rows, improvement, reference)
    print(f"wrote {out / 'results.json'}")
    return 0

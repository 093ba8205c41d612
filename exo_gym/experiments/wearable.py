"""The wearer's benchmark, part 2: each family's Pareto front and wearable point, judged on held-out episodes.

From the reports of ``exo-gym fronts`` (one per family, every trial of every sampler seed's study):

- the **front** of a family: its feasible trials (saturation within the bound, no unstable episode) that no other
  feasible trial of the family beats on both tracking J and RMS interaction force, pooled over the seeds;
- the **force budget**: the RMS interaction force of the paper's VDC-NAL gains on the same tuning episodes (the
  first, enqueued trial of every ``vdc-nal`` study), unless ``--force-budget`` gives one in N;
- a family's **wearable point** of one sampler seed: the feasible trial of that seed's study with the best J whose
  force is within the budget. Each seed's point is a repetition of the whole tuning procedure.

Every seed's wearable point and every family's default gains then run on the same ``--episodes`` held-out episodes
(seeds ``--seed`` …). The report gives, per family, the IQM and a 95 % interval of every metric over the
(sampler seed × episode) matrix, resampling seeds and episodes (``two_level_bootstrap_ci``), and each family's
improvement over the paper's gains on the same episodes, **in %, positive = the family's point is better** (lower
J, lower force), and each seed's point's intervals on its own beside the pooled ones (``per_seed``).

On an env with drives (ExoArm-v2) every seed's wearable point and every family's default also get their **delay
margin** on that env (``exo_gym.experiments.delay_margin.delay_margin``: the largest loop delay with saturation
≤ 1 % and no unstable episode, on the margin's own episodes, seeds 60 000…), and whether they limit-cycle at the
nominal delay; ``--no-delay-margin`` skips it.

    exo-gym wearable --fronts runs/fronts_001 --episodes 30      # runs/wearable_NNN/results.json + PNGs
"""

from __future__ import annotations

import argparse
import json
import math
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from exo_gym.experiments import search_spaces as spaces
from exo_gym.experiments.commandline import check_duration, checked_out
from exo_gym.experiments.tuning import ORI_WEIGHT_MM_PER_DEG

REFERENCE = "vdc-nal"
"""The family whose default (the paper's gains) sets the force budget and is the reference of the improvements."""

METRICS = (
    "tracking_j",
    "pos_rmse_mm",
    "ori_rmse_deg",
    "rms_interaction_force",
    "peak_interaction_force",
    "rms_human_torque",
    "human_at_cap",
    "saturation",
    "mech_power_w",
    "rms_jerk",
)
"""Per-episode metrics summarised for every row (``EpisodeLog.metrics`` plus tracking J)."""


def pareto_front(points: np.ndarray) -> np.ndarray:
    """Indices of the non-dominated rows of ``points`` (k, 2), both minimised, sorted by the first column. A point
    is dominated when another is no worse in both and better in one."""
    p = np.asarray(points, dtype=float)
    kept: list[int] = []
    for i in range(len(p)):
        others = np.delete(p, i, axis=0)
        dominated = np.any(np.all(others <= p[i], axis=1) & np.any(others < p[i], axis=1))
        if not dominated:
            kept.append(i)
    keep = np.array(kept, dtype=int)
    return keep[np.argsort(p[keep, 0], kind="stable")] if keep.size else keep


def load_fronts(folder: str | Path, families: tuple[str, ...] = spaces.FAMILIES) -> dict[str, dict[str, Any]]:
    """The ``exo-gym fronts`` reports ``folder/<family>.json`` present (a ValueError if none is)."""
    folder = Path(folder)
    out = {}
    for f in families:
        path = folder / f"{f}.json"
        if path.is_file():
            with open(path) as fh:
                out[f] = json.load(fh)
    if not out:
        raise ValueError(f"no fronts report (FAMILY.json for FAMILY in {families}) in {folder}")
    return out


def incomparable(reports: dict[str, dict[str, Any]]) -> str | None:
    """Why the families' reports cannot be compared (None if they can): every family must have been searched on
    the same env and tuning episodes, with the same constraint, trial budget and sampler seeds."""
    for key in ("env", "tuning_episodes", "max_saturation", "trials_per_seed", "seeds"):
        values = {f: r[key] for f, r in reports.items()}
        if len({json.dumps(v, sort_keys=True) for v in values.values()}) != 1:
            return f"the fronts reports differ in {key}: {values}"
    return None


def default_trial(report: dict[str, Any], seed: str) -> dict[str, Any] | None:
    """The study's trial with the family's default parameters (its first, enqueued trial)."""
    d = report["default_params"]
    return next((t for t in report["studies"][seed]["trials"] if t["params"] == d), None)


def force_budget(reports: dict[str, dict[str, Any]]) -> float:
    """The RMS interaction force (N) of the paper's gains on the tuning episodes (the reference family's default
    trial, the same in every seed's study)."""
    if REFERENCE not in reports:
        raise ValueError(f"the force budget is the {REFERENCE} default's force: give its report or --force-budget")
    rep = reports[REFERENCE]
    values = [t["values"][1] for s in rep["studies"] if (t := default_trial(rep, s)) is not None]
    if not values:
        raise ValueError(f"the {REFERENCE} report has no trial at the default gains")
    return float(values[0])


def wearable_trial(trials: list[dict[str, Any]], budget: float) -> dict[str, Any] | None:
    """The feasible trial with the lowest J whose force is at most ``budget`` (None if there is none)."""
    ok = [t for t in trials if t["feasible"] and t["values"][1] <= budget]
    return min(ok, key=lambda t: t["values"][0]) if ok else None


def best_so_far(trials: list[dict[str, Any]], budget: float, n: int) -> list[float | None]:
    """The wearable J after each of the first ``n`` trials (by trial number; None while none qualifies)."""
    out: list[float | None] = []
    best = math.inf
    by_number = sorted(trials, key=lambda t: t["number"])
    for k in range(n):
        if k < len(by_number):
            t = by_number[k]
            if t["feasible"] and t["values"][1] <= budget:
                best = min(best, t["values"][0])
        out.append(best if math.isfinite(best) else None)
    return out


def select(reports: dict[str, dict[str, Any]], budget: float) -> dict[str, Any]:
    """Per family: the front (pooled over seeds), every seed's wearable point and best-so-far curve, and the
    parameters of each point that sit at a bound of the search space."""
    out = {}
    for family, rep in reports.items():
        pooled = [dict(t, sampler_seed=int(s)) for s, st in rep["studies"].items() for t in st["trials"]]
        feasible = [t for t in pooled if t["feasible"]]
        idx = pareto_front(np.array([t["values"] for t in feasible])) if feasible else np.array([], int)
        points = {}
        for s, st in rep["studies"].items():
            t = wearable_trial(st["trials"], budget)
            if t is not None:
                points[s] = {
                    "trial": t["number"],
                    "values": t["values"],
                    "params": t["params"],
                    "at_bounds": spaces.at_bounds(family, t["params"], 7),
                }
        out[family] = {
            "n_trials": {s: len(st["trials"]) for s, st in rep["studies"].items()},
            "n_feasible": {s: sum(t["feasible"] for t in st["trials"]) for s, st in rep["studies"].items()},
            "front": [
                {"values": feasible[i]["values"], "sampler_seed": feasible[i]["sampler_seed"]} for i in idx.tolist()
            ],
            "wearable": points,
            "best_so_far": {
                s: best_so_far(st["trials"], budget, rep["trials_per_seed"]) for s, st in rep["studies"].items()
            },
        }
    return out


def episode_matrix(rows: list[list[dict[str, float]]], key: str) -> np.ndarray:
    """(runs, episodes) of one metric from per-episode metric dicts (tracking J computed here)."""

    def value(m: dict[str, float]) -> float:
        if key == "tracking_j":
            return float(m["pos_rmse_mm"] + ORI_WEIGHT_MM_PER_DEG * m["ori_rmse_deg"])
        return float(m[key])

    return np.array([[value(m) for m in run] for run in rows])


def interval(x: np.ndarray, seed: int = 0) -> dict[str, Any]:
    """IQM and its 95 % two-level bootstrap interval of a (runs, episodes) matrix, and the plain mean
    (``statistics.iqm_interval``)."""
    from exo_gym.experiments.statistics import iqm_interval

    out = iqm_interval(x, seed)
    out.pop("bootstrap")
    return out


def improvement(candidate: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Per-episode improvement in % of every candidate run over the reference on the same episode
    (``statistics.improvement_pct``: positive = the candidate is lower, i.e. better)."""
    from exo_gym.experiments.statistics import improvement_pct

    return improvement_pct(candidate, np.asarray(reference, dtype=float)[None, :])


def held_out(
    reports: dict[str, dict[str, Any]], chosen: dict[str, Any], args: argparse.Namespace
) -> dict[str, dict[str, Any]]:
    """Every family's default and every seed's wearable point on the held-out episodes: per-episode metrics."""
    from exo_gym.experiments.evaluation import evaluate_controllers

    env = next(iter(reports.values()))["env"]
    rows: dict[str, dict[str, Any]] = {}
    for family in reports:
        runs = [("default", spaces.default_params(family, 7))]
        runs += [(f"seed{s}", p["params"]) for s, p in chosen[family]["wearable"].items()]
        for label, params in runs:
            s = evaluate_controllers(
                [family],
                episodes=args.episodes,
                seed=args.seed,
                episode_duration=args.duration,
                progress=not args.no_progress,
                controller_kwargs=spaces.controller_kwargs(family, params, 7),
                env_id=env,
            )[family]
            rows.setdefault(family, {})[label] = {
                "params": params,
                "per_episode": [{k: m[k] for k in METRICS if k in m} for m in s["per_episode"]],
                "unstable": s["unstable"],
                "seeds": s["seeds"],
            }
    return rows


PER_SEED_METRICS = ("tracking_j", "pos_rmse_mm", "rms_interaction_force", "saturation")
"""The metrics of each seed's point reported on its own (``summarise``'s ``per_seed``)."""


def summarise(rows: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """Per family: its default's and its wearable points' intervals of every metric (pooled over the sampler
    seeds), each seed's point's own intervals of ``PER_SEED_METRICS`` (``per_seed``: over its episodes), and the
    improvements over the paper's gains (the reference family's default) in % (positive: better)."""
    ref = rows[REFERENCE]["default"]["per_episode"] if REFERENCE in rows else None
    out: dict[str, Any] = {}
    for family, runs in rows.items():
        points = [r["per_episode"] for k, r in runs.items() if k != "default"]
        present = [
            k for k in METRICS if k == "tracking_j" or all(k in m for r in runs.values() for m in r["per_episode"])
        ]
        entry: dict[str, Any] = {
            "default": {k: interval(episode_matrix([runs["default"]["per_episode"]], k)) for k in present},
            "unstable": {k: r["unstable"] for k, r in runs.items()},
        }
        if points:
            entry["wearable"] = {k: interval(episode_matrix(points, k)) for k in present}
            entry["per_seed"] = {
                label: {k: interval(episode_matrix([r["per_episode"]], k)) for k in PER_SEED_METRICS if k in present}
                for label, r in runs.items()
                if label != "default"
            }
            if ref is not None:
                entry["improvement_over_paper_pct"] = {
                    k: interval(improvement(episode_matrix(points, k), episode_matrix([ref], k)[0]))
                    for k in ("tracking_j", "pos_rmse_mm", "rms_interaction_force", "peak_interaction_force")
                }
        out[family] = entry
    return out


def margins(env: str, chosen: dict[str, Any], args: argparse.Namespace) -> dict[str, Any]:
    """The delay margin (``delay_margin.delay_margin`` on ``env``) of every family's default gains and of every
    sampler seed's wearable point: {"config": the margin's budget, "rows": {family: {"default" | "seedS": margin}}};
    on an env without drives (no delay to vary) {"skipped": why}."""
    from exo_gym.experiments import delay_margin as dm

    if not dm.has_drives(env):
        return {"skipped": f"{env} has no drives (the ideal exo): no loop delay to vary"}
    out: dict[str, Any] = {
        "config": {
            "env": env,
            "max_delay": args.max_delay,
            "episodes": args.margin_episodes,
            "duration_s": args.margin_duration,
            "first_seed": dm.SEED,
            "nominal_delay_steps": dm.NOMINAL_DELAY,
            "max_saturation": dm.MAX_SATURATION,
        },
        "rows": {},
    }
    for family, sel in chosen.items():
        runs = [("default", spaces.default_params(family, 7))]
        runs += [(f"seed{s}", p["params"]) for s, p in sel["wearable"].items()]
        for label, params in runs:
            with warnings.catch_warnings():  # the NAL's κ warning of a small γ: the margin judges the outcome
                warnings.simplefilter("ignore", RuntimeWarning)
                m = dm.delay_margin(
                    family,
                    spaces.controller_kwargs(family, params, 7),
                    max_delay=args.max_delay,
                    episodes=args.margin_episodes,
                    duration=args.margin_duration,
                    env_id=env,
                )
            m.pop("controller_kwargs")  # the gains are the point's (selection, held_out)
            out["rows"].setdefault(family, {})[label] = m
            if not args.no_progress:
                print(f"{family} {label}: delay margin {dm.margin_text(m)} ms", flush=True)
    return out


def _export_key(item: tuple[str, dict[str, Any]], margins: dict[str, Any]) -> tuple[bool, float]:
    """The order of a family's sampler-seed points for export: those without a limit cycle at the nominal delay (by
    their margin, measured on the margin's own episodes, not the held-out ones) first, then the lowest tuning J."""
    seed, point = item
    m = margins.get(f"seed{seed}")
    return (bool(m is not None and m["limit_cycle_at_nominal"]), point["values"][0])


def write_points(chosen: dict[str, Any], folder: Path, margin_rows: dict[str, Any] | None = None) -> dict[str, Any]:
    """Each family's wearable point over its sampler seeds as ``folder/<family>.json`` = ``{"wearable_point":
    {"controller", "controller_kwargs", …}}``, the file ``exo-gym train --base-gains`` and ``exo-gym headline
    --base-gains`` read: the lowest tuning J of the seeds' points without a limit cycle at the nominal delay (by their
    margins, when ``margin_rows`` (``margins``' rows) has them; chosen without the held-out episodes), with its delay
    margin; and the best family by the same rule. Returns {family: file, "best_family": name}."""
    from exo_gym.experiments.reporting import write_json

    files: dict[str, Any] = {}
    best: tuple[tuple[bool, float], str] | None = None
    for family, sel in chosen.items():
        if not sel["wearable"]:
            continue
        margins = (margin_rows or {}).get(family, {})
        seed, p = min(sel["wearable"].items(), key=lambda kv: _export_key(kv, margins))
        point = {
            "controller": family,
            "controller_kwargs": spaces.controller_kwargs(family, p["params"], 7),
            "params": p["params"],
            "sampler_seed": int(seed),
            "trial": p["trial"],
            "tuning_values": p["values"],
            "rule": "the lowest tuning J of the sampler seeds' points without a limit cycle at the nominal delay",
        }
        m = (margin_rows or {}).get(family, {}).get(f"seed{seed}")
        if m is not None:
            point["delay_margin_ms"] = m["delay_margin_ms"]
            point["limit_cycle_at_nominal"] = m["limit_cycle_at_nominal"]
        path = folder / f"{family}.json"
        write_json(str(path), {"wearable_point": point})
        files[family] = str(path)
        key = _export_key((seed, p), margins)  # a family whose every point limit-cycles is not the best
        if best is None or key < best[0]:
            best = (key, family)
    files["best_family"] = best[1] if best else None
    return files


def from_args(args: argparse.Namespace, p: argparse.ArgumentParser) -> dict[str, Any]:
    """``exo-gym wearable`` on its parsed ``args`` (``p``: its parser, for the usage errors)."""
    from exo_gym.experiments.front_plots import plot_best_so_far, plot_fronts
    from exo_gym.experiments.reporting import write_json

    if args.episodes < 1:
        p.error(f"--episodes must be >= 1, got {args.episodes}")
    if args.force_budget is not None and not (math.isfinite(args.force_budget) and args.force_budget > 0):
        p.error(f"--force-budget must be > 0 N, got {args.force_budget}")
    if (why := check_duration(args.duration)) is not None:
        p.error(why)
    if not 0 <= args.max_delay <= 100 or args.margin_episodes < 1:
        p.error(f"--max-delay in 0…100 and --margin-episodes >= 1, got {args.max_delay}, {args.margin_episodes}")
    if (why := check_duration(args.margin_duration)) is not None:
        p.error(f"--margin-duration: {why}")
    out = Path(checked_out(p, args.out, "wearable"))  # before the held-out episodes
    try:
        reports = load_fronts(args.fronts)
        budget = args.force_budget if args.force_budget is not None else force_budget(reports)
    except ValueError as exc:
        p.error(str(exc))
    if why := incomparable(reports):
        p.error(why)
    first = next(iter(reports.values()))["tuning_episodes"]
    tune = range(first["first_seed"], first["first_seed"] + first["episodes"])
    if set(tune) & set(range(args.seed, args.seed + args.episodes)):
        p.error(
            f"held-out seeds {args.seed}…{args.seed + args.episodes - 1} overlap the tuning episodes "
            f"{tune.start}…{tune.stop - 1}"
        )
    chosen = select(reports, budget)
    result: dict[str, Any] = {
        "env": next(iter(reports.values()))["env"],
        "force_budget_N": budget,
        "force_budget_source": "--force-budget" if args.force_budget is not None else f"{REFERENCE} default gains",
        "sign_convention": "improvement in %, positive = better (lower) than the paper's gains on the same episode",
        "tuning": {
            f: {
                "trials_per_seed": r["trials_per_seed"],
                "seeds": r["seeds"],
                "objectives": r["objectives"],
                "constraints": r["constraints"],
                "max_saturation": r["max_saturation"],
                "n_parameters": r["search_space"]["n_parameters"],
                "n_per_joint": r["search_space"]["n_per_joint"],
                "n_shared": r["search_space"]["n_shared"],
                "episodes": r["tuning_episodes"],
            }
            for f, r in reports.items()
        },
        "selection": chosen,
        "held_out_config": {"episodes": args.episodes, "first_seed": args.seed, "duration_s": args.duration},
    }
    if not (args.no_eval or args.no_delay_margin):
        result["delay_margin"] = margins(result["env"], chosen, args)
    result["points"] = write_points(chosen, out / "points", result.get("delay_margin", {}).get("rows"))
    plot_fronts(reports, chosen, budget, str(out / "pareto.png"))
    plot_best_so_far(chosen, str(out / "best_so_far.png"))
    if not args.no_eval:
        rows = held_out(reports, chosen, args)
        result["held_out"] = rows
        result["summary"] = summarise(rows)
        print_summary(result)
    write_json(str(out / "results.json"), result)
    print(f"wrote {out}/results.json, pareto.png, best_so_far.png")
    return result


def seed_margins(result: dict[str, Any], family: str) -> dict[str, Any]:
    """{"seedS": margin} of ``family``'s wearable points (empty without margins)."""
    rows = result.get("delay_margin", {}).get("rows", {}).get(family, {})
    return {k: m for k, m in rows.items() if k != "default"}


def print_summary(result: dict[str, Any]) -> None:
    """The console's table: per family the pooled held-out J and force, and each seed's point's delay margin (ms;
    "(limit cycle at N)" when it fails at the nominal delay N)."""
    from exo_gym.experiments.delay_margin import margin_text

    print(f"force budget {result['force_budget_N']:.2f} N ({result['force_budget_source']})")
    if "skipped" in result.get("delay_margin", {}):
        print(f"no delay margins: {result['delay_margin']['skipped']}")
    for family, e in result["summary"].items():
        w = e.get("wearable")
        if w is None:
            print(f"{family:16s} no wearable point")
            continue
        j, f = w["tracking_j"], w["rms_interaction_force"]
        ms = seed_margins(result, family)
        margin = f"  delay margin per seed (ms) {'; '.join(margin_text(m) for m in ms.values())}" if ms else ""
        print(
            f"{family:16s} J IQM {j['iqm']:.2f} [{j['ci95'][0]:.2f}, {j['ci95'][1]:.2f}]  "
            f"force {f['iqm']:.2f} N [{f['ci95'][0]:.2f}, {f['ci95'][1]:.2f}]{margin}"
        )

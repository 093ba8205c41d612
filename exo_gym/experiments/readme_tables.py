"""Rewrite the generated blocks of README.md and of the pages under docs/ from the JSON the project's commands
saved in results/ (never by hand).

    exo-gym readme [--results results] [--readme README.md] [--check]      (or python scripts/update_readme.py)

Each block sits between ``<!-- BEGIN:name -->`` and ``<!-- END:name -->`` in the README or in one page of the
``docs/`` folder beside it (``pages``); a block is written wherever its markers are, and each name has one home.
``SECTIONS`` names each block's JSON file under results/ and its writer (a block whose JSON is missing is left as
it is); ``STATIC_SECTIONS`` are the blocks made from the code itself (the env ids from Gymnasium's registry), and
a caller may add more (``agents.results`` adds the command list of ``exo-gym --help``). ``--check`` writes nothing
and fails if a page is out of date. Prose lines are wrapped at ``WIDTH`` characters; table rows are not.
"""

from __future__ import annotations

import argparse
import functools
import json
import re
import textwrap
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from controllers.registry import LAWS
from exo_gym.experiments.generalisation import improvement_over
from exo_gym.experiments.reporting import COUPLING_LABELS
from exo_gym.experiments.statistics import improvement_pct

ROOT = Path.cwd()
"""The repository root the defaults refer to: the working directory (run from the clone's top level)."""


def _pm(r: dict[str, Any], key: str, spec: str = ".2f") -> str:
    return f"{format(r[f'{key}_mean'], spec)} ± {format(r[f'{key}_std'], spec)}"


def _num(x: Any, spec: str) -> str:
    return "–" if x is None else format(x, spec)


def _pct(x: Any) -> str:
    return "–" if x is None or x != x else f"{100 * x:.1f} %"


def soak_section(
    data: dict[str, Any], source: str, results_dir: Path, folder: str = "soak", wearer: str | None = None
) -> list[str]:
    """The soak benchmark (scripts/soak.py): every results/<folder>/*.json (of v1's ``wearer`` only, if given), the
    paper's law beside the robust one; the strapped wearer's (v1) with the largest coupling force of each cell."""
    files = sorted((results_dir / folder).glob("*.json"))
    if wearer is not None:
        files = [f for f in files if json.loads(f.read_text())["config"].get("wearer", "strapped") == wearer]
    cells = [c for f in files for c in json.loads(f.read_text())["cells"]]
    from exo_gym.experiments.soak import ACTIONS, INTENTS

    order = {law: k for k, law in enumerate(LAWS)}  # the law registry's order
    env = cells[0].get("env", "ExoArm-v0") if cells else "ExoArm-v0"
    v1 = env == "ExoArm-v1"
    cells.sort(key=lambda c: (INTENTS.index(c["intent"]), ACTIONS.index(c["actions"]), order.get(c["law"], 9)))
    rows = [
        f"From `{', '.join(str(f.relative_to(results_dir.parent)) for f in files)}`; 10 s episodes of "
        f"{env.replace('ExoArm', 'ExoArmResidual')}, seeds from 20 000 (the same per cell for both laws).",
        "",
        "| intent | residual | law | episodes | unstable | escaped exceptions | min λ(L̂) over all steps | "
        "max mass-estimate ratio | substeps at a torque limit |" + (" largest coupling force (N) |" if v1 else ""),
        "|---|---|---|---|---|---|---|---|---|" + ("---|" if v1 else ""),
    ]
    for c in cells:
        rows.append(
            f"| {c['intent']} | {c['actions']} | {c['law']} | {c['episodes']} | {c['unstable']} | "
            f"{c['escaped_exceptions']} | {c['min_eig_L']:.2e} | {c['max_mass_ratio']:.3g} | {_pct(c['saturation'])} |"
            + (f" {c['max_interaction_force']:.0f} |" if v1 else "")
        )
    total = {law: [c for c in cells if c["law"] == law] for law in order}
    for law, cs in total.items():
        resist = [c for c in cs if c["intent"] in ("reach", "random")]
        if resist:
            rows.append("")
            rows.append(
                f"**{law}**, reach and random intent: {sum(c['unstable'] for c in resist)} unstable of "
                f"{sum(c['episodes'] for c in resist)} episodes, {sum(c['escaped_exceptions'] for c in resist)} "
                f"escaped exceptions, largest mass-estimate ratio {max(c['max_mass_ratio'] for c in resist):.3g}."
            )
    return rows


def controller_table(results: dict[str, dict[str, Any]]) -> list[str]:
    """A controller table in Markdown, the columns of the console's (``reporting.CONTROLLER_COLUMNS``)."""
    from exo_gym.experiments.reporting import controller_columns

    columns = controller_columns(results)
    headers = ["controller", *(h for h, _ in columns)]
    rows = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
    for name, r in results.items():
        rows.append("| " + " | ".join([name, *(cell(r) for _, cell in columns)]) + " |")
    return rows


def baseline_section(data: dict[str, Any], source: str, results_dir: Path) -> list[str]:
    cfg = data.get("config", {})
    results = {k: v for k, v in data.items() if k != "config"}
    env = cfg.get("env", "ExoArm-v0")
    wearer = "the strapped wearer" if env == "ExoArm-v1" else f"human `{cfg.get('human', '?')}`"
    head = (
        f"{env}: {cfg.get('episodes', '?')} held-out episodes (seeds {cfg.get('seed', 0)}…), {wearer}"
        f"{', intent ' + repr(cfg['intent']) if cfg.get('intent') else ''}, mean ± std over episodes; from `{source}`."
    )
    return [head, "", *controller_table(results)]


def paper_section(data: dict[str, Any], source: str, results_dir: Path) -> list[str]:
    f3, exo = data["fig3"], data["exo"]
    paper = exo["paper"]
    joint_rmse = lambda r: ", ".join(f"{x:.2e}" for x in r["rmse_rad"])  # noqa: E731
    lines = [
        f"From `{source}`.",
        "",
        "**Fig. 3** (3-DoF RRR, every joint tracking sin t from rest, same control gains for both laws): RMSE per "
        "joint over the last half of the run, and the adaptation's tuning parameters.",
        "",
        "| law | RMSE joints 1, 2, 3 (rad) | first-second RMSE (rad) | min λ(L̂) | gains | bounds |",
        "|---|---|---|---|---|---|",
    ]
    for label, r in (("projection (Zhu)", f3["projection"]), ("NAL", f3["nal"]), *f3.get("stress", {}).items()):
        first = ", ".join(f"{x:.2e}" for x in r["first_second_rmse_rad"])
        lines.append(
            f"| {label} | {joint_rmse(r)} | {first} | {r['min_eig_L']:.2e} | {r['n_gains_law']} | {r['n_bounds_law']} |"
        )
    lines += [
        "",
        f"**Exoskeleton** with the paper's gains (ξ = 25 I, K_B = 1.2, k_a = 0.1, γ = γ_a = 10), {exo['episodes']} "
        f"episodes of {exo['duration_s']:g} s, default human (RMS handle force {exo['rms_human_force']:.1f} N):",
        "",
        "| | position RMSE (mm) | orientation RMSE (deg) |",
        "|---|---|---|",
        f"| paper, hardware (Sec. V) | {_pm(paper, 'pos_rmse_mm', '.1f')} | {_pm(paper, 'ori_rmse_deg')} |",
        f"| this simulation, VDC-NAL | {_pm(exo, 'pos_rmse_mm', '.1f')} | {_pm(exo, 'ori_rmse_deg')} |",
    ]
    if "human_ablation" in exo:
        lines += [
            "",
            "Which part of the simulated person costs the orientation accuracy (VDC-NAL, same episodes):",
            "",
            "| simulated person | position RMSE (mm) | orientation RMSE (deg) | RMS handle force (N) |",
            "|---|---|---|---|",
        ]
        lines += [
            f"| {label} | {_pm(r, 'pos_rmse_mm')} | {_pm(r, 'ori_rmse_deg')} | {r['rms_human_force']:.1f} |"
            for label, r in exo["human_ablation"].items()
        ]
    return lines


def _ci(c: dict[str, Any], unit: str = " %") -> str:
    if c.get("iqm") is None:
        return "– (a score is not finite)"
    return f"{c['iqm']:+.1f}{unit} (95 % CI {c['ci95'][0]:+.1f} … {c['ci95'][1]:+.1f}{unit})"


def _residual_env(cfg: dict[str, Any]) -> str:
    env = cfg.get("env") or "ExoArm-v0"
    return env.replace("ExoArm-", "ExoArmResidual-")


def _gains_source(data: dict[str, Any]) -> str:
    g = data.get("base_gains") or {}
    src = g.get("sources") if isinstance(g, dict) else None
    return ", ".join(f"`{x}`" for x in src) if src else "the tuned base"


def headline_seeds_section(data: dict[str, Any], source: str, results_dir: Path) -> list[str]:
    """The N-seed headline (agents/headline_seeds.py)."""
    cfg, ref = data["config"], data["reference"]
    seeds = cfg["seeds"]
    rows = dict(data["rows"])
    agents = data["agents"]
    walls = [w for w in data["train_wall_s_per_seed"].values() if w == w]
    all_walls = len(walls) == len(data["train_wall_s_per_seed"])
    pooled = data["residual_pos_rmse_mm"]
    base = data.get("base_row") or "vdc-nal-robust"
    lines = [
        f"{cfg['algo'].upper()} residual agents on {_residual_env(cfg)} (base `{base}`"
        f", {'gains of ' + _gains_source(data) if data.get('base_gains') else 'paper gains'}), "
        + _steps_text(data)
        + f", training seeds {', '.join(map(str, seeds))}; "
        f"{cfg['episodes']} held-out episodes (seeds {cfg['eval_seed']}…), human `{cfg['human']}`; training "
        + (
            f"{sum(walls) / 60:.0f} min of process time in all (two at a time)"
            if all_walls and sum(walls) >= 30.0
            else "time not summed (the runs were resumed; each run's config.json has its last start's)"
        )
        + f"; from `{source}`."
        + _agent_tuning_text(data),
    ]
    if data.get("timesteps_default") and cfg["timesteps"] < data["timesteps_default"]:
        lines[-1] += (
            f" The compute budget (a shared 2-core machine) forced {cfg['timesteps']} steps per agent, "
            f"below the headline's default of {data['timesteps_default']}."
        )
    lines += [
        "",
        *controller_table({**rows, **{f"residual-{cfg['algo']} seed {s}": a for s, a in agents.items()}}),
        "",
        f"**Residual agents vs the better wearable VDC-NAL row (`{ref}`, {rows[ref]['pos_rmse_mm_mean']:.2f} mm; "
        f"candidates: {', '.join(f'`{c}`' for c in data['reference_candidates'])}), position RMSE "
        f"improvement per episode, interquartile mean over {len(agents)} seeds × {cfg['episodes']} episodes: "
        f"{_ci(data['claim']['pos'])}**; orientation RMSE {_ci(data['claim']['ori'])}. The residual agents' "
        f"position RMSE: IQM {pooled['iqm']:.2f} mm (95 % CI {pooled['ci95'][0]:.2f} … {pooled['ci95'][1]:.2f}). "
        "Positive: the agent has the lower error. Mean improvement per seed: "
        + ", ".join(f"{x:+.1f} %" for x in data["claim"]["pos"]["per_seed_mean"])
        + ". Substeps with a joint at its "
        f"torque limit: `{ref}` {100 * rows[ref]['saturation']:.1f} %, the residual agents "
        f"{100 * sum(a['saturation'] for a in agents.values()) / len(agents):.1f} % (mean over seeds). Wearable: no "
        "unstable held-out episode (its RMSE would cover a shorter run) and a joint at its torque limit in at most "
        f"{100 * data.get('max_reference_saturation', 0.05):g} % of the substeps"
        + (
            "; the other tuned rows, which hold the torques at their limits most of the time, are in the table below "
            "with the agents' standing against them."
            if any(r.get("saturation", 0.0) > data.get("max_reference_saturation", 0.05) for r in rows.values())
            else "; every row's standing is in the table below."
        ),
        "",
        "| against | its position RMSE (mm) | position improvement, IQM (95 % CI) | orientation improvement | "
        "RMS interaction force improvement |",
        "|---|---|---|---|---|",
    ]
    for k, v in data["improvement_vs"].items():
        force = _ci(v["force"]) if "force" in v else "–"
        lines.append(f"| {k} | {_pm(rows[k], 'pos_rmse_mm')} | {_ci(v['pos'])} | {_ci(v['ori'])} | {force} |")
    if "force" in data["claim"]:
        lines += ["", _answer(ref, data["claim"], bool(cfg.get("reference")))]
    lines += absolute_lines(data, ref) + reward_share_lines(data)
    best = data.get("claim_best_checkpoint")
    if best and "force" in best:
        lines += [
            "",
            f"Each agent at its best periodic-evaluation checkpoint instead (EvalCallback's `best/best_model.zip`, "
            f"chosen on the periodic-evaluation episodes, seeds 10 000…, not the held-out ones), against `{ref}`: "
            f"position RMSE {_ci(best['pos'])}, orientation {_ci(best['ori'])}, RMS interaction force "
            f"{_ci(best['force'])}.",
        ]
    lines += [
        "",
        f"Performance profile: `{Path(source).parent}/performance_profile.png`; learning curves: "
        f"`{Path(source).parent}/learning_curves.png`. "
        + (
            "Two-level bootstrap: seeds and episodes resampled"
            if "bootstrap" in data["claim"]["pos"]
            else "Stratified bootstrap over seeds within each episode"
        )
        + ", 5000 replicates (`exo_gym/experiments/statistics.py`).",
    ]
    return lines


_UNITS = {"pos_rmse_mm": ("position RMSE", "mm", ".4f"), "ori_rmse_deg": ("orientation RMSE", "deg", ".4f"),
          "rms_interaction_force": ("RMS interaction force", "N", ".2f")}  # fmt: skip


def absolute_lines(data: dict[str, Any], ref: str) -> list[str]:
    """The agents' differences from the reference in absolute units beside each metric's margin of practical
    equivalence and the verdict (``agents.headline_seeds.absolute_comparison``; absent in older results)."""
    comp = (data.get("absolute_vs") or {}).get(ref)
    if not comp:
        return []
    lines = [
        "",
        f"In absolute units, agent − `{ref}` per episode (IQM over seeds × episodes, 95 % CI; negative: the agent "
        "lower), against a margin of practical equivalence:",
        "",
        "| metric | difference | margin | why this margin | verdict |",
        "|---|---|---|---|---|",
    ]
    for key, c in comp.items():
        name, unit, spec = _UNITS.get(key, (key, "", ".4g"))
        lo, hi = c["ci95"]
        iv = "–" if c["iqm"] is None else f"{c['iqm']:+{spec}} [{lo:+{spec}}, {hi:+{spec}}] {unit}"
        lines.append(f"| {name} | {iv} | ±{c['margin']:{spec}} {unit} | {c['margin_reason']} | {c['verdict']} |")
    verdicts = {k: c["verdict"] for k, c in comp.items()}
    pos, force = verdicts.get("pos_rmse_mm"), verdicts.get("rms_interaction_force")
    if pos is not None:
        lines += [
            "",
            f"**In absolute units the residual agents are {pos} than `{ref}` on position"
            + (f" and {force} on interaction force" if force is not None else "")
            + ' ("equivalent": the whole interval inside the margin; "inconclusive": it straddles a margin\'s '
            "edge).**",
        ]
    return lines


def reward_share_lines(data: dict[str, Any]) -> list[str]:
    """Each row's mean return and each reward term's share of it (the agents' reward weights on every row)."""
    shares = data.get("reward_shares")
    if not shares or not any(shares.values()):
        return []
    terms = next(v["shares"] for v in shares.values() if v)
    lines = [
        "",
        "The return per held-out episode and each reward term's share of it (every row under the agents' reward "
        f"weights, interaction weight {data['config'].get('interaction_weight')}):",
        "",
        "| row | return (mean) | " + " | ".join(f"{t} share" for t in terms) + " |",
        "|---|---|" + "---|" * len(terms),
    ]
    for row, v in shares.items():
        if v:
            cells = " | ".join(_pct(v["shares"][t]) for t in terms)
            lines.append(f"| {row} | {v['return_mean']:.2f} | {cells} |")
    return lines


def tuning_section(data: dict[str, Any], source: str, results_dir: Path) -> list[str]:
    """The tuned classical baselines (results/tuning/*.json, scripts/tune.py)."""
    lines = [
        "Each target tuned on tuning episodes only (seeds from 50 000; J = position RMSE in mm + 1.745 × "
        "orientation RMSE in deg, the reward's weighting), the winner and the default gains then on the baseline's "
        "held-out episodes (seeds 0…). From `results/tuning/<target>.json`.",
        "",
        "| study (target) | trials (complete / pruned) | tuning episodes per trial | default gains: J | tuned: J | "
        "held-out default: position (mm), orientation (deg) | held-out tuned: position (mm), orientation (deg) | "
        "tuned: peak τ (N·m), substeps at a torque limit, unstable | tuned gains |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for path in sorted((results_dir / "tuning").glob("*.json")):
        d = json.loads(path.read_text())
        ho = d["held_out"]
        gains = ", ".join(f"{k} = {v:.3g}" for k, v in d["best_params"].items())
        cell = lambda r: f"{_pm(r, 'pos_rmse_mm')}, {_pm(r, 'ori_rmse_deg')}"  # noqa: E731
        dv = "–" if d.get("default_value") is None else f"{d['default_value']:.2f}"
        t = ho["tuned"]
        frac = t.get("saturation")
        sat = "–" if frac is None or frac != frac else f"{100 * frac:.1f} %"
        lines.append(
            f"| {d['study']} ({d['target']}) | {d['n_trials']} ({d['n_complete']} / {d['n_pruned']}) | "
            f"{d['config']['episodes']} | {dv} | {d['best_value']:.2f} | {cell(ho['default'])} "
            f"({ho['default']['episodes']} ep.) | {cell(t)} | {t['peak_torque']:.1f}, {sat}, "
            f"{t['unstable']}/{t['episodes']} | {gains} |"
        )
    return lines


def generalisation_section(data: dict[str, Any], source: str, results_dir: Path) -> list[str]:
    """The agent on people it was not trained with (exo_gym/experiments/generalisation.py)."""
    cfg = data["config"]
    names = list(next(iter(data["results"].values())))
    agents = data["agents"]
    lines = [
        f"{cfg['episodes']} held-out episodes (seeds {cfg['seed']}…) per condition, the same for every row; position "
        f"RMSE (mm) / orientation RMSE (deg), mean over episodes; improvement of the agent over its own controller "
        f"alone (vdc-nal-robust; positive: the agent is better); from `{source}`.",
        "",
        "| person | "
        + " | ".join(names)
        + " | "
        + " | ".join(f"{a} improvement over vdc-nal-robust" for a in agents)
        + " |",
        "|---|" + "---|" * (len(names) + len(agents)),
    ]
    for label, rows in data["results"].items():
        cells = [
            f"{rows[n]['pos_rmse_mm_mean']:.2f} / {rows[n]['ori_rmse_deg_mean']:.2f}"
            + (f" ({rows[n]['unstable']} unstable)" if rows[n]["unstable"] else "")
            for n in names
        ]
        ch = [
            f"{improvement_over(rows, a, 'vdc-nal-robust'):+.1f} % / "
            f"{improvement_over(rows, a, 'vdc-nal-robust', 'ori_rmse_deg'):+.1f} %"
            for a in agents
        ]
        lines.append(f"| {label} | " + " | ".join(cells) + " | " + " | ".join(ch) + " |")
    return lines


def _default_feasibility(data: dict[str, Any]) -> str:
    """', infeasible: …' when the default parameters' trial broke a constraint (which ones, by how much), else ''."""
    default = next((t for t in data["trials"] if t["params"] == data["default_params"]), None)
    cons = None if default is None else data.get("trial_constraints", {}).get(str(default["number"]))
    broken = [f"{n} {v:+.4f}" for n, v in zip(data["constraints"], cons or [], strict=False) if v > 0]
    return f", infeasible: {', '.join(broken)}" if broken else ""


def residual_tuning_section(data: dict[str, Any], source: str, results_dir: Path) -> list[str]:
    """The residual agent's residual scale and SAC hyperparameters (agents/tuning.py, target residual-sac)."""
    cfg, space = data["config"], data["search_space"]
    lines = [
        f"`{data['env_id']}`, {data['algo']} over `{data['base']['controller']}`"
        + (f" at the gains of `{data['base']['sources'][0].split(' ', 1)[-1]}`" if data["base"].get("sources") else "")
        + f", reward interaction weight {data['interaction_weight']}. {data['n_trials']} trials ({data['n_complete']} "
        f"complete, {data['n_pruned']} pruned by the median pruner, {data['n_feasible']} feasible) of "
        f"{cfg['timesteps']} training steps; each scored every {cfg['eval_every']} steps by J on {cfg['episodes']} "
        f"tuning episodes of {cfg['duration']:g} s (seeds {cfg['tuning_seed']}…); the value is the last "
        f"evaluation's J. Constraints: {data['constraint_definition']}; the force budget "
        f"{data['force_budget_n']:.2f} N is {data['force_budget_source']}. The base alone on the same episodes: J "
        f"{data['base_tuning_j']:.3f}, RMS interaction force {data['base_tuning_force_n']:.2f} N. "
        f"Best{'' if data.get('best_feasible', True) else ' (no trial feasible: the lowest J of all)'}: trial "
        f"{data['best_trial']}, J {data['best_value']:.3f} (the default's: "
        + ("–" if data.get("default_value") is None else f"{data['default_value']:.3f}")
        + _default_feasibility(data)
        + f"). From `{source}`.",
        "",
        "| parameter | range | default | tuned |",
        "|---|---|---|---|",
    ]
    for k, (lo, hi, log) in space.items():
        lines.append(
            f"| {k} | {lo:g} … {hi:g}{' (log)' if log else ''} | {data['default_params'][k]:.3g} | "
            f"{data['best_params'][k]:.3g} |"
        )
    ho = data["held_out"]
    lines += [
        "",
        f"A fresh agent of each, trained {cfg['timesteps']} steps, on {ho['tuned']['episodes']} held-out episodes "
        f"(seeds {cfg['eval_seed']}…):",
        "",
        "| agent | position RMSE (mm) | orientation RMSE (deg) | RMS interaction force (N) | saturation | unstable |",
        "|---|---|---|---|---|---|",
    ]
    for label in ("default", "tuned"):
        s = ho[label]
        sat = float(np.mean([m["saturation"] for m in s["per_episode"]]))
        force = s.get("rms_interaction_force", float("nan"))
        lines.append(
            f"| {label} | {s['pos_rmse_mm_mean']:.3f} ± {s['pos_rmse_mm_std']:.3f} | {s['ori_rmse_deg_mean']:.3f} | "
            f"{force:.2f} | {100 * sat:.2f} % | {s['unstable']}/{s['episodes']} |"
        )
    return lines


def generalisation_v1_section(data: dict[str, Any], source: str, results_dir: Path) -> list[str]:
    """Residual agents and every family's wearable point on people the agents were not trained with."""
    cfg, agents = data["config"], data["agents"]
    default = next(iter(data["results"].values()))  # the first condition, the trained person
    others = [k for k in default if k not in agents]
    base = data.get("agents_base_row")
    lines = [
        f"`{data['env_id']}`, {len(agents)} residual agents ({', '.join(agents)}); {cfg['episodes']} held-out "
        f"episodes (seeds {cfg['seed']}…) per condition, the same for every row. Cells: position RMSE (mm) / RMS "
        "interaction force over all couplings (N), mean over episodes (the agents: over agents and episodes). "
        f"Improvement of the agents over their base (`{base}`) and over the paper's gains (`vdc-nal`): IQM [95 % CI, "
        f"two-level bootstrap over agents and episodes], positive = the agents are better. From `{source}`.",
        "",
        "| person | "
        + " | ".join(f"`{k}`" for k in others)
        + " | agents | position vs base | force vs base | position vs paper gains | force vs paper gains |",
        "|---|" + "---|" * (len(others) + 5),
    ]

    def pct(c: dict[str, Any] | None) -> str:
        if not c or c.get("iqm") is None:
            return "–"
        return f"{c['iqm']:+.1f} % [{c['ci95'][0]:+.1f}, {c['ci95'][1]:+.1f}]"

    same: list[str] = []
    for label, rows in data["results"].items():
        if rows is not default and all(
            [m["pos_rmse_mm"] for m in rows[k]["per_episode"]] == [m["pos_rmse_mm"] for m in default[k]["per_episode"]]
            for k in rows
        ):
            same.append(label)
        shown = label + (" †" if label in same else "")
        cells = []
        for k in others:
            r = rows[k]
            cells.append(
                f"{r['pos_rmse_mm_mean']:.2f} / {r.get('rms_interaction_force', float('nan')):.1f}"
                + (f" ({r['unstable']} unstable)" if r["unstable"] else "")
            )
        pos = np.mean([rows[a]["pos_rmse_mm_mean"] for a in agents])
        force = np.sqrt(np.mean([rows[a].get("rms_interaction_force", float("nan")) ** 2 for a in agents]))
        unstable = sum(rows[a]["unstable"] for a in agents)
        imp = data["improvement"][label]
        vs_base, vs_paper = imp.get(base, {}), imp.get("vdc-nal", {})
        lines.append(
            f"| {shown} | "
            + " | ".join(cells)
            + f" | {pos:.2f} / {force:.1f}{f' ({unstable} unstable)' if unstable else ''} | "
            f"{pct(vs_base.get('pos'))} | {pct(vs_base.get('force'))} | {pct(vs_paper.get('pos'))} | "
            f"{pct(vs_paper.get('force'))} |"
        )
    if same:
        cap = max(float(r.get("human_at_cap", 0.0)) for c in same for r in data["results"][c].values())
        lines += [
            "",
            "† Every row's every episode equals the first condition's to the last digit: what the condition changes "
            f"did not act in these episodes (the person at their cap in at most {100 * cap:.1f} % of the steps of any "
            "of its rows, so a strength range changes nothing).",
        ]
    return lines


def handle_force_section(data: dict[str, Any], source: str, results_dir: Path) -> list[str]:
    """VDC with and without the measured handle wrench (exo_gym/experiments/handle_force.py)."""
    cfg, paper = data["config"], data["paper_hardware"]
    lines = [
        f"`{cfg['controller']}` at the paper's gains, {cfg['episodes']} held-out episodes (seeds {cfg['seed']}…), "
        f"human `{cfg['human']}`; from `{source}`.",
        "",
        "| VDC's required end-effector force | position RMSE (mm) | orientation RMSE (deg) | RMS handle force (N) | "
        "peak τ (N·m) | unstable |",
        "|---|---|---|---|---|---|",
        f"| paper, hardware (Sec. V) | {paper['pos_rmse_mm_mean']} ± {paper['pos_rmse_mm_std']} | "
        f"{paper['ori_rmse_deg_mean']} ± {paper['ori_rmse_deg_std']} | – | – | – |",
    ]
    for label, r in data["results"].items():
        lines.append(
            f"| {label} | {_pm(r, 'pos_rmse_mm')} | {_pm(r, 'ori_rmse_deg')} | {r['rms_human_force']:.1f} | "
            f"{r['peak_torque']:.1f} | {r['unstable']}/{r['episodes']} |"
        )
    res = list(data["results"].values())
    off, ideal, worst = res[0], res[1], res[-1]
    o0, o1, p0 = off["ori_rmse_deg_mean"], ideal["ori_rmse_deg_mean"], paper["ori_rmse_deg_mean"]
    ps = paper["ori_rmse_deg_std"]
    where = "within one standard deviation of" if abs(o1 - p0) <= ps else "below" if o1 < p0 else "above"
    verdict = "confirms" if o1 < 0.6 * o0 else "does not confirm"
    f0, f1 = off["rms_human_force"], ideal["rms_human_force"]
    price = (
        f"The price: the arm yields less to the person, whose RMS force at the handle rises from {f0:.1f} N to "
        f"{f1:.1f} N (the lagged impedance pulls harder against an arm that holds its course)."
        if f1 > f0
        else f"The person's RMS force at the handle goes from {f0:.1f} N to {f1:.1f} N."
    )
    lines += [
        "",
        f"With the measured handle wrench the orientation RMSE goes from {o0:.2f}° to {o1:.2f}° (ideal "
        f"sensor) and {worst['ori_rmse_deg_mean']:.2f}° (noise and bias), {where} the paper's hardware "
        f"figure ({p0} ± {ps}°); position RMSE from {off['pos_rmse_mm_mean']:.2f} to "
        f"{ideal['pos_rmse_mm_mean']:.2f} mm. This {verdict} that the orientation gap is the person's force "
        f"at the handle, which VDC ignores at ᵀ⁷F_r = 0. {price}",
    ]
    return lines


def _verdict(c: dict[str, Any]) -> str:
    """What a 95 % interval of an improvement says: better, worse, or no difference shown."""
    lo, hi = c["ci95"]
    if lo is None or hi is None:
        return "cannot be judged on (a score is not finite)"
    if lo > 0:
        return "improves"
    if hi < 0:
        return "worsens"
    return "does not change (the interval includes 0)"


def _answer(ref: str, claim: dict[str, Any], chosen: bool = False) -> str:
    """The headline's answer in one sentence, read from the intervals of its claim (``chosen``: the reference is
    the row ``--reference`` named, not the best wearable one)."""
    what = "the row" if chosen else "the best wearable classical controller"
    return (
        f"**Answer: residual RL {_verdict(claim['pos'])} {what} (`{ref}`) on "
        f"tracking, {_ci(claim['pos'])} on position RMSE, and {_verdict(claim['force'])} it on interaction force, "
        f"{_ci(claim['force'])} on the RMS force of all couplings.**"
    )


def _steps_text(data: dict[str, Any]) -> str:
    """How long the headline's agents trained: a fixed budget, or until their learning curves were flat."""
    cfg = data["config"]
    if not cfg.get("stop_when_flat"):
        return f"{cfg['timesteps']} agent steps (100 Hz) each"
    curves = data.get("learning_curve_per_seed") or {}
    steps = [c.get("num_timesteps") for c in curves.values()]
    stopped = sum(bool(c.get("stopped_when_flat")) for c in curves.values())
    criterion = next((c.get("criterion") for c in curves.values() if c.get("criterion")), "flat")
    return (
        f"trained until the learning curve was flat ({criterion}) or {cfg['timesteps']} agent steps (100 Hz): "
        f"{stopped} of {len(curves)} stopped flat, at {', '.join(str(s) for s in steps)} steps"
    )


def _agent_tuning_text(data: dict[str, Any]) -> str:
    """The residual scale and hyperparameters the agents took from a residual-sac tuning report, if any."""
    t = data.get("agent_tuning")
    if not t:
        return ""
    values = {**t["env_kwargs"], **t["hyperparams"]}
    shown = ", ".join(f"{k} {v:.3g}" for k, v in values.items())
    return f" Residual scale and hyperparameters tuned on tuning episodes (`{t['source']}`): {shown}."


def headline_section(data: dict[str, Any], source: str, results_dir: Path) -> list[str]:
    if "claim" in data:
        return headline_seeds_section(data, source, results_dir)
    cfg = data["config"]
    lines = [
        f"{cfg['algo'].upper()}, {cfg['timesteps']} agent steps (100 Hz) for each agent, training seed {cfg['seed']}, "
        f"{cfg['episodes']} held-out episodes (seeds {cfg.get('eval_seed', cfg['seed'])}…), human `{cfg['human']}`; "
        "training wall time "
        f"{data['train_wall_s'] / 60:.1f} min (both agents in parallel), total {data['total_wall_s'] / 60:.1f} min; "
        f"from `{source}`.",
        "",
        *controller_table(data["results"]),
        "",
        f"Improvement of the residual agent over VDC-NAL alone, position RMSE: **{_improvement(data):+.1f} %**. "
        "Learning curves: `results/headline/learning_curves.png`.",
    ]
    ref, periodic = data.get("periodic_eval_reference_vdc_nal"), data.get("periodic_eval_pos_rmse_mm", {})
    if ref and periodic:
        last = "; ".join(
            f"{k} {v['pos_rmse_mm'][-1]:.2f} mm after {v['timesteps'][-1]} steps" for k, v in periodic.items()
        )
        lines += [
            "",
            f"On the periodic evaluation's own fixed episodes VDC-NAL alone has {ref['pos_rmse_mm']:.2f} mm "
            f"position RMSE; {last}.",
        ]
    others = []
    for path in sorted(results_dir.glob("headline_seed*/results.json")):
        d = json.loads(path.read_text())
        res = d["results"][f"residual-{d['config']['algo']}"]
        others.append(
            f"training seed {d['config']['seed']}: residual {_pm(res, 'pos_rmse_mm')} mm, "
            f"improvement {_improvement(d):+.1f} % (`{path.parent.name}/results.json`)"
        )
    if others:
        lines += ["", "The same run with other training seeds (same held-out episodes): " + "; ".join(others) + "."]
    return lines


def benchmark_section(data: dict[str, Any], source: str, results_dir: Path) -> list[str]:
    """The speed table (scripts/benchmark.py --json): controller, env step and reset beside Pusher-v5, training."""
    rows = [
        ("`mj_step` of the 7-DoF exo (µs)", "mj_step_us", ".2f"),
        ("VDC-NAL controller step, numba (µs)", "controller_step_us", ".2f"),
        ("controller step ÷ `mj_step`", "controller_over_mj_step", ".2f"),
        ("robust NAL controller step, numba (µs)", "robust_step_us", ".2f"),
        ("robust NAL step ÷ `mj_step`", "robust_over_mj_step", ".2f"),
        ("VDC-NAL controller step, reference numpy (µs)", "reference_step_us", ".0f"),
        ("ExoArmResidual-v0 step, 10 substeps (µs)", "residual_step_us", ".0f"),
        ("ExoArm-v0 step, 10 substeps (µs)", "exo_step_us", ".0f"),
        ("Pusher-v5 step (µs)", "pusher_step_us", ".0f"),
        ("ExoArmResidual-v0 ÷ Pusher-v5 step time (aim ≤ 3)", "residual_over_pusher", ".2f"),
        ("ExoArm-v0 ÷ Pusher-v5 step time (aim ≤ 2)", "exo_over_pusher", ".2f"),
        ("ExoArmResidual-v1 step, the strapped wearer, 10 substeps (µs)", "residual_v1_step_us", ".0f"),
        ("ExoArmResidual-v1 ÷ Pusher-v5 step time (aim ≤ 4)", "residual_v1_over_pusher", ".2f"),
        ("ExoArm-v1 ÷ Pusher-v5 step time", "exo_v1_over_pusher", ".2f"),
        ("ExoArmResidual-v1 reset (ms)", "reset_v1_ms", ".1f"),
        ("ExoArmResidual-v2 step, the drives and encoders, 10 substeps (µs)", "residual_v2_step_us", ".0f"),
        ("ExoArmResidual-v2 ÷ Pusher-v5 step time (aim ≤ 5)", "residual_v2_over_pusher", ".2f"),
        ("ExoArmResidual-v1 step, the muscled wearer (Python path only) (µs)", "myoarm_step_us", ".0f"),
        ("  ÷ the strapped wearer on the Python path", "myoarm_over_strapped_python", ".1f"),
        ("  ÷ the strapped wearer compiled", "myoarm_over_strapped_compiled", ".1f"),
        ("ExoArmResidual-v0 reset (ms)", "reset_ms", ".2f"),
        ("Pusher-v5 reset (ms)", "pusher_reset_ms", ".2f"),
        ("PPO training on ExoArmResidual-v0 (steps/s)", "ppo_steps_per_s", ".0f"),
        ("PPO training on Pusher-v5 (steps/s)", "ppo_pusher_steps_per_s", ".0f"),
        ("SAC training on ExoArmResidual-v0 (steps/s)", "sac_steps_per_s", ".0f"),
        ("SAC training on Pusher-v5 (steps/s)", "sac_pusher_steps_per_s", ".0f"),
        ("ExoArmResidual-v0 SubprocVecEnv(2) ÷ DummyVecEnv(1) throughput", "residual_subproc2_speedup", ".2f"),
        ("Pusher-v5 SubprocVecEnv(2) ÷ DummyVecEnv(1) throughput", "pusher_subproc2_speedup", ".2f"),
    ]
    if "residual_step_us" not in data and "residual_env_step_us" in data:  # a JSON of the earlier benchmark
        data = {**data, "residual_step_us": data["residual_env_step_us"], "pusher_step_us": data["pusher_v5_step_us"]}
    path = "the compiled substep loop (`exo_gym/compiled/`)" if data.get("compiled", False) else "the Python path"
    load = data.get("load_average_1min")
    lines = [
        f"Measured in one process on {path}, medians of interleaved repeats"
        + (f", machine load average {load:.1f} at the end" if load is not None else "")
        + f"; from `{source}`.",
        "",
        "| quantity | value |",
        "|---|---|",
    ]
    lines += [f"| {label} | {format(data[key], spec)} |" for label, key, spec in rows if key in data]
    if "ppo_steps_per_s" in data:
        lines += [
            "",
            f"PPO on ExoArmResidual-v0 runs at {100 * data['ppo_over_pusher']:.0f} % of its speed on "
            f"Pusher-v5, SAC at {100 * data['sac_over_pusher']:.0f} % (default hyperparameters, one env, one "
            "torch thread).",
        ]
    return lines + training_lines(data.get("training"))


def training_lines(t: dict[str, Any] | None) -> list[str]:
    """The RL algorithms' table (``exo-gym benchmark``'s ``algorithms``, the JSON key ``training``), if measured."""
    if not t or not t.get("algorithms"):
        return []
    lines = [
        "",
        f"Training per algorithm (bundled hyperparameters, one env, one thread), load average "
        f"{t['load_average_1min_start']:.1f} at its start; time to improvement: {t['criterion']}.",
        "",
        "| algorithm | steps/s on ExoArmResidual-v1 | ÷ Pusher-v5 | ÷ SB3 SAC | time to improvement (s, steps) |",
        "|---|---|---|---|---|",
    ]
    for a in t["algorithms"]:
        tti = t["time_to_improvement"].get(a)
        if tti is None:
            reached = "not run"
        elif tti["reached"]:
            reached = f"{tti['train_wall_s']:.0f} s, {tti['steps']}"
        else:
            best = tti["best_J_over_base"]
            reached = f"not within {tti['trained_wall_s']:.0f} s, {tti['trained_steps']}"
            reached += "" if best is None else f" (best J {best:.3f} × base)"
        over_sac = t.get("over_sac", {}).get(a)
        lines.append(
            f"| {a} | {t['steps_per_s'][a]['ExoArmResidual-v1']:.1f} | {t['over_pusher'][a]:.2f} | "
            f"{'' if over_sac is None else format(over_sac, '.2f')} | {reached} |"
        )
    return lines


def _iv(c: dict[str, Any], spec: str = ".2f", unit: str = "") -> str:
    """'IQM [lo, hi]' of an interval dict (``wearable.interval``)."""
    if c.get("iqm") is None:
        return "–"
    return f"{format(c['iqm'], spec)}{unit} [{format(c['ci95'][0], spec)}, {format(c['ci95'][1], spec)}]"


def _improvement(d: dict[str, Any]) -> float:
    """The single-seed headline's improvement in % (positive: the agent better); JSON saved before the one sign
    convention holds the change (negative: better) instead."""
    if "residual_pos_rmse_improvement_pct" in d:
        return float(d["residual_pos_rmse_improvement_pct"])
    return -float(d["residual_pos_rmse_change_pct"])


def wearable_section(data: dict[str, Any], source: str, results_dir: Path) -> list[str]:
    """The wearer's benchmark (exo-gym fronts, exo-gym wearable): fronts, wearable points, held-out intervals."""
    tune, ho = data["tuning"], data["held_out_config"]
    any_t = next(iter(tune.values()))
    margins = data["delay_margin"] if "rows" in data.get("delay_margin", {}) else None
    lines = [
        f"`{data['env']}`. Every family: {any_t['trials_per_seed']} trials × sampler seeds {any_t['seeds']} "
        f"(multivariate TPE), {any_t['episodes']['episodes']} tuning episodes of {any_t['episodes']['duration_s']:g} s "
        f"(seeds {any_t['episodes']['first_seed']}…), objectives tracking J and RMS interaction force, constraints "
        f"saturation ≤ {100 * any_t['max_saturation']:g} % and no unstable episode. Wearable point: the best J "
        f"with the RMS interaction force within {data['force_budget_N']:.2f} N ({data['force_budget_source']}), one "
        f"per sampler seed. Held out: {ho['episodes']} episodes (seeds {ho['first_seed']}…) per point; IQM "
        "[95 % interval, bootstrap over sampler seeds and episodes]. Improvement over the paper's gains (VDC-NAL "
        f"default) on the same episodes, positive = better. From `{source}`; plots `pareto.png`, `best_so_far.png`.",
        "",
        "| family (parameters: per joint + shared) | feasible trials | wearable J (tuning) | held out: J | "
        "position RMSE (mm) | RMS interaction force (N) | peak force (N) | person's RMS torque (N·m) | "
        "saturation (mean) | J improvement | force improvement | parameters at a bound |"
        + (" delay margin (ms) | limit cycle at the nominal delay |" if margins is not None else ""),
        "|---|---|---|---|---|---|---|---|---|---|---|---|" + ("---|---|" if margins is not None else ""),
    ]
    for family, e in data["summary"].items():
        t, sel = tune[family], data["selection"][family]
        feas = sum(sel["n_feasible"].values())
        total = sum(sel["n_trials"].values())
        pts = sel["wearable"]
        tj = ", ".join(f"{p['values'][0]:.2f}" for p in pts.values()) or "none"
        bounds = sorted({b for p in pts.values() for b in p["at_bounds"]})
        head = f"{family} ({t['n_per_joint']}×7 + {t['n_shared']})"
        w = e.get("wearable")
        margin = "" if margins is None else " {} | {} |".format(*_margin_cells(margins["rows"].get(family, {})))
        if w is None:
            lines.append(f"| {head} | {feas}/{total} | none | – | – | – | – | – | – | – | – | – |{margin}")
            continue
        imp = e.get("improvement_over_paper_pct", {})
        lines.append(
            f"| {head} | {feas}/{total} | {tj} | {_iv(w['tracking_j'])} | {_iv(w['pos_rmse_mm'])} | "
            f"{_iv(w['rms_interaction_force'])} | {_iv(w['peak_interaction_force'], '.1f')} | "
            f"{_iv(w['rms_human_torque'])} | {_pct(w['saturation']['mean'])} | "
            f"{_iv(imp.get('tracking_j', {}), '+.1f', ' %')} | "
            f"{_iv(imp.get('rms_interaction_force', {}), '+.1f', ' %')} | {', '.join(bounds) or 'none'} |{margin}"
        )
    ref = data["summary"].get("vdc-nal", {}).get("default")
    if ref is not None:
        lines += [
            "",
            f"The paper's gains on the same held-out episodes: J {_iv(ref['tracking_j'])}, position "
            f"{_iv(ref['pos_rmse_mm'])} mm, RMS interaction force {_iv(ref['rms_interaction_force'])} N.",
        ]
    if margins is not None:
        lines += ["", *_margin_note(margins)]
    if any("per_seed" in e for e in data["summary"].values()):
        lines += ["", *wearable_per_seed(data)]
    return lines


def _margin_cells(rows: dict[str, Any]) -> tuple[str, str]:
    """(each seed's point's margin, which seeds' points limit-cycle at the nominal delay) of one family's margins."""
    from exo_gym.experiments.delay_margin import margin_text

    seeds = {k: m for k, m in rows.items() if k != "default"}
    if not seeds:
        return "–", "–"
    cycling = [k.removeprefix("seed") for k, m in seeds.items() if m["limit_cycle_at_nominal"]]
    return "; ".join(margin_text(m).split(" (")[0] for m in seeds.values()), (
        f"seeds {', '.join(cycling)}" if cycling else "none"
    )


def _margin_note(margins: dict[str, Any]) -> list[str]:
    """The sentence under the wearable table that says how its delay margins were measured."""
    c = margins["config"]
    return [
        f"Delay margin: the largest measurement-to-torque delay (1 ms control periods, tried 0…{c['max_delay']}) "
        f"at which the point still tracks on `{c['env']}` (no unstable episode, at most "
        f"{100 * c['max_saturation']:g} % of the substeps at a torque limit), {c['episodes']} episodes of "
        f"{c['duration_s']:g} s per delay (seeds {c['first_seed']}…; `exo_gym/experiments/delay_margin.py`), one "
        f"value per sampler seed's point in the seeds' order; the nominal delay is {c['nominal_delay_steps']} "
        "period, and a point that fails there limit-cycles on the drives as built."
    ]


def wearable_per_seed(data: dict[str, Any]) -> list[str]:
    """Every sampler seed's wearable point on its own (its tuning values, its held-out IQM over the episodes, its
    delay margin when measured) beside the family's pooled figure (IQM over seeds × episodes) and its defaults."""
    from exo_gym.experiments.delay_margin import margin_text

    margins = data["delay_margin"]["rows"] if "rows" in data.get("delay_margin", {}) else None
    lines = [
        "Each sampler seed's wearable point on its own (held out: IQM [95 % interval] over its episodes), beside "
        "the family's pooled figure (over seeds × episodes) and its default gains:",
        "",
        "| family | point | tuning J, force (N) | held out: J | position RMSE (mm) | RMS interaction force (N) | "
        "saturation (mean) |" + (" delay margin (ms) |" if margins is not None else ""),
        "|---|---|---|---|---|---|---|" + ("---|" if margins is not None else ""),
    ]
    for family, e in data["summary"].items():
        pts, ms = data["selection"][family]["wearable"], (margins or {}).get(family, {})
        rows = [(f"seed {s}", f"seed{s}", e.get("per_seed", {}).get(f"seed{s}"), p) for s, p in pts.items()]
        pooled = e.get("wearable")
        for label, key, w, p in [
            ("default gains", "default", e["default"], None),
            *rows,
            ("**pooled**", "", pooled, None),
        ]:
            if w is None:
                continue
            tune = "–" if p is None else f"{p['values'][0]:.2f}, {p['values'][1]:.2f}"
            margin = ""
            if margins is not None:
                margin = f" {_margin_cells(ms)[0] if key == '' else margin_text(ms.get(key))} |"
            lines.append(
                f"| {family} | {label} | {tune} | {_iv(w['tracking_j'])} | {_iv(w['pos_rmse_mm'])} | "
                f"{_iv(w['rms_interaction_force'])} | {_pct(w['saturation']['mean'])} |{margin}"
            )
    return lines


def fronts_v2_section(data: dict[str, Any], source: str, results_dir: Path) -> list[str]:
    """The v2 fronts (exo-gym fronts --env ExoArm-v2): every family's search per sampler seed on its own (feasible
    trials, least J, least force, wearable point, its points on the pooled front) beside the pooled front (every
    family's report present in the folder, in ``search_spaces.FAMILIES`` order)."""
    from exo_gym.experiments import wearable

    folder = Path(source).parent
    reports = wearable.load_fronts(results_dir / folder.name)
    budget = wearable.force_budget(reports)
    chosen = wearable.select(reports, budget)
    first = next(iter(reports.values()))
    ep = first["tuning_episodes"]
    lines = [
        f"`{first['env']}`, {len(reports)} families: {first['trials_per_seed']} trials × sampler seeds "
        f"{', '.join(map(str, first['seeds']))} each (multivariate TPE, one study per seed), {ep['episodes']} tuning "
        f"episodes of {ep['duration_s']:g} s (seeds {ep['first_seed']}…); feasible: saturation ≤ "
        f"{100 * first['max_saturation']:g} % and no unstable episode. Values on the tuning episodes (the held-out "
        f"ones are in the wearable table below): J = position RMSE (mm) + 1.745 × orientation RMSE (deg), force = "
        f"RMS interaction force of all couplings (N); wearable point: the least J with the force within "
        f"{budget:.2f} N (the paper's gains' force). Each seed's search is reported on its own, then the front "
        f"pooled over the seeds (its size, and how many of its points each seed found). From `{folder}/*.json`.",
        "",
        "| family | sampler seed | feasible trials | least J (its force) | least force (its J) | wearable point: J, "
        "force (trial) | points on the pooled front |",
        "|---|---|---|---|---|---|---|",
    ]
    for family, rep in reports.items():
        on_front = [p["sampler_seed"] for p in chosen[family]["front"]]
        seeded: dict[str, list[dict[str, Any]]] = {
            s: [dict(t, sampler_seed=int(s)) for t in st["trials"]] for s, st in rep["studies"].items()
        }
        runs = [(s, trials, str(on_front.count(int(s)))) for s, trials in seeded.items()]
        runs.append(("**pooled**", [t for trials in seeded.values() for t in trials], str(len(on_front))))
        for label, trials, front in runs:
            ok = [t for t in trials if t["feasible"]]
            lj = min(ok, key=lambda t: t["values"][0], default=None)
            lf = min(ok, key=lambda t: t["values"][1], default=None)
            w = wearable.wearable_trial(trials, budget)
            which = "" if w is None or label != "**pooled**" else f", seed {w['sampler_seed']}"
            lines.append(
                f"| {family} | {label} | {len(ok)}/{len(trials)} | "
                + ("–" if lj is None else f"{lj['values'][0]:.2f} ({lj['values'][1]:.2f} N)")
                + " | "
                + ("–" if lf is None else f"{lf['values'][1]:.2f} N ({lf['values'][0]:.2f})")
                + " | "
                + (
                    "none"
                    if w is None
                    else f"{w['values'][0]:.2f}, {w['values'][1]:.2f} N (trial {w['number']}{which})"
                )
                + f" | {front} |"
            )
    spread = {
        f: [p["values"][0] for p in sel["wearable"].values()] for f, sel in chosen.items() if len(sel["wearable"]) > 1
    }
    if spread:
        lines += [
            "",
            "Spread of the wearable J between the sampler seeds (largest ÷ least, tuning episodes): "
            + "; ".join(f"{f} {max(v) / min(v):.1f}×" for f, v in spread.items() if min(v) > 0)
            + ".",
        ]
    return lines


def sag_section(data: dict[str, Any], source: str, results_dir: Path) -> list[str]:
    """The handle's sag (exo-gym sag): the signed mean e_z per wearer and controller."""
    cfg, res = data["config"], data["results"]
    names = cfg["controllers"]
    lines = [
        f"{cfg['env']}, {cfg['episodes']} held-out episodes (seeds {cfg['seed']}…) per cell, the same in every cell; "
        f"mean over the episodes of the signed e_z = p_d,z − p_z (mm; > 0: the handle below the target), "
        f"position RMSE in brackets; from `{source}`.",
        "",
        "| wearer | " + " | ".join(names) + " |",
        "|---|" + "---|" * len(names),
    ]
    for label, rows in res.items():
        cells = [f"{rows[c]['pos_mean_z_mm']:+.2f} ({rows[c]['pos_rmse_mm_mean']:.2f})" for c in names]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return lines


def myoarm_section(data: dict[str, Any], source: str, results_dir: Path) -> list[str]:
    """The muscled wearer's effort (exo-gym myoarm-effort): summed activation and coupling forces per exo control."""
    cfg, w = data["config"], data["wearer"]
    rows = data["rows"]
    couplings = list(next(iter(rows.values()))["interaction"])
    lines = [
        f"MyoSuite's arm (`wearer: myoarm`), intent `{w['intent']}`, holding σ = {w['gravity_support'][0]:g} of their "
        f"arm's weight; {cfg['episodes']} episodes of {cfg['duration']:g} s (seeds {cfg['seed']}…), the same in every "
        f"row; mean ± std over episodes; from `{source}`, plot `effort.png`.",
        "",
        "| exo control | summed muscle activation | RMS activation | "
        + " | ".join(f"{COUPLING_LABELS.get(c, c)}: RMS force (N)" for c in couplings)
        + " | person's RMS joint torque (N·m) | position RMSE (mm) |",
        "|---|---|---|" + "---|" * len(couplings) + "---|---|",
    ]
    for name, r in rows.items():
        lines.append(
            f"| {name} | {r['summed_activation']:.2f} ± {r['summed_activation_std']:.2f} | {r['rms_activation']:.3f} | "
            + " | ".join(f"{r['interaction'][c]['rms_force']:.1f}" for c in couplings)
            + f" | {r['rms_human_torque']:.2f} | {_pm(r, 'pos_rmse_mm')} |"
        )
    for label, a in (data.get("agents") or {}).items():
        kw = a.get("env_kwargs", {})
        lines += [
            "",
            f"`{label}`: a residual agent of `{a.get('env_id')}` on its own base, "
            f"`{kw.get('controller', 'its default')}`"
            + (" at the gains it was trained on" if kw.get("controller_kwargs") else "")
            + ", with this wearer (trained with the torque-driven one).",
        ]
    base, other = rows.get("exo at zero torque"), [k for k in rows if k != "exo at zero torque"]
    if base is not None and other:
        lines += [
            "",
            "Summed activation against the exo at zero torque (improvement, positive = less effort): "
            + "; ".join(
                f"{k} {improvement_pct(rows[k]['summed_activation'], base['summed_activation']):+.0f} %" for k in other
            )
            + ".",
        ]
    return lines


def calibration_v2_section(data: dict[str, Any], source: str, results_dir: Path) -> list[str]:
    """ExoArm-v2 against the paper's hardware at the paper's gains (exo_gym/experiments/calibration.py)."""
    paper, best = data["paper"], data["best"]
    fitted = ", ".join(f"`{k}` {best[k]:g}" for k in data["fitted"])
    lines = [
        f"{data['controller']}; {len(data['held_out_seeds'])} held-out episodes of 10 s (seeds "
        f"{data['held_out_seeds'][0]}…), the follow intent; mean ± std over episodes [95 % bootstrap interval of the "
        f"mean]. Fitted on {len(data['tuning_seeds'])} tuning episodes (seeds {data['tuning_seeds'][0]}…): "
        f"{fitted}; every other value from its source (docs/design.md §11). From `{source}`.",
        "",
        "| | position RMSE (mm) | orientation RMSE (deg) | substeps at a torque limit | unstable |",
        "|---|---|---|---|---|",
        f"| the paper's ExoArm-v2 (hardware) | {paper['pos_rmse_mm']['mean']} ± {paper['pos_rmse_mm']['std']} | "
        f"{paper['ori_rmse_deg']['mean']} ± {paper['ori_rmse_deg']['std']} | – | – |",
    ]
    for label, key in (
        ("`ExoArm-v2` (drives and encoders)", "held_out_v2"),
        ("`ExoArm-v1` (the ideal exo)", "held_out_v1"),
    ):
        r = data.get(key)
        if r is None:
            continue
        p, o = r["pos_rmse_mm"], r["ori_rmse_deg"]
        pc, oc = r["pos_rmse_mm_ci95"], r["ori_rmse_deg_ci95"]
        lines.append(
            f"| {label} | {p['mean']:.2f} ± {p['std']:.2f} [{pc[0]:.2f}, {pc[1]:.2f}] | {o['mean']:.2f} ± "
            f"{o['std']:.2f} [{oc[0]:.2f}, {oc[1]:.2f}] | {r['saturation']:.1%} (worst episode "
            f"{r.get('max_episode_saturation', r['saturation']):.1%}) | {r['unstable']}/{len(r['seeds'])} |"
        )
    v2 = data.get("held_out_v2")
    if v2 is not None:
        cycles = sum(x > 0.01 for x in v2["per_episode"].get("saturation", []))
        lines += [
            "",
            f"Held-out episodes of `ExoArm-v2` with a limit cycle (over 1 % of their substeps at a torque limit): "
            f"{cycles} of {len(v2['seeds'])}"
            + (
                " — the paper's gains under one sample of delay limit-cycle at the wrist in some episodes even at "
                "the friction the grid chose; the paper's hardware did not, so the model is not yet calibrated there."
                if cycles
                else "."
            ),
        ]
    grid = sorted(data["grid"], key=lambda g: (g["coulomb_nm"], g["wrist_factor"]))
    cells = "; ".join(
        f"{g['coulomb_nm']:g}/{g['wrist_factor']:g}: {g['pos_rmse_mm']:.1f} mm {g['ori_rmse_deg']:.2f}°"
        + ("" if g.get("max_episode_saturation", 1.0) <= 0.01 else " (limit cycle)")
        for g in grid
    )
    lines += ["", f"The grid (F_c N·m / wrist share: tuning-episode means): {cells}."]
    return lines


def delay_margin_v2_section(data: dict[str, Any], source: str, results_dir: Path) -> list[str]:
    """Every controller's delay margin on the v2 exo (exo_gym/experiments/delay_margin.py)."""
    rows = data["rows"]
    first = next(iter(rows.values()))
    lines = [
        f"The largest measurement-to-torque delay (1 ms control periods, tried 0…{first['max_delay']}) with no "
        f"unstable episode and at most {data['max_saturation']:.0%} of the substeps at a torque limit; "
        f"{data['hardware']}; {len(first['seeds'])} episodes of {first['duration_s']:g} s (seeds "
        f"{first['seeds'][0]}…) per delay, zero residual. The nominal delay is "
        f"{first.get('nominal_delay_steps', 1)} period: gains that fail there limit-cycle on the drives as built "
        f"(an ideal-machine result). From `{source}`.",
        "",
        "| controller | delay margin (ms) | position RMSE at the margin (mm) | saturation one period beyond | "
        "at the nominal delay: saturation, unstable episodes | limit cycle at the nominal delay |",
        "|---|---|---|---|---|---|",
    ]
    from exo_gym.experiments.delay_margin import margin_text

    for label, m in rows.items():
        tried = {r["delay_steps"]: r for r in m["rows"]}
        at = tried.get(m["delay_margin_steps"])
        beyond = tried.get(m["delay_margin_steps"] + 1)
        nominal = m.get("at_nominal") or tried.get(m.get("nominal_delay_steps", 1))
        lc = m.get("limit_cycle_at_nominal", m["below_nominal"])
        lines.append(
            f"| {label} | {margin_text(m).split(' (')[0]} | "
            f"{'–' if at is None else format(at['pos_rmse_mm'], '.2f')} | "
            f"{'–' if beyond is None else format(beyond['saturation'], '.1%')} | "
            + ("–" if nominal is None else f"{nominal['saturation']:.1%}, {nominal['unstable']}")
            + f" | {'yes' if lc else 'no'} |"
        )
    return lines


LEADING_COLUMNS: tuple[tuple[str, str, str], ...] = (
    ("hand dev. from the free arm, RMS (mm)", "hand_deviation_mm", ".1f"),
    ("max (mm)", "hand_deviation_max_mm", ".0f"),
    ("joint dev. RMS (deg)", "joint_deviation_deg", ".2f"),
    ("effort ratio", "effort_ratio", ".2f"),
    ("movement time (s)", "movement_time_mean_s", ".2f"),
    ("free arm (s)", "free_movement_time_mean_s", ".2f"),
    ("movement-time ratio", "movement_time_ratio", ".2f"),
    ("force above the floor (N)", "force_above_floor_n", ".2f"),
    ("floor (N)", "floor_force_n", ".1f"),
    ("return", "return", ".0f"),
)
"""(header, metric, format) of the leading tables' columns (``exo_gym.experiments.leading``); each task's reward
terms' returns follow."""


def leading_section(data: dict[str, Any], source: str, results_dir: Path) -> list[str]:
    """The wearer leads (``exo-gym leading``): per task a row per controller, every metric against the free arm as
    IQM [95 % interval] over the episodes, each reward term's part of the return, the unstable episodes, and the
    row of the highest IQM return among the rows without an unstable episode (an unstable episode ends at its
    failure, so its return sums fewer steps); a run still going (``complete`` false) is marked partial."""
    cfg = data["config"]
    lines = [
        f"{cfg['episodes']} held-out episodes of {cfg['duration']:g} s per row (seeds {cfg['seed']}…, the same in "
        f"every row and task), zero residual, assistance level {cfg['assistance_level']:g} (the gravity-assistance "
        f"row's fraction), {cfg['condition']} person; IQM [95 % interval]: {cfg['statistics']}. Effort ratio: the "
        "person's RMS joint torque ÷ the same on the free arm; movement time: the mean of the movements timed in the "
        "episode (5 % of the peak hand speed); force above the misalignment floor: signed. An unstable episode ends "
        "at its failure: its metrics and return cover the steps before it, so a row with one is not ranked. From `"
        + source
        + "`.",
    ]
    if not data.get("complete", True):
        lines += ["", "**Partial**: the run was still going when this was written; each row's episodes are shown."]
    for env_id, task in data["tasks"].items():
        terms = task["terms"]
        headers = ["controller", "episodes", *(h for h, _, _ in LEADING_COLUMNS), *(f"return: {t}" for t in terms)]
        lines += [
            "",
            f"**`{env_id}`** ({task['task']}):",
            "",
            "| " + " | ".join([*headers, "unstable"]) + " |",
            "|" + "---|" * (len(headers) + 1),
        ]
        for name, row in task["rows"].items():
            m = row["metrics"]
            cells = [_iv(m[k], spec) for _, k, spec in LEADING_COLUMNS]
            cells += [_iv(m[f"return_{t}"], ".0f") for t in terms]
            lines.append(
                f"| {name} | {row['episodes']} | " + " | ".join(cells) + f" | {row['unstable']}/{row['episodes']} |"
            )
        returns = {n: r["metrics"]["return"] for n, r in task["rows"].items() if r["unstable"] == 0}
        ranked = sorted((c["iqm"], n) for n, c in returns.items() if c["iqm"] is not None)[::-1]
        if ranked:
            best = returns[ranked[0][1]]
            overlap = [n for _, n in ranked[1:] if returns[n]["ci95"][1] >= best["ci95"][0]]
            lines += [
                "",
                f"Highest IQM return of the rows without an unstable episode: **{ranked[0][1]}** "
                f"({_iv(best, '.0f')}); "
                + (
                    f"the return intervals of {', '.join(overlap)} overlap it."
                    if overlap
                    else "no other row's return interval overlaps it."
                ),
            ]
    return lines


WIDTH = 120
"""Prose lines of a generated block are wrapped at this many characters (table rows are not)."""


def summary_section(data: dict[str, Any], source: str, results_dir: Path) -> list[str]:
    """The README's one results table: the main job's rows, a few columns of the full table (``SUMMARY_COLUMNS``
    of ``reporting.controller_columns``; the full table is the ``baseline_v1`` block of docs/results/)."""
    from exo_gym.experiments.reporting import controller_columns

    cfg = data.get("config", {})
    results = {k: v for k, v in data.items() if k != "config"}
    columns = [c for c in controller_columns(results) if c[0] in SUMMARY_COLUMNS]
    lines = [
        f"`{cfg.get('env', 'ExoArm-v0')}`, {cfg.get('episodes', '?')} held-out episodes (seeds {cfg.get('seed', 0)}…), "
        f"mean ± std over episodes; from `{source}` (every column: "
        "[docs/results/strapped.md](docs/results/strapped.md)).",
        "",
        "| controller | " + " | ".join(h for h, _ in columns) + " |",
        "|" + "---|" * (len(columns) + 1),
    ]
    lines += ["| " + " | ".join([name, *(cell(r) for _, cell in columns)]) + " |" for name, r in results.items()]
    return lines


def answer_v2_section(data: dict[str, Any], source: str, results_dir: Path) -> list[str]:
    """The README's answer on the exo as it is built: does residual RL improve the best wearable classical
    controller of ExoArm-v2, in absolute units beside the margins of practical equivalence (the v2 headline)."""
    ref, cfg = data["reference"], data["config"]
    comp = (data.get("absolute_vs") or {}).get(ref, {})
    rows = data["rows"]
    parts = []
    for key in ("pos_rmse_mm", "rms_interaction_force", "ori_rmse_deg"):
        c = comp.get(key)
        if c is None or c["iqm"] is None:
            continue
        name, unit, spec = _UNITS[key]
        parts.append(
            f"{name} {c['iqm']:+{spec}} {unit} [{c['ci95'][0]:+{spec}}, {c['ci95'][1]:+{spec}}] against ±"
            f"{c['margin']:{spec}} {unit}: **{c['verdict']}**"
        )
    agents = data["agents"]
    pos = data["residual_pos_rmse_mm"]
    verdict = comp.get("pos_rmse_mm", {}).get("verdict")
    force = comp.get("rms_interaction_force", {}).get("verdict")
    short = (
        "Yes"
        if verdict == "better" and force != "worse"
        else "No: not beyond what one encoder count resolves at the handle"
        if verdict in ("equivalent", "inconclusive")
        else "No"
    )
    shares = data.get("reward_shares") or {}
    base, mine = shares.get(ref), [v for k, v in shares.items() if k.startswith("residual seed") and v]
    own = (
        f" Under their own reward the agents' mean return is {sum(v['return_mean'] for v in mine) / len(mine):.2f} "
        f"against {base['return_mean']:.2f} for `{ref}` alone (zero residual), the action's cost "
        f"{100 * sum(v['shares']['ctrl'] for v in mine) / len(mine):.0f} % of it: the agents did not learn to output "
        "zero where zero was better."
        if base
        and mine
        and "ctrl" in base["shares"]
        and sum(v["return_mean"] for v in mine) / len(mine) < base["return_mean"]
        else ""
    )
    return [
        f"**Does residual RL improve the best wearable classical controller on the exo as it is built? {short}.** On "
        f"`{_residual_env(cfg)}` (drives with delay, bandwidth and friction; 17-bit encoders), {len(agents)} residual "
        f"{cfg['algo'].upper()} agents on `{ref}` ({rows[ref]['pos_rmse_mm_mean']:.3f} mm, "
        f"{rows[ref]['rms_interaction_force']:.1f} N on {cfg['episodes']} held-out episodes) reach "
        f"{pos['iqm']:.3f} mm (IQM, 95 % CI {pos['ci95'][0]:.3f} … {pos['ci95'][1]:.3f}). Agent − `{ref}` per "
        "episode, IQM over seeds × episodes with its 95 % interval, against the margin of practical equivalence: "
        + "; ".join(parts)
        + "."
        + own
        + f" From `{source}`; the whole table and the reward's shares: "
        "[docs/results/hardware.md](docs/results/hardware.md).",
    ]


SUMMARY_COLUMNS = (
    "position RMSE (mm)",
    "orientation RMSE (deg)",
    "all couplings: RMS force (N)",
    "person's RMS joint torque (N·m)",
    "substeps at a torque limit",
    "unstable",
)
"""The columns of the README's results table (headers of ``reporting.controller_columns``)."""

SECTIONS = {
    "summary": ("baseline_v1/results.json", summary_section),
    "baseline_v1": ("baseline_v1/results.json", baseline_section),
    "soak_v1": ("soak_v1/robust.json", lambda d, s, r: soak_section(d, s, r, folder="soak_v1", wearer="strapped")),
    "soak_myoarm": ("soak_v1/myoarm.json", lambda d, s, r: soak_section(d, s, r, folder="soak_v1", wearer="myoarm")),
    "myoarm": ("myoarm/results.json", myoarm_section),
    "wearable": ("wearable/results.json", wearable_section),
    "baseline": ("baseline/results.json", baseline_section),
    "sag": ("sag/results.json", sag_section),
    "paper": ("paper/results.json", paper_section),
    "headline_v1": ("headline_v1/results.json", headline_section),
    "headline": ("headline/results.json", headline_section),
    "benchmark": ("benchmark.json", benchmark_section),
    "benchmark_myoarm": ("benchmark_myoarm/benchmark.json", benchmark_section),
    "soak": ("soak/robust_resist.json", soak_section),
    "tuning": ("tuning/vdc-nal.json", tuning_section),
    "generalisation": ("generalisation/results.json", generalisation_section),
    "residual_tuning": ("residual_tuning/residual-sbx-sac-v1.json", residual_tuning_section),
    "headline_v1_tuned": ("headline_v1_tuned/results.json", headline_section),
    "generalisation_v1": ("generalisation_v1/results.json", generalisation_v1_section),
    "handle_force": ("handle_force/results.json", handle_force_section),
    "calibration_v2": ("calibration_v2/results.json", calibration_v2_section),
    "fronts_v2": ("fronts_v2/vdc-nal.json", fronts_v2_section),
    "wearable_v2": ("wearable_v2/results.json", wearable_section),
    "delay_margin_v2": ("delay_margin_v2/results.json", delay_margin_v2_section),
    "leading_v2": ("leading_v2/results.json", leading_section),
    "headline_v2": ("headline_v2/results.json", headline_section),
    "answer_v2": ("headline_v2/results.json", answer_v2_section),
}


WEARER_TEXT = {
    "payload": "the person's arm a load on the exo's links, their push at the handle (the paper's setting)",
    "strapped": "the person's arm its own chain, strapped in at two cuffs and holding the handle",
    "myoarm": "MyoSuite's muscled arm, strapped in as `strapped` is (the `myo` extra; the Python path only)",
}
"""How the README describes each wearer of the registry (one not here: the first line of its class docstring)."""

HARDWARE_TEXT = {
    None: "ideal torque motors",
    "ideal": "ideal torque motors",
    "exoarm-v2": "as built: drives and encoders",
}
"""How the env-id table describes each registered ``hardware`` kwarg."""


def _default(entry_point: Any, name: str) -> Any:
    """The default of argument ``name`` of a registered env's class or of the first base that has one (or None)."""
    import importlib
    import inspect

    module, _, attr = str(entry_point).partition(":")
    for cls in getattr(importlib.import_module(module), attr).__mro__:  # a subclass may pass it on in **kwargs
        param = inspect.signature(cls.__init__).parameters.get(name)
        if param is not None and param.default is not inspect.Parameter.empty:
            return param.default
    return None


def env_ids_section() -> list[str]:
    """Every ExoArm id of Gymnasium's registry: its wearer, its exo, what the agent commands, its step limit."""
    import gymnasium as gym

    import exo_gym  # noqa: F401  (registers the envs)

    lines = [
        "| env id | wearer | the exo | what the agent commands | `max_episode_steps` |",
        "|---|---|---|---|---|",
    ]
    for env_id, spec in gym.registry.items():
        if not env_id.startswith("ExoArm"):
            continue
        kw = spec.kwargs or {}
        wearer = kw.get("wearer", _default(spec.entry_point, "wearer"))
        hardware = kw.get("hardware")
        residual = "Residual" in str(spec.entry_point)
        lines.append(
            f"| `{env_id}` | `{wearer}` | {HARDWARE_TEXT.get(hardware, hardware)} | "
            + ("a residual torque added to robust VDC-NAL's (1 kHz)" if residual else "joint torques")
            + f" | {'–' if spec.max_episode_steps is None else spec.max_episode_steps} |"
        )
    return lines


def wearers_section() -> list[str]:
    """Every wearer of the registry (``exo_gym.WEARERS``): its name, what it is, its class."""
    from exo_gym import WEARERS

    lines = ["| wearer | what it is | class |", "|---|---|---|"]
    for name, cls in WEARERS.items():
        what = WEARER_TEXT.get(name) or (cls.__doc__ or "").strip().split("\n")[0]
        lines.append(f"| `{name}` | {what} | `{cls.__module__}.{cls.__qualname__}` |")
    return lines


EXAMPLE = """\
import gymnasium as gym

import exo_gym  # noqa: F401  (registers the envs)

env = gym.make("ExoArm-v1")  # the strapped wearer
print(env.observation_space)  # qpos, qvel, the target's pose, twist and acceleration, the pose error
print(env.action_space)  # joint torques, a fraction of each joint's limit
obs, info = env.reset(seed=0)
for _ in range(100):  # 1 s: 100 agent steps of 10 physics steps (1 ms) each
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
print(sorted(info))  # docs/environment.md says what each holds
print(list(info["interaction_rms"]))  # the couplings: each one's RMS force and torque over the step
"""
"""The README's first example (``example_section`` writes it with what it prints)."""


def example_section() -> list[str]:
    """``EXAMPLE`` as a Python block and, below it, what it prints, run in a fresh process (long lines wrapped)."""
    import os
    import subprocess
    import sys

    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl"), "PYTHONWARNINGS": "ignore"}
    p = subprocess.run([sys.executable, "-c", EXAMPLE], capture_output=True, text=True, timeout=600, env=env)
    if p.returncode != 0:
        raise ValueError(f"the README's example failed:\n{p.stderr[-2000:]}")
    printed = [w for line in p.stdout.splitlines() for w in textwrap.wrap(line, WIDTH - 4) or [""]]
    return ["```python", *EXAMPLE.rstrip("\n").split("\n"), "```", "", "It prints:", "", "```text", *printed, "```"]


STATIC_SECTIONS: dict[str, Callable[[], list[str]]] = {
    "env_ids": env_ids_section,
    "wearers": wearers_section,
    "example": example_section,
}
"""Blocks made from the code, not from results/ (name → writer)."""


def wrap(lines: list[str], width: int = WIDTH) -> list[str]:
    """``lines`` with every prose line longer than ``width`` wrapped (table rows, blank lines and code kept)."""
    out: list[str] = []
    code = False
    for line in lines:
        code ^= line.startswith("```")
        if code or len(line) <= width or line.startswith(("|", "    ", "```")):
            out.append(line)
        else:
            indent = "  " if line.startswith("- ") else ""  # a list item's lines stay in the item
            out += textwrap.wrap(line, width, subsequent_indent=indent, break_long_words=False, break_on_hyphens=False)
    return out


def _block(name: str) -> re.Pattern[str]:
    return re.compile(rf"(<!-- BEGIN:{re.escape(name)} -->\n)(?:.*?\n)?(<!-- END:{re.escape(name)} -->)", re.S)


def render(
    text: str, results_dir: Path, extra: Mapping[str, Callable[[], list[str]]] | None = None
) -> tuple[str, list[str]]:
    """``text`` (the README or a docs page) with each generated block it has the markers of rewritten, and the
    blocks done: every ``SECTIONS`` block whose JSON is in ``results_dir``, every ``STATIC_SECTIONS`` block and
    every block of ``extra`` (name → writer); a ValueError naming the file if one is not valid JSON."""
    done = []
    writers: dict[str, Callable[[], list[str]]] = {**STATIC_SECTIONS, **(extra or {})}
    for name, (rel, fn) in SECTIONS.items():
        path = results_dir / rel
        if path.exists() and _block(name).search(text):
            try:
                data = json.loads(path.read_text())
            except ValueError as exc:
                raise ValueError(f"{path}: not valid JSON ({exc})") from None
            writers[name] = functools.partial(fn, data, f"{results_dir.name}/{rel}", results_dir)
    for name, writer in writers.items():
        pattern = _block(name)
        if not pattern.search(text):
            continue
        body = "\n".join(wrap(writer()))

        def fill(m: re.Match[str], b: str = body) -> str:
            return m.group(1) + b + "\n" + m.group(2)

        text = pattern.sub(fill, text)
        done.append(name)
    return text, done


def pages(readme: Path) -> list[Path]:
    """The files whose blocks are generated: the README and every Markdown page under the docs/ folder beside it."""
    return [readme, *sorted((readme.parent / "docs").rglob("*.md"))]


def render_pages(
    readme: Path, results_dir: Path, extra: Mapping[str, Callable[[], list[str]]] | None = None
) -> tuple[dict[Path, str], list[str]]:
    """Every page of ``pages(readme)`` rendered (``render``): path → its new text, and the blocks done. A ValueError
    if a block has markers in more than one page, or a result of ``SECTIONS`` (in ``results_dir``) has none."""
    texts: dict[Path, str] = {}
    home: dict[str, Path] = {}
    for page in pages(readme):
        texts[page], done = render(page.read_text(), results_dir, extra)
        for name in done:
            if name in home:
                raise ValueError(f"<!-- BEGIN:{name} --> is in both {home[name]} and {page}: a block has one home")
            home[name] = page
    for name, (rel, _) in SECTIONS.items():
        if (results_dir / rel).exists() and name not in home:
            raise ValueError(
                f"no page has <!-- BEGIN:{name} --> … <!-- END:{name} --> markers (README.md or docs/*.md) for "
                f"{results_dir / rel}"
            )
    return texts, list(home)


def from_args(
    args: argparse.Namespace, p: argparse.ArgumentParser, extra: Mapping[str, Callable[[], list[str]]] | None = None
) -> int:
    """``exo-gym readme`` on its parsed ``args`` (``p``: its parser, for the usage errors): rewrite (or, with
    ``--check``, compare) the generated blocks of the README and docs/; ``extra``: more blocks (name → writer) than
    this module's."""
    if (why := check_inputs(args.results, args.readme)) is not None:
        p.error(why)
    try:
        texts, done = render_pages(Path(args.readme), Path(args.results), extra)
        stale = [page for page, text in texts.items() if page.read_text() != text]
        if args.check:
            for page in stale:
                print(f"out of date: {page} (run exo-gym readme)")
            return 1 if stale else 0
        for page in stale:
            page.write_text(texts[page])
    except ValueError as exc:
        p.error(str(exc))
    except OSError as exc:
        p.error(f"--readme {args.readme}: {exc.strerror or exc}")
    print(f"updated sections: {', '.join(done) or 'none'}; pages rewritten: {', '.join(map(str, stale)) or 'none'}")
    return 0


def check_inputs(results: str, readme: str) -> str | None:
    """Why ``results`` and ``readme`` cannot be the results directory and the README whose tables are rewritten
    from it (None if they can): an existing directory and an existing file (``exo-gym readme`` and
    ``exo-gym results`` check them before anything runs)."""
    if not Path(results).is_dir():
        what = "is not a directory" if Path(results).exists() else "does not exist"
        return f"--results {results} {what} (the directory of the saved results, results/ of the clone)"
    if not Path(readme).is_file():
        what = "is not a file" if Path(readme).exists() else "does not exist"
        return f"--readme {readme} {what} (the README whose tables are rewritten)"
    return None

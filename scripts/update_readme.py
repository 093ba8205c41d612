"""Rewrite the results tables of README.md from the JSON the project's scripts saved (never by hand).

    python scripts/update_readme.py [--results results] [--readme README.md]

Each table sits between ``<!-- BEGIN:name -->`` and ``<!-- END:name -->``; a section whose JSON is missing
is left as it is. Sources: results/baseline/results.json (scripts/evaluate_baseline.py),
results/paper/results.json (scripts/reproduce_paper.py), results/headline/results.json
(scripts/headline_residual.py), results/benchmark.json (scripts/benchmark.py --json).
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]


def _pm(r: dict[str, Any], key: str, spec: str = ".2f") -> str:
    return f"{format(r[f'{key}_mean'], spec)} ± {format(r[f'{key}_std'], spec)}"


def _num(x: Any, spec: str) -> str:
    return "–" if x is None else format(x, spec)


def controller_table(results: dict[str, dict[str, Any]]) -> list[str]:
    rows = [
        "| controller | position RMSE (mm) | orientation RMSE (deg) | x / y / z RMSE (mm) | peak τ (N·m) | "
        "RMS τ (N·m) | RMS handle force (N) | min λ(L̂) | tuning parameters | unstable |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, r in results.items():
        xyz = " / ".join(f"{r[f'pos_rmse_{a}_mm']:.1f}" for a in "xyz")
        rows.append(
            f"| {name} | {_pm(r, 'pos_rmse_mm')} | {_pm(r, 'ori_rmse_deg')} | {xyz} | {r['peak_torque']:.1f} | "
            f"{r['rms_torque']:.2f} | {r['rms_human_force']:.1f} | {_num(r.get('min_eig_L'), '.2e')} | "
            f"{r.get('n_tuning_params', '–')} | {r['unstable']}/{r['episodes']} |"
        )
    return rows


def baseline_section(data: dict[str, Any], source: str, results_dir: Path) -> list[str]:
    cfg = data.get("config", {})
    results = {k: v for k, v in data.items() if k != "config"}
    head = (f"{cfg.get('episodes', '?')} held-out episodes (seeds {cfg.get('seed', 0)}…), human "
            f"`{cfg.get('human', '?')}`, mean ± std over episodes; from `{source}`.")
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
        lines.append(f"| {label} | {joint_rmse(r)} | {first} | {r['min_eig_L']:.2e} | {r['n_gains_law']} | "
                     f"{r['n_bounds_law']} |")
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
        lines += [f"| {label} | {_pm(r, 'pos_rmse_mm')} | {_pm(r, 'ori_rmse_deg')} | {r['rms_human_force']:.1f} |"
                  for label, r in exo["human_ablation"].items()]  # fmt: skip
    return lines


def headline_section(data: dict[str, Any], source: str, results_dir: Path) -> list[str]:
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
        f"Residual agent vs VDC-NAL alone, position RMSE: **{data['residual_pos_rmse_change_pct']:+.1f} %**. "
        "Learning curves: `results/headline/learning_curves.png`.",
    ]
    ref, periodic = data.get("periodic_eval_reference_vdc_nal"), data.get("periodic_eval_pos_rmse_mm", {})
    if ref and periodic:
        last = "; ".join(
            f"{k} {v['pos_rmse_mm'][-1]:.2f} mm after {v['timesteps'][-1]} steps" for k, v in periodic.items()
        )
        lines += ["", f"On the periodic evaluation's own fixed episodes VDC-NAL alone has {ref['pos_rmse_mm']:.2f} mm "
                      f"position RMSE; {last}."]
    others = []
    for path in sorted(results_dir.glob("headline_seed*/results.json")):
        d = json.loads(path.read_text())
        res = d["results"][f"residual-{d['config']['algo']}"]
        others.append(f"training seed {d['config']['seed']}: residual {_pm(res, 'pos_rmse_mm')} mm, "
                      f"{d['residual_pos_rmse_change_pct']:+.1f} % (`{path.parent.name}/results.json`)")
    if others:
        lines += ["", "The same run with other training seeds (same held-out episodes): " + "; ".join(others) + "."]
    return lines


def benchmark_section(data: dict[str, Any], source: str, results_dir: Path) -> list[str]:
    rows = [
        ("`mj_step` of the 7-DoF exo (µs)", "mj_step_us", ".2f"),
        ("VDC-NAL controller step, numba (µs)", "controller_step_us", ".2f"),
        ("controller step ÷ `mj_step`", "controller_over_mj_step", ".2f"),
        ("VDC-NAL controller step, reference numpy (µs)", "reference_step_us", ".0f"),
        ("ExoArmResidual-v0 step, 10 substeps (µs)", "residual_env_step_us", ".0f"),
        ("Pusher-v5 step (µs)", "pusher_v5_step_us", ".0f"),
        ("ExoArmResidual-v0 ÷ Pusher-v5 step time", "residual_over_pusher", ".2f"),
        ("ExoArmResidual-v0 SubprocVecEnv(2) ÷ DummyVecEnv(1) throughput", "residual_subproc2_speedup", ".2f"),
        ("Pusher-v5 SubprocVecEnv(2) ÷ DummyVecEnv(1) throughput", "pusher_subproc2_speedup", ".2f"),
    ]
    lines = [f"Measured in one process, medians of repeats; from `{source}`.", "", "| quantity | value |",
             "|---|---|"]
    lines += [f"| {label} | {format(data[key], spec)} |" for label, key, spec in rows if key in data]
    return lines


SECTIONS = {
    "baseline": ("baseline/results.json", baseline_section),
    "paper": ("paper/results.json", paper_section),
    "headline": ("headline/results.json", headline_section),
    "benchmark": ("benchmark.json", benchmark_section),
}


def render(readme: str, results_dir: Path) -> tuple[str, list[str]]:
    done = []
    for name, (rel, fn) in SECTIONS.items():
        path = results_dir / rel
        if not path.exists():
            continue
        body = "\n".join(fn(json.loads(path.read_text()), f"{results_dir.name}/{rel}", results_dir))
        pattern = re.compile(rf"(<!-- BEGIN:{name} -->\n).*?(\n<!-- END:{name} -->)", re.S)
        if not pattern.search(readme):
            raise ValueError(f"README has no <!-- BEGIN:{name} --> … <!-- END:{name} --> markers")
        readme = pattern.sub(lambda m, b=body: m.group(1) + b + m.group(2), readme)
        done.append(name)
    return readme, done


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--results", default=str(ROOT / "results"))
    p.add_argument("--readme", default=str(ROOT / "README.md"))
    args = p.parse_args(argv)
    path = Path(args.readme)
    text, done = render(path.read_text(), Path(args.results))
    path.write_text(text)
    print(f"updated sections: {', '.join(done) or 'none'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

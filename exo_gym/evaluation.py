"""Baseline evaluation: classical controllers (and, through ``run_episode``, any policy) tracking poses on
ExoArm-v0 under the simulated wearer, summarised in a table, ``results.json`` and plots like the paper's
Figs. 4–5.

The classical controllers run exactly as the residual env with a zero residual: the controller is the env's
low-level layer at 1 kHz (``ControllerAdapter``), ``residual_scale=0.1``, ``frame_skip=10`` and the action
is zero, so an RL agent evaluated with ``run_episode`` on ``make_env(name)`` is comparable row by row.

    results = evaluate_controllers(["vdc-nal", "pd-gravity"], episodes=6, seed=0)
    print_table(results)

Console script: ``exo-gym-evaluate`` (= ``python scripts/evaluate_baseline.py``).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from exo_gym.control import CONTROLLER_NAMES, min_eig_L
from exo_gym.observation import OBS_LAYOUT

AXES = ("x", "y", "z")


def default_backend() -> str:
    """ "fast" (numba) when ``controllers.fast`` is importable, else "reference"."""
    try:
        import controllers.fast  # noqa: F401
    except ImportError:
        return "reference"
    return "fast"


@dataclass
class EpisodeLog:
    """Per agent step records of one episode (arrays of length T, the number of agent steps taken)."""

    seed: int
    t: np.ndarray  # (T,) s, simulated time after the step
    step_time: np.ndarray  # (T,) s, wall time of act(obs) + env.step
    pos_error: np.ndarray  # (T,) m, ‖e_p‖
    ori_error: np.ndarray  # (T,) rad, rotation angle between desired and actual orientation
    pos_error_xyz: np.ndarray  # (T, 3) m, signed e_p = p_d − p (world)
    desired_pos: np.ndarray  # (T, 3) m
    actual_pos: np.ndarray  # (T, 3) m
    torque: np.ndarray  # (T, 7) N·m, total joint torque of the last substep
    human_wrench: np.ndarray  # (T, 6) [f; n], N and N·m (world)
    min_eig_L: np.ndarray  # (T,) λ_min over the links of L̂ (NaN when the controller has none)
    torque_limits: np.ndarray | None = None  # (7,) N·m, for the saturation metric
    unstable: bool = False
    failure: str = ""  # the exception that ended the episode, if a controller raised one
    info: dict[str, Any] = field(default_factory=dict)  # the reset info (human and task draws)

    def metrics(self) -> dict[str, float]:
        """Scalar metrics of this episode."""
        f = np.linalg.norm(self.human_wrench[:, :3], axis=1) if len(self.t) else np.zeros(1)
        tau = self.torque if len(self.t) else np.zeros((1, 7))
        eig = self.min_eig_L[np.isfinite(self.min_eig_L)]
        out = {
            "pos_rmse_mm": 1e3 * _rms(self.pos_error),
            "ori_rmse_deg": math.degrees(_rms(self.ori_error)),
            "peak_torque": float(np.max(np.abs(tau))),
            "rms_torque": float(np.sqrt(np.mean(np.sum(tau**2, axis=1)))),
            "rms_human_force": _rms(f),
            "peak_human_force": float(np.max(f)),
            "min_eig_L": float(np.min(eig)) if eig.size else float("nan"),
            "step_time_ms": 1e3 * float(np.mean(self.step_time)) if len(self.t) else float("nan"),
            "unstable": bool(self.unstable),
            "saturation": float("nan"),
        }
        if self.torque_limits is not None and len(self.t):
            sat = np.abs(tau) >= 0.999 * self.torque_limits
            out["saturation"] = float(np.mean(np.any(sat, axis=1)))  # fraction of steps with a joint at its limit
            for j in range(tau.shape[1]):
                out[f"saturation_j{j + 1}"] = float(np.mean(sat[:, j]))
        for k, a in enumerate(AXES):
            out[f"pos_rmse_{a}_mm"] = 1e3 * _rms(self.pos_error_xyz[:, k])
        return out


def _rms(x: np.ndarray) -> float:
    x = np.asarray(x, dtype=float)
    return float(np.sqrt(np.mean(x**2))) if x.size else float("nan")


def run_episode(
    env: Any,
    act: Callable[[np.ndarray], np.ndarray],
    seed: int,
    *,
    min_eig: Callable[[], float] | None = None,
    max_steps: int | None = None,
) -> EpisodeLog:
    """Run one episode of ``env`` (Gymnasium API) from ``reset(seed=seed)`` with ``action = act(obs)``.

    ``min_eig()`` (optional) reports λ_min of the controller's L̂ after each step. Stops at termination,
    truncation or ``max_steps``.
    """
    obs, reset_info = env.reset(seed=int(seed))
    L = OBS_LAYOUT
    rec: dict[str, list] = {k: [] for k in ("t", "dt", "pe", "oe", "exyz", "pd", "p", "tau", "w", "eig")}
    unstable = False
    failure = ""
    n = 0
    while max_steps is None or n < max_steps:
        t0 = time.perf_counter()
        try:
            action = act(obs)
            obs, _, terminated, truncated, info = env.step(action)
        except (FloatingPointError, np.linalg.LinAlgError) as e:  # a controller blew up (e.g. NAL overflow)
            unstable = True
            failure = f"{type(e).__name__}: {e}"
            break
        rec["dt"].append(time.perf_counter() - t0)
        e_p = np.asarray(obs[L.pos_error], dtype=float)
        p_d = np.asarray(obs[L.target_pos], dtype=float)
        rec["t"].append(float(info.get("time", np.nan)))
        rec["pe"].append(float(info["pos_error"]))
        rec["oe"].append(float(info["ori_error"]))
        rec["exyz"].append(e_p)
        rec["pd"].append(p_d)
        rec["p"].append(p_d - e_p)
        rec["tau"].append(np.asarray(info["torque"], dtype=float))
        rec["w"].append(np.asarray(info["human_wrench"], dtype=float))
        rec["eig"].append(float(min_eig()) if min_eig is not None else float("nan"))
        n += 1
        if info.get("unstable", False) or terminated:
            unstable = bool(info.get("unstable", terminated))
            failure = str(info.get("failure", "") or "")
            break
        if truncated:
            break

    def arr(k: str, shape: tuple[int, ...]) -> np.ndarray:
        return np.asarray(rec[k], dtype=float).reshape((-1, *shape))

    return EpisodeLog(
        seed=int(seed),
        t=arr("t", ()),
        step_time=arr("dt", ()),
        pos_error=arr("pe", ()),
        ori_error=arr("oe", ()),
        pos_error_xyz=arr("exyz", (3,)),
        desired_pos=arr("pd", (3,)),
        actual_pos=arr("p", (3,)),
        torque=arr("tau", (7,)),
        human_wrench=arr("w", (6,)),
        min_eig_L=arr("eig", ()),
        torque_limits=getattr(getattr(env, "unwrapped", env), "torque_limits", None),
        unstable=unstable,
        failure=failure,
        info=dict(reset_info),
    )


def make_env(
    name: str,
    *,
    human: str = "intent",
    episode_duration: float = 10.0,
    human_options: dict[str, Any] | None = None,
    backend: str | None = None,
    controller_kwargs: dict[str, Any] | None = None,
    **env_kwargs: Any,
) -> tuple[Any, Any]:
    """(env, controller): ExoArmResidual-v0 with controller ``name`` as the 1 kHz low-level layer
    (``residual_scale=0.1``, ``frame_skip=10``); driven with a zero action it is the classical controller alone,
    which makes its rows comparable with residual agents evaluated on the same env."""
    from exo_gym.envs.exo_arm_residual_v0 import ExoArmResidualEnv

    env = ExoArmResidualEnv(
        controller=name,
        controller_backend=backend or default_backend(),
        controller_kwargs=controller_kwargs,
        human=human,
        human_options=human_options,
        episode_duration=episode_duration,
        **env_kwargs,
    )
    return env, env.controller


def summarize(logs: Sequence[EpisodeLog], controller: Any = None) -> dict[str, Any]:
    """Mean/std over episodes of the per-episode metrics, plus the controller's tuning-parameter count."""
    per = [lg.metrics() for lg in logs]
    out: dict[str, Any] = {}
    for key in ("pos_rmse_mm", "ori_rmse_deg"):
        v = np.array([m[key] for m in per])
        out[f"{key}_mean"] = float(np.mean(v))
        out[f"{key}_std"] = float(np.std(v))
    for a in AXES:
        out[f"pos_rmse_{a}_mm"] = float(np.mean([m[f"pos_rmse_{a}_mm"] for m in per]))
    out["peak_torque"] = float(np.max([m["peak_torque"] for m in per]))
    out["rms_torque"] = float(np.sqrt(np.mean([m["rms_torque"] ** 2 for m in per])))
    out["rms_human_force"] = float(np.sqrt(np.mean([m["rms_human_force"] ** 2 for m in per])))
    out["peak_human_force"] = float(np.max([m["peak_human_force"] for m in per]))
    eig = np.array([m["min_eig_L"] for m in per])
    out["min_eig_L"] = float(np.min(eig)) if np.any(np.isfinite(eig)) else None
    out["step_time_ms"] = float(np.mean([m["step_time_ms"] for m in per]))
    out["saturation"] = float(np.mean([m["saturation"] for m in per]))
    out["unstable"] = int(sum(m["unstable"] for m in per))
    out["failures"] = [lg.failure for lg in logs if lg.failure]
    out["episodes"] = len(per)
    out["seeds"] = [lg.seed for lg in logs]
    if controller is not None:
        out["n_gains"] = int(controller.n_gains)
        out["n_bounds"] = int(controller.n_bounds)
        out["n_tuning_params"] = int(controller.n_gains + controller.n_bounds)
    out["per_episode"] = per
    return out


def evaluate_controllers(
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
) -> dict[str, dict[str, Any]]:
    """Evaluate each controller on the held-out seeds seed, seed+1, …, seed+episodes−1 (the same for all).

    Returns {name: summary} (see ``summarize``); ``logs_out`` (a dict) receives {name: [EpisodeLog, …]}.
    """
    if episodes < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes}")
    for name in names:
        if name not in CONTROLLER_NAMES:
            raise ValueError(f"unknown controller {name!r}; choose from {CONTROLLER_NAMES}")
    from tqdm.auto import tqdm

    results: dict[str, dict[str, Any]] = {}
    bar = tqdm(total=len(names) * episodes, desc="evaluate", unit="ep", disable=not progress)
    for name in names:
        env, ctrl = make_env(
            name,
            human=human,
            episode_duration=episode_duration,
            human_options=human_options,
            backend=backend,
            controller_kwargs=controller_kwargs,
        )
        zero = np.zeros(env.action_space.shape, dtype=env.action_space.dtype)
        logs = []
        for k in range(episodes):
            bar.set_postfix_str(f"{name} seed {seed + k}")
            logs.append(run_episode(env, lambda o, z=zero: z, seed + k, min_eig=lambda c=ctrl: min_eig_L(c)))
            bar.update(1)
        env.close()
        results[name] = summarize(logs, ctrl)
        if logs_out is not None:
            logs_out[name] = logs
    bar.close()
    return results


# --------------------------------------------------------------------------------------------------------
# Output: table, JSON, plots
# --------------------------------------------------------------------------------------------------------


def _fmt(x: Any, spec: str = ".2f") -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "–"
    return format(x, spec)


def print_table(results: dict[str, dict[str, Any]], title: str = "Pose tracking (mean ± std over episodes)") -> None:
    """A rich table of the summaries returned by ``evaluate_controllers``."""
    from rich.console import Console
    from rich.table import Table

    table = Table(title=title)
    for col in ("controller", "pos RMSE mm", "ori RMSE deg", "x/y/z RMSE mm", "peak τ N·m", "RMS τ N·m",
                "RMS F_h N", "min λ(L̂)", "tuning", "unstable", "ms/step"):  # fmt: skip
        table.add_column(col, justify="left" if col == "controller" else "right")
    for name, r in results.items():
        xyz = "/".join(_fmt(r[f"pos_rmse_{a}_mm"], ".1f") for a in AXES)
        table.add_row(
            name,
            f"{r['pos_rmse_mm_mean']:.2f} ± {r['pos_rmse_mm_std']:.2f}",
            f"{r['ori_rmse_deg_mean']:.2f} ± {r['ori_rmse_deg_std']:.2f}",
            xyz,
            _fmt(r["peak_torque"], ".1f"),
            _fmt(r["rms_torque"], ".2f"),
            _fmt(r["rms_human_force"], ".1f"),
            _fmt(r.get("min_eig_L"), ".2e"),
            str(r.get("n_tuning_params", "–")),
            f"{r['unstable']}/{r['episodes']}",
            _fmt(r["step_time_ms"], ".1f"),
        )
    Console(width=180).print(table)


def write_json(path: str, data: Any) -> None:
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    with open(path, "w") as f:
        json.dump(data, f, indent=2, default=_json_default)


def _json_default(o: Any) -> Any:
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.generic):
        return o.item()
    raise TypeError(f"not JSON serialisable: {type(o)}")


def _stack(logs: Sequence[EpisodeLog], attr: str) -> tuple[np.ndarray, np.ndarray]:
    """(t, values stacked over episodes) truncated to the shortest episode."""
    n = min(len(lg.t) for lg in logs)
    return logs[0].t[:n], np.stack([getattr(lg, attr)[:n] for lg in logs])


def plot_results(logs: dict[str, list[EpisodeLog]], out_dir: str) -> list[str]:
    """PNG plots like the paper's Figs. 4a, 4b and 5; returns the paths written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    os.makedirs(out_dir, exist_ok=True)
    paths = []
    names = [n for n in logs if logs[n] and min(len(lg.t) for lg in logs[n]) > 0]

    fig, axs = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    for name in names:
        t, e = _stack(logs[name], "pos_error_xyz")
        for k, ax in enumerate(axs):
            m, s = 1e3 * e[:, :, k].mean(0), 1e3 * e[:, :, k].std(0)
            (line,) = ax.plot(t, m, lw=1, label=name)
            ax.fill_between(t, m - s, m + s, color=line.get_color(), alpha=0.2, lw=0)
    for k, ax in enumerate(axs):
        ax.set_ylabel(f"e_{AXES[k]} (mm)")
        ax.grid(alpha=0.3)
    axs[0].legend(fontsize=7, ncol=3)
    axs[-1].set_xlabel("time (s)")
    fig.suptitle("End-effector position error, mean ± std over episodes (cf. paper Fig. 4a)")
    fig.tight_layout()
    paths.append(os.path.join(out_dir, "position_error.png"))
    fig.savefig(paths[-1], dpi=120)
    plt.close(fig)

    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    if names:
        lg0 = logs[names[0]][0]
        ax.plot(*lg0.desired_pos.T, "k--", lw=2, label="desired")
    for name in names:
        ax.plot(*logs[name][0].actual_pos.T, lw=1, label=name)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.legend(fontsize=7)
    ax.set_title(f"Cartesian path, seed {logs[names[0]][0].seed if names else '-'} (cf. paper Fig. 4b)")
    fig.tight_layout()
    paths.append(os.path.join(out_dir, "path_3d.png"))
    fig.savefig(paths[-1], dpi=120)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(8, 3.5))
    for name in names:
        t, e = _stack(logs[name], "ori_error")
        m, s = np.degrees(e.mean(0)), np.degrees(e.std(0))
        (line,) = ax.plot(t, m, lw=1, label=name)
        ax.fill_between(t, m - s, m + s, color=line.get_color(), alpha=0.2, lw=0)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("orientation error (deg)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=3)
    ax.set_title("End-effector orientation error, mean ± std (cf. paper Fig. 5)")
    fig.tight_layout()
    paths.append(os.path.join(out_dir, "orientation_error.png"))
    fig.savefig(paths[-1], dpi=120)
    plt.close(fig)
    return paths


def _json_results(results: dict[str, dict[str, Any]], config: dict[str, Any]) -> dict[str, Any]:
    """results.json: one entry per controller (keys pos_rmse_mm_mean, …) and a "config" entry."""
    return {**results, "config": config}


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        description="Evaluate the classical controllers on ExoArm-v0 under the simulated wearer (paper Sec. V)."
    )
    p.add_argument("--episodes", type=int, default=6, help="episodes per controller (held-out seeds seed, seed+1, …)")
    p.add_argument("--seed", type=int, default=0, help="first seed")
    p.add_argument("--human", choices=("intent", "passive", "none"), default="intent", help="wearer model")
    p.add_argument("--controllers", nargs="+", default=list(CONTROLLER_NAMES), choices=CONTROLLER_NAMES)
    p.add_argument("--duration", type=float, default=10.0, help="episode duration (simulated s)")
    p.add_argument(
        "--backend", choices=("fast", "reference"), default=None, help="VDC backend (default: fast if importable)"
    )
    p.add_argument("--out", default="results/baseline", help="output directory (results.json, PNGs)")
    p.add_argument("--json", action="store_true", help="also print results.json to stdout")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument(
        "--agent", nargs="*", default=[], metavar="RUN_DIR",
        help="also evaluate saved SB3 agents (directories written by scripts/train_residual.py) on the same seeds",
    )  # fmt: skip
    return p


AgentEvaluator = Callable[..., dict[str, Any]]


def main(argv: Sequence[str] | None = None, agent_evaluator: AgentEvaluator | None = None) -> dict[str, Any]:
    """``exo-gym-evaluate`` / ``scripts/evaluate_baseline.py``.

    ``agent_evaluator(run_dir, episodes=, seed=, human=, episode_duration=, logs_out=)`` evaluates a saved agent
    (``agents.evaluation.evaluate_agent``; injected so that exo_gym does not import agents)."""
    args = build_parser().parse_args(argv)
    if args.agent and agent_evaluator is None:
        raise SystemExit("--agent needs the agents package: run scripts/evaluate_baseline.py or exo-gym-evaluate")
    t0 = time.perf_counter()
    logs: dict[str, list[EpisodeLog]] = {}
    backend = args.backend or default_backend()
    results = evaluate_controllers(
        args.controllers,
        episodes=args.episodes,
        seed=args.seed,
        human=args.human,
        episode_duration=args.duration,
        backend=backend,
        progress=not args.no_progress,
        logs_out=logs,
    )
    for run_dir in args.agent:
        label = f"agent:{os.path.basename(os.path.normpath(run_dir))}"
        logs[label] = []
        results[label] = agent_evaluator(
            run_dir, episodes=args.episodes, seed=args.seed, human=args.human, episode_duration=args.duration,
            logs_out=logs[label],
        )  # fmt: skip
    wall = time.perf_counter() - t0
    config = {
        "episodes": args.episodes,
        "seed": args.seed,
        "human": args.human,
        "duration_s": args.duration,
        "backend": backend,
        "wall_time_s": wall,
        "controllers": list(args.controllers),
        "agents": list(args.agent),
    }
    data = _json_results(results, config)
    print_table(results, title=f"Pose tracking, human={args.human}, {args.episodes} episodes × {args.duration:g} s")
    print(f"wall time {wall:.1f} s")
    write_json(os.path.join(args.out, "results.json"), data)
    if not args.no_plots:
        for path in plot_results(logs, args.out):
            print(f"wrote {path}")
    print(f"wrote {os.path.join(args.out, 'results.json')}")
    if args.json:
        print(json.dumps(data, indent=2, default=_json_default))
    return data


if __name__ == "__main__":
    main()

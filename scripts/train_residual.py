"""Train a residual RL agent on VDC-NAL (ExoArmResidual-v0), or RL from scratch (--base none, ExoArm-v0).

Examples:
    python scripts/train_residual.py --algo sac --timesteps 60000 --out runs/sac_residual
    python scripts/train_residual.py --algo sac --base none --timesteps 60000 --out runs/sac_scratch
    python scripts/train_residual.py --out runs/sac_residual --timesteps 80000 --resume   # continue

Writes OUT/model.zip, OUT/vecnormalize.pkl, OUT/config.json, OUT/checkpoints/, OUT/eval/evaluations.npz,
OUT/monitor/*.monitor.csv and TensorBoard logs in OUT/tb when tensorboard is installed.
"""

from __future__ import annotations

import argparse
import json
import sys


def main(argv: list[str] | None = None) -> int:
    from agents.training import ALGOS, BASES, TrainConfig, train

    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--algo", choices=ALGOS, default="sac")
    p.add_argument("--base", choices=BASES, default="vdc-nal", help="low-level controller (none: RL from scratch)")
    p.add_argument("--timesteps", type=int, default=None, help="total env steps (default: the YAML's n_timesteps)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--n-envs", type=int, default=None)
    p.add_argument("--out", default="runs/residual")
    p.add_argument("--resume", action="store_true", help="continue from the newest checkpoint in --out")
    p.add_argument("--hyperparams", default=None, help="YAML file (default: agents/hyperparams/<env>.yml)")
    p.add_argument("--eval-freq", type=int, default=5000)
    p.add_argument("--eval-episodes", type=int, default=3)
    p.add_argument("--checkpoint-freq", type=int, default=10000)
    p.add_argument("--human", default=None, help="human mode of the env (intent, passive, none)")
    p.add_argument("--residual-scale", type=float, default=None)
    p.add_argument("--no-progress", action="store_true")
    args = p.parse_args(argv)
    env_kwargs = {}
    if args.human is not None:
        env_kwargs["human"] = args.human
    if args.residual_scale is not None:
        if args.base == "none":
            p.error("--residual-scale needs --base vdc-nal")
        env_kwargs["residual_scale"] = args.residual_scale
    try:
        cfg = TrainConfig(
            algo=args.algo,
            base=args.base,
            timesteps=args.timesteps,
            seed=args.seed,
            n_envs=args.n_envs,
            out=args.out,
            resume=args.resume,
            hyperparams=args.hyperparams,
            eval_freq=args.eval_freq,
            eval_episodes=args.eval_episodes,
            checkpoint_freq=args.checkpoint_freq,
            env_kwargs=env_kwargs,
            progress_bar=not args.no_progress,
        )
        summary = train(cfg)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(json.dumps({k: summary[k] for k in ("env_id", "num_timesteps", "resumed_from", "model")}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())

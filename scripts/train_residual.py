"""Train a residual RL agent on VDC-NAL (ExoArmResidual-v0), or RL from scratch (--base none, ExoArm-v0).

Examples:
    python scripts/train_residual.py --algo sac --timesteps 60000 --out runs/sac_residual
    python scripts/train_residual.py --algo sac --base none --timesteps 60000 --out runs/sac_scratch
    python scripts/train_residual.py --out runs/sac_residual --timesteps 80000 --resume   # continue
    python scripts/train_residual.py --out runs/        # a new numbered run: runs/sac_001, runs/sac_002, ...

Writes OUT/model.zip, OUT/vecnormalize.pkl, OUT/config.json (with the disk use), OUT/checkpoints/step_N/
(crash-safe; the replay buffer only in the newest), OUT/eval/evaluations.npz, OUT/eval/pos_rmse.npz,
OUT/monitor/*.monitor.csv and TensorBoard logs in OUT/tb. Ctrl-C (SIGINT) or SIGTERM saves a checkpoint and
stops; --resume continues from the newest complete checkpoint. Exit status 2: bad arguments or configuration.
"""

import sys

from agents.train_cli import build_parser, main

__all__ = ["build_parser", "main"]

if __name__ == "__main__":
    sys.exit(main())

"""Train a residual RL agent on ExoArmResidual-v0 (or from scratch on ExoArm-v0); ``--help`` lists every option.

The command lives in ``agents/train_cli.py``.
"""

import sys

from agents.train_cli import build_parser, main

__all__ = ["build_parser", "main"]

if __name__ == "__main__":
    sys.exit(main())

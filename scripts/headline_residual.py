"""The headline residual-RL experiment: residual SAC on VDC-NAL vs VDC-NAL alone vs SAC from scratch, the same
training budget, the same held-out episodes and human as the baseline evaluation.

    python scripts/headline_residual.py --timesteps 30000 --out results/headline

Writes OUT/results.json and OUT/learning_curves.png; the logic lives in ``agents.headline``.
"""

import sys

from agents.headline import main

if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

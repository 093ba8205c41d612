"""Soak benchmark of VDC's adaptation under a person who resists (``exo_gym.experiments.soak``).

    python scripts/soak.py --episodes 36 --law nal nal-robust --json results/soak/results.json
"""

import sys

from exo_gym.experiments.soak import main

if __name__ == "__main__":
    main(sys.argv[1:])

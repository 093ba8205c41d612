"""Timing benchmarks in one process (ratios to mj_step and to Pusher-v5): ``python scripts/benchmark.py [--json]``.

The benchmarks live in ``exo_gym/experiments/benchmark.py``; ``--help`` lists every option.
"""

import sys

from exo_gym.experiments.benchmark import main

if __name__ == "__main__":
    sys.exit(main())

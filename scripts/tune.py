"""Optuna gain / hyperparameter search (one worker; start several, on any machines, on one --storage).

    python scripts/tune.py --target vdc-nal --trials 30
    python scripts/tune.py --target pd-gravity --trials 30 --storage postgresql://user@host/optuna --seed 1

The logic lives in ``exo_gym.experiments.tuning`` (classical targets) and ``agents.tuning`` (residual-sac).
"""

import sys

from agents.tuning import main

if __name__ == "__main__":
    main(sys.argv[1:])
    sys.exit(0)

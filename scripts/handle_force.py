"""VDC with and without the measured handle wrench (a simulated F/T sensor) as its required end-effector force.

    python scripts/handle_force.py --out results/handle_force

The logic lives in ``exo_gym.experiments.handle_force``.
"""

import sys

from exo_gym.experiments.handle_force import main

if __name__ == "__main__":
    main(sys.argv[1:])
    sys.exit(0)

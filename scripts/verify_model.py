"""Check that VDC models a robot (its inverse dynamics against MuJoCo's mj_inverse):

    python scripts/verify_model.py PATH.xml [--env] [--json]

The command lives in ``exo_gym/experiments/verify_model.py``; ``--help`` lists every option.
"""

import sys

from exo_gym.experiments.verify_model import main

if __name__ == "__main__":
    sys.exit(main())

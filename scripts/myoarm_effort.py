"""The muscled wearer's effort (summed muscle activation, cuff forces) under the exo at zero torque, gravity
compensation and VDC-NAL (``exo_gym.experiments.myoarm_effort``; needs myo-sim: pip install -e ".[myo]").

    python scripts/myoarm_effort.py --episodes 3 --out results/myoarm

An alias of ``exo-gym myoarm-effort``.
"""

import sys

from agents.cli import run_command

if __name__ == "__main__":
    sys.exit(run_command("myoarm-effort", sys.argv[1:]))

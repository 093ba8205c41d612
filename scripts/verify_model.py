"""Check that VDC models a robot: compare VDC inverse dynamics with MuJoCo's mj_inverse.

Usage: python scripts/verify_model.py PATH.xml [--states N] [--seed S] [--site NAME] [--tol 1e-9] [--json]
                                      [--env]

PATH.xml is any MJCF serial chain of hinge joints on a fixed base. The chain and the true parameters are
read from the file (jointless bodies merged into their parent link, armature as motor inertia). Every problem
of the model is reported at once (``exo_gym.model.ArmSpec.problems``): those that break the chain reader stop
the check; the others only keep the model out of ExoArm-v0 (a handle site, torque motors, joint ranges, the
integrator, the payload bodies) and are printed as notes, or count as failures with ``--env``.
Exits with status 1 when the largest relative torque difference exceeds the tolerance, 2 when the model is
not supported (by the chain reader, or with ``--env`` by ExoArm-v0).
"""

import sys

from exo_gym.experiments.verify_model import main

if __name__ == "__main__":
    sys.exit(main())

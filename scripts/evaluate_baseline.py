"""The main job: evaluate VDC-NAL and its rivals on ExoArm-v0 under the default human intent model.

    python scripts/evaluate_baseline.py [--episodes 6] [--seed 0] [--human intent] [--controllers ...]
                                        [--out results/baseline] [--json] [--agent RUN_DIR ...]

Prints a table (position/orientation RMSE mean ± std, per-axis RMSE, torques, human force, min λ(L̂),
tuning parameters), writes OUT/results.json and the PNG plots (cf. the paper's Figs. 4–5). ``--agent`` adds
saved SB3 agents (scripts/train_residual.py runs) as rows, on the same held-out seeds and human. Same as the
``exo-gym-evaluate`` console script; the logic lives in ``exo_gym.experiments.evaluation``.
"""

import sys

from agents.commands import evaluate_baseline

if __name__ == "__main__":
    evaluate_baseline(sys.argv[1:])

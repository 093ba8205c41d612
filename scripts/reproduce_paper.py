"""Reproduce Hejrati & Mattila (2022), Sec. V, in simulation: Fig. 3 (3-DoF RRR, projection VDC vs VDC-NAL),
the exoskeleton experiment with the paper's gains, and the physical consistency of the estimates.

    python scripts/reproduce_paper.py [--out results/paper] [--episodes 6] [--json] [--fast]

Writes OUT/results.json (keys fig3.nal.rmse_rad, fig3.projection.rmse_rad, exo.pos_rmse_mm_mean,
exo.ori_rmse_deg_mean, …) and PNG plots; the logic lives in ``exo_gym.experiments.reproduction``.
"""

import sys

from exo_gym.experiments.reproduction import main

if __name__ == "__main__":
    main(sys.argv[1:])

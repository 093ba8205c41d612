"""PNG plots of evaluation episodes (cf. the paper's Figs. 4–5)."""

from __future__ import annotations

import os
from collections.abc import Sequence

import numpy as np

from exo_gym.experiments.metrics import AXES, EpisodeLog


def _stack(logs: Sequence[EpisodeLog], attr: str) -> tuple[np.ndarray, np.ndarray]:
    """(t, values stacked over episodes) truncated to the shortest episode."""
    n = min(len(lg.t) for lg in logs)
    return logs[0].t[:n], np.stack([getattr(lg, attr)[:n] for lg in logs])


def plot_results(logs: dict[str, list[EpisodeLog]], out_dir: str) -> list[str]:
    """PNG plots like the paper's Figs. 4a, 4b and 5; returns the paths written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    os.makedirs(out_dir, exist_ok=True)
    paths = []
    names = [n for n in logs if logs[n] and min(len(lg.t) for lg in logs[n]) > 0]

    fig, axs = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    for name in names:
        t, e = _stack(logs[name], "pos_error_xyz")
        for k, ax in enumerate(axs):
            m, s = 1e3 * e[:, :, k].mean(0), 1e3 * e[:, :, k].std(0)
            (line,) = ax.plot(t, m, lw=1, label=name)
            ax.fill_between(t, m - s, m + s, color=line.get_color(), alpha=0.2, lw=0)
    for k, ax in enumerate(axs):
        ax.set_ylabel(f"e_{AXES[k]} (mm)")
        ax.grid(alpha=0.3)
    axs[0].legend(fontsize=7, ncol=3)
    axs[-1].set_xlabel("time (s)")
    fig.suptitle("End-effector position error, mean ± std over episodes (cf. paper Fig. 4a)")
    fig.tight_layout()
    paths.append(os.path.join(out_dir, "position_error.png"))
    fig.savefig(paths[-1], dpi=120)
    plt.close(fig)

    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    if names:
        lg0 = logs[names[0]][0]
        ax.plot(*lg0.desired_pos.T, "k--", lw=2, label="desired")
    for name in names:
        ax.plot(*logs[name][0].actual_pos.T, lw=1, label=name)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.legend(fontsize=7)
    ax.set_title(f"Cartesian path, seed {logs[names[0]][0].seed if names else '-'} (cf. paper Fig. 4b)")
    fig.tight_layout()
    paths.append(os.path.join(out_dir, "path_3d.png"))
    fig.savefig(paths[-1], dpi=120)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(8, 3.5))
    for name in names:
        t, e = _stack(logs[name], "ori_error")
        m, s = np.degrees(e.mean(0)), np.degrees(e.std(0))
        (line,) = ax.plot(t, m, lw=1, label=name)
        ax.fill_between(t, m - s, m + s, color=line.get_color(), alpha=0.2, lw=0)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("orientation error (deg)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=3)
    ax.set_title("End-effector orientation error, mean ± std (cf. paper Fig. 5)")
    fig.tight_layout()
    paths.append(os.path.join(out_dir, "orientation_error.png"))
    fig.savefig(paths[-1], dpi=120)
    plt.close(fig)
    return paths



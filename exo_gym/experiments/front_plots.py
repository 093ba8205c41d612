"""PNG plots of the wearer's benchmark (``exo-gym wearable``):

- ``pareto.png``: every feasible trial of every family (tracking J against RMS interaction force, pale), each
  family's Pareto front pooled over its sampler seeds (a step line), each seed's wearable point (a star) and the
  force budget (a dashed line);
- ``best_so_far.png``: each family's wearable J after each trial, the mean over the sampler seeds and their range
  (min–max), on the same axes.

matplotlib is imported inside the functions only.
"""

from __future__ import annotations

import os
import warnings
from typing import Any

import numpy as np

COLOURS = {"vdc-nal": "C0", "vdc-nal-robust": "C1", "pd-gravity": "C2", "computed-torque": "C3", "vdc-nal-fc": "C4"}


def _figure() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _finish(plt: Any, fig: Any, ax: Any, path: str) -> None:
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_fronts(reports: dict[str, Any], chosen: dict[str, Any], budget: float, path: str) -> None:
    """``pareto.png`` (see the module docstring)."""
    plt = _figure()
    fig, ax = plt.subplots(figsize=(7.5, 5.0))
    for family, rep in reports.items():
        c = COLOURS.get(family, None)
        pts = np.array([t["values"] for st in rep["studies"].values() for t in st["trials"] if t["feasible"]])
        if pts.size:
            ax.scatter(pts[:, 0], pts[:, 1], s=10, color=c, alpha=0.35, linewidths=0)
        front = np.array([p["values"] for p in chosen[family]["front"]])
        if front.size:
            dashed = family.endswith("-robust")  # the robust law's front often lies on the NAL's: keep both visible
            ax.step(
                front[:, 0],
                front[:, 1],
                where="post",
                color=c,
                lw=1.6,
                ls="--" if dashed else "-",
                label=f"{family} front",
            )
        for w in chosen[family]["wearable"].values():
            ax.scatter(*w["values"], marker="*", s=140, color=c, edgecolors="k", linewidths=0.6, zorder=5)
    ax.axhline(budget, color="k", ls="--", lw=1.0, label=f"force budget {budget:.1f} N (paper's gains)")
    ax.set_xscale("log")
    ax.set_xlabel("tracking J = pos RMSE (mm) + 1.745 × ori RMSE (deg), tuning episodes")
    ax.set_ylabel("RMS interaction force (N), all couplings")
    ax.set_title("Pareto fronts per family (feasible trials; ★ each sampler seed's wearable point)")
    _finish(plt, fig, ax, path)


def plot_best_so_far(chosen: dict[str, Any], path: str) -> None:
    """``best_so_far.png`` (see the module docstring)."""
    plt = _figure()
    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    for family, sel in chosen.items():
        curves = [np.array([np.nan if v is None else v for v in c], dtype=float) for c in sel["best_so_far"].values()]
        if not curves:
            continue
        m = np.vstack(curves)
        x = np.arange(1, m.shape[1] + 1)
        c = COLOURS.get(family, None)
        with warnings.catch_warnings():  # a seed with no wearable trial yet is NaN there
            warnings.simplefilter("ignore", RuntimeWarning)
            ls = "--" if family.endswith("-robust") else "-"  # often on the NAL's curve: keep both visible
            ax.plot(x, np.nanmean(m, axis=0), color=c, ls=ls, label=f"{family} ({m.shape[0]} seeds)")
            ax.fill_between(x, np.nanmin(m, axis=0), np.nanmax(m, axis=0), color=c, alpha=0.2)
    ax.set_yscale("log")
    ax.set_xlabel("trial")
    ax.set_ylabel("best wearable J so far (tuning episodes)")
    ax.set_title("Convergence: mean over sampler seeds, band = min–max")
    _finish(plt, fig, ax, path)

"""When has a learning curve flattened: the criterion for training "until the curve flattens".

The periodic evaluation (``agents.callbacks.PeriodicEvalCallback``) gives, every ``eval_freq`` env steps, the mean
return R_1, R_2, … over the same held-out episodes. With B_m = max(R_1 … R_m), the best mean return up to
evaluation m, a run has **flattened at evaluation m** (m > K) when the best return of its last K evaluations
improved on the best before them by less than X %:

    improvement_m = 100 · (B_m − B_{m−K}) / |B_{m−K}|  <  X

Defaults ``FLAT_PCT`` X = 1 % and ``FLAT_EVALS`` K = 5 (at eval_freq 5000: no 1 % gain in 25 000 steps). The
best-so-far (as SB3's ``StopTrainingOnNoModelImprovement``) makes one unlucky evaluation not end a run, while a
curve that rises by more than X % over any K evaluations never counts as flat; a curve that falls is flat (it
improves on nothing). ``FlatCriterion`` is the post-hoc check of a saved curve (``eval/evaluations.npz``);
``agents.callbacks.StopWhenFlatCallback`` applies it during training (``--stop-when-flat``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

FLAT_PCT = 1.0
"""X: the % improvement of the best mean return below which the last K evaluations count as flat."""
FLAT_EVALS = 5
"""K: the evaluations over which the improvement is measured."""


@dataclass(frozen=True)
class FlatCriterion:
    """Flat at evaluation m when 100·(B_m − B_{m−K})/|B_{m−K}| < ``pct`` (module docstring), ``evals`` = K."""

    pct: float = FLAT_PCT
    evals: int = FLAT_EVALS

    def __post_init__(self) -> None:
        if isinstance(self.pct, bool) or not isinstance(self.pct, int | float) or not (math.isfinite(self.pct)):
            raise ValueError(f"flat_pct must be a finite number of % (>= 0), got {self.pct!r}")
        if self.pct < 0:
            raise ValueError(f"flat_pct must be >= 0 %, got {self.pct!r}")
        if isinstance(self.evals, bool) or not isinstance(self.evals, int) or self.evals < 1:
            raise ValueError(f"flat_evals must be an integer >= 1 (evaluations), got {self.evals!r}")

    def improvements(self, mean_returns: Sequence[float]) -> np.ndarray:
        """improvement_m in % for every evaluation m (NaN for the first K, which have no K evaluations before)."""
        r = np.asarray(mean_returns, dtype=float)
        if r.ndim != 1:
            raise ValueError(f"mean_returns must be one number per evaluation, got shape {r.shape}")
        out = np.full(r.shape, np.nan)
        best = np.maximum.accumulate(r) if r.size else r
        k = self.evals
        for m in range(k, r.size):
            before, now = best[m - k], best[m]
            if before == 0.0:
                out[m] = 0.0 if now == 0.0 else math.inf
            else:
                out[m] = 100.0 * (now - before) / abs(before)
        return out

    def is_flat(self, mean_returns: Sequence[float]) -> bool:
        """Whether the curve is flat at its last evaluation (False with K evaluations or fewer)."""
        imp = self.improvements(mean_returns)
        return bool(imp.size > self.evals and imp[-1] < self.pct)

    def first_flat(self, mean_returns: Sequence[float]) -> int | None:
        """The index of the first evaluation at which the curve is flat (None: never)."""
        imp = self.improvements(mean_returns)
        hits = np.flatnonzero(imp < self.pct)  # NaN compares False
        return int(hits[0]) if hits.size else None

    def report(self, timesteps: Sequence[int], mean_returns: Sequence[float]) -> dict[str, Any]:
        """The criterion applied to a curve: the last improvement, whether it is flat at its end, and the first
        step at which it was (None: never)."""
        imp = self.improvements(mean_returns)
        first = self.first_flat(mean_returns)
        last = float(imp[-1]) if imp.size and not np.isnan(imp[-1]) else None
        return {
            "criterion": self.describe(),
            "flat_pct": float(self.pct),
            "flat_evals": int(self.evals),
            "evaluations": int(imp.size),
            "last_improvement_pct": last,
            "flat": self.is_flat(mean_returns),
            "first_flat_step": None if first is None else int(timesteps[first]),
        }

    def describe(self) -> str:
        return (
            f"flat when the best periodic-evaluation mean return improved by less than {self.pct:g} % over the last "
            f"{self.evals} evaluations"
        )


def curve_of_run(run_dir: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """(timesteps, mean return per evaluation) of a training run's ``eval/evaluations.npz``."""
    path = Path(run_dir) / "eval" / "evaluations.npz"
    try:
        with np.load(path) as d:
            t, results = np.asarray(d["timesteps"]), np.asarray(d["results"], dtype=float)
    except (OSError, KeyError, ValueError) as exc:
        raise ValueError(f"{path}: no learning curve ({type(exc).__name__}: {exc})") from None
    return t, (results.mean(axis=1) if results.ndim == 2 else results)


def flat_report_of_run(run_dir: str | Path, criterion: FlatCriterion | None = None) -> dict[str, Any]:
    """``FlatCriterion.report`` of a training run's saved learning curve."""
    t, r = curve_of_run(run_dir)
    return (criterion or FlatCriterion()).report(t.tolist(), r.tolist())


def add_flat_options(p: Any, stop_help: str) -> None:
    """The flattening options of a training command (``exo-gym train``, ``exo-gym headline``): ``--stop-when-flat``
    (with the command's own help), ``--flat-pct`` and ``--flat-evals`` (defaults ``FLAT_PCT``, ``FLAT_EVALS``)."""
    p.add_argument("--stop-when-flat", action="store_true", help=stop_help)
    p.add_argument(
        "--flat-pct",
        type=float,
        default=FLAT_PCT,
        help="flat: the best periodic-evaluation mean return improved by less than this many %% over ...",
    )
    p.add_argument("--flat-evals", type=int, default=FLAT_EVALS, help="... the last this many evaluations")

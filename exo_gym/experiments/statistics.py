"""Aggregate statistics over training seeds: the interquartile mean (IQM), a stratified-bootstrap confidence
interval and performance profiles, after Agarwal et al. (2021), *Deep RL at the edge of the statistical
precipice* (the ``rliable`` library).

``rliable`` 1.2.0 does not import with the pinned stack here (its dependency ``arch`` 7.2 fails against
pandas 3), so the three estimators are implemented with numpy, seeded, and tested against brute-force
computations (``tests/test_statistics.py``).

Scores come as a matrix ``(runs, tasks)``: here a run is a training seed and a task one held-out episode.
The stratified bootstrap resamples the runs with replacement *within each task* (each column on its own),
which keeps every task in every replicate, as rliable's ``StratifiedBootstrap`` does.
"""

from __future__ import annotations

from typing import Any

import numpy as np


def improvement_pct(candidate, reference):
    """The project's one sign convention for a comparison: 100 (reference − candidate) / reference in %, positive
    when the candidate's value (an error, a force: lower is better) is lower than the reference's. Broadcasts
    numpy arrays (e.g. (seeds, episodes) candidates against (episodes,) references)."""
    c, r = np.asarray(candidate, dtype=float), np.asarray(reference, dtype=float)
    out = 100.0 * (r - c) / r
    return float(out) if out.ndim == 0 else out


def _scores(scores: np.ndarray) -> np.ndarray:
    x = np.asarray(scores, dtype=float)
    if x.ndim != 2 or x.shape[0] < 1 or x.shape[1] < 1:
        raise ValueError(f"scores must be a (runs, tasks) matrix with at least one of each, got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError("scores must be finite")
    return x


def iqm(scores: np.ndarray) -> float:
    """Interquartile mean of all entries: the mean of the middle 50 % of the sorted values.

    With N values the lowest and highest N/4 are dropped, fractional parts weighted (the 25 %-trimmed mean of
    ``scipy.stats.trim_mean`` when N is a multiple of 4, and its continuous generalisation otherwise: each
    sorted value x_(k) (k = 0 … N−1) gets the weight of the overlap of [k, k+1] with [N/4, 3N/4])."""
    x = np.sort(_scores(np.atleast_2d(scores)).ravel())
    n = x.size
    lo, hi = 0.25 * n, 0.75 * n
    k = np.arange(n)
    w = np.clip(np.minimum(k + 1, hi) - np.maximum(k, lo), 0.0, 1.0)
    return float(np.dot(w, x) / w.sum())


def _bootstrap(
    scores: np.ndarray, statistic, reps: int, confidence: float, seed: int, resample
) -> tuple[float, float, float]:
    """(statistic, lower, upper) of ``resample(x, rng)`` replicates' percentile interval."""
    x = _scores(scores)
    if reps < 1:
        raise ValueError(f"reps must be >= 1, got {reps}")
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must be in (0, 1), got {confidence}")
    rng = np.random.default_rng(seed)
    stats = np.array([statistic(resample(x, rng)) for _ in range(reps)])
    alpha = 0.5 * (1.0 - confidence)
    lo, hi = np.percentile(stats, [100.0 * alpha, 100.0 * (1.0 - alpha)])
    return float(statistic(x)), float(lo), float(hi)


def stratified_bootstrap_ci(
    scores: np.ndarray, statistic=iqm, *, reps: int = 2000, confidence: float = 0.95, seed: int = 0
) -> tuple[float, float, float]:
    """(point estimate, lower, upper): ``statistic`` of ``scores`` (runs, tasks) and the percentile interval of
    its stratified-bootstrap distribution (``reps`` replicates, each task's runs resampled with replacement,
    from ``numpy.random.default_rng(seed)``)."""

    def resample(x: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        runs, tasks = x.shape
        return x[rng.integers(0, runs, size=(runs, tasks)), np.arange(tasks)]

    return _bootstrap(scores, statistic, reps, confidence, seed, resample)


def two_level_bootstrap_ci(
    scores: np.ndarray, statistic=iqm, *, reps: int = 2000, confidence: float = 0.95, seed: int = 0
) -> tuple[float, float, float]:
    """(point estimate, lower, upper) as ``stratified_bootstrap_ci``, but every replicate resamples the runs *and*
    the tasks with replacement (``scores[r][:, t]`` for a draw r of the runs and t of the tasks): the interval then
    covers which episodes were drawn as well as which seeds, so it is wider than the stratified one that keeps
    the episodes fixed."""

    def resample(x: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        runs, tasks = x.shape
        return x[np.ix_(rng.integers(0, runs, size=runs), rng.integers(0, tasks, size=tasks))]

    return _bootstrap(scores, statistic, reps, confidence, seed, resample)


def iqm_interval(x: np.ndarray, seed: int = 0, reps: int = 2000) -> dict[str, Any]:
    """IQM of a (runs, episodes) matrix with its 95 % two-level bootstrap interval (``two_level_bootstrap_ci``),
    and the plain mean; every value None when ``x`` holds a non-finite score."""
    x = np.asarray(x, dtype=float)
    if not np.all(np.isfinite(x)):
        return {"iqm": None, "ci95": [None, None], "mean": None, "bootstrap": TWO_LEVEL}
    est, lo, hi = two_level_bootstrap_ci(x, iqm, reps=reps, confidence=0.95, seed=seed)
    return {"iqm": est, "ci95": [lo, hi], "mean": float(np.mean(x)), "bootstrap": TWO_LEVEL}


TWO_LEVEL = "two-level: seeds and episodes resampled"
"""How ``iqm_interval``'s bootstrap resamples."""


def performance_profile(scores: np.ndarray, thresholds: np.ndarray) -> np.ndarray:
    """Fraction of all (run, task) scores above each threshold τ (the run-score distribution, rliable's
    ``create_performance_profile`` with ``score > τ``)."""
    x = _scores(np.atleast_2d(scores)).ravel()
    t = np.asarray(thresholds, dtype=float)
    return np.mean(x[None, :] > t[:, None], axis=1)

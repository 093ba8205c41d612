"""Round-off budgets: the tolerance of every comparison between two implementations of the same math.

Two implementations of one formula (a numba kernel and its numpy reference, the compiled loop and the Python
path, OpenBLAS's SkylakeX kernel and its Haswell one, a value recorded on another machine and this one's) may
round each floating-point operation differently: each result differs by at most the unit round-off
u = 2⁻⁵³ ≈ 1.1e-16 of its magnitude. Which operations round differently depends on the CPU (FMA contraction,
the order of a BLAS reduction, SIMD width), so a comparison that holds the bits equal holds one machine's
fingerprint, not a truth. The tolerances here are argued instead, from how far round-off can grow:

* **A kernel** of ``ops`` dependent operations (a chain in which each result feeds the next): the two results
  differ by at most about ``ops · u`` of the largest magnitude involved (Higham, *Accuracy and Stability of
  Numerical Algorithms*, 2nd ed., §3.1: the forward error of a sum or dot product of length n is ≤ n·u·Σ|x_i|).
* **A closed loop** run for ``substeps`` physics steps: each substep adds at most a kernel's error (bounded here
  by ``OPS_PER_SUBSTEP`` operations), and a stable, damped loop does not amplify it, so the difference grows at
  most linearly: ``OPS_PER_SUBSTEP · substeps · u``. A loop that diverges amplifies it exponentially; such runs
  are compared by what is robust (that both end, within a few substeps, of the same cause), never bit for bit.

Errors are measured against the **scale** of the quantity (its largest magnitude, at least ``floor``), since a
component near zero inherits the absolute error of its larger neighbours (a torque of 0.37 N·m computed beside
7 N·m ones differs by 1.5e-12 N·m, 4e-12 of itself but 2e-13 of the vector). Where bitwise identity is the
claim (determinism, the state unchanged by a refused action), both runs are made on the machine the test runs
on, and compared exactly.
"""

from __future__ import annotations

import numpy as np

U = 2.0**-53
"""The unit round-off of IEEE double precision (half the machine epsilon 2.2e-16)."""

OPS_PER_SUBSTEP = 1000
"""A bound on the dependent floating-point operations of one 1 kHz substep of the loop: MuJoCo's ``mj_step`` of a
7-link chain (the composite-rigid-body inertia and its factorisation, about 7 × 36 multiply-adds in the longest
chain), VDC's forward and backward recursions (7 links × 6×6 products, about 500), the adaptation law of one link
(a 4×4 matrix exponential by scaling and squaring, about 100) and the CLIK solve (a 6×6 Cholesky). Rounded up to
1000; the differences measured between the paths are 10⁻³–10⁻² of the budget it gives (tests/test_compiled_loop.py)."""


def kernel_rtol(ops: int) -> float:
    """The relative tolerance of a kernel of ``ops`` dependent operations: ``ops · u``."""
    if ops < 1:
        raise ValueError(f"ops must be ≥ 1, got {ops}")
    return ops * U


def loop_rtol(substeps: int, ops_per_substep: int = OPS_PER_SUBSTEP) -> float:
    """The relative tolerance of a stable closed loop after ``substeps`` physics steps: linear growth,
    ``ops_per_substep · substeps · u`` (at least one substep's worth)."""
    return kernel_rtol(ops_per_substep * max(1, int(substeps)))


def assert_within(actual, desired, rtol: float, floor: float = 1.0, err_msg: str = "") -> None:
    """``|actual − desired| ≤ rtol · max(max|desired|, floor)`` element-wise, with NaN equal to NaN and infinities
    equal only to themselves. ``floor`` is the quantity's own unit scale (1 N·m, 1 rad, 1 N): below it the bound
    is absolute."""
    a, d = np.asarray(actual, dtype=float), np.asarray(desired, dtype=float)
    if a.shape != d.shape:
        raise AssertionError(f"{err_msg}: shapes {a.shape} and {d.shape} differ")
    nan_a, nan_d = np.isnan(a), np.isnan(d)
    if not np.array_equal(nan_a, nan_d):
        raise AssertionError(f"{err_msg}: NaN in one and not the other")
    inf = np.isinf(a) | np.isinf(d)
    if not np.array_equal(a[inf], d[inf]):
        raise AssertionError(f"{err_msg}: infinities differ")
    ok = ~(nan_a | inf)
    if not ok.any():
        return
    scale = max(float(np.max(np.abs(d[ok]))), floor)
    bound = rtol * scale
    err = np.abs(a[ok] - d[ok])
    worst = float(err.max())
    if worst > bound:
        k = int(np.argmax(err))
        raise AssertionError(
            f"{err_msg}: |Δ| = {worst:.3g} > budget {bound:.3g} (rtol {rtol:.3g} × scale {scale:.3g}); "
            f"element {k} of the compared: {a[ok][k]!r} vs {d[ok][k]!r}"
        )


def isclose_within(actual: float, desired: float, rtol: float, floor: float = 1.0) -> bool:
    """The scalar form of ``assert_within`` (NaN equal to NaN)."""
    a, d = float(actual), float(desired)
    if np.isnan(a) or np.isnan(d):
        return bool(np.isnan(a) and np.isnan(d))
    if np.isinf(a) or np.isinf(d):
        return a == d
    return abs(a - d) <= rtol * max(abs(d), floor)

"""Numba twin of ``exo_gym.human.Human.wrench`` and the rotation helpers it and the env need, written in the same
operation order as the numpy reference (``exo_gym/human/wearer.py``, ``controllers/rotations.py``), so that they
give the same bits (tests/test_compiled_loop.py, tests/test_human.py's pinned fingerprints).

    f = K_h (p_h − p) + B_h (v_h − v) + w_f,          ‖f‖ ≤ f_max
    n = 2 K_w e_o(Q_h, Q) + B_w (ω_h − ω) + w_n,       ‖n‖ ≤ n_max       (docs/design.md §5)

with e_o the paper's eq. (38) and w the tabulated tremor + noise of the substep.
"""

from __future__ import annotations

import math

from numba import njit


@njit(cache=True)
def orientation_error_into(qd, q, e, off):
    """Twin of ``controllers.rotations.orientation_error`` (eq. 38, with the Q_d flip), written into e[off:off+3]."""
    d0, d1, d2, d3 = qd[0], qd[1], qd[2], qd[3]
    if d0 * q[0] + d1 * q[1] + d2 * q[2] + d3 * q[3] < 0.0:
        d0, d1, d2, d3 = -d0, -d1, -d2, -d3
    eta = q[0]
    e[off] = (eta * d1 - d0 * q[1]) - (d2 * q[3] - d3 * q[2])
    e[off + 1] = (eta * d2 - d0 * q[2]) - (d3 * q[1] - d1 * q[3])
    e[off + 2] = (eta * d3 - d0 * q[3]) - (d1 * q[2] - d2 * q[1])


@njit(cache=True)
def human_wrench(k_h, b_h, k_w, b_w, f_max, n_max, hpos, hquat, htwist, dist, pos, quat, twist, out):
    """The person's wrench [f; n] (world frame, about the handle point) into ``out`` (6,), from the intended
    motion (hpos, hquat, htwist), the substep's disturbance ``dist`` (6,) and the handle's pose and twist [v; ω]."""
    for i in range(3):
        out[i] = k_h * (hpos[i] - pos[i]) + b_h * (htwist[i] - twist[i]) + dist[i]
    orientation_error_into(hquat, quat, out, 3)
    kw2 = 2.0 * k_w
    for i in range(3):
        out[3 + i] = kw2 * out[3 + i] + b_w * (htwist[3 + i] - twist[3 + i]) + dist[3 + i]
    fn = math.sqrt(out[0] * out[0] + out[1] * out[1] + out[2] * out[2])
    nn = math.sqrt(out[3] * out[3] + out[4] * out[4] + out[5] * out[5])
    if fn > f_max:
        s = f_max / fn
        for i in range(3):
            out[i] *= s
    if nn > n_max:
        s = n_max / nn
        for i in range(3):
            out[3 + i] *= s

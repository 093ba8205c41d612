"""The numba twins of the strapped wearer's intended-motion table (``exo_gym.compiled.clik_kernel``) equal their numpy
references (``exo_gym.strapped.wearer.clik_table_reference``, ``hermite_reference``), on the exo's chains (7- and
5-DoF) and the person's, from starts inside and outside the joint bounds and with bounds the motion runs into; an
ExoArm-v1 reset gives the same observation and tables on either; and the fallback to the references. Also the
disturbance table's twin (``clik_kernel.disturbance_table_twin``) against ``exo_gym.strapped.motor``'s.

Budgets (tests/roundoff.py): a table row is one CLIK step after the last, each step well under
``OPS_PER_SUBSTEP`` dependent operations (MuJoCo's kinematics and Jacobian of a 14-dof chain, a 6×6 solve), and
the CLIK is a stable loop (the pose error closed at ξ, the clip only cuts), so the rows agree to
``loop_rtol(rows)`` (≈ 6e-11 rad for the env's 500 rows; measured: ≲ 1e-14). The spline's rate q̇ is a sum of
four terms with coefficients ≤ 6 divided by the row spacing h: its budget is 20 × the rows' over h.
"""

from __future__ import annotations

from functools import cache
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from roundoff import assert_within, kernel_rtol, loop_rtol

import exo_gym  # noqa: F401  (registers the ids)
import exo_gym.compiled.clik_kernel as clik_kernel
import exo_gym.strapped.wearer as wearer
from controllers.dls import CLIK_GAINS, damped_gram, dls_step
from controllers.trajectory import PoseTrajectory
from exo_gym.strapped.compose import StrappedModel, compose_strapped
from exo_gym.strapped.motor import disturbance_table_reference as disturbance_table
from exo_gym.strapped.wearer import (
    IK_DT,
    TWINS_ENV,
    clik_table,
    clik_table_reference,
    hermite,
    hermite_reference,
    twins_problem,
)

pytestmark = pytest.mark.skipif(twins_problem() is not None, reason=f"the twins cannot run here: {twins_problem()}")


@cache
def composed(xml: str) -> StrappedModel:
    return compose_strapped(xml)


def chain_of(sm: StrappedModel, chain: str) -> tuple[np.ndarray, np.ndarray, int, np.ndarray, np.ndarray]:
    """(qpos ids, dof ids, handle site, lower, upper) of the exo's or the person's chain in the composed model."""
    idx, m = sm.index, sm.model
    handle = list(idx.couplings).index("handle")
    if chain == "exo":
        lo, hi = m.jnt_range[idx.exo_qpos].T  # the exo's joints are the model's first (qpos = joint ids)
        return idx.exo_qpos, idx.exo_dof, int(idx.exo_sites[handle]), lo.copy(), hi.copy()
    lo, hi = m.jnt_range[idx.human_joints].T
    return idx.human_qpos, idx.human_dof, int(idx.human_sites[handle]), lo.copy(), hi.copy()


def reachable_path(
    m: mujoco.MjModel, qpos_ids: np.ndarray, site: int, lo: np.ndarray, hi: np.ndarray, rng: np.random.Generator
) -> PoseTrajectory:
    """A three-waypoint path (1.0 and 0.8 s moves, 0.2 s holds) through poses the chain reaches (its forward
    kinematics at random joint angles in the middle of the range)."""
    d = mujoco.MjData(m)
    mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    pos, quat = [], []
    for _ in range(3):
        d.qpos[qpos_ids] = mid + 0.4 * half * rng.uniform(-1, 1, len(lo))
        mujoco.mj_kinematics(m, d)
        q = np.empty(4)
        mujoco.mju_mat2Quat(q, d.site_xmat[site])
        pos.append(d.site_xpos[site].copy())
        quat.append(q)
    return PoseTrajectory(np.array(pos), np.array(quat), np.array([1.0, 0.8]), np.array([0.2, 0.2]))


def both(
    sm: StrappedModel,
    chain: tuple[np.ndarray, np.ndarray, int],
    traj: PoseTrajectory,
    times: np.ndarray,
    q0: np.ndarray,
    bounds: tuple[np.ndarray, np.ndarray],
    seed: int,
) -> tuple[np.ndarray, np.ndarray, mujoco.MjData, mujoco.MjData]:
    """(twin rows, reference rows, twin's data, reference's data) of ``clik_table`` and ``clik_table_reference`` on
    the chain (qpos ids, dof ids, site), each from the same scratch state (the other joints drawn)."""
    m = sm.model
    start = np.random.default_rng(seed).uniform(-0.3, 0.3, m.nq)
    out = []
    for fn in (clik_table, clik_table_reference):
        d = mujoco.MjData(m)
        d.qpos[:] = start
        out.append((fn(m, d, *chain, traj, times, q0, *bounds), d))
    (tw, d_tw), (ref, d_ref) = out
    return tw, ref, d_tw, d_ref


CASES = [
    ("exo_arm.xml", "exo", "inside", 0),
    ("exo_arm.xml", "exo", "inside", 1),
    ("exo_arm.xml", "exo", "outside", 2),
    ("exo_arm.xml", "exo", "clipped", 3),
    ("exo_arm_5dof.xml", "exo", "inside", 4),
    ("exo_arm_5dof.xml", "exo", "clipped", 5),
    ("exo_arm.xml", "human", "inside", 6),
    ("exo_arm.xml", "human", "clipped", 7),
]


@pytest.mark.parametrize("n", [7, 5])
def test_the_twins_step_is_dls_step(n: int) -> None:
    """``clik_kernel.dls_null_step`` (z + Jᵀ A⁻¹ (v − J z), Cholesky) equals ``controllers.dls.dls_step`` with z
    (J⁺ v + N z, LU) on random 6×n Jacobians, near-singular ones too: ~300 dependent operations (A's 7-term sums,
    its 6×6 factor, the products), amplified by the condition of A (Higham Thm 7.2), as tests/test_dls.py holds
    the numba CLIK's step."""
    rng = np.random.default_rng(n)
    for shrink in (1.0, 1e-3):
        J = rng.normal(size=(6, n))
        J[5] = J[4] + shrink * rng.normal(size=n)  # two task rows nearly parallel: A's small eigenvalue ~ λ²
        v, z = rng.normal(size=6), rng.normal(size=n)
        out, L, w = np.empty(n), np.empty((6, 6)), np.empty(6)
        clik_kernel.dls_null_step(J, v, CLIK_GAINS.damping, z, out, L, w)
        kappa = float(np.linalg.cond(damped_gram(J, CLIK_GAINS.damping)))
        assert_within(out, dls_step(J, v, CLIK_GAINS.damping, z), kernel_rtol(300) * kappa)


@pytest.mark.parametrize(("xml", "chain", "start", "seed"), CASES)
def test_clik_twin_equals_the_reference(xml: str, chain: str, start: str, seed: int) -> None:
    """The twin's rows equal the reference's within ``loop_rtol(rows)``, and it leaves the scratch data where the
    reference does (the joints at the last row but one). ``outside``: q0 beyond the bounds (clipped at the start);
    ``clipped``: bounds narrowed to the middle half of the range around the start, which the motion runs into
    (asserted: some rows lie on a bound, and the path ends away from the start)."""
    sm = composed(xml)
    qpos_ids, dof_ids, site, lo, hi = chain_of(sm, chain)
    rng = np.random.default_rng(100 + seed)
    traj = reachable_path(sm.model, qpos_ids, site, lo, hi, rng)
    times = np.arange(int(np.ceil(traj.duration / IK_DT)) + 2) * IK_DT - 0.1  # the lag's negative times too
    mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    q0 = mid + 0.5 * half * rng.uniform(-1, 1, len(lo))
    if start == "outside":
        q0 = np.where(rng.uniform(size=len(lo)) < 0.5, lo - 0.2, hi + 0.2)
    if start == "clipped":
        lo, hi = mid - 0.25 * half, mid + 0.25 * half
        q0 = np.clip(q0, lo, hi)
    tw, ref, d_tw, d_ref = both(sm, (qpos_ids, dof_ids, site), traj, times, q0, (lo, hi), seed)
    print(f"{xml} {chain} {start}: {len(times)} rows, max |twin − reference| = {np.max(np.abs(tw - ref)):.2e} rad")
    assert tw.shape == ref.shape == (len(times), len(lo))
    assert np.max(np.abs(ref[-1] - ref[0])) > 0.05  # the table moves
    if start == "outside":
        assert_within(ref[0], np.clip(q0, lo, hi), 0.0)
    if start == "clipped":
        on_bound = np.isclose(ref, lo, rtol=0, atol=1e-12) | np.isclose(ref, hi, rtol=0, atol=1e-12)
        assert on_bound[1:].any(), "the narrowed bounds should clip some rows"
        assert np.all(tw >= lo) and np.all(tw <= hi)
    assert_within(tw, ref, loop_rtol(len(times)))
    assert_within(d_tw.qpos, d_ref.qpos, loop_rtol(len(times)))
    assert_within(d_tw.site_xpos, d_ref.site_xpos, loop_rtol(len(times)))


def test_hermite_twin_equals_the_reference() -> None:
    """The twin's spline and rate equal the reference's at times before, inside and after the rows (the same
    operations in the same order: a few operations' round-off at most; here they are the same bits)."""
    rng = np.random.default_rng(11)
    t_rows = np.arange(60) * IK_DT - 0.05
    q_rows = np.cumsum(rng.normal(0.0, 0.02, (60, 7)), axis=0)
    t = np.concatenate([[-0.2, t_rows[0]], rng.uniform(-0.1, 1.3, 500), [t_rows[-1], 1.5], np.arange(1200) * 1e-3])
    q, qd = hermite(t_rows, q_rows, t)
    q_ref, qd_ref = hermite_reference(t_rows, q_rows, t)
    print(f"hermite: max |Δq| = {np.max(np.abs(q - q_ref)):.1e}, max |Δq̇| = {np.max(np.abs(qd - qd_ref)):.1e}")
    assert_within(q, q_ref, kernel_rtol(30))
    assert_within(qd, qd_ref, kernel_rtol(30) / IK_DT)
    assert np.all(qd[t < t_rows[0]] == 0.0) and np.all(qd[t > t_rows[-1]] == 0.0)
    assert_within(q[t < t_rows[0]], np.broadcast_to(q_rows[0], q[t < t_rows[0]].shape), 0.0)


STEPS = 10


@pytest.mark.parametrize(("m", "even"), [(8, True), (3, True), (64, True), (8, False)])
def test_disturbance_twin_equals_the_reference(m: int, even: bool) -> None:
    """``disturbance_table_twin`` (what ``exo_gym.strapped.motor.disturbance_table`` calls) equals
    ``disturbance_table_reference`` on the substeps' times (10 s at 1 kHz) and on uneven times. Budget: between
    its exact rows a unit sine is rotated on at most ``DISTURBANCE_BLOCK`` − 1 times, each rotation two products
    and a sum (a few u each, with cos ωΔt and sin ωΔt rounded), so ≤ 4 · block · u of each of the m sines, of the
    table's bound Σ amplitudes; uneven times take every sine exactly (block 1)."""
    rng = np.random.default_rng(20 + m)
    ts = np.arange(10_002) * 1e-3 if even else np.sort(rng.uniform(0.0, 10.0, 2000))
    freqs, phases = rng.uniform(1.0, 5.0, (7, m)), rng.uniform(0.0, 2 * np.pi, (7, m))
    amps, tremor_amp = rng.uniform(0.01, 0.05, 7), rng.uniform(-0.1, 0.1, 7)
    args = (ts, freqs, phases, amps, tremor_amp, float(rng.uniform(8, 12)), float(rng.uniform(0, 2 * np.pi)))
    tw, ref = clik_kernel.disturbance_table_twin(*args), disturbance_table(*args)
    bound = float(np.max(m * amps + np.abs(tremor_amp)))
    print(f"disturbance m={m} even={even}: max |twin − reference| = {np.max(np.abs(tw - ref)):.1e} N·m of {bound:.2f}")
    block = clik_kernel.DISTURBANCE_BLOCK if even else 1
    assert_within(tw, ref, kernel_rtol(4 * block * m), floor=bound)


def _reset_tables(
    env_id: str, seed: int, monkeypatch: pytest.MonkeyPatch
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, int]:
    """The reset's observation, the wearer's q_int, q̇_int and disturbance tables, the observation after ``STEPS``
    steps of a fixed action sequence, and the CLIK table's rows."""
    rows: list[int] = []
    table = wearer.clik_table

    def counted(*args: Any, **kwargs: Any) -> np.ndarray:
        out = table(*args, **kwargs)
        rows.append(len(out))
        return out

    monkeypatch.setattr(wearer, "clik_table", counted)
    env: Any = gym.make(env_id).unwrapped
    obs, _ = env.reset(seed=seed)
    w = env.human
    monkeypatch.setattr(wearer, "clik_table", table)
    assert len(rows) == 1
    tables = w.q_int.copy(), w.qd_int.copy(), w.dist.copy()
    later = obs
    for k in range(STEPS):
        later, *_ = env.step((0.3 * np.sin(0.5 * k + np.arange(7))).astype(np.float32))
    env.close()
    return obs, *tables, later, rows[0]


@pytest.mark.parametrize("seed", range(5))
def test_reset_on_the_twins_equals_the_reference(seed: int, monkeypatch: pytest.MonkeyPatch) -> None:
    """ExoArm-v1's reset(seed) gives the same observation and intended-motion table (q, q̇ at every substep) with
    the twins (the default) as with the references (``EXO_GYM_TABLE_TWINS=0``), and so the same observation
    ``STEPS`` steps later (the person's torque follows the table: its round-off, then the loop's own over the
    steps' substeps)."""
    obs, q_int, qd_int, dist, later, rows = _reset_tables("ExoArm-v1", seed, monkeypatch)
    monkeypatch.setenv(TWINS_ENV, "0")
    assert twins_problem() == f"{TWINS_ENV}=0"
    obs_ref, q_ref, qd_ref, dist_ref, later_ref, _ = _reset_tables("ExoArm-v1", seed, monkeypatch)
    print(
        f"seed {seed}: {rows} rows, max |Δq_int| = {np.max(np.abs(q_int - q_ref)):.1e} rad, "
        f"|Δq̇_int| = {np.max(np.abs(qd_int - qd_ref)):.1e} rad/s, reset obs {np.max(np.abs(obs - obs_ref)):.1e}, "
        f"obs after {STEPS} steps {np.max(np.abs(later - later_ref)):.1e}"
    )
    assert np.max(np.abs(q_ref[-1] - q_ref[0])) > 0.05  # the person intends a motion
    assert_within(q_int, q_ref, loop_rtol(rows))
    assert_within(qd_int, qd_ref, 20 * loop_rtol(rows) / IK_DT)
    assert_within(obs, obs_ref, loop_rtol(rows))
    # the disturbance (motor.disturbance_table: its twin by default, within the twin's budget)
    assert_within(dist, dist_ref, kernel_rtol(4 * clik_kernel.DISTURBANCE_BLOCK * 64))
    assert_within(later, later_ref, loop_rtol(rows + 10 * STEPS))


def test_the_references_run_when_the_twins_cannot(monkeypatch: pytest.MonkeyPatch) -> None:
    """If the compiled kernels cannot run (here: their self-test reports a problem), ``clik_table`` and ``hermite``
    are their references, bit for bit, and ``twins_problem`` says why."""
    sm = composed("exo_arm.xml")
    qpos_ids, dof_ids, site, lo, hi = chain_of(sm, "exo")
    traj = reachable_path(sm.model, qpos_ids, site, lo, hi, np.random.default_rng(3))
    times = np.arange(40) * IK_DT
    q0 = 0.5 * (lo + hi)
    reason = "MuJoCo's kinematics called from compiled code differ from the bindings' (self-test failed)"
    monkeypatch.setattr(clik_kernel, "clik_problem", lambda: reason)
    assert twins_problem() == reason
    tw, ref, _, _ = both(sm, (qpos_ids, dof_ids, site), traj, times, q0, (lo, hi), 0)
    np.testing.assert_array_equal(tw, ref)
    t = np.arange(900) * 1e-3
    for a, b in zip(hermite(times, ref, t), hermite_reference(times, ref, t), strict=True):
        np.testing.assert_array_equal(a, b)


def test_the_compiled_kinematics_pass_their_self_test() -> None:
    """MuJoCo's kinematics called from numba equal the bindings' bit for bit here (``clik_problem``)."""
    assert clik_kernel.clik_problem.__wrapped__() is None

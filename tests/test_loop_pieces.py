"""Each piece of the compiled substep loop (``exo_gym.compiled.substep_loop``) against its Python counterpart on
the same state: the observation, the torque clip, the state check, the person's wrench and the low-level torque of
VDC-NAL and of both baselines. A drift names the piece (whole episodes: tests/test_compiled_loop.py)."""

from __future__ import annotations

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from roundoff import assert_within, kernel_rtol, loop_rtol

import exo_gym  # noqa: F401
from controllers.rotations import quat_from_mat
from exo_gym.compiled import loop_layout as L
from exo_gym.compiled import substep_loop as K
from exo_gym.stepping import state_failure


def _env(env_id: str = "ExoArm-v0", **kw):
    env = gym.make(env_id, compiled=True, episode_duration=0.5, **kw).unwrapped
    env.reset(seed=3)
    assert env.compiled, env.compiled_reason
    return env


def _random_state(env, rng: np.random.Generator) -> None:
    lo, hi = env.model.jnt_range.T
    env.data.qpos[:] = rng.uniform(lo, hi)
    env.data.qvel[:] = rng.normal(0.0, 0.5, env.model.nv)
    mujoco.mj_forward(env.model, env.data)


def _pose(env) -> tuple[np.ndarray, np.ndarray]:
    pos = env.data.site_xpos[env.config.site].copy()
    quat = np.empty(4)
    K.quat_from_mat9(env.data.site_xmat[env.config.site].copy(), quat)
    # Shepperd's method: a sqrt, a sum of 3 and a division per entry (8 operations)
    assert_within(quat, quat_from_mat(env.data.site_xmat[env.config.site].reshape(3, 3)), kernel_rtol(8))
    return pos, quat


def test_observation_piece_equals_obs_from() -> None:
    env = _env()
    rng = np.random.default_rng(0)
    t = env.task.table
    for k in (0, 17, 233):
        _random_state(env, rng)
        env.record.nsub = k
        pos, quat = _pose(env)
        obs = np.full(env.obs_layout.size, np.nan)
        K.observation_into(
            env._stepper.iset, env.data.qpos, env.data.qvel, t.pos[k], t.quat[k], t.twist[k], t.accel[k], pos, quat, obs
        )
        # copies and the pose error (a quaternion product and log: about 64 operations)
        assert_within(obs, env._obs_from(pos, quat), kernel_rtol(64))


def test_clip_piece_equals_numpy_clip() -> None:
    rng = np.random.default_rng(1)
    limits = np.array([40.0, 40.0, 15.0, 20.0, 5.0, 5.0, 5.0])
    for _ in range(20):
        ll, at = rng.normal(0, 20, 7), rng.normal(0, 10, 7)
        total, sat = np.empty(7), np.empty(7)
        any_sat = K.clip_torque(ll, at, limits, total, sat)
        want = np.clip(ll + at, -limits, limits)
        # exact on every machine: one IEEE addition and two comparisons, each correctly rounded
        np.testing.assert_array_equal(total, want)
        np.testing.assert_array_equal(sat != 0.0, want != ll + at)
        assert any_sat == bool(np.any(want != ll + at))


@pytest.mark.parametrize("case", ["ok", "nan_qpos", "inf_qacc", "too_fast", "nan_qvel"])
def test_state_piece_equals_state_failure(case: str) -> None:
    env = _env()
    d = env.data
    if case == "nan_qpos":
        d.qpos[2] = np.nan
    elif case == "inf_qacc":
        d.qacc[4] = np.inf
    elif case == "too_fast":
        d.qvel[1] = 2 * env.config.max_joint_velocity
    elif case == "nan_qvel":
        d.qvel[5] = np.nan
    ok = K.state_ok(d.qpos, d.qvel, d.qacc, env.config.max_joint_velocity)
    assert ok == (state_failure(d, env.config.max_joint_velocity) == "")
    assert ok == (case == "ok")


def test_person_piece_equals_human_wrench_and_apply_ft() -> None:
    env = _env(human_options={"intent": "reach"})
    st, rng = env._stepper, np.random.default_rng(2)
    for k in (0, 40, 311):
        _random_state(env, rng)
        env.record.nsub = k
        pos, quat = _pose(env)
        want = env.human.wrench(env.time, pos, quat, env.handle_twist())
        qfrc_want = np.zeros(env.model.nv)
        mujoco.mj_applyFT(env.model, env.data, want[:3], want[3:], pos, env.config.site_body, qfrc_want)
        qfrc, wrench = np.zeros(env.model.nv), np.zeros(6)
        t = st.tables
        K.person_wrench(
            st.P[L.P_FN_OBJECT_VELOCITY],
            st.P[L.P_FN_APPLY_FT],
            st.P[L.P_MODEL],
            st.P[L.P_DATA],
            st.iset[L.I_OBJ_SITE],
            env.config.site,
            env.config.site_body,
            k * env.config.dt,
            st.rset,
            t[4][k],
            t[5][k],
            t[6][k],
            t[7],
            t[8],
            t[9],
            t[10],
            pos,
            quat,
            qfrc,
            wrench,
        )
        # the intent's spring-damper, the disturbance's 11 sines of arguments up to 2π·12 Hz·0.3 s and a 3×nv
        # Jacobian transpose: one substep's budget of operations
        assert_within(wrench, want, loop_rtol(1))
        assert_within(qfrc, qfrc_want, loop_rtol(1))


@pytest.mark.parametrize("controller", ["vdc-nal", "vdc-nal-robust", "pd-gravity", "computed-torque"])
def test_controller_piece_equals_the_adapter(controller: str) -> None:
    """The loop's low-level torque equals ``ControllerAdapter.torque`` of an identical controller on the same
    state, target and action torque, over a few consecutive substeps (the estimates and references evolve)."""
    env = _env("ExoArmResidual-v0", controller=controller)
    st, rng = env._stepper, np.random.default_rng(4)
    arrays = [x.copy() for x in st.kernel_arrays]  # the piece runs on its own copy of the kernel's state
    base = st.base
    n = env.model.nu
    base_arrays = np.zeros((4, n))
    if base is not None:
        base_arrays[0], base_arrays[1] = base.kp, base.kd
    cnt = np.zeros(L.CNW, dtype=np.int64)
    t = env.task.table
    for k in range(5):
        _random_state(env, rng)
        env.record.nsub = k
        at = rng.uniform(-0.1, 0.1, n) * env.torque_limits
        pos, quat = _pose(env)
        want = env.low_level_controller.torque(env._obs_from(pos, quat), at)
        llv, out, outj = np.zeros(n), np.empty(st._out_size), np.empty(st._out_size)
        stop = K.controller_torque(
            st.kind,
            False,
            bool(st.iset[L.I_ADAPT_MOTORS]),
            env.config.dt,
            env.data.qpos.copy(),
            env.data.qvel.copy(),
            at,
            t.pos[k],
            t.quat[k],
            t.twist[k],
            t.accel[k],
            *arrays,
            out,
            outj,
            base_arrays[0],
            base_arrays[1],
            base_arrays[2],
            base_arrays[3],
            cnt,
            llv,
        )
        assert stop == L.STOP_OK
        # one substep of the controller (CLIK, recursions, the law) after k substeps of its own evolving state
        assert_within(llv, want, loop_rtol(k + 1), err_msg=f"substep {k}")


def test_motor_piece_equals_motor_torque() -> None:
    """The strapped wearer's motor control: the numba twin equals ``exo_gym.strapped.motor.motor_torque`` bitwise,
    below and above the spastic threshold and at q̇ = 0."""
    from exo_gym.compiled.motor import motor_torque_into
    from exo_gym.strapped.motor import motor_torque

    rng = np.random.default_rng(7)
    for _ in range(50):
        K, B, kp, ks = (rng.uniform(0, 40, 7) for _ in range(4))
        q_int, qd_int, q, dist = (rng.normal(0, 1, 7) for _ in range(4))
        qd = rng.normal(0, 2, 7)
        qd[rng.integers(7)] = 0.0
        vth = float(rng.uniform(0.3, 1.8))
        out = np.empty(7)
        motor_torque_into(K, B, q_int, qd_int, q, qd, dist, kp, ks, vth, out)
        # exact on every machine: +, −, ×, |·| and sign in numpy's order, each correctly rounded (numba contracts
        # no multiply-add into an FMA without fastmath)
        np.testing.assert_array_equal(out, motor_torque(K, B, q_int, qd_int, q, qd, dist, kp, ks, vth))

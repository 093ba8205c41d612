"""The handle F/T sensor and VDC fed with the measured handle wrench (ᵀⁿF_r = −reading)."""

import mujoco
import numpy as np
import pytest
from roundoff import assert_within, loop_rtol

from controllers.chain import forward_kinematics
from controllers.mujoco_reader import chain_from_mujoco, link_parameters, motor_inertias
from controllers.recursion import inverse_dynamics
from exo_gym.envs.exo_arm_v0 import ExoArmEnv
from exo_gym.experiments.rollout import make_env, run_episode
from exo_gym.handle_force import make_handle_force_env
from exo_gym.sensors import HandleWrenchSensor

NOISY = {"noise_force": 0.5, "noise_torque": 0.02, "bias_force_std": 2.0, "bias_torque_std": 0.1}


def test_minus_the_persons_wrench_in_the_handle_frame_is_the_inverse_dynamics_under_that_wrench():
    """The sign and frame of ᵀⁿF_r: with the true parameters, V_r = V and q̈_r = q̈, VDC's torque with
    ᵀⁿF_r = −[Rᵀ f; Rᵀ n] is the torque without it minus Jᵀ w, i.e. minus the generalised force MuJoCo applies
    for the person's wrench w on the handle (mj_applyFT)."""
    env = ExoArmEnv()
    env.reset(seed=3)
    m, d = env.model, env.data
    chain = chain_from_mujoco(m, "handle")
    rng = np.random.default_rng(0)
    phis, im = link_parameters(m), motor_inertias(m)
    for _ in range(3):
        q, qd, qdd = d.qpos.copy(), rng.normal(size=7), rng.normal(size=7)
        w = rng.normal(size=6) * [10, 10, 10, 1, 1, 1]
        mujoco.mj_forward(m, d)
        qf = np.zeros(7)
        mujoco.mj_applyFT(m, d, w[:3], w[3:], d.site_xpos[env.config.site].copy(), env.config.site_body, qf)
        R = forward_kinematics(chain, q).R_ee
        np.testing.assert_allclose(R, d.site_xmat[env.config.site].reshape(3, 3), atol=1e-12)
        F = np.concatenate([R.T @ w[:3], R.T @ w[3:]])
        tau0 = inverse_dynamics(chain, q, qd, qdd, phis, im)
        tau = inverse_dynamics(chain, q, qd, qdd, phis, im, -F)
        np.testing.assert_allclose(tau, tau0 - qf, atol=1e-10 * (1 + np.abs(tau0).max()))
        assert np.abs(qf).max() > 0.1  # the wrench matters


def _torques(backend: str, sensor: dict, seed: int = 2, duration: float = 0.05, human: str = "intent"):
    env, _ = make_handle_force_env(
        "vdc-nal", HandleWrenchSensor(**sensor), backend=backend, human=human, episode_duration=duration
    )
    log = run_episode(env, lambda o: np.zeros(7), seed)
    return log, env


def test_the_numba_path_is_the_reference_controller_with_the_wrench_to_round_off():
    ref, _ = _torques("reference", NOISY)
    fast, _ = _torques("fast", NOISY)
    assert ref.torque.shape == fast.torque.shape == (5, 7)
    np.testing.assert_allclose(fast.torque, ref.torque, rtol=0, atol=1e-9 * np.abs(ref.torque).max())
    np.testing.assert_allclose(fast.pos_error, ref.pos_error, rtol=1e-9)
    auto, _ = _torques("auto", NOISY)  # "auto" is the reference (the kernel takes no wrench)
    np.testing.assert_array_equal(auto.torque, ref.torque)


def test_the_sensor_changes_the_torque_by_minus_jacobian_transpose_of_the_reading():
    """In the running adapter (reference controller): the ideal reading is the person's last wrench in {T_n}, and
    the torque differs from the same controller state's torque without ee_wrench by −Jᵀ of the world wrench."""
    import copy

    from exo_gym.control import target_from_observation

    env, ctrl = make_handle_force_env("vdc-nal", HandleWrenchSensor(), backend="reference", episode_duration=0.05)
    env.reset(seed=1)
    adapter = env.low_level_controller_adapter
    for _ in range(2):
        env.step(np.zeros(7))
    obs = env._get_obs()
    w = env.record.human_wrench.copy()
    assert np.linalg.norm(w[:3]) > 0.1
    before = copy.deepcopy(ctrl)
    tau = adapter.torque(obs, np.zeros(7))
    R, J = adapter.kinematics_source()
    np.testing.assert_allclose(adapter.last_reading, np.concatenate([R.T @ w[:3], R.T @ w[3:]]), atol=1e-12)
    tau0 = before.compute(obs[:7], obs[7:14], target_from_observation(obs), torque_offset=np.zeros(7))
    np.testing.assert_allclose(tau - tau0, -J.T @ w, atol=1e-10 * np.abs(tau0).max())


def test_without_a_push_the_sensor_fed_controller_is_the_plain_one():
    """human="passive": the person applies no wrench, the sensor reads zero, the torques are VDC's alone."""
    log, _ = _torques("fast", {}, human="passive", duration=0.1)
    plain, _ = make_env("vdc-nal", human="passive", episode_duration=0.1, env_id="ExoArm-v0")
    ref = run_episode(plain, lambda o: np.zeros(7), 2)
    # the sensor-fed controller with a zero reading against the plain one over 10 substeps: the loop's budget
    assert_within(log.torque, ref.torque, loop_rtol(10 * len(ref.torque)))


def test_the_sensors_draws_leave_the_person_and_the_task_unchanged():
    a, _ = _torques("fast", NOISY, duration=0.02)
    b, _ = _torques("fast", {}, duration=0.02)
    assert a.info["human"] == b.info["human"] and a.info["task"] == b.info["task"]


def test_sensor_reading_rotation_bias_and_noise():
    R = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    w = np.array([1.0, 2.0, 3.0, 0.1, 0.2, 0.3])
    s = HandleWrenchSensor(bias=[0.5, 0, 0, 0, 0, -0.1])
    s.reset(np.random.default_rng(0))
    np.testing.assert_allclose(s.measure(w, R), [2.5, -1.0, 3.0, 0.2, -0.1, 0.2])
    noisy = HandleWrenchSensor(noise_force=0.5, noise_torque=0.02, bias_force_std=2.0)
    noisy.reset(np.random.default_rng(1))
    readings = np.array([noisy.measure(np.zeros(6), np.eye(3)) for _ in range(20000)])
    np.testing.assert_allclose(readings.std(axis=0), [0.5] * 3 + [0.02] * 3, rtol=0.03)
    np.testing.assert_allclose(readings.mean(axis=0), noisy.episode_bias, atol=0.02)
    assert np.all(noisy.episode_bias[3:] == 0) and np.all(noisy.episode_bias[:3] != 0)
    again = HandleWrenchSensor(noise_force=0.5, noise_torque=0.02, bias_force_std=2.0)
    again.reset(np.random.default_rng(1))
    np.testing.assert_array_equal(again.episode_bias, noisy.episode_bias)


@pytest.mark.parametrize("kwargs", [{"noise_force": -1.0}, {"bias": [1.0, 2.0]}, {"bias_torque_std": np.inf}])
def test_bad_sensor_options_raise(kwargs):
    with pytest.raises(ValueError, match="must be"):
        HandleWrenchSensor(**kwargs)


def test_noisy_sensor_needs_a_generator_and_bad_inputs_raise():
    with pytest.raises(ValueError, match="reset"):
        HandleWrenchSensor(noise_force=1.0).measure(np.zeros(6), np.eye(3))
    with pytest.raises(ValueError, match="shape"):
        HandleWrenchSensor().measure(np.zeros(3), np.eye(3))
    with pytest.raises(ValueError, match="VDC controllers"):
        make_handle_force_env("pd-gravity")
    with pytest.raises(ValueError, match="backend"):
        make_handle_force_env("vdc-nal", backend="numba")

"""The pose-tracking task: sized from the model's joints, drawing from the ArmSpec's comfort range, every
waypoint reachable (the handle pose of a drawn configuration) and in front of the shoulder."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from random_arms import random_arm_xml

from exo_gym.model import EXO_ARM_5DOF_XML, EXO_ARM_XML, ArmSpec, load_model
from exo_gym.task import COMFORT_RANGE_DEG, PoseTrackingTask, TaskConfig


def _task(model: mujoco.MjModel, spec: ArmSpec | None = None, **cfg) -> PoseTrackingTask:
    return PoseTrackingTask(model, model.site("handle").id, TaskConfig(**cfg), spec=spec)


@pytest.mark.parametrize("xml", [EXO_ARM_XML, EXO_ARM_5DOF_XML])
def test_bundled_arms_draw_reachable_waypoints_in_the_comfort_range(xml):
    model = load_model(xml)
    spec = ArmSpec.from_model(model)
    task = _task(model, spec)
    assert task.n == spec.n and task.comfort_range.shape == (spec.n, 2)
    np.testing.assert_array_equal(task.comfort_range, spec.comfort_range)
    np.testing.assert_array_equal(_task(model).comfort_range, spec.comfort_range)  # same range without the spec
    rng = np.random.default_rng(0)
    q0 = task.sample_qpos(rng)
    task.reset(rng, q0)
    traj, qs = task.trajectory, task.waypoint_qpos
    assert qs.shape[1] == spec.n and traj.duration >= task.episode_duration
    lo, hi = spec.comfort_range.T
    assert np.all((qs >= lo - 1e-12) & (qs <= hi + 1e-12))
    data = mujoco.MjData(model)
    for q, p in zip(qs, traj.positions, strict=True):
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        np.testing.assert_allclose(p, data.site_xpos[spec.site_id], atol=1e-12)
        assert p[0] - task.config.shoulder_pos[0] >= task.config.min_forward_x - 1e-12
    np.testing.assert_allclose(task.target(0.0).pos, task.handle_pose(q0)[0], atol=1e-12)


def test_the_seven_dof_comfort_range_is_unchanged():
    model = load_model(EXO_ARM_XML)
    np.testing.assert_array_equal(_task(model).comfort_range, np.radians(COMFORT_RANGE_DEG))
    np.testing.assert_array_equal(
        COMFORT_RANGE_DEG,
        [[10, 80], [5, 50], [-40, 30], [30, 110], [-50, 50], [-30, 30], [-10, 15]],
    )


@pytest.mark.parametrize("seed", range(4))
def test_random_arms_of_any_size(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 10))
    model = mujoco.MjModel.from_xml_string(random_arm_xml(rng, n))
    spec = ArmSpec.from_model(model)
    task = _task(model, spec, shoulder_pos=(-100.0, 0.0, 0.0), episode_duration=4.0)  # every pose is "in front"
    q0 = task.sample_qpos(rng)
    assert q0.shape == (n,)
    task.reset(rng, q0)
    lo, hi = spec.comfort_range.T
    assert np.all((task.waypoint_qpos >= lo - 1e-12) & (task.waypoint_qpos <= hi + 1e-12))
    steps = np.abs(np.diff(task.waypoint_qpos, axis=0))
    assert np.all(steps <= np.radians(task.config.max_joint_step_deg) + 1e-12)


def test_a_comfort_range_of_the_wrong_size_is_refused():
    model = load_model(EXO_ARM_XML)
    spec = ArmSpec.from_xml(EXO_ARM_5DOF_XML)
    with pytest.raises(ValueError, match=r"comfort range must be \(7, 2\)"):
        _task(model, spec)


def test_impossible_task_is_refused():
    model = load_model(EXO_ARM_5DOF_XML)
    with pytest.raises(ValueError, match="min_forward_x"):
        _task(model, min_forward_x=5.0).sample_qpos(np.random.default_rng(0))

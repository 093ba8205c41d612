"""ExoArm-v2 on the compiled loop (the drives and encoders of exo_gym.drives, compiled in
exo_gym.compiled.drive_kernels) equals its Python path over whole episodes: observation (the encoders' reading),
reward, the drives' applied torque, the command, estimates; with the nominal drives, with encoder noise (the same
draws from the env's np_random on both paths), with backlash, without delay; and when the env changes path in the
middle of an episode (the drives' state is one set of arrays both paths step)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from roundoff import assert_within, isclose_within, loop_rtol
from test_compiled_loop import _actions, _pair, _run_both

import exo_gym  # noqa: F401

CASES = {
    "residual/vdc-nal/nominal": ("ExoArmResidual-v2", {}, 1.0),
    "residual/pd-gravity/noise+delay3": (
        "ExoArmResidual-v2",
        {"controller": "pd-gravity", "hardware_options": {"encoder_noise_counts": 0.7, "delay_steps": 3}},
        1.0,
    ),
    "residual/vdc-nal-robust/backlash": (
        "ExoArmResidual-v2",
        {"controller": "vdc-nal-robust", "hardware_options": {"backlash_deg": 0.11, "delay_steps": 0}},
        1.0,
    ),
    "residual/computed-torque/ranges": (
        "ExoArmResidual-v2",
        {"controller": "computed-torque", "hardware_options": {"coulomb_nm": (1.0, 3.0), "bandwidth_hz": (5, 100)}},
        1.0,
    ),
    "exo/nominal": ("ExoArm-v2", {}, 0.2),
    "residual/vdc-nal-fc/nominal": ("ExoArmResidual-v2", {"controller": "vdc-nal-fc"}, 1.0),
    "residual/vdc-nal-fc/ranges": (
        "ExoArmResidual-v2",
        {"controller": "vdc-nal-fc", "hardware_options": {"coulomb_nm": (1.0, 3.0), "viscous_nms": (0.5, 1.5)}},
        1.0,
    ),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_v2_compiled_equals_python_path(name: str) -> None:
    env_id, kw, amp = CASES[name]
    ref, fast = _pair(env_id, episode_duration=1.0, **kw)
    last = _run_both(ref, fast, amp * _actions(7, 120, 4), seed=5)
    assert last["truncated"] and not last["terminated"], last
    assert "drive_torque" in last["info"]
    if kw.get("controller") == "vdc-nal-fc":
        assert_within(fast.controller.feed_forward, ref.controller.feed_forward, loop_rtol(last["nsub"]), err_msg=name)
    for a, b in (
        (fast.exo_hardware.drives.state, ref.exo_hardware.drives.state),
        (fast.exo_hardware.encoders.reading, ref.exo_hardware.encoders.reading),
    ):
        assert_within(a, b, loop_rtol(last["nsub"]), err_msg=name)


@pytest.mark.parametrize("controller", ["vdc-nal", "vdc-nal-fc"])
def test_v2_changes_path_mid_episode_without_losing_the_drives_state(controller: str) -> None:
    """Every third step on the Python path, the others compiled: the same episode as the Python path alone (the
    delayed commands, the torque loop, the filter's velocity, the noise's draws and the friction feed-forward carry
    across)."""
    kw = {"episode_duration": 1.0, "hardware_options": {"encoder_noise_counts": 0.5, "delay_steps": 2}}
    ref, fast = _pair("ExoArmResidual-v2", controller=controller, **kw)
    ref.reset(seed=9)
    fast.reset(seed=9)
    assert fast.compiled, fast.compiled_reason
    compiled_step = fast._stepper.step
    calls = {"n": 0, "python": 0}

    def every_third_on_python(*args, **kwargs):
        calls["n"] += 1
        if calls["n"] % 3 == 0:
            calls["python"] += 1
            return None
        return compiled_step(*args, **kwargs)

    fast._stepper.step = every_third_on_python
    for k, a in enumerate(_actions(7, 100, 8)):
        r, f = ref.step(a), fast.step(a)
        rtol = loop_rtol(ref.record.nsub)
        assert_within(f[0], r[0], rtol, err_msg=f"step {k}")
        assert isclose_within(f[1], r[1], rtol), f"step {k}"
        assert_within(f[4]["drive_torque"], r[4]["drive_torque"], rtol, err_msg=f"step {k}")
        if r[2] or r[3]:
            break
    assert calls["python"] >= 30
    if controller == "vdc-nal-fc":  # the feed-forward is the same array on both paths, and it acted
        assert_within(fast.controller.feed_forward, ref.controller.feed_forward, loop_rtol(ref.record.nsub))
        assert np.max(np.abs(ref.controller.feed_forward)) > 0.1


def test_v2_runs_compiled_by_default() -> None:
    env = gym.make("ExoArmResidual-v2").unwrapped
    env.reset(seed=0)
    env.step(np.zeros(7, dtype=np.float32))
    assert env.compiled, env.compiled_reason


def test_a_copy_of_a_v2_env_steps_on_its_own_drives_and_encoders() -> None:
    """copy.deepcopy mid-episode: the copy continues the episode as the original does, on either path, and after a
    reset of both with one seed they run alike (the encoders' reading and the drives' state are one array each in
    the copy too)."""
    import copy

    env = gym.make("ExoArmResidual-v2", episode_duration=1.0).unwrapped
    env.reset(seed=4)
    acts = _actions(7, 60, 2)
    for a in acts[:5]:
        env.step(a)
    twin = copy.deepcopy(env)
    assert np.shares_memory(twin.exo_hardware.encoders.q, twin.exo_hardware.encoders.reading)
    assert not np.shares_memory(twin.exo_hardware.encoders.reading, env.exo_hardware.encoders.reading)
    for k, a in enumerate(acts[5:25]):
        if k == 7:  # one step of the copy on the Python path
            twin._stepper, twin.compiled_reason = None, "a test's Python step"
        if k == 8:
            twin.compiled_reason = ""
        o, t = env.step(a), twin.step(a)
        assert_within(t[0], o[0], loop_rtol(env.record.nsub), err_msg=f"step {k}")
    env.reset(seed=11)
    twin.reset(seed=11)
    for k, a in enumerate(acts[25:45]):
        o, t = env.step(a), twin.step(a)
        assert_within(t[0], o[0], loop_rtol(env.record.nsub), err_msg=f"after the reset, step {k}")
        assert_within(t[4]["drive_torque"], o[4]["drive_torque"], loop_rtol(env.record.nsub))


def test_the_drives_saturate_at_the_env_s_torque_limits_on_both_paths() -> None:
    """A user who doubles env.torque_limits (and the action scale) gets the same drives on both paths."""
    ref, fast = _pair("ExoArm-v2", episode_duration=1.0)
    for env in (ref, fast):
        env.reset(seed=1)
        env.torque_limits = env.torque_limits * 2.0
        env._action_scale = env.torque_limits.copy()
    beyond = False
    for k in range(10):
        a = np.full(7, 0.6, dtype=np.float32)  # 1.2 × the built-in limits
        r, f = ref.step(a), fast.step(a)
        assert_within(f[4]["drive_torque"], r[4]["drive_torque"], loop_rtol(ref.record.nsub), err_msg=f"step {k}")
        beyond |= bool(np.any(np.abs(r[4]["drive_torque"]) > 1.1 * ref.torque_limits / 2.0))
        if r[2] or r[3]:
            break
    assert beyond  # the drives passed more than the limits they were built with


def test_a_stopped_step_draws_the_encoder_noise_the_python_path_draws() -> None:
    """With encoder noise the compiled path draws a step's noise before the step; a refused action or a step that
    fails part-way leaves the env's generator where the Python path leaves it (the next episode's unseeded reset
    and the rest of the episode equal)."""
    kw = {"episode_duration": 1.0, "hardware_options": {"encoder_noise_counts": 0.7}}
    ref, fast = _pair("ExoArmResidual-v2", **kw)
    for env in (ref, fast):
        env.reset(seed=2)
        env.step(np.zeros(7, np.float32))
        with pytest.raises(ValueError, match="non-finite"):
            env.step(np.full(7, np.nan, np.float32))
    r, f = ref.step(np.zeros(7, np.float32)), fast.step(np.zeros(7, np.float32))
    assert_within(f[0], r[0], loop_rtol(ref.record.nsub), err_msg="after a refused action")
    for env in (ref, fast):
        env.data.qvel[3] = np.nan  # the next step stops at its first substep's state check
    r, f = ref.step(np.zeros(7, np.float32)), fast.step(np.zeros(7, np.float32))
    assert r[2] and f[2] and r[4]["failure"] == f[4]["failure"]
    o_r, _ = ref.reset()
    o_f, _ = fast.reset()
    assert_within(o_f, o_r, loop_rtol(0), err_msg="the next episode's unseeded reset")

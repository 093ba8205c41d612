"""Running episodes: the env of a classical controller (ExoArmResidual-v0 with a zero residual) and the
episode runner that records an ``EpisodeLog`` for any act(obs) -> action."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

from controllers.errors import NUMERICAL_ERRORS
from exo_gym.experiments.metrics import EpisodeLog
from exo_gym.observation import OBS_LAYOUT, ObservationLayout
from exo_gym.reward import REWARD_TERMS


def run_episode(
    env: Any,
    act: Callable[[np.ndarray], np.ndarray],
    seed: int,
    *,
    min_eig: Callable[[], float] | None = None,
    max_steps: int | None = None,
) -> EpisodeLog:
    """Run one episode of ``env`` (Gymnasium API) from ``reset(seed=seed)`` with ``action = act(obs)``.

    ``min_eig()`` (optional) reports λ_min of the controller's L̂ after each step. Stops at termination,
    truncation or ``max_steps``.
    """
    obs, reset_info = env.reset(seed=int(seed))
    base = getattr(env, "unwrapped", env)
    L: ObservationLayout = getattr(base, "obs_layout", OBS_LAYOUT)
    keys = (
        "t",
        "dt",
        "pe",
        "oe",
        "exyz",
        "eo",
        "pd",
        "p",
        "tau",
        "w",
        "eig",
        "sat",
        "ims",
        "ipk",
        "htau",
        "en",
        "cap",
        "act",
        "rew",
    )
    rec: dict[str, list] = {k: [] for k in keys}
    couplings = tuple(getattr(getattr(base, "wearer", None), "measured_couplings", ()))
    unstable = False
    failure = ""
    n = 0
    while max_steps is None or n < max_steps:
        t0 = time.perf_counter()
        try:
            action = act(obs)
            obs, _, terminated, truncated, info = env.step(action)
        except NUMERICAL_ERRORS as e:  # a policy outside the env blew up (the env itself never raises for this)
            unstable = True
            failure = f"{type(e).__name__}: {e}"
            break
        rec["dt"].append(time.perf_counter() - t0)
        e_p = np.asarray(obs[L.pos_error], dtype=float)
        p_d = np.asarray(obs[L.target_pos], dtype=float)
        rec["t"].append(float(info.get("time", np.nan)))
        rec["pe"].append(float(info["pos_error"]))
        rec["oe"].append(float(info["ori_error"]))
        rec["exyz"].append(e_p)
        rec["eo"].append(np.asarray(obs[L.ori_error], dtype=float))
        rec["pd"].append(p_d)
        rec["p"].append(p_d - e_p)
        rec["tau"].append(np.asarray(info["torque"], dtype=float))
        rec["w"].append(np.asarray(info["human_wrench"], dtype=float))
        rec["eig"].append(float(min_eig()) if min_eig is not None else float("nan"))
        rec["sat"].append(int(info.get("saturated_substeps", 0)))
        rec["en"].append(float(info.get("energy", np.nan)))
        rec["cap"].append(float(info.get("human_at_cap", np.nan)))
        rec["rew"].append([float(info.get(term.info_key, np.nan)) for term in REWARD_TERMS])
        if couplings:  # the strapped wearer: every coupling's mean square over the step, its peak, the person's torque
            rec["ims"].append([np.asarray(info["interaction_rms"][c], dtype=float) ** 2 for c in couplings])
            rec["ipk"].append([float(info["interaction_peak"][c]) for c in couplings])
            rec["htau"].append(np.asarray(info["human_torque"], dtype=float))
        if "muscle_activation" in info:  # the muscled wearer
            rec["act"].append(np.asarray(info["muscle_activation"], dtype=float))
        n += 1
        if info.get("unstable", False) or terminated:
            unstable = bool(info.get("unstable", terminated))
            failure = str(info.get("failure", "") or "")
            break
        if truncated:
            break

    def arr(k: str, shape: tuple[int, ...]) -> np.ndarray:
        return np.asarray(rec[k], dtype=float).reshape((-1, *shape))

    return EpisodeLog(
        seed=int(seed),
        t=arr("t", ()),
        step_time=arr("dt", ()),
        pos_error=arr("pe", ()),
        ori_error=arr("oe", ()),
        pos_error_xyz=arr("exyz", (3,)),
        desired_pos=arr("pd", (3,)),
        actual_pos=arr("p", (3,)),
        torque=arr("tau", (L.n,)),
        human_wrench=arr("w", (6,)),
        min_eig_L=arr("eig", ()),
        saturated_substeps=arr("sat", ()),
        frame_skip=int(getattr(getattr(env, "unwrapped", env), "frame_skip", 1)),
        torque_limits=getattr(getattr(env, "unwrapped", env), "torque_limits", None),
        unstable=unstable,
        failure=failure,
        info=dict(reset_info),
        ori_error_vec=arr("eo", (3,)),
        couplings=couplings,
        interaction_ms=arr("ims", (len(couplings), 6)) if couplings else np.zeros((0, 0, 6)),
        interaction_peak=arr("ipk", (len(couplings),)) if couplings else np.zeros((0, 0)),
        human_torque=arr("htau", (7,)) if couplings else np.zeros((0, 7)),
        energy=arr("en", ()),
        human_at_cap=arr("cap", ()),
        muscle_activation=np.asarray(rec["act"], dtype=float) if rec["act"] else np.zeros((0, 0)),
        reward_terms=arr("rew", (len(REWARD_TERMS),)),
    )


ENV_IDS = ("ExoArm-v1", "ExoArm-v0", "ExoArm-v2")
"""The envs the experiments run a classical controller on (as ``ExoArmResidual-v*`` with a zero residual)."""


def env_kwargs_of(env_id: str) -> dict[str, Any]:
    """The ExoArmResidualEnv arguments of an env id: v0 the payload wearer, v1 the strapped one on the ideal exo, v2
    the strapped one on the exo as it is built (``hardware="exoarm-v2"``)."""
    if env_id in ("ExoArm-v2", "ExoArmResidual-v2"):
        return {"wearer": "strapped", "hardware": "exoarm-v2"}
    return {"wearer": wearer_of(env_id)}


def wearer_of(env_id: str) -> str:
    """The ``wearer`` of an env id: v1 and v2 (``ExoArm-v1``, ``ExoArmResidual-v2``, …) strapped, v0 the payload."""
    if env_id in ("ExoArm-v1", "ExoArmResidual-v1", "ExoArm-v2", "ExoArmResidual-v2"):
        return "strapped"
    if env_id in ("ExoArm-v0", "ExoArmResidual-v0"):
        return "payload"
    raise ValueError(f"env must be one of {ENV_IDS} (or their ExoArmResidual ids), got {env_id!r}")


def make_env(
    name: str,
    *,
    human: str = "intent",
    episode_duration: float = 10.0,
    human_options: dict[str, Any] | None = None,
    backend: str | None = None,
    controller_kwargs: dict[str, Any] | None = None,
    env_id: str = "ExoArm-v1",
    **env_kwargs: Any,
) -> tuple[Any, Any]:
    """(env, controller): ExoArmResidual-v0 with controller ``name`` as the 1 kHz low-level layer
    (``residual_scale=0.1``, ``frame_skip=10``); driven with a zero action it is the classical controller alone,
    which makes its rows comparable with residual agents evaluated on the same env. ``env_id``: ``ExoArm-v1`` (the
    strapped wearer) or ``ExoArm-v0`` (the payload wearer; the residual ids are accepted too). The projection law
    runs with ``allow_inconsistent_estimates`` (it does not keep L̂ ≻ 0, which is what its row shows)."""
    from exo_gym.envs.exo_arm_residual import ExoArmResidualEnv

    env_kwargs.setdefault("allow_inconsistent_estimates", name == "vdc-projection")
    for key, value in env_kwargs_of(env_id).items():
        if key != "wearer":
            env_kwargs.setdefault(key, value)
    env = ExoArmResidualEnv(
        wearer=wearer_of(env_id),
        controller=name,
        controller_backend=backend or "auto",
        controller_kwargs=controller_kwargs,
        human=human,
        human_options=human_options,
        episode_duration=episode_duration,
        **env_kwargs,
    )
    return env, env.controller

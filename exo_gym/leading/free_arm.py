"""The free arm: the same person, the same draws and intent, simulated without the exo (``ArmAlone``) at the env's
physics timestep with the person's own torque law (``exo_gym.leading.person.AdaptivePerson``, a fresh ŝ), cached
with the misalignment floor (``exo_gym.leading.floor``) by a digest of everything they depend on (``run_key``), so
the same (seed, options) is simulated once.

Arrays are indexed by substep: ``q[k]``, ``hand[k]`` the state before substep k (k = 0..N), ``torque[k]`` the
person's torque applied during substep k (k = 0..N−1)."""

from __future__ import annotations

import hashlib
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np

from exo_gym.leading.arm_alone import ArmAlone
from exo_gym.leading.person import AdaptivePerson
from exo_gym.strapped.compose import StrappedIndex

CACHE_SIZE = 64
_CACHE: OrderedDict[tuple[str, str], object] = OrderedDict()


@dataclass
class FreeArmRun:
    """The free arm's episode (see the module docstring)."""

    q: np.ndarray  # (N + 1, 7) rad
    qd: np.ndarray  # (N + 1, 7) rad/s
    hand: np.ndarray  # (N + 1, 3) m, world
    torque: np.ndarray  # (N, 7) N·m
    share: np.ndarray  # (N, 7) ŝ at each substep


def run_key(*arrays: object) -> str:
    """A digest of the arrays, numbers and digests (strings) a run depends on."""
    h = hashlib.sha1()
    for a in arrays:
        h.update(a.encode() if isinstance(a, str) else np.ascontiguousarray(np.asarray(a, dtype=float)).tobytes())
        h.update(b"|")
    return h.hexdigest()


def cached(kind: str, key: str, run: Callable[[], object]) -> object:
    """``run()`` once per (kind, key), the last ``CACHE_SIZE`` kept."""
    k = (kind, key)
    if k in _CACHE:
        _CACHE.move_to_end(k)
        return _CACHE[k]
    out = run()
    _CACHE[k] = out
    while len(_CACHE) > CACHE_SIZE:
        _CACHE.popitem(last=False)
    return out


def simulate_free_arm(arm: ArmAlone, person: AdaptivePerson, q0: np.ndarray, n_substeps: int) -> FreeArmRun:
    """The arm alone from rest at ``q0`` for ``n_substeps`` substeps under the person's torque."""
    m, d = arm.model, arm.data
    mujoco.mj_resetData(m, d)
    d.qpos[arm.qpos] = q0
    mujoco.mj_forward(m, d)
    q, qd = np.empty((n_substeps + 1, 7)), np.empty((n_substeps + 1, 7))
    hand, tau, share = np.empty((n_substeps + 1, 3)), np.empty((n_substeps, 7)), np.empty((n_substeps, 7))
    for k in range(n_substeps):
        q[k], qd[k], hand[k] = d.qpos[arm.qpos], d.qvel[arm.dof], d.site_xpos[arm.hand_site]
        share[k] = person.share
        tau[k] = person.torque(k, q[k], qd[k])
        d.ctrl[arm.actuators] = tau[k]
        mujoco.mj_step(m, d)
    mujoco.mj_kinematics(m, d)
    q[-1], qd[-1], hand[-1] = d.qpos[arm.qpos], d.qvel[arm.dof], d.site_xpos[arm.hand_site]
    return FreeArmRun(q=q, qd=qd, hand=hand, torque=tau, share=share)


def exo_path(index: StrappedIndex, q_person: np.ndarray, q_exo0: np.ndarray) -> np.ndarray:
    """The person's joint path (r, 7) as the exo's joint angles (r, n): each exo joint takes the person's joint of
    the same motion (``exo_joint_by_human``); an exo joint without one stays at ``q_exo0``."""
    out = np.repeat(np.asarray(q_exo0, dtype=float)[None, :], len(q_person), axis=0)
    for h, e in enumerate(index.exo_joint_by_human.tolist()):
        if e >= 0:
            out[:, e] = q_person[:, h]
    return out

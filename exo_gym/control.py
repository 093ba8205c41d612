"""Controllers of ``controllers/`` made usable on ExoArm: built from the env's MuJoCo model, run as the env's
low-level layer (``ControllerAdapter``) or as an SB3-style policy (``ControllerPolicy``).

Both read only the observation (see ``ObservationLayout``) plus the chain description, so the same objects
run on recorded data or on a real arm.

What the controllers know (the "nominal" model): the exoskeleton's own links and motor inertias exactly as
in the MJCF (a CAD model), and nothing of the wearer: the human_* payload bodies are left out. The human's
arm (2–6 kg drawn per episode) and intent force are what adaptation has to cope with.
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from typing import Any, Protocol

import mujoco
import numpy as np

from controllers.adaptation import FixedLaw, NaturalAdaptationLaw, ProjectionLaw
from controllers.baselines import ComputedTorqueController, PDGravityController
from controllers.chain import Chain
from controllers.clik import CLIK
from controllers.mujoco_reader import chain_from_mujoco, link_parameters, motor_inertias
from controllers.trajectory import CartesianTarget
from exo_gym.human import SEGMENT_BODIES
from exo_gym.model import HANDLE_SITE
from exo_gym.observation import OBS_LAYOUT

CONTROLLER_NAMES = ("vdc-nal", "vdc-projection", "vdc-fixed", "computed-torque", "pd-gravity")
"""The controllers the baseline evaluation compares, in table order."""

PAPER_GAINS: dict[str, float] = {"xi": 25.0, "K_B": 1.2, "k_a": 0.1, "gamma": 10.0, "gamma_a": 10.0}
"""The paper's exoskeleton gains (Sec. V): ξ = 25 I₆, K_Bi = 1.2, k_ai = 0.1, γ = γ_a = 10."""


class TaskSpaceController(Protocol):
    """What the adapters need of a controller of ``controllers/``."""

    n_gains: int
    n_bounds: int

    def reset(self) -> None: ...

    def compute(self, q: np.ndarray, qd: np.ndarray, target: CartesianTarget) -> np.ndarray: ...


def nominal_parameters(model: mujoco.MjModel) -> tuple[np.ndarray, np.ndarray]:
    """(φ (7, 10), motor inertias (7,)) the controllers start from: the exo without the wearer's arm."""
    m = copy.deepcopy(model)
    for name in SEGMENT_BODIES:
        b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name)
        if b >= 0:
            m.body_mass[b] = 0.0
            m.body_inertia[b] = 0.0
    return link_parameters(m), motor_inertias(m)


def make_controller(
    name: str,
    model: mujoco.MjModel,
    *,
    dt: float | None = None,
    backend: str = "fast",
    xi: float = PAPER_GAINS["xi"],
    K_B: float = PAPER_GAINS["K_B"],
    k_a: float = PAPER_GAINS["k_a"],
    gamma: float = PAPER_GAINS["gamma"],
    gamma_a: float = PAPER_GAINS["gamma_a"],
    projection_rho: float = 0.1,
    chain: Chain | None = None,
) -> TaskSpaceController:
    """Build one of ``CONTROLLER_NAMES`` for the arm in ``model`` with nominal parameters and the paper's gains.

    ``backend``: "fast" (numba kernel) or "reference" (readable numpy); both give the same torques to round-off
    (tests/test_fast_vdc.py, tests/test_controllers.py).
    """
    if name not in CONTROLLER_NAMES:
        raise ValueError(f"unknown controller {name!r}; choose one of {CONTROLLER_NAMES}")
    if backend not in ("fast", "reference"):
        raise ValueError(f"backend must be 'fast' or 'reference', got {backend!r}")
    chain = chain if chain is not None else chain_from_mujoco(model, HANDLE_SITE)
    phi0, m0 = nominal_parameters(model)
    dt = float(model.opt.timestep) if dt is None else float(dt)
    clik = CLIK(chain, xi=xi)
    if name == "pd-gravity":
        return PDGravityController(chain, phi0, m0, dt=dt, clik=clik, backend=backend)
    if name == "computed-torque":
        return ComputedTorqueController(chain, phi0, m0, dt=dt, clik=clik, backend=backend)
    law = {
        "vdc-nal": lambda: NaturalAdaptationLaw(gamma, gamma_a),
        "vdc-projection": lambda: ProjectionLaw(projection_rho),
        "vdc-fixed": FixedLaw,
    }[name]()
    if backend == "fast":
        from controllers.fast import FastVDCController as cls
    else:
        from controllers.vdc import VDCController as cls
    return cls(chain, phi0, m0, law, K_B=K_B, k_a=k_a, dt=dt, clik=clik, adapt_motors=name != "vdc-fixed")


def target_from_observation(obs: np.ndarray) -> CartesianTarget:
    """The desired motion held in one (39,) observation."""
    L = OBS_LAYOUT
    quat = obs[L.target_quat]
    return CartesianTarget(obs[L.target_pos], quat / np.linalg.norm(quat), obs[L.target_twist], obs[L.target_accel])


def min_eig_L(controller: Any) -> float:
    """Smallest eigenvalue of the controller's link pseudo-inertia estimates (constant for fixed parameters)."""
    last = getattr(controller, "last", None)
    eig = getattr(last, "min_eig_L", None) if last is not None else None  # computed on access by the fast backend
    if eig is not None:
        return float(np.min(eig))
    value = getattr(controller, "min_eig_L", None)
    return float(value) if value is not None and not callable(value) else float("nan")


def torque_from_observation(controller: TaskSpaceController, observation: np.ndarray) -> np.ndarray:
    """One control step of ``controller`` on a (39,) observation: joint torques in N·m."""
    obs = np.asarray(observation, dtype=np.float64)
    if obs.shape != (OBS_LAYOUT.size,):
        raise ValueError(f"observation must have shape ({OBS_LAYOUT.size},), got {obs.shape}")
    return controller.compute(obs[OBS_LAYOUT.qpos], obs[OBS_LAYOUT.qvel], target_from_observation(obs))


class ControllerAdapter:
    """A controller as the env's low-level layer (``LowLevelController``): torque(observation) in N·m."""

    def __init__(self, controller: TaskSpaceController) -> None:
        self.controller = controller

    def reset(self) -> None:
        self.controller.reset()

    def torque(self, observation: np.ndarray) -> np.ndarray:
        return torque_from_observation(self.controller, observation)


class ControllerPolicy:
    """A controller as an SB3-style policy for ExoArm-v0 (action = torque / torque limit, clipped to [-1, 1]).

    ``predict(observation, state=None, episode_start=None, deterministic=True) -> (actions, state)`` takes one
    (39,) observation or a batch (N, 39) (SB3's ``evaluate_policy`` passes a DummyVecEnv batch). One
    controller per env index, created by ``factory()``; its adaptation state persists between calls and is
    reset where ``episode_start`` is True. Actions are float32 (the action space's dtype) unless ``dtype``
    says otherwise (float64 keeps the torque exact to round-off). The controllers assume that their sample
    time ``dt`` elapses between calls: ``from_env`` sets it to the env's step (frame_skip × timestep); run them
    at the physics rate (``frame_skip=1``, the paper's 1 ms) — at frame_skip=10 the torque is held for 10 ms.
    """

    def __init__(
        self, factory: Callable[[], TaskSpaceController], torque_limits: np.ndarray, dtype: Any = np.float32
    ) -> None:
        self.factory = factory
        self.dtype = np.dtype(dtype)
        self.torque_limits = np.asarray(torque_limits, dtype=np.float64)
        if self.torque_limits.shape != (7,) or np.any(self.torque_limits <= 0):
            raise ValueError(f"torque_limits must be 7 positive numbers, got {torque_limits}")
        self.controllers: list[TaskSpaceController] = []

    @classmethod
    def from_env(cls, env: Any, name: str = "vdc-nal", dtype: Any = np.float32, **kwargs: Any) -> ControllerPolicy:
        """Policy for ``env`` (a Gymnasium ExoArm env, wrapped or not) driven by controller ``name``."""
        base = env.unwrapped
        kwargs.setdefault("dt", base.dt)  # one control step per env step: frame_skip × timestep
        return cls(lambda: make_controller(name, base.model, **kwargs), base.torque_limits, dtype)

    def reset(self) -> None:
        for c in self.controllers:
            c.reset()

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        obs = np.asarray(observation, dtype=np.float64)
        single = obs.ndim == 1
        batch = obs[None] if single else obs
        if batch.ndim != 2 or batch.shape[1] != OBS_LAYOUT.size:
            raise ValueError(f"observation must have shape (39,) or (N, 39), got {obs.shape}")
        while len(self.controllers) < batch.shape[0]:
            self.controllers.append(self.factory())
        starts = np.zeros(batch.shape[0], bool) if episode_start is None else np.asarray(episode_start, bool)
        starts = np.broadcast_to(starts, (batch.shape[0],))
        actions = np.empty((batch.shape[0], 7), dtype=self.dtype)
        for i, o in enumerate(batch):
            if starts[i]:
                self.controllers[i].reset()
            tau = torque_from_observation(self.controllers[i], o)
            actions[i] = np.clip(tau / self.torque_limits, -1.0, 1.0)
        return (actions[0] if single else actions), state

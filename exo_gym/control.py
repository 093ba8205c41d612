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
import inspect
from collections.abc import Callable, Mapping
from typing import Any, Protocol

import mujoco
import numpy as np

from controllers.adaptation import DEFAULT_BOX_RATIO, FixedLaw, ProjectionLaw
from controllers.chain import Chain
from controllers.clik import CLIK
from controllers.friction import FrictionCompensated, FrictionModel
from controllers.mujoco_reader import chain_from_mujoco, link_parameters, motor_inertias
from controllers.registry import (  # the one controller registry; re-exported here for the env's users
    BASELINE_GAINS,
    BASELINES,
    CONTROLLER_NAMES,
    FRICTION_COMPENSATED,
    LAWS,
    VDC_LAWS,
    check_backend,
    check_controller_name,
    is_adaptive,
    make_law,
    make_vdc,
    uncompensated,
    vdc_laws,
)
from controllers.trajectory import CartesianTarget
from exo_gym.model import HANDLE_SITE, ArmSpec, payload_bodies_of
from exo_gym.observation import ObservationLayout

__all__ = [
    "BASELINES",
    "BASELINE_GAINS",
    "CONTROLLER_NAMES",
    "FRICTION_COMPENSATED",
    "PAPER_GAINS",
    "VDC_LAWS",
    "ControllerAdapter",
    "ControllerPolicy",
    "check_controller_kwargs",
    "check_controller_name",
    "controller_gains",
    "is_adaptive",
    "make_controller",
    "target_from_observation",
    "torque_from_observation",
    "vdc_laws",
]


def controller_gains(name: str) -> tuple[str, ...]:
    """The gains ``make_controller`` takes for controller ``name`` (the keys ``controller_kwargs`` may have)."""
    name = uncompensated(check_controller_name(name))
    if name in BASELINES:
        return ("xi", *BASELINE_GAINS[name])
    law = LAWS[vdc_laws()[name]]
    params = inspect.signature(law.__init__).parameters
    own = [g for g in ("gamma", "gamma_a") if g in params]
    if "rho" in params:
        own.append("projection_rho" if issubclass(law, ProjectionLaw) else "rho")
    return ("xi", "K_B", "k_a", *own)


def check_controller_kwargs(name: str, kwargs: Any) -> dict[str, Any]:
    """``kwargs`` (gains of controller ``name``) as a dict, after checking that every key is one of its gains
    (``controller_gains``) and every value a finite real number (or an array of them); else a ValueError naming
    the gain and listing the controller's gains. The controllers check the ranges themselves."""
    if kwargs is None:
        return {}
    if not isinstance(kwargs, Mapping):
        raise ValueError(f"controller_kwargs must be a dict of gains of {name}, got {kwargs!r}")
    gains = controller_gains(name)
    if unknown := sorted(str(k) for k in kwargs if k not in gains):
        raise ValueError(f"controller_kwargs {unknown}: not gains of {name}; its gains are {gains}")
    for key, value in kwargs.items():
        try:
            arr = np.asarray(value)
        except Exception:  # noqa: BLE001  (a ragged list and the like)
            arr = np.asarray(None)
        if arr.dtype.kind not in "iuf" or arr.size == 0 or not np.all(np.isfinite(arr)):
            raise ValueError(
                f"controller_kwargs[{key!r}] (a gain of {name}) must be a finite real number, got {value!r}"
            )
    return dict(kwargs)


def law_gains(law_name: str, offered: dict[str, float]) -> dict[str, float]:
    """The gains of ``offered`` that the law's constructor takes (by name)."""
    params = inspect.signature(LAWS[law_name].__init__).parameters
    return {k: v for k, v in offered.items() if k in params}


PAPER_GAINS: dict[str, float] = {"xi": 25.0, "K_B": 1.2, "k_a": 0.1, "gamma": 10.0, "gamma_a": 10.0}
"""The paper's exoskeleton gains (Sec. V): ξ = 25 I₆, K_Bi = 1.2, k_ai = 0.1, γ = γ_a = 10."""


class TaskSpaceController(Protocol):
    """What the adapters need of a controller of ``controllers/``."""

    n_gains: int
    n_bounds: int

    @property
    def chain(self) -> Chain:
        """The kinematic chain the controller drives."""

    @property
    def phi_hat(self) -> np.ndarray:
        """The current inertial-parameter estimates φ̂ (n, 10)."""

    @property
    def motor_inertia_hat(self) -> np.ndarray:
        """The current motor-inertia estimates (n,)."""

    @property
    def min_eig_L(self) -> float:
        """λ_min over the links of the current pseudo-inertia estimates (> 0: physically consistent)."""

    def reset(self) -> None: ...

    def compute(
        self, q: np.ndarray, qd: np.ndarray, target: CartesianTarget, torque_offset: np.ndarray | None = None
    ) -> np.ndarray: ...

    def estimate_failure(self) -> str | None:
        """None while the estimates are valid, else what is broken (which estimate, which link, the value)."""


def nominal_parameters(model: mujoco.MjModel, spec: ArmSpec | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(φ (n, 10), motor inertias (n,)) the controllers start from: the exo without the wearer's arm (the payload
    bodies of ``spec``, or the default ``human_*`` bodies present in ``model``, are left out)."""
    bodies = spec.payload_bodies if spec is not None else payload_bodies_of(model)[0]
    m = copy.deepcopy(model)
    for b in bodies.values():
        m.body_mass[b] = 0.0
        m.body_inertia[b] = 0.0
    return link_parameters(m), motor_inertias(m)


def identified_friction(model: mujoco.MjModel, n: int) -> FrictionModel:
    """The friction model a control engineer identifies on an exo of ``model``: Coulomb = the first ``n`` joints'
    ``dof_frictionloss``, viscous = their ``dof_damping`` (N·m, N·m·s/rad)."""
    return FrictionModel(np.array(model.dof_frictionloss[:n]), np.array(model.dof_damping[:n]))


def make_controller(  # noqa: PLR0913  (the controller's keyword options: its gains, backend and limits)
    name: str,
    model: mujoco.MjModel,
    *,
    dt: float | None = None,
    backend: str = "auto",
    xi: float = PAPER_GAINS["xi"],
    K_B: float = PAPER_GAINS["K_B"],
    k_a: float = PAPER_GAINS["k_a"],
    gamma: float = PAPER_GAINS["gamma"],
    gamma_a: float = PAPER_GAINS["gamma_a"],
    projection_rho: float = 0.1,
    rho: float = DEFAULT_BOX_RATIO,
    chain: Chain | None = None,
    torque_limits: np.ndarray | None = None,
    spec: ArmSpec | None = None,
    friction: FrictionModel | None = None,
    **baseline_gains: float,
) -> TaskSpaceController:
    """Build one of ``CONTROLLER_NAMES`` for the arm in ``model`` with nominal parameters and the paper's gains.

    ``backend``: "auto" (the numba kernel where it implements the law, else numpy), "fast" or "reference"; both
    give the same torques to round-off (tests/test_fast_vdc.py, tests/test_controllers.py). ``rho``: the box
    ratio of "vdc-nal-robust". ``torque_limits`` (default: the model's actuator limits) is the clip the torque
    meets, which the robust law's saturation-aware adaptation needs. ``spec``: the arm's ``ArmSpec`` (default:
    read from ``model``), for the payload bodies the nominal model leaves out and the torque limits.
    ``baseline_gains``: the gains of a non-VDC controller, passed on to its class (``BASELINE_GAINS``:
    pd-gravity ``kp``, ``zeta``; computed-torque ``omega``, ``zeta``); any other name is a ValueError.
    ``friction``: the identified friction model a friction-compensated controller (``FRICTION_COMPENSATED``) feeds
    forward (default: ``identified_friction(model)``, the joints' ``frictionloss`` and ``damping`` in ``model``; the
    v2 envs pass their drives' nominal values); other controllers refuse it.
    """
    check_controller_name(name)
    if name in FRICTION_COMPENSATED:
        if baseline_gains:
            raise ValueError(f"{name} takes no gains {sorted(baseline_gains)}; its gains are {controller_gains(name)}")
        base = make_controller(
            FRICTION_COMPENSATED[name],
            model,
            dt=dt,
            backend=backend,
            xi=xi,
            K_B=K_B,
            k_a=k_a,
            gamma=gamma,
            gamma_a=gamma_a,
            projection_rho=projection_rho,
            rho=rho,
            chain=chain,
            torque_limits=torque_limits,
            spec=spec,
        )
        model_friction = friction if friction is not None else identified_friction(model, base.chain.n)
        return FrictionCompensated(base, model_friction)
    if friction is not None:
        raise ValueError(
            f"{name} takes no friction model; the friction-compensated controllers are {FRICTION_COMPENSATED}"
        )
    check_backend(backend)
    chain = chain if chain is not None else chain_from_mujoco(model, HANDLE_SITE)
    phi0, m0 = nominal_parameters(model, spec)
    dt = float(model.opt.timestep) if dt is None else float(dt)
    clik = CLIK(chain, xi=xi)
    if unknown := sorted(set(baseline_gains) - set(BASELINE_GAINS.get(name, ()))):
        raise ValueError(f"{name} takes no gains {unknown}; its gains are {controller_gains(name)}")
    if name in BASELINES:
        return BASELINES[name](
            chain,
            phi0,
            m0,
            dt=dt,
            clik=clik,
            backend="reference" if backend == "reference" else "fast",
            **baseline_gains,
        )
    law_name = vdc_laws()[name]
    is_projection = issubclass(LAWS[law_name], ProjectionLaw)  # its ρ is a gain, the robust law's a box ratio
    gains = law_gains(law_name, {"gamma": gamma, "gamma_a": gamma_a, "rho": projection_rho if is_projection else rho})
    if torque_limits is None:
        torque_limits = (spec or ArmSpec.from_model(model)).torque_limits
    return make_vdc(
        chain,
        phi0,
        m0,
        make_law(law_name, **gains),
        backend=backend,
        K_B=K_B,
        k_a=k_a,
        dt=dt,
        clik=clik,
        adapt_motors=LAWS[law_name] is not FixedLaw,
        torque_limits=torque_limits,
    )


def target_from_observation(obs: np.ndarray, layout: ObservationLayout | None = None) -> CartesianTarget:
    """The desired motion held in one observation (of the 7-DoF exo unless ``layout`` says otherwise)."""
    L = layout or ObservationLayout((obs.shape[-1] - 25) // 2)  # size 2n + 25
    quat = obs[L.target_quat]
    return CartesianTarget(obs[L.target_pos], quat / np.linalg.norm(quat), obs[L.target_twist], obs[L.target_accel])


def torque_from_observation(
    controller: TaskSpaceController, observation: np.ndarray, torque_offset: np.ndarray | None = None
) -> np.ndarray:
    """One control step of ``controller`` (of an n-joint chain) on one observation of the (2n + 25) layout:
    joint torques in N·m. ``torque_offset``: a torque added after the controller (the residual), which the
    controller counts in the clip."""
    obs = np.asarray(observation, dtype=np.float64)
    L = _layout(controller)
    if obs.shape != (L.size,):
        raise ValueError(f"observation must have shape ({L.size},) for a {L.n}-joint arm, got {obs.shape}")
    return controller.compute(obs[L.qpos], obs[L.qvel], target_from_observation(obs, L), torque_offset=torque_offset)


_LAYOUTS: dict[int, ObservationLayout] = {}


def _layout(controller: TaskSpaceController) -> ObservationLayout:
    n = controller.chain.n
    if n not in _LAYOUTS:
        _LAYOUTS[n] = ObservationLayout(n)
    return _LAYOUTS[n]


class ControllerAdapter:
    """A controller as the env's low-level layer (``LowLevelController``): torque(observation) in N·m."""

    def __init__(self, controller: TaskSpaceController, allow_inconsistent: bool = False) -> None:
        self.controller = controller
        self.allow_inconsistent = bool(allow_inconsistent)

    def reset(self) -> None:
        self.controller.reset()

    def torque(self, observation: np.ndarray, action_torque: np.ndarray | None = None) -> np.ndarray:
        return torque_from_observation(self.controller, observation, action_torque)

    def failure(self) -> str | None:
        """What is broken in the controller's estimates, or None (see ``LowLevelController.failure``). With
        ``allow_inconsistent`` (the projection law, which does not keep L̂ ≻ 0) only non-finite estimates count."""
        if not self.allow_inconsistent:
            return self.controller.estimate_failure()
        c = self.controller
        phi, im = np.asarray(c.phi_hat), np.asarray(c.motor_inertia_hat)
        if np.all(np.isfinite(phi)) and np.all(np.isfinite(im)) and np.all(im > 0.0):
            return None
        return c.estimate_failure() or "an estimate is not finite"

    @property
    def min_eig_L(self) -> float:
        return float(self.controller.min_eig_L)


class ControllerPolicy:
    """A controller as an SB3-style policy for ExoArm-v0 (action = torque / torque limit, clipped to [-1, 1]).

    ``predict(observation, state=None, episode_start=None, deterministic=True) -> (actions, state)`` takes one
    observation ((39,) for the 7-DoF exo, (2n + 25,) for n joints) or a batch (N, 2n + 25) (SB3's
    ``evaluate_policy`` passes a DummyVecEnv batch). One controller per env index, created by ``factory()``;
    its adaptation state persists between calls and is reset where ``episode_start`` is True. Actions are
    float32 (the action space's dtype) unless ``dtype`` says otherwise (float64 keeps the torque exact to
    round-off). The controllers assume that their sample time ``dt`` elapses between calls: ``from_env`` sets
    it to the env's step (frame_skip × timestep); run them at the physics rate (``frame_skip=1``, the paper's
    1 ms) — at frame_skip=10 the torque is held for 10 ms. ``from_env`` refuses an adaptive controller on an env
    whose step is longer than its physics step (the NAL steps κ = (dt/γ)·max|d| grow ≫ 0.1 at the paper's γ
    and the estimates run away), unless ``allow_coarse_adaptation=True``; ExoArmResidual-v0 runs the same
    controllers inside at the physics rate.
    """

    def __init__(
        self, factory: Callable[[], TaskSpaceController], torque_limits: np.ndarray, dtype: Any = np.float32
    ) -> None:
        self.factory = factory
        self.dtype = np.dtype(dtype)
        self.torque_limits = np.asarray(torque_limits, dtype=np.float64)
        if self.torque_limits.ndim != 1 or self.torque_limits.size < 1 or np.any(~(self.torque_limits > 0)):
            raise ValueError(f"torque_limits must be n positive numbers (one per joint), got {torque_limits}")
        self.layout = ObservationLayout(self.torque_limits.size)
        self.controllers: list[TaskSpaceController] = []

    @classmethod
    def from_env(
        cls,
        env: Any,
        name: str = "vdc-nal",
        dtype: Any = np.float32,
        allow_coarse_adaptation: bool = False,
        **kwargs: Any,
    ) -> ControllerPolicy:
        """Policy for ``env`` (a Gymnasium ExoArm env, wrapped or not) driven by controller ``name``."""
        check_controller_name(name)
        base = env.unwrapped
        kwargs.setdefault("dt", base.dt)  # one control step per env step: frame_skip × timestep
        physics_dt = float(base.model.opt.timestep)
        if is_adaptive(name) and kwargs["dt"] > 1.5 * physics_dt and not allow_coarse_adaptation:
            raise ValueError(
                f"{name} adapts once per env step, here every {kwargs['dt'] * 1e3:g} ms (frame_skip="
                f"{getattr(base, 'frame_skip', '?')}); at the paper's gains its adaptation steps are far too large "
                "and the estimates run away. Use gym.make('ExoArm-v0', frame_skip=1) "
                "(the paper's 1 kHz), or ExoArmResidual-v0 (the controller runs inside at every physics step), or "
                "a non-adaptive controller (vdc-fixed, pd-gravity, computed-torque); "
                "allow_coarse_adaptation=True overrides this check."
            )
        kwargs.setdefault("spec", getattr(base, "arm", None))
        make_controller(name, base.model, **kwargs)  # bad gains or backend raise here, not at the first predict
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
        size = self.layout.size
        if batch.ndim != 2 or batch.shape[1] != size:
            raise ValueError(f"observation must have shape ({size},) or (N, {size}), got {obs.shape}")
        while len(self.controllers) < batch.shape[0]:
            self.controllers.append(self.factory())
        starts = np.zeros(batch.shape[0], bool) if episode_start is None else np.asarray(episode_start, bool)
        starts = np.broadcast_to(starts, (batch.shape[0],))
        actions = np.empty((batch.shape[0], self.layout.n), dtype=self.dtype)
        for i, o in enumerate(batch):
            if starts[i]:
                self.controllers[i].reset()
            tau = torque_from_observation(self.controllers[i], o)
            actions[i] = np.clip(tau / self.torque_limits, -1.0, 1.0)
        return (actions[0] if single else actions), state

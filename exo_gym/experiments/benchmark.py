"""Timing benchmarks, all in ONE process on the bundled 7-DoF exoskeleton model (exo_gym/assets/exo_arm.xml).

    exo-gym benchmark                     # table (or python scripts/benchmark.py)
    exo-gym benchmark --json              # {"controller_step_us": ..., "mj_step_us": ..., ...}
    exo-gym benchmark --out results       # also writes results/benchmark.json (the README's Speed table)

Measured: ``mj_step`` of the model, one full controller step (kinematics, CLIK, forward/backward recursion, all
link and motor NAL updates) of the reference numpy ``VDCController`` and of the numba ``FastVDCController``
(after compilation / cache load, which is timed separately as ``numba_compile_s``), and the ratio
controller_step_us / mj_step_us. Each figure is the median over ``--repeats`` blocks of ``--steps`` calls
(time.perf_counter). The controller is timed on a recorded closed-loop sequence of states and targets, so
the timed loop contains only the controller call.

The envs (``bench_envs``): one ``step`` of ExoArmResidual-v0 (``residual_step_us``, VDC at each of its 10
substeps, the compiled substep loop unless ``--python-path``), of ExoArm-v0 (``exo_step_us``) and of Pusher-v5
(``pusher_step_us``), timed in interleaved blocks in this one process so that the ratios ``residual_over_pusher``
and ``exo_over_pusher`` see the same machine load; the same for ``reset`` (``reset_ms``, ``pusher_reset_ms``); and
SubprocVecEnv scaling. Training (``bench_training``): short SB3 PPO and SAC runs with default hyperparameters,
``torch.set_num_threads(1)``, on ExoArmResidual-v0 and on Pusher-v5 (``ppo_steps_per_s``,
``ppo_pusher_steps_per_s``, ``sac_steps_per_s``, ``sac_pusher_steps_per_s``).

Structure: one ``bench_*`` function per figure returning a dict; ``main(argv)`` collects them (``--only``).
Another package adds its own benchmarks as ``Extension``s (``exo-gym benchmark`` runs ``agents.train_benchmark``,
which adds ``algorithms``: training speed and time-to-improvement of every RL algorithm, under the JSON key
``training``), so that this module imports nothing of ``agents``. ``--no-training`` skips every benchmark that
trains an agent (``training`` and the slow extensions).
"""

from __future__ import annotations

import argparse
import inspect
import json
import statistics
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np

from controllers.registry import LAWS
from exo_gym.model import ASSETS_DIR

if TYPE_CHECKING:
    from pathlib import Path

    from controllers.trajectory import CartesianTarget

MODEL_PATH = ASSETS_DIR / "exo_arm.xml"
EE_SITE = "handle"


def _median_us(fn: Callable[[], None], steps: int, repeats: int) -> float:
    """Median over ``repeats`` of the mean time per call (µs) of ``steps`` calls of ``fn``."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(steps):
            fn()
        times.append((time.perf_counter() - t0) / steps * 1e6)
    return statistics.median(times)


def bench_mj_step(steps: int = 5000, repeats: int = 7) -> dict:
    """mj_step of the exo model (no control input), µs per step."""
    model = mujoco.MjModel.from_xml_path(str(MODEL_PATH))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    step = mujoco.mj_step

    def run() -> None:
        step(model, data)

    for _ in range(200):
        run()
    return {"mj_step_us": _median_us(run, steps, repeats), "timestep_s": float(model.opt.timestep)}


def _closed_loop_inputs(n_steps: int, seed: int = 0):
    """A reproducible closed-loop sequence (q, q̇, target) on the exo model: a quintic pose trajectory through
    random reachable waypoints, tracked by the reference VDC-NAL controller in MuJoCo."""
    from controllers.adaptation import NaturalAdaptationLaw
    from controllers.chain import forward_kinematics
    from controllers.mujoco_reader import chain_from_mujoco, link_parameters, motor_inertias
    from controllers.rotations import quat_from_mat
    from controllers.trajectory import PoseTrajectory
    from controllers.vdc import VDCController

    model = mujoco.MjModel.from_xml_path(str(MODEL_PATH))
    data = mujoco.MjData(model)
    chain = chain_from_mujoco(model, EE_SITE)
    phi, Im = link_parameters(model), motor_inertias(model)
    rng = np.random.default_rng(seed)
    assert chain.lower is not None and chain.upper is not None  # the exo's joints are limited
    mid, half = 0.5 * (chain.lower + chain.upper), 0.5 * (chain.upper - chain.lower)
    qs = [mid + 0.3 * half * rng.uniform(-1, 1, chain.n) for _ in range(3)]
    kins = [forward_kinematics(chain, q) for q in qs]
    traj = PoseTrajectory(
        np.array([k.p_ee for k in kins]), np.array([quat_from_mat(k.R_ee) for k in kins]), [1.0, 1.0], [0.1, 0.1]
    )
    ctrl = VDCController(chain, phi, Im, NaturalAdaptationLaw(100.0))
    data.qpos[:] = qs[0]
    mujoco.mj_forward(model, data)
    seq = []
    for k in range(n_steps):
        target = traj.sample(k * model.opt.timestep)
        q, qd = data.qpos.copy(), data.qvel.copy()
        seq.append((q, qd, target))
        data.ctrl[:] = ctrl.compute(q, qd, target)
        mujoco.mj_step(model, data)
    return chain, phi, Im, seq


def _time_controller(ctrl, seq, n_calls: int, repeats: int) -> float:
    """Median µs per ``compute`` of ``ctrl`` cycling through the first ``n_calls`` recorded inputs."""
    it: Iterator[tuple[np.ndarray, np.ndarray, CartesianTarget]] = iter(())

    def run() -> None:
        nonlocal it
        try:
            q, qd, target = next(it)
        except StopIteration:
            ctrl.reset()
            it = iter(seq[:n_calls])
            q, qd, target = next(it)
        ctrl.compute(q, qd, target)

    for _ in range(min(n_calls, 50)):
        run()
    return _median_us(run, n_calls, repeats)


BENCH_GAINS = {"gamma": 100.0, "rho": 1.0}
"""The gains of the fast/reference comparison: each law of the registry gets those its constructor requires (no
default; ``required_gains``): γ = 100 for the natural laws, ρ = 1 for the projection law, none for ``fixed``."""


def required_gains(law: str) -> dict[str, float]:
    """``BENCH_GAINS`` of the gains law ``law`` of ``LAWS`` cannot do without (a ValueError names one it lacks)."""
    params = list(inspect.signature(LAWS[law].__init__).parameters.values())[1:]  # after self
    needed = [p.name for p in params if p.default is inspect.Parameter.empty and p.kind is p.POSITIONAL_OR_KEYWORD]
    if missing := [g for g in needed if g not in BENCH_GAINS]:
        raise ValueError(f"the {law!r} law needs {missing}, which BENCH_GAINS does not give")
    return {g: BENCH_GAINS[g] for g in needed}


def bench_controller(steps: int = 1000, repeats: int = 7, reference_steps: int = 100, law: str = "nal") -> dict:
    """One controller step (µs) of the fast and the reference controller on the same closed-loop inputs, and the
    robust NAL's step (paper's γ, the exo's torque limits): typical (``robust_step_us``) and with the geodesic
    box active at every step (``robust_boundary_step_us``, a box ratio of 1.0001)."""
    from controllers import fast
    from controllers.registry import make_law, make_vdc

    t0 = time.perf_counter()
    fast.warm_up()
    compile_s = time.perf_counter() - t0
    chain, phi, Im, seq = _closed_loop_inputs(max(steps, reference_steps))
    result = {"law": law, "numba_compile_s": compile_s}
    for backend, n_calls, key in (
        ("fast", steps, "controller_step_us"),
        ("reference", reference_steps, "reference_step_us"),
    ):
        ctrl = make_vdc(chain, phi, Im, make_law(law, **required_gains(law)), backend=backend)
        result[key] = _time_controller(ctrl, seq, n_calls, repeats)
    limits = np.array([40.0, 40.0, 15.0, 20.0, 5.0, 5.0, 5.0])
    for rho, key in ((None, "robust_step_us"), (1.0001, "robust_boundary_step_us")):
        law_kw = {"gamma": 10.0} if rho is None else {"gamma": 10.0, "rho": rho}
        ctrl = make_vdc(chain, phi, Im, make_law("nal-robust", **law_kw), backend="fast", torque_limits=limits)
        result[key] = _time_controller(ctrl, seq, steps, repeats)
    return result


def bench_fast_kernel(steps: int = 2000, repeats: int = 7) -> dict:
    """The numba kernel alone (no Python wrapper) on one state, to separate kernel from call overhead."""
    from controllers import fast
    from controllers.adaptation import NaturalAdaptationLaw

    chain, phi, Im, seq = _closed_loop_inputs(10)
    ctrl = fast.FastVDCController(chain, phi, Im, NaturalAdaptationLaw(100.0))
    q, qd, t = seq[5]
    out = np.empty(fast.out_size(chain.n))
    args = (q, qd, t.pos, t.quat, t.twist, t.accel, ctrl._C, ctrl._G, ctrl._S, ctrl._Wk, ctrl._X, out)
    kernel = fast.task_step

    def run() -> None:
        kernel(*args)

    run()
    return {"fast_kernel_call_us": _median_us(run, steps, repeats)}


def _make_env(env_id: str, python_path: bool = False):
    import gymnasium as gym

    import exo_gym  # noqa: F401

    kwargs = {"compiled": False} if python_path and env_id.startswith("ExoArm") else {}
    return gym.make(env_id, **kwargs)


def _env_steps_us(env_ids: list[str], steps: int, repeats: int, python_path: bool = False) -> dict[str, float]:
    """Median µs per ``step`` (zero action; a reset whenever an episode ends, not timed) of each env, the envs timed
    in interleaved blocks of ``steps`` steps so that all see the same machine load."""
    return _steps_us({e: _make_env(e, python_path) for e in env_ids}, steps, repeats)


def _steps_us(envs: dict[str, Any], steps: int, repeats: int) -> dict[str, float]:
    """``_env_steps_us`` of envs already made (label → env)."""
    times: dict[str, list[float]] = {e: [] for e in envs}
    for env in envs.values():
        env.reset(seed=0)
    zeros = {e: np.zeros(env.action_space.shape, dtype=env.action_space.dtype) for e, env in envs.items()}
    for r in range(repeats + 1):
        for e, env in envs.items():
            zero, total, done = zeros[e], 0.0, 0
            while done < steps:
                t0 = time.perf_counter()
                for _ in range(steps - done):
                    done += 1
                    _, _, term, trunc, _ = env.step(zero)
                    if term or trunc:
                        break
                total += time.perf_counter() - t0
                if term or trunc:
                    env.reset()
            if r:  # the first block warms up
                times[e].append(total / steps * 1e6)
    for env in envs.values():
        env.close()
    return {e: statistics.median(t) for e, t in times.items()}


def _reset_ms(env_ids: list[str], resets: int, python_path: bool = False) -> dict[str, float]:
    """Median ms per ``reset(seed=k)`` of each env, interleaved."""
    envs = {e: _make_env(e, python_path) for e in env_ids}
    times: dict[str, list[float]] = {e: [] for e in env_ids}
    for k in range(resets + 1):
        for e, env in envs.items():
            t0 = time.perf_counter()
            env.reset(seed=k)
            if k:
                times[e].append((time.perf_counter() - t0) * 1e3)
    return {e: statistics.median(t) for e, t in times.items()}


def _vec_env_steps_per_s(env_id: str, n_envs: int, steps: int) -> float:
    """Total env steps/s of a SubprocVecEnv (n_envs > 1) or DummyVecEnv (1), zero actions."""
    import gymnasium as gym
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    import exo_gym  # noqa: F401

    fns = [lambda: gym.make(env_id) for _ in range(n_envs)]
    venv = DummyVecEnv(fns) if n_envs == 1 else SubprocVecEnv(fns, start_method="fork")
    venv.reset()
    shape = venv.action_space.shape
    assert shape is not None  # a Box
    zero = np.zeros((n_envs, *shape), dtype=venv.action_space.dtype)
    for _ in range(20):
        venv.step(zero)
    t0 = time.perf_counter()
    for _ in range(steps):
        venv.step(zero)
    rate = n_envs * steps / (time.perf_counter() - t0)
    venv.close()
    return rate


def bench_envs(steps: int = 300, repeats: int = 5, vec_steps: int = 500, python_path: bool = False) -> dict:
    """ExoArmResidual-v0 (its default controller at every one of its 10 substeps, default human) and ExoArm-v0 beside
    Pusher-v5, interleaved in this process; resets; and the envs under SubprocVecEnv on 2 processes vs a
    single-process DummyVecEnv."""
    ids = ["ExoArmResidual-v0", "ExoArm-v0", "ExoArmResidual-v1", "ExoArm-v1", "ExoArmResidual-v2", "Pusher-v5"]
    step_us = _env_steps_us(ids, steps, repeats, python_path)
    reset = _reset_ms(["ExoArmResidual-v0", "ExoArmResidual-v1", "Pusher-v5"], 3 * repeats, python_path)
    res = {
        "compiled": not python_path,
        "residual_step_us": step_us["ExoArmResidual-v0"],
        "exo_step_us": step_us["ExoArm-v0"],
        "pusher_step_us": step_us["Pusher-v5"],
        "reset_ms": reset["ExoArmResidual-v0"],
        "pusher_reset_ms": reset["Pusher-v5"],
    }
    res["residual_over_pusher"] = res["residual_step_us"] / res["pusher_step_us"]
    res["exo_over_pusher"] = res["exo_step_us"] / res["pusher_step_us"]
    # the strapped wearer (v1): the person's arm, its motor control and the three couplings in every substep
    res["residual_v1_step_us"], res["exo_v1_step_us"] = step_us["ExoArmResidual-v1"], step_us["ExoArm-v1"]
    res["residual_v1_over_pusher"] = res["residual_v1_step_us"] / res["pusher_step_us"]
    res["exo_v1_over_pusher"] = res["exo_v1_step_us"] / res["pusher_step_us"]
    res["reset_v1_ms"] = reset["ExoArmResidual-v1"]
    # the exo as it is built (v2): the drives and encoders in every substep
    res["residual_v2_step_us"] = step_us["ExoArmResidual-v2"]
    res["residual_v2_over_pusher"] = res["residual_v2_step_us"] / res["pusher_step_us"]
    # the names of the earlier benchmark
    res["residual_env_step_us"], res["exo_arm_env_step_us"] = res["residual_step_us"], res["exo_step_us"]
    res["pusher_v5_step_us"] = res["pusher_step_us"]
    for env_id, key in (("ExoArmResidual-v0", "residual"), ("Pusher-v5", "pusher")):
        one = _vec_env_steps_per_s(env_id, 1, vec_steps)
        two = _vec_env_steps_per_s(env_id, 2, vec_steps)
        res[f"{key}_dummy1_steps_per_s"] = one
        res[f"{key}_subproc2_steps_per_s"] = two
        res[f"{key}_subproc2_speedup"] = two / one
    return res


def _train_steps_per_s(algo: str, env_id: str, steps: int, python_path: bool = False) -> float:
    """Env steps/s of ``steps`` steps of SB3 ``algo`` (default hyperparameters, one env, one torch thread)."""
    import torch
    from stable_baselines3 import PPO, SAC

    torch.set_num_threads(1)
    env = _make_env(env_id, python_path)
    cls = {"ppo": PPO, "sac": SAC}[algo]
    kw = {"n_steps": 1024, "batch_size": 64} if algo == "ppo" else {"learning_starts": 100}
    model = cls("MlpPolicy", env, seed=0, device="cpu", verbose=0, **kw)
    model.learn(total_timesteps=min(steps, 256) if algo == "ppo" else 120)  # warm-up (and numba cache load)
    t0 = time.perf_counter()
    model.learn(total_timesteps=steps, reset_num_timesteps=False)
    rate = steps / (time.perf_counter() - t0)
    env.close()
    return rate


def bench_training(ppo_steps: int = 4096, sac_steps: int = 600, python_path: bool = False) -> dict:
    """PPO and SAC training steps/s on ExoArmResidual-v0 next to the same algorithm on Pusher-v5 (same process)."""
    res = {}
    for algo, steps in (("ppo", ppo_steps), ("sac", sac_steps)):
        res[f"{algo}_steps_per_s"] = _train_steps_per_s(algo, "ExoArmResidual-v0", steps, python_path)
        res[f"{algo}_pusher_steps_per_s"] = _train_steps_per_s(algo, "Pusher-v5", steps, python_path)
        res[f"{algo}_over_pusher"] = res[f"{algo}_steps_per_s"] / res[f"{algo}_pusher_steps_per_s"]
    return res


def bench_myoarm(steps: int = 40, repeats: int = 3) -> dict:
    """ExoArmResidual-v1 with the muscled wearer (MyoSuite's arm; Python path only) beside the torque-driven strapped
    wearer on the Python path and compiled, beside its physics floor (``myoarm_floor_us``: ``frame_skip`` = 10 bare
    ``mj_step`` of the composed muscled model, ``PhysicsFloor``; the median over the repeats of the mean per block)
    and beside Pusher-v5, all interleaved in this process (``_steps_us``): ``myoarm_over_floor`` (issue 31's target
    ≤ 3) and ``myoarm_over_pusher``. Empty (with a note) without myo-sim."""
    from exo_gym.myoarm.compose import myo_sim_problem

    if problem := myo_sim_problem():
        print(f"myoarm benchmark skipped: {problem}", file=sys.stderr)
        return {"myoarm_skipped": problem}
    import gymnasium as gym

    import exo_gym  # noqa: F401

    class PhysicsFloor:
        """The env's physics floor, timed like an env by ``_steps_us``: each ``step`` is ``frame_skip`` bare
        ``mj_step`` calls of the env's own model on a data of its own (no controller, no wearer), from the state the
        env was in at the floor's last ``reset`` (every ``episode`` steps it reports truncation and ``_steps_us``
        resets it outside the timed blocks: the floor follows the states the env steps through)."""

        def __init__(self, env: Any, episode: int = 10) -> None:
            self.env = env.unwrapped
            self.action_space = env.action_space
            self.episode = episode
            self.model = self.env.model
            self.data = mujoco.MjData(self.model)
            self.frame_skip = int(self.env.frame_skip)
            self.count = 0

        def reset(self, seed: int | None = None) -> None:
            src, d = self.env.data, self.data
            d.qpos[:], d.qvel[:], d.act[:], d.ctrl[:] = src.qpos, src.qvel, src.act, src.ctrl
            d.time = src.time
            mujoco.mj_forward(self.model, d)
            self.count = 0

        def step(self, action: np.ndarray) -> tuple[None, float, bool, bool, dict]:
            m, d, step = self.model, self.data, mujoco.mj_step
            for _ in range(self.frame_skip):
                step(m, d)
            self.count += 1
            return None, 0.0, False, self.count >= self.episode, {}

        def close(self) -> None:
            return None

    myoarm = gym.make("ExoArmResidual-v1", human_options={"wearer": "myoarm"})
    floor = PhysicsFloor(myoarm)
    envs = {
        "myoarm": myoarm,
        "myoarm_floor": floor,  # after the env: its first reset copies the env's reset state
        "strapped_python": gym.make("ExoArmResidual-v1", compiled=False),
        "strapped_compiled": gym.make("ExoArmResidual-v1"),
        "pusher": gym.make("Pusher-v5"),
    }
    us = _steps_us(envs, steps, repeats)
    return {
        "myoarm_step_us": us["myoarm"],
        "myoarm_floor_us": us["myoarm_floor"],
        "myoarm_mj_step_us": us["myoarm_floor"] / floor.frame_skip,
        "myoarm_over_floor": us["myoarm"] / us["myoarm_floor"],
        "myoarm_pusher_step_us": us["pusher"],
        "myoarm_over_pusher": us["myoarm"] / us["pusher"],
        "strapped_python_step_us": us["strapped_python"],
        "strapped_compiled_step_us": us["strapped_compiled"],
        "myoarm_over_strapped_python": us["myoarm"] / us["strapped_python"],
        "myoarm_over_strapped_compiled": us["myoarm"] / us["strapped_compiled"],
    }


BENCHMARKS: dict[str, Callable[..., dict]] = {
    "envs": bench_envs,
    "training": bench_training,
    "mj_step": bench_mj_step,
    "controller": bench_controller,
    "fast_kernel": bench_fast_kernel,
    "myoarm": bench_myoarm,
}


@dataclass(frozen=True)
class Extension:
    """A benchmark that another package adds to the command (``--only NAME``), without this module importing it."""

    name: str
    add_arguments: Callable[[argparse.ArgumentParser], None]  # its options
    run: Callable[[argparse.Namespace], dict]  # its figures, merged into the JSON
    describe: Callable[[dict], list[str]]  # the table's lines of the merged results
    slow: bool = True  # skipped by --no-training


def _load_average() -> float | None:
    """The machine's 1-minute load average at the end of the run (the figures are noisy when it exceeds the cores)."""
    try:
        import os

        return os.getloadavg()[0]
    except (OSError, AttributeError):
        return None


def _checked_out(args: argparse.Namespace, parser: argparse.ArgumentParser) -> Path | None:
    """The checks of the command line's counts and ``--merge``; the output directory of ``--out`` (None: none)."""
    from exo_gym.experiments.commandline import resolve_out

    if args.steps < 1 or args.repeats < 1:
        parser.error(f"--steps and --repeats must be >= 1, got {args.steps} and {args.repeats}")
    if args.merge and args.out is None:
        parser.error("--merge keeps the figures of DIR/benchmark.json: give --out DIR")
    if args.out is None:
        return None
    try:
        out = resolve_out(args.out, "benchmark")
    except ValueError as exc:
        parser.error(str(exc))
    if out.exists() and not out.is_dir():
        parser.error(f"--out {args.out} exists and is not a directory")
    return out


def _selected(args: argparse.Namespace, parser: argparse.ArgumentParser, extensions: Sequence[Extension]) -> list[str]:
    """The benchmarks to run: ``--only``'s or all, without those that train under ``--no-training``."""
    selected = args.only or [*BENCHMARKS, *(e.name for e in extensions)]
    if args.no_training:
        trains = {"training", *(e.name for e in extensions if e.slow)}
        if args.only and set(args.only) & trains:
            parser.error(f"--no-training contradicts --only {' '.join(sorted(set(args.only) & trains))}")
        selected = [name for name in selected if name not in trains]
    return selected


_RUNS: dict[str, Callable[[argparse.Namespace], dict]] = {
    "mj_step": lambda a: bench_mj_step(steps=5 * a.steps, repeats=a.repeats),
    "controller": lambda a: bench_controller(steps=a.steps, repeats=a.repeats, law=a.law),
    "fast_kernel": lambda a: bench_fast_kernel(steps=2 * a.steps, repeats=a.repeats),
    "envs": lambda a: bench_envs(
        steps=max(a.steps // 3, 50), repeats=max(a.repeats // 2, 3), python_path=a.python_path
    ),
    "training": lambda a: bench_training(python_path=a.python_path),
    "myoarm": lambda a: bench_myoarm(steps=max(a.steps // 25, 20), repeats=max(a.repeats // 2, 3)),
}
"""Benchmark name → its run with the command line's sizes, in the order they run (and the JSON's keys come)."""


def _run_selected(args: argparse.Namespace, selected: list[str], extensions: Sequence[Extension]) -> dict:
    """The figures of the ``selected`` benchmarks and extensions, the load average and the step-time ratios."""
    res: dict = {}
    for name, run in _RUNS.items():
        if name in selected:
            res.update(run(args))
    for extension in extensions:
        if extension.name in selected:
            res.update(extension.run(args))
    res["load_average_1min"] = _load_average()
    if "controller_step_us" in res and "mj_step_us" in res:
        res["controller_over_mj_step"] = res["controller_step_us"] / res["mj_step_us"]
        res["robust_over_mj_step"] = res["robust_step_us"] / res["mj_step_us"]
        res["robust_boundary_over_mj_step"] = res["robust_boundary_step_us"] / res["mj_step_us"]
        res["reference_over_fast"] = res["reference_step_us"] / res["controller_step_us"]
    return res


def _write_benchmark_json(args: argparse.Namespace, parser: argparse.ArgumentParser, out: Path, res: dict) -> dict:
    """Write ``out/benchmark.json`` (with ``--merge``: over the figures already there); the figures written."""
    out.mkdir(parents=True, exist_ok=True)
    path = out / "benchmark.json"
    if args.merge and path.exists():
        try:
            earlier = json.loads(path.read_text())
        except ValueError as exc:
            parser.error(f"--merge: {path} is not valid JSON ({exc}); move it away or run without --merge")
        res = {**earlier, **res}
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(res, indent=2) + "\n")
    tmp.replace(path)
    print(f"wrote {out / 'benchmark.json'}", file=sys.stderr if args.json else sys.stdout)
    return res


def from_args(args: argparse.Namespace, parser: argparse.ArgumentParser, extensions: Sequence[Extension] = ()) -> int:
    """``exo-gym benchmark`` on its parsed ``args`` (``parser``: for the usage errors; ``extensions``: the
    benchmarks of other packages, whose options ``add_arguments`` added)."""
    out = _checked_out(args, parser)
    selected = _selected(args, parser, extensions)
    res = _run_selected(args, selected, extensions)
    if out is not None:
        res = _write_benchmark_json(args, parser, out, res)
    if args.json:
        print(json.dumps(res, indent=2))
        return 0
    print(f"model: {MODEL_PATH.name}   (median of {args.repeats} repeats)")
    labels = {
        "mj_step_us": "mj_step [µs]",
        "controller_step_us": f"fast controller step, {res.get('law', '')} [µs]",
        "fast_kernel_call_us": "  of which numba kernel call [µs]",
        "reference_step_us": "reference numpy controller step [µs]",
        "numba_compile_s": "numba compile / cache load [s]",
        "controller_over_mj_step": "controller_step / mj_step",
        "robust_step_us": "robust NAL controller step, fast [µs]",
        "robust_over_mj_step": "robust NAL step / mj_step (target ≤ 2)",
        "robust_boundary_step_us": "robust NAL step, box active every step [µs]",
        "robust_boundary_over_mj_step": "  ÷ mj_step",
        "reference_over_fast": "reference / fast",
        "residual_step_us": "ExoArmResidual-v0 step (10 substeps) [µs]",
        "exo_step_us": "ExoArm-v0 step (10 substeps) [µs]",
        "pusher_step_us": "Pusher-v5 step [µs]",
        "residual_over_pusher": "ExoArmResidual-v0 / Pusher-v5 step time (target ≤ 3)",
        "exo_over_pusher": "ExoArm-v0 / Pusher-v5 step time (target ≤ 2)",
        "residual_v1_over_pusher": "ExoArmResidual-v1 / Pusher-v5 step time (the strapped wearer; target ≤ 4)",
        "exo_v1_over_pusher": "ExoArm-v1 / Pusher-v5 step time",
        "residual_v2_over_pusher": "ExoArmResidual-v2 / Pusher-v5 step time (the drives and encoders; target ≤ 5)",
        "reset_v1_ms": "ExoArmResidual-v1 reset [ms]",
        "reset_ms": "ExoArmResidual-v0 reset [ms]",
        "pusher_reset_ms": "Pusher-v5 reset [ms]",
        "ppo_steps_per_s": "PPO on ExoArmResidual-v0 [steps/s]",
        "ppo_pusher_steps_per_s": "PPO on Pusher-v5 [steps/s]",
        "ppo_over_pusher": "  ratio",
        "sac_steps_per_s": "SAC on ExoArmResidual-v0 [steps/s]",
        "sac_pusher_steps_per_s": "SAC on Pusher-v5 [steps/s]",
        "sac_over_pusher": "  ratio",
        "load_average_1min": "machine load average (1 min)",
        "residual_dummy1_steps_per_s": "ExoArmResidual-v0 DummyVecEnv(1) [steps/s]",
        "residual_subproc2_steps_per_s": "ExoArmResidual-v0 SubprocVecEnv(2) [steps/s]",
        "residual_subproc2_speedup": "  speed-up on 2 processes",
        "pusher_dummy1_steps_per_s": "Pusher-v5 DummyVecEnv(1) [steps/s]",
        "pusher_subproc2_steps_per_s": "Pusher-v5 SubprocVecEnv(2) [steps/s]",
        "pusher_subproc2_speedup": "  speed-up on 2 processes",
        "myoarm_step_us": "ExoArmResidual-v1 step, the muscled wearer [µs]",
        "myoarm_floor_us": "  its physics floor, 10 × mj_step [µs]",
        "myoarm_mj_step_us": "  mj_step of its composed model [µs]",
        "myoarm_over_floor": "  ÷ its physics floor (target ≤ 3)",
        "myoarm_pusher_step_us": "  Pusher-v5 step, in the same blocks [µs]",
        "myoarm_over_pusher": "  ÷ Pusher-v5 step",
        "strapped_python_step_us": "ExoArmResidual-v1 step, strapped wearer, Python path [µs]",
        "strapped_compiled_step_us": "ExoArmResidual-v1 step, strapped wearer, compiled [µs]",
        "myoarm_over_strapped_python": "  muscled ÷ strapped, Python path",
        "myoarm_over_strapped_compiled": "  muscled ÷ strapped, compiled",
    }
    width = max((len(label) for key, label in labels.items() if res.get(key) is not None), default=0)
    for key, label in labels.items():
        if res.get(key) is not None:
            print(f"  {label:<{width}s} {res[key]:10.3f}")
    for extension in extensions:
        if extension.name in selected:
            for line in extension.describe(res):
                print(line)
    return 0

"""Per-episode records and the metrics computed from them (position/orientation RMSE, torques, handle force,
λ_min(L̂), saturation; the wearer's: the RMS and peak interaction force (v1: every coupling's RMS force and moment
over the substeps and its peak, all couplings together; v0: the handle), the person's RMS joint torque (v1) and the
fraction of time at their cap, with the muscled wearer its summed and RMS muscle activation; the exo's mechanical
energy and the handle's jerk), and their summary over episodes."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from exo_gym.reward import REWARD_TERMS

AXES = ("x", "y", "z")


@dataclass
class EpisodeLog:
    """Per agent step records of one episode (arrays of length T, the number of agent steps taken)."""

    seed: int
    t: np.ndarray  # (T,) s, simulated time after the step
    step_time: np.ndarray  # (T,) s, wall time of act(obs) + env.step
    pos_error: np.ndarray  # (T,) m, ‖e_p‖
    ori_error: np.ndarray  # (T,) rad, rotation angle between desired and actual orientation
    pos_error_xyz: np.ndarray  # (T, 3) m, signed e_p = p_d − p (world)
    desired_pos: np.ndarray  # (T, 3) m
    actual_pos: np.ndarray  # (T, 3) m
    torque: np.ndarray  # (T, 7) N·m, total joint torque of the last substep
    human_wrench: np.ndarray  # (T, 6) [f; n], N and N·m (world)
    min_eig_L: np.ndarray  # (T,) λ_min over the links of L̂ (NaN when the controller has none)
    torque_limits: np.ndarray | None = None  # (7,) N·m, for the saturation metric
    unstable: bool = False
    failure: str = ""  # the exception that ended the episode, if a controller raised one
    info: dict[str, Any] = field(default_factory=dict)  # the reset info (human and task draws)
    ori_error_vec: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # (T, 3) e_o (eq. 38), world
    saturated_substeps: np.ndarray | None = None  # (T,) substeps of each step with a joint at its torque limit
    frame_skip: int = 1  # substeps per step
    couplings: tuple[str, ...] = ()  # the strapped wearer's couplings (v1; empty for the payload wearer)
    interaction_ms: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 6)))  # (T, nc, 6) mean squares
    interaction_peak: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))  # (T, nc) N, per step
    human_torque: np.ndarray = field(default_factory=lambda: np.zeros((0, 7)))  # (T, 7) the person's joint torques
    energy: np.ndarray = field(default_factory=lambda: np.zeros(0))  # (T,) J, Σ|τᵀq̇|dt over each step's substeps
    human_at_cap: np.ndarray = field(default_factory=lambda: np.zeros(0))  # (T,) 1: the person at their cap
    muscle_activation: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))  # (T, muscles), the myoarm wearer
    reward_terms: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))  # (T, terms) exo_gym.reward.REWARD_TERMS

    def metrics(self) -> dict[str, float]:
        """Scalar metrics of this episode."""
        f = np.linalg.norm(self.human_wrench[:, :3], axis=1) if len(self.t) else np.zeros(1)
        tau = self.torque if len(self.t) else np.zeros((1, 7))
        eig = self.min_eig_L[np.isfinite(self.min_eig_L)]
        out = {
            "pos_rmse_mm": 1e3 * rms(self.pos_error),
            "ori_rmse_deg": math.degrees(rms(self.ori_error)),
            "peak_torque": float(np.max(np.abs(tau))),
            "rms_torque": float(np.sqrt(np.mean(np.sum(tau**2, axis=1)))),
            "rms_human_force": rms(f),
            "peak_human_force": float(np.max(f)),
            "min_eig_L": float(np.min(eig)) if eig.size else float("nan"),
            "step_time_ms": 1e3 * float(np.mean(self.step_time)) if len(self.t) else float("nan"),
            "unstable": bool(self.unstable),
            "saturation": float("nan"),
        }
        if self.torque_limits is not None and len(self.t):
            sat = np.abs(tau) >= 0.999 * self.torque_limits
            for j in range(tau.shape[1]):  # fraction of steps whose last substep had joint j at its limit
                out[f"saturation_j{j + 1}"] = float(np.mean(sat[:, j]))
        if self.saturated_substeps is not None and len(self.t):  # fraction of substeps with any joint clipped
            out["saturation"] = float(np.sum(self.saturated_substeps)) / (len(self.t) * self.frame_skip)
        for k, a in enumerate(AXES):
            out[f"pos_rmse_{a}_mm"] = 1e3 * rms(self.pos_error_xyz[:, k])
            out[f"pos_mean_{a}_mm"] = 1e3 * float(np.mean(self.pos_error_xyz[:, k])) if len(self.t) else float("nan")
        out.update(self.wearer_metrics())
        if self.couplings and len(self.t):
            for c, name in enumerate(self.couplings):  # over every substep: the step's mean squares averaged
                ms = self.interaction_ms[:, c]
                out[f"rms_force_{name}"] = float(np.sqrt(np.mean(np.sum(ms[:, :3], axis=1))))
                out[f"rms_moment_{name}"] = float(np.sqrt(np.mean(np.sum(ms[:, 3:], axis=1))))
                out[f"peak_force_{name}"] = float(np.max(self.interaction_peak[:, c]))
            out["rms_human_torque"] = float(np.sqrt(np.mean(np.sum(self.human_torque**2, axis=1))))
            out["rms_interaction_force"] = float(np.sqrt(np.mean(np.sum(self.interaction_ms[:, :, :3], axis=(1, 2)))))
            out["peak_interaction_force"] = float(np.max(self.interaction_peak))
        else:  # the payload wearer: their one coupling is the handle
            out["rms_interaction_force"] = out["rms_human_force"]
            out["peak_interaction_force"] = out["peak_human_force"]
        out.update(effort_metrics(self.muscle_activation))
        out.update(self.return_metrics())
        return out

    def return_metrics(self) -> dict[str, float]:
        """The episode's return and each reward term's part of it (``return_<term>``, the sum over the steps of
        ``info["reward_<term>"]``, ``exo_gym.reward.REWARD_TERMS``' order) and its share of the return
        (``share_<term>``: a fraction of the total; every term is a penalty, so the shares are in [0, 1])."""
        r = self.reward_terms
        if r.ndim != 2 or r.shape[1] != len(REWARD_TERMS) or not len(r) or not np.all(np.isfinite(r)):
            return {}
        parts = r.sum(axis=0)
        total = float(parts.sum())
        out = {"return": total}
        for term, part in zip(REWARD_TERMS, parts, strict=True):
            out[f"return_{term.name}"] = float(part)
            out[f"share_{term.name}"] = float(part / total) if total != 0.0 else float("nan")
        return out

    def wearer_metrics(self) -> dict[str, float]:
        """What the exo costs and how smooth it moves: its mechanical energy ``energy_j`` = ∫|τᵀq̇| dt (J, over every
        substep) and mean power ``mech_power_w``, the handle's RMS jerk ``rms_jerk`` (m/s³, third differences of
        the handle position at the agent steps), and ``human_at_cap``, the fraction of steps in which the person
        acts at their cap (strength or force bound; NaN where the env does not report it)."""
        T = len(self.t)
        out = {"energy_j": float("nan"), "mech_power_w": float("nan"), "rms_jerk": float("nan")}
        out["human_at_cap"] = float(np.mean(self.human_at_cap)) if self.human_at_cap.size else float("nan")
        if self.energy.size and T:
            out["energy_j"] = float(np.sum(self.energy))
            duration = float(self.t[-1]) - (float(self.t[0]) - step_period(self.t))
            out["mech_power_w"] = out["energy_j"] / duration if duration > 0 else float("nan")
        if T >= 4:
            h = step_period(self.t)
            jerk = np.diff(self.actual_pos, n=3, axis=0) / h**3
            out["rms_jerk"] = float(np.sqrt(np.mean(np.sum(jerk**2, axis=1))))
        return out


def step_period(t: np.ndarray) -> float:
    """The agent step (s) of an episode's step times (their median spacing; the first step's time if only one)."""
    return float(np.median(np.diff(t))) if len(t) > 1 else float(t[0])


def effort_metrics(activation: np.ndarray) -> dict[str, float]:
    """The muscled wearer's effort from its activations (T, muscles) at the agent steps (none without muscles):
    ``summed_activation`` the mean over the steps of Σᵢ aᵢ (in "muscles fully on"), ``peak_summed_activation`` its
    largest step, ``rms_activation`` the RMS of every muscle's activation over the steps and the muscles."""
    a = np.asarray(activation, dtype=float)
    if a.ndim != 2 or not a.size:
        return {}
    summed = a.sum(axis=1)
    return {
        "summed_activation": float(np.mean(summed)),
        "peak_summed_activation": float(np.max(summed)),
        "rms_activation": float(np.sqrt(np.mean(a**2))),
    }


def rms(x: np.ndarray) -> float:
    x = np.asarray(x, dtype=float)
    return float(np.sqrt(np.mean(x**2))) if x.size else float("nan")


def summarize(logs: Sequence[EpisodeLog], controller: Any = None) -> dict[str, Any]:
    """Mean/std over episodes of the per-episode metrics, plus the controller's tuning-parameter count."""
    per = [lg.metrics() for lg in logs]
    out: dict[str, Any] = {}
    for key in ("pos_rmse_mm", "ori_rmse_deg"):
        v = np.array([m[key] for m in per])
        out[f"{key}_mean"] = float(np.mean(v))
        out[f"{key}_std"] = float(np.std(v))
    for a in AXES:
        out[f"pos_rmse_{a}_mm"] = float(np.mean([m[f"pos_rmse_{a}_mm"] for m in per]))
        out[f"pos_mean_{a}_mm"] = float(np.mean([m[f"pos_mean_{a}_mm"] for m in per]))  # signed e = p_d − p
    out["peak_torque"] = float(np.max([m["peak_torque"] for m in per]))
    out["rms_torque"] = float(np.sqrt(np.mean([m["rms_torque"] ** 2 for m in per])))
    out["rms_human_force"] = float(np.sqrt(np.mean([m["rms_human_force"] ** 2 for m in per])))
    out["peak_human_force"] = float(np.max([m["peak_human_force"] for m in per]))
    eig = np.array([m["min_eig_L"] for m in per])
    out["min_eig_L"] = float(np.min(eig)) if np.any(np.isfinite(eig)) else None
    out["step_time_ms"] = float(np.mean([m["step_time_ms"] for m in per]))
    out["saturation"] = float(np.mean([m["saturation"] for m in per]))
    out["rms_interaction_force"] = float(np.sqrt(np.mean([m["rms_interaction_force"] ** 2 for m in per])))
    out["peak_interaction_force"] = float(np.max([m["peak_interaction_force"] for m in per]))
    for key in ("energy_j", "mech_power_w", "rms_jerk", "human_at_cap"):
        v = np.array([m[key] for m in per], dtype=float)
        out[key] = float(np.mean(v)) if np.all(np.isfinite(v)) else None
    out["unstable"] = int(sum(m["unstable"] for m in per))
    out["failures"] = [lg.failure for lg in logs if lg.failure]
    out["episodes"] = len(per)
    out["seeds"] = [lg.seed for lg in logs]
    if controller is not None:
        out["n_gains"] = int(controller.n_gains)
        out["n_bounds"] = int(controller.n_bounds)
        out["n_tuning_params"] = int(controller.n_gains + controller.n_bounds)
    couplings = logs[0].couplings if logs else ()
    if couplings:
        out["interaction"] = {
            name: {
                "rms_force": float(np.sqrt(np.mean([m[f"rms_force_{name}"] ** 2 for m in per]))),
                "peak_force": float(np.max([m[f"peak_force_{name}"] for m in per])),
                "rms_moment": float(np.sqrt(np.mean([m[f"rms_moment_{name}"] ** 2 for m in per]))),
            }
            for name in couplings
        }
        out["rms_human_torque"] = float(np.sqrt(np.mean([m["rms_human_torque"] ** 2 for m in per])))
    if per and all("summed_activation" in m for m in per):  # the muscled wearer's effort
        out["summed_activation"] = float(np.mean([m["summed_activation"] for m in per]))
        out["summed_activation_std"] = float(np.std([m["summed_activation"] for m in per]))
        out["peak_summed_activation"] = float(np.max([m["peak_summed_activation"] for m in per]))
        out["rms_activation"] = float(np.sqrt(np.mean([m["rms_activation"] ** 2 for m in per])))
    if per and all("return" in m for m in per):  # the return and each reward term's share of it, over episodes
        total = float(np.sum([m["return"] for m in per]))
        out["return_mean"] = total / len(per)
        out["return_std"] = float(np.std([m["return"] for m in per]))
        out["reward_shares"] = {
            t.name: float(np.sum([m[f"return_{t.name}"] for m in per]) / total) if total else float("nan")
            for t in REWARD_TERMS
        }
    out["per_episode"] = per
    return out

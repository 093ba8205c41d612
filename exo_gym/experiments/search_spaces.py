"""The gain search spaces of the wearer's benchmark: every controller family with the same freedom per joint.

Each family tunes the CLIK gain ξ (shared: every family tracks the same CLIK reference) and **two gains per joint**:

- VDC (``vdc-nal``, ``vdc-nal-robust``, and ``vdc-nal-fc``, VDC-NAL with the identified friction's feed-forward,
  whose model is identified and not searched): the link's K_B scale sᵢ and its actuator damping k_aᵢ (eq. 47), with
  K_Bᵢ = diag(F sᵢ I₃, M sᵢ I₃): the force rows' level F and the moment rows' level M are shared (K_B multiplies a
  velocity error in m/s on its force rows and in rad/s on its moment rows, eq. 43, so one scalar for both rows makes
  one of them wrong), and the adaptation gain γ = γ_a (eq. 31/48);
- PD + gravity (``pd-gravity``): each joint's stiffness kpⱼ and damping ratio ζⱼ;
- computed torque (``computed-torque``): each joint's natural frequency ωⱼ and damping ratio ζⱼ.

VDC has three shared scalars more than the baselines (F, M and γ: its law has an adaptation gain, and its K_B acts
on six rows of unlike units); the per-joint freedom (2n) is the same. The ranges span two or more decades around the
paper's gains and the previous single-objective studies' winners; a study's report says which of its best trial's
parameters sit within ``AT_BOUND_FRACTION`` of a bound (a search that wants a wider range)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from exo_gym.control import PAPER_GAINS


@dataclass(frozen=True)
class Gain:
    """One searched gain: ``low``…``high`` (log-uniform if ``log``); ``per_joint``: one per joint, named ``name_j``
    (j = 1…n)."""

    name: str
    low: float
    high: float
    log: bool = True
    per_joint: bool = False
    default: float = 1.0

    def __post_init__(self) -> None:
        if not (0 < self.low < self.high if self.log else self.low < self.high):
            raise ValueError(f"gain {self.name}: need low < high (> 0 on a log scale), got {self.low}, {self.high}")
        if not self.low <= self.default <= self.high:
            raise ValueError(f"gain {self.name}: default {self.default} outside [{self.low}, {self.high}]")


_XI = Gain("xi", 5.0, 400.0, default=PAPER_GAINS["xi"])
_VDC = (
    _XI,
    Gain("K_B_force", 0.3, 3000.0, default=PAPER_GAINS["K_B"]),
    Gain("K_B_moment", 0.01, 300.0, default=PAPER_GAINS["K_B"]),
    Gain("K_B_scale", 0.05, 20.0, per_joint=True, default=1.0),
    Gain("k_a", 1e-3, 100.0, per_joint=True, default=PAPER_GAINS["k_a"]),
    Gain("gamma", 0.3, 3000.0, default=PAPER_GAINS["gamma"]),
)

FAMILY_SPACES: dict[str, tuple[Gain, ...]] = {
    "vdc-nal": _VDC,
    "vdc-nal-robust": _VDC,
    "vdc-nal-fc": _VDC,
    "pd-gravity": (
        _XI,
        Gain("kp", 3.0, 1e5, per_joint=True, default=300.0),
        Gain("zeta", 0.05, 4.0, log=False, per_joint=True, default=0.7),
    ),
    "computed-torque": (
        _XI,
        Gain("omega", 1.0, 300.0, per_joint=True, default=20.0),
        Gain("zeta", 0.05, 4.0, log=False, per_joint=True, default=1.0),
    ),
}
"""Family → its searched gains. The defaults are the baseline table's gains (the paper's for VDC)."""

FAMILIES = tuple(FAMILY_SPACES)

AT_BOUND_FRACTION = 0.02
"""A parameter within this fraction of its range (in log units on a log scale) of a bound counts as at the bound."""


def check_family(family: str) -> str:
    if family not in FAMILY_SPACES:
        raise ValueError(f"unknown controller family {family!r}; choose one of {FAMILIES}")
    return family


def parameters(family: str, n: int) -> dict[str, Gain]:
    """Every scalar parameter of ``family``'s space for an n-joint arm: name → its gain (``kp_1`` … ``kp_n``)."""
    out: dict[str, Gain] = {}
    for g in FAMILY_SPACES[check_family(family)]:
        for name in [f"{g.name}_{j + 1}" for j in range(n)] if g.per_joint else [g.name]:
            out[name] = g
    return out


def suggest(trial: Any, family: str, n: int) -> dict[str, float]:
    """The trial's parameters (Optuna's ``suggest_float`` for each of ``parameters(family, n)``)."""
    return {k: trial.suggest_float(k, g.low, g.high, log=g.log) for k, g in parameters(family, n).items()}


def default_params(family: str, n: int) -> dict[str, float]:
    """The baseline table's gains in the space's parameters (the first trial of every study)."""
    return {k: float(g.default) for k, g in parameters(family, n).items()}


def _joint_values(params: Mapping[str, float], name: str, n: int) -> np.ndarray:
    try:
        return np.array([float(params[f"{name}_{j + 1}"]) for j in range(n)])
    except KeyError as exc:
        raise ValueError(f"parameters lack {exc.args[0]!r}: need {name}_1 … {name}_{n}") from None


def controller_kwargs(family: str, params: Mapping[str, float], n: int) -> dict[str, Any]:
    """``make_controller`` keyword arguments of a parameter set (K_B as (n, 6, 6) diagonal matrices, per-joint gains
    as (n,) arrays; γ_a = γ for VDC)."""
    check_family(family)
    missing = sorted(set(parameters(family, n)) - set(params))
    if missing:
        raise ValueError(f"{family} parameters lack {missing}")
    if family.startswith("vdc"):
        s = _joint_values(params, "K_B_scale", n)
        rows = np.array([params["K_B_force"]] * 3 + [params["K_B_moment"]] * 3)
        K_B = np.array([np.diag(rows * si) for si in s])
        g = float(params["gamma"])
        return {
            "xi": float(params["xi"]),
            "K_B": K_B,
            "k_a": _joint_values(params, "k_a", n),
            "gamma": g,
            "gamma_a": g,
        }
    if family == "pd-gravity":
        return {
            "xi": float(params["xi"]),
            "kp": _joint_values(params, "kp", n),
            "zeta": _joint_values(params, "zeta", n),
        }
    return {
        "xi": float(params["xi"]),
        "omega": _joint_values(params, "omega", n),
        "zeta": _joint_values(params, "zeta", n),
    }


def at_bounds(family: str, params: Mapping[str, float], n: int) -> list[str]:
    """The parameters of ``params`` within ``AT_BOUND_FRACTION`` of their range of a bound."""
    out = []
    for k, g in parameters(family, n).items():
        if k not in params:
            continue
        f = (lambda x: math.log(x)) if g.log else (lambda x: x)
        lo, hi, v = f(g.low), f(g.high), f(float(params[k]))
        if min(v - lo, hi - v) <= AT_BOUND_FRACTION * (hi - lo):
            out.append(k)
    return out


def describe(family: str, n: int) -> dict[str, Any]:
    """The space as JSON: every gain's range, scale and whether it is per joint, and the parameter counts."""
    space = FAMILY_SPACES[check_family(family)]
    return {
        "gains": {g.name: {"low": g.low, "high": g.high, "log": g.log, "per_joint": g.per_joint} for g in space},
        "n_parameters": len(parameters(family, n)),
        "n_per_joint": sum(g.per_joint for g in space),
        "n_shared": sum(not g.per_joint for g in space),
    }

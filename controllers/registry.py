"""The one registry of the controllers: the adaptation laws, the VDC controllers built on them, the baselines
and the VDC backends.

``LAWS`` maps a law's name to its class (constructor keyword arguments are the law's gains); ``make_vdc``
builds a VDC controller on a backend: ``"fast"`` (the numba kernel of ``controllers.fast``), ``"reference"``
(the readable numpy ``controllers.vdc.VDCController``) or ``"auto"`` (the kernel where it implements the law,
the reference otherwise). A new law is one file with an ``AdaptationLaw`` subclass plus one line in ``LAWS``;
it runs on the reference backend (and on "auto") at once.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from controllers.adaptation import (
    AdaptationLaw,
    FixedLaw,
    NaturalAdaptationLaw,
    ProjectionLaw,
    RobustNaturalAdaptationLaw,
)
from controllers.baselines import ComputedTorqueController, PDGravityController
from controllers.chain import Chain

LAWS: dict[str, type[AdaptationLaw]] = {
    "nal": NaturalAdaptationLaw,
    "nal-robust": RobustNaturalAdaptationLaw,
    "projection": ProjectionLaw,
    "fixed": FixedLaw,
}
"""Adaptation law name → class."""

BACKENDS = ("auto", "fast", "reference")


def check_backend(backend: str) -> str:
    """``backend`` if it is one of ``BACKENDS``, else a ValueError listing them."""
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    return backend


def vdc_laws() -> dict[str, str]:
    """VDC controller name → adaptation law name: ``"vdc-<law>"`` for every law of ``LAWS``
    (read at each call, so a law registered there is a controller here at once)."""
    return {f"vdc-{law}": law for law in LAWS}


VDC_LAWS: dict[str, str] = vdc_laws()
"""The VDC controllers at import: vdc-nal, vdc-nal-robust, vdc-projection, vdc-fixed."""

BASELINES: dict[str, type] = {"computed-torque": ComputedTorqueController, "pd-gravity": PDGravityController}
"""Non-VDC controller name → class (nominal parameters, no adaptation)."""

BASELINE_GAINS: dict[str, tuple[str, ...]] = {"computed-torque": ("omega", "zeta"), "pd-gravity": ("kp", "zeta")}
"""The keyword gains ``make_controller`` passes on to each non-VDC controller's class."""

FRICTION_COMPENSATED: dict[str, str] = {"vdc-nal-fc": "vdc-nal"}
"""Friction-compensated controller name → the VDC controller under it: that controller plus the feed-forward of the
exo's identified friction model at its required velocity (``controllers.friction.FrictionCompensated``; the
classical answer to the drives' friction). Its gains are the VDC controller's."""

CONTROLLER_NAMES = (*VDC_LAWS, *FRICTION_COMPENSATED, *BASELINES)
"""Every controller ``make_controller`` builds, in the baseline table's order."""


def uncompensated(name: str) -> str:
    """The controller under a friction-compensated one (``FRICTION_COMPENSATED``); any other name itself."""
    return FRICTION_COMPENSATED.get(name, name)


def is_adaptive(name: str) -> bool:
    """Whether controller ``name``'s estimates adapt at its sample time (unsafe at a coarse control rate)."""
    law = vdc_laws().get(uncompensated(name))
    return law is not None and LAWS[law] is not FixedLaw


def check_controller_name(name: str) -> str:
    """``name`` if ``make_controller`` builds it, else a ValueError listing the controllers."""
    if name not in vdc_laws() and name not in BASELINES and name not in FRICTION_COMPENSATED:
        known = (*vdc_laws(), *FRICTION_COMPENSATED, *BASELINES)
        raise ValueError(f"unknown controller {name!r}; choose one of {known}")
    return name


def make_law(name: str, **gains: Any) -> AdaptationLaw:
    """The law ``name`` of ``LAWS`` with its gains (e.g. ``make_law("nal", gamma=10.0)``)."""
    if name not in LAWS:
        raise ValueError(f"unknown adaptation law {name!r}; choose one of {tuple(LAWS)}")
    try:
        return LAWS[name](**gains)
    except TypeError as exc:
        raise ValueError(f"invalid gains {sorted(gains)} for the {name!r} law: {exc}") from exc


def resolve_backend(backend: str, law: AdaptationLaw) -> str:
    """ "fast" or "reference" for ``backend`` in ``BACKENDS`` and ``law`` ("auto": fast where it is supported)."""
    if check_backend(backend) != "auto":
        return backend
    from controllers.fast import SUPPORTED_LAWS

    return "fast" if type(law) in SUPPORTED_LAWS else "reference"


def make_vdc(
    chain: Chain,
    phi0: np.ndarray,
    motor_inertia0: np.ndarray,
    law: AdaptationLaw,
    *,
    backend: str = "auto",
    **kwargs: Any,
) -> Any:
    """A VDC controller (``VDCController`` or its numba twin ``FastVDCController``; same interface)."""
    if resolve_backend(backend, law) == "fast":
        from controllers.fast import FastVDCController

        return FastVDCController(chain, phi0, motor_inertia0, law, **kwargs)
    from controllers.vdc import VDCController

    return VDCController(chain, phi0, motor_inertia0, law, **kwargs)

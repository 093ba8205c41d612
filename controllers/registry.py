"""One registry of the adaptation laws and of the VDC backends.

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
from controllers.chain import Chain

LAWS: dict[str, type[AdaptationLaw]] = {
    "nal": NaturalAdaptationLaw,
    "nal-robust": RobustNaturalAdaptationLaw,
    "projection": ProjectionLaw,
    "fixed": FixedLaw,
}
"""Adaptation law name → class."""

BACKENDS = ("auto", "fast", "reference")


def make_law(name: str, **gains: Any) -> AdaptationLaw:
    """The law ``name`` of ``LAWS`` with its gains (e.g. ``make_law("nal", gamma=10.0)``)."""
    if name not in LAWS:
        raise ValueError(f"unknown adaptation law {name!r}; choose one of {tuple(LAWS)}")
    try:
        return LAWS[name](**gains)
    except TypeError as exc:
        raise ValueError(f"invalid gains {sorted(gains)} for the {name!r} law: {exc}") from exc


def resolve_backend(backend: str, law: AdaptationLaw) -> str:
    """"fast" or "reference" for ``backend`` in ``BACKENDS`` and ``law`` ("auto": fast where it is supported)."""
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    if backend != "auto":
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

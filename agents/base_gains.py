"""The gains of the controller under a residual agent: ``--controller-kwargs JSON`` and/or ``--base-gains FILE``.

``FILE`` is a tuning report (JSON). A report with a top-level ``"wearable_point"`` gives its
``{"controller": <name>, "controller_kwargs": {<gain>: <value>, ...}, ...}``; an older report (no wearable point) its
``"target"`` and ``"best_params"`` (as ``exo_gym.experiments.tuning.controller_kwargs`` turns them into gains: γ_a = γ).
A gain's value is a number or a nested list of numbers (e.g. ``K_B`` per link, (n, 6, 6); ``k_a`` per joint, (n,)).
``--controller-kwargs``' keys replace the file's. The controller the file names is the base unless ``--base`` names
it too (then they must agree).

The resolved gains go into the run's ``env_kwargs["controller_kwargs"]`` (config.json), so a resume and
``agents.load_agent`` rebuild the same env, and the headline evaluates the base with them beside the agent. This
module imports no torch (the command line checks its arguments before it imports torch).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from controllers.registry import CONTROLLER_NAMES

FORMATS = (
    '{"wearable_point": {"controller": <name>, "controller_kwargs": {<gain>: <value>, ...}, ...}, ...}',
    '{"target": <name>, "best_params": {<gain>: <number>, ...}, ...} (an older tuning report)',
)
"""The tuning-report layouts ``--base-gains`` reads."""


@dataclass(frozen=True)
class BaseGains:
    """A base controller and its gains, with where they came from."""

    controller: str
    kwargs: dict[str, Any] = field(default_factory=dict)
    sources: tuple[str, ...] = ()

    def record(self) -> dict[str, Any]:
        """What a result file records of the base: controller, gains and their sources."""
        return {"controller": self.controller, "controller_kwargs": dict(self.kwargs), "sources": list(self.sources)}


def as_json(value: Any) -> Any:
    """``value`` as JSON would give it back (tuples and numpy arrays as lists), for comparing and saving."""
    return json.loads(json.dumps(value, default=lambda o: o.tolist() if hasattr(o, "tolist") else str(o)))


def parse_controller_kwargs(text: str) -> dict[str, Any]:
    """The gains of ``--controller-kwargs``: a JSON object; else a ValueError saying what was wrong."""
    try:
        data = json.loads(text)
    except ValueError as exc:
        raise ValueError(
            f"--controller-kwargs: not valid JSON ({exc}); give a JSON object of gains, e.g. "
            """'{"K_B": 5.0, "k_a": [0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1]}'"""
        ) from None
    if not isinstance(data, dict):
        raise ValueError(
            f"--controller-kwargs: must be a JSON object of gains (name: number or list), got {type(data).__name__} "
            f"{text.strip()[:80]!r}"
        )
    return data


def gains_of_report(report: Any, where: str) -> tuple[str, dict[str, Any]]:
    """(controller, gains) of a parsed tuning report (``FORMATS``); a ValueError naming ``where`` and what was wrong."""
    if not isinstance(report, Mapping):
        raise ValueError(
            f"{where}: a tuning report is a JSON object ({' or '.join(FORMATS)}), got {type(report).__name__}"
        )
    if "wearable_point" in report:
        point = report["wearable_point"]
        if not isinstance(point, Mapping):
            raise ValueError(f"{where}: wearable_point must be an object {FORMATS[0]}, got {point!r:.80}")
        missing = [k for k in ("controller", "controller_kwargs") if k not in point]
        if missing:
            raise ValueError(f"{where}: wearable_point has no {' and no '.join(missing)}; expected {FORMATS[0]}")
        name, gains = point["controller"], point["controller_kwargs"]
        what = "wearable_point.controller_kwargs"
    elif "best_params" in report and "target" in report:
        from exo_gym.experiments.tuning import controller_kwargs

        name, params = report["target"], report["best_params"]
        if not isinstance(params, Mapping):
            raise ValueError(f"{where}: best_params must be an object of gains, got {params!r:.80}")
        gains = controller_kwargs(name, params) if name in CONTROLLER_NAMES else params
        what = "best_params"
    else:
        raise ValueError(
            f"{where}: not a tuning report of a controller's gains: it has neither wearable_point nor target + "
            f"best_params (its keys: {sorted(map(str, report))}); expected {' or '.join(FORMATS)}"
        )
    if name not in CONTROLLER_NAMES:
        raise ValueError(f"{where}: the report's controller {name!r} is not one of {CONTROLLER_NAMES}")
    if not isinstance(gains, Mapping):
        raise ValueError(f"{where}: {what} must be an object of gains, got {type(gains).__name__}")
    return name, dict(gains)


def read_gains_file(path: str | Path) -> tuple[str, dict[str, Any]]:
    """(controller, gains) of the tuning report at ``path``; a ValueError naming the file and what was wrong."""
    where = f"--base-gains {path}"
    try:
        text = Path(path).read_text()
    except OSError as exc:
        raise ValueError(f"{where}: cannot be read ({exc.strerror or exc})") from None
    try:
        report = json.loads(text)
    except ValueError as exc:
        raise ValueError(f"{where}: not valid JSON ({exc}); expected a tuning report {' or '.join(FORMATS)}") from None
    return gains_of_report(report, where)


def resolve_base_gains(
    base: str | None, controller_kwargs: str | None, base_gains: str | None, default_base: str
) -> BaseGains | None:
    """The base controller and its gains from the command line's ``--base`` (None: not given), ``--controller-kwargs``
    (JSON text) and ``--base-gains`` (a tuning report's path). None when neither gains option is given (the base
    then runs at its default gains). Every value is checked (``exo_gym.control.check_controller_kwargs``: the
    controller's gains, finite real numbers); a ValueError says what was wrong and what is allowed."""
    if controller_kwargs is None and base_gains is None:
        return None
    from exo_gym.control import check_controller_kwargs

    kwargs: dict[str, Any] = {}
    sources: list[str] = []
    named = base
    if base_gains is not None:
        file_base, kwargs = read_gains_file(base_gains)
        sources.append(f"--base-gains {base_gains}")
        if base is not None and base != file_base:
            raise ValueError(
                f"--base-gains {base_gains} holds gains of {file_base}, but --base is {base}: give --base {file_base} "
                "(or leave --base out), or another report"
            )
        named = file_base
    if controller_kwargs is not None:
        kwargs = {**kwargs, **parse_controller_kwargs(controller_kwargs)}
        sources.append("--controller-kwargs")
    controller = named if named is not None else default_base
    if controller == "none":
        raise ValueError(
            "--controller-kwargs/--base-gains: --base none (RL from scratch) has no controller to take the gains"
        )
    try:
        check_controller_kwargs(controller, kwargs)
    except ValueError as exc:
        raise ValueError(f"{' + '.join(sources)}: {exc}") from None
    return BaseGains(controller, as_json(kwargs), tuple(sources))


def check_gains_build(env_id: str, gains: BaseGains, env_kwargs: Mapping[str, Any] | None = None) -> None:
    """Build the env ``env_id`` with the base and its gains once (shapes and ranges are the controller's to check,
    e.g. ``K_B`` per link (n, 6, 6)): a ValueError naming the gains' sources if it refuses them."""
    import gymnasium as gym

    import exo_gym  # noqa: F401  (registers the envs)

    kw = {**(env_kwargs or {}), "controller": gains.controller, "controller_kwargs": gains.kwargs}
    try:
        gym.make(env_id, **kw).close()
    except (ValueError, TypeError) as exc:
        shapes = "" if "K_B" not in str(exc) and "k_a" not in str(exc) else f" ({VDC_SHAPES})"
        raise ValueError(
            f"{' + '.join(gains.sources)}: {gains.controller} on {env_id} refuses the gains "
            f"{sorted(gains.kwargs)}: {exc}{shapes}"
        ) from None


VDC_SHAPES = (
    "VDC: K_B a number, a (6,) diagonal, a (6, 6) matrix or one per link (n, 6, 6); k_a a number or one per joint (n,)"
)
"""The shapes the VDC controllers take for their gains (``controllers.vdc.check_vdc_arguments``)."""

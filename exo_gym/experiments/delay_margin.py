"""The delay margin of a controller at its gains (issue 28; docs/design.md §11): the largest measurement-to-torque
delay (control periods of 1 ms) at which it still tracks without a limit cycle on the v2 exo, all its other
hardware at the nominal values: every episode stable and at most ``MAX_SATURATION`` of the substeps with a torque
at its limit (a limit cycle held by the clip shows as saturation long before anything diverges).

A gain that only an ideal machine could run has a margin below the nominal delay (``NOMINAL_DELAY``, one period:
``HardwareConfig.delay_steps``); the margin is searched upward from zero delay and stops at the first delay that
fails (a margin is the largest delay of an unbroken run of passing delays, so a later lucky pass does not count).
Whether the gains limit-cycle at the nominal delay itself is measured too (the nominal delay's row is run even when
the search stopped below it), so every margin says whether the point runs on the drives as built.

    exo-gym delay-margin --controller vdc-nal [--controller-kwargs JSON] [--max-delay 8]
    exo-gym delay-margin --points results/wearable_v2/points/*.json --fresh --out results/delay_margin_v2/results.json
"""

from __future__ import annotations

import argparse
import json
from typing import Any

from exo_gym.drives.hardware import HardwareConfig

MAX_SATURATION = 0.01
SEED = 60_000  # the margin's own episodes: neither the tuning (50 000…) nor the held-out (0…) ones
NOMINAL_DELAY = int(HardwareConfig().delay_steps)
"""The v2 exo's loop delay as built (control periods of 1 ms)."""

EPISODES = 2
DURATION_S = 5.0
MAX_DELAY = 8
"""The default budget of a margin: ``EPISODES`` episodes of ``DURATION_S`` per delay, delays 0…``MAX_DELAY``."""

POINT_EPISODES = 6
POINT_DURATION_S = 10.0
"""The budget of a tuned point's margin (``exo-gym wearable``, the v2 recipe's ``delay-margin --points``): six
episodes of the tuning episodes' 10 s per delay. Two of 5 s missed it: VDC-NAL-FC's seed-2 point passed them and then
held a torque at its limit in 14 of 30 held-out episodes (results/headline_v2's rows)."""

MARGIN_ENV = "ExoArm-v2"
"""The env a margin is measured on when the caller's env has no drives (the strapped wearer on the v2 exo)."""


def has_drives(env_id: str) -> bool:
    """Whether ``env_id`` runs on the exo as it is built (a ``hardware`` kind: its loop has a delay to vary)."""
    from exo_gym.experiments.rollout import env_kwargs_of

    return env_kwargs_of(env_id).get("hardware") is not None


def delay_run(
    controller: str,
    delay: int,
    seeds: list[int],
    controller_kwargs: dict[str, Any] | None = None,
    duration: float = DURATION_S,
    hardware_options: dict[str, Any] | None = None,
    env_id: str = MARGIN_ENV,
) -> dict[str, Any]:
    """The episodes of ``controller`` on ``env_id``'s residual twin (zero residual) on the v2 drives (the env's
    wearer; ``hardware="exoarm-v2"``, its other options nominal or ``hardware_options``) with the loop delayed
    ``delay`` periods: saturation, unstable episodes, position RMSE."""
    from exo_gym.experiments.evaluation import evaluate_controllers

    if list(seeds) != list(range(seeds[0], seeds[0] + len(seeds))):
        raise ValueError(f"seeds must be consecutive, got {seeds}")
    options = {**(hardware_options or {}), "delay_steps": int(delay)}
    s = evaluate_controllers(
        [controller],
        episodes=len(seeds),
        seed=seeds[0],
        episode_duration=duration,
        controller_kwargs=controller_kwargs,
        env_kwargs={"hardware": "exoarm-v2", "hardware_options": options},
        env_id=env_id,
        progress=False,
    )[controller]
    ok = s["unstable"] == 0 and s["saturation"] <= MAX_SATURATION
    return {
        "delay_steps": int(delay),
        "saturation": s["saturation"],
        "unstable": s["unstable"],
        "pos_rmse_mm": s["pos_rmse_mm_mean"],
        "tracks": bool(ok),
    }


def delay_margin(  # noqa: PLR0913  (the margin's budget and the env's options, each a keyword of the CLI)
    controller: str,
    controller_kwargs: dict[str, Any] | None = None,
    max_delay: int = MAX_DELAY,
    episodes: int = EPISODES,
    duration: float = DURATION_S,
    hardware_options: dict[str, Any] | None = None,
    env_id: str = MARGIN_ENV,
) -> dict[str, Any]:
    """The margin (−1: it fails even without delay), every tried delay's row and the row at the nominal delay
    (``at_nominal``; run on its own if the search stopped below it): ``limit_cycle_at_nominal`` when it fails
    there (saturation above ``MAX_SATURATION`` or an unstable episode)."""
    seeds = list(range(SEED, SEED + episodes))
    rows, margin = [], -1
    for d in range(max_delay + 1):
        row = delay_run(controller, d, seeds, controller_kwargs, duration, hardware_options, env_id)
        rows.append(row)
        if not row["tracks"]:
            break
        margin = d
    tried = {r["delay_steps"]: r for r in rows}
    nominal = tried.get(NOMINAL_DELAY) or delay_run(
        controller, NOMINAL_DELAY, seeds, controller_kwargs, duration, hardware_options, env_id
    )
    return {
        "controller": controller,
        "controller_kwargs": controller_kwargs or {},
        "env": env_id,
        "delay_margin_steps": margin,
        "delay_margin_ms": float(margin),  # one control period is 1 ms
        "nominal_delay_steps": NOMINAL_DELAY,
        "below_nominal": margin < NOMINAL_DELAY,
        "at_nominal": nominal,
        "limit_cycle_at_nominal": not nominal["tracks"],
        "max_delay": max_delay,
        "seeds": seeds,
        "duration_s": duration,
        "rows": rows,
    }


SHORT_FLAG = "(lc)"
"""The short cell's mark of a margin whose gains limit-cycle at the nominal delay (the console's tables)."""


def margin_text(m: dict[str, Any] | None, short: bool = False) -> str:
    """A margin as a table cell: its delay in ms ("≥ MAX" when every tried delay passed, "–" if None), and "(limit
    cycle at N ms)" (``short``: ``SHORT_FLAG``) when the gains fail at the nominal delay N."""
    if m is None:
        return "–"
    steps = m["delay_margin_steps"]
    text = f"≥ {steps}" if steps == m["max_delay"] else str(steps)
    if not m.get("limit_cycle_at_nominal", m.get("below_nominal", False)):
        return text
    return (
        f"{text} {SHORT_FLAG}" if short else f"{text} (limit cycle at {m.get('nominal_delay_steps', NOMINAL_DELAY)} ms)"
    )


def margins_of_points(  # noqa: PLR0913  # the points, the file and the margin's budget
    points: list[str],
    out: str,
    max_delay: int = MAX_DELAY,
    episodes: int = EPISODES,
    fresh: bool = False,
    duration: float = DURATION_S,
) -> dict[str, Any]:
    """The margin of every controller at its default (the paper's) gains and at every wearable point given
    (``exo-gym wearable``'s ``points/<family>.json``), saved to ``out`` as it goes; the rows already in ``out`` are
    kept (a stopped run resumes) unless ``fresh``."""
    from pathlib import Path

    from exo_gym.control import CONTROLLER_NAMES

    path = Path(out)
    path.parent.mkdir(parents=True, exist_ok=True)
    result: dict[str, Any] = json.loads(path.read_text()) if path.exists() and not fresh else {"rows": {}}
    result.update({"max_saturation": MAX_SATURATION, "hardware": "exoarm-v2 (nominal) with the delay varied"})
    todo = [(f"{name} (default gains)", name, None) for name in CONTROLLER_NAMES if name != "vdc-projection"]
    for f in points:
        wp = json.loads(Path(f).read_text())["wearable_point"]
        todo.append((f"{wp['controller']} (wearable point)", wp["controller"], wp["controller_kwargs"]))
    for label, name, kwargs in todo:
        if label in result["rows"]:
            continue
        m = delay_margin(name, kwargs, max_delay, episodes, duration)
        result["rows"][label] = m
        path.write_text(json.dumps(result, indent=2))
        print(f"{label}: delay margin {m['delay_margin_steps']} ms", flush=True)
    return result


def from_args(args: argparse.Namespace, p: argparse.ArgumentParser) -> int:
    """``exo-gym delay-margin`` on its parsed ``args`` (``p``: its parser, for the usage errors)."""
    from exo_gym.control import CONTROLLER_NAMES

    if args.controller not in CONTROLLER_NAMES:
        p.error(f"--controller must be one of {CONTROLLER_NAMES}, got {args.controller!r}")
    if not 0 <= args.max_delay <= 100 or args.episodes < 1 or not 0 < args.duration <= 1000:
        p.error("--max-delay in 0…100, --episodes >= 1, --duration in (0, 1000]")
    if args.points is not None:
        margins_of_points(args.points, args.out, args.max_delay, args.episodes, args.fresh, args.duration)
        return 0
    print(
        json.dumps(
            delay_margin(args.controller, args.controller_kwargs, args.max_delay, args.episodes, args.duration),
            indent=2,
        )
    )
    return 0

"""Output of the experiments: the rich console table and JSON files."""

from __future__ import annotations

import json
import math
import os
from typing import Any

import numpy as np

from exo_gym.experiments.metrics import AXES


def fmt(x: Any, spec: str = ".2f") -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "–"
    return format(x, spec)


def _pm(r: dict[str, Any], key: str) -> str:
    return f"{r[f'{key}_mean']:.2f} ± {r[f'{key}_std']:.2f}"


def _pct(x: Any) -> str:
    return "–" if x is None or x != x else f"{100 * x:.1f} %"


CONTROLLER_COLUMNS: tuple[tuple[str, Any], ...] = (
    ("position RMSE (mm)", lambda r: _pm(r, "pos_rmse_mm")),
    ("orientation RMSE (deg)", lambda r: _pm(r, "ori_rmse_deg")),
    ("x / y / z RMSE (mm)", lambda r: " / ".join(f"{r[f'pos_rmse_{a}_mm']:.1f}" for a in AXES)),
    ("peak τ (N·m)", lambda r: f"{r['peak_torque']:.1f}"),
    ("RMS τ (N·m)", lambda r: f"{r['rms_torque']:.2f}"),
    ("RMS handle force (N)", lambda r: f"{r['rms_human_force']:.1f}"),
    ("min λ(L̂)", lambda r: "–" if r.get("min_eig_L") is None else format(r["min_eig_L"], ".2e")),
    ("substeps at a torque limit", lambda r: _pct(r.get("saturation"))),
    ("tuning parameters", lambda r: str(r.get("n_tuning_params", "–"))),
    ("unstable", lambda r: f"{r['unstable']}/{r['episodes']}"),
)
"""The columns of a controller table after the row name, (header, cell of a summary): the console table and the
README's tables (``exo_gym.experiments.readme_tables``) are built from this one list."""

COUPLING_LABELS = {"upper_arm_cuff": "upper-arm cuff", "forearm_cuff": "forearm cuff", "handle": "handle"}


def controller_columns(results: dict[str, dict[str, Any]]) -> tuple[tuple[str, Any], ...]:
    """``CONTROLLER_COLUMNS``, and with the strapped wearer (summaries with ``interaction``) every coupling's RMS /
    peak force and the person's RMS joint torque."""
    names = next((tuple(r["interaction"]) for r in results.values() if "interaction" in r), ())
    extra: list[tuple[str, Any]] = []
    for c in names:
        label = COUPLING_LABELS.get(c, c)
        extra.append(
            (
                f"{label}: RMS / peak force (N)",
                lambda r, c=c: (
                    f"{r['interaction'][c]['rms_force']:.1f} / {r['interaction'][c]['peak_force']:.0f}"
                    if "interaction" in r
                    else "–"
                ),
            )
        )
    if names:
        extra.append(("person's RMS joint torque (N·m)", lambda r: _num(r.get("rms_human_torque"), ".2f")))
    if any("summed_activation" in r for r in results.values()):  # the muscled wearer
        extra.append(("summed muscle activation", lambda r: _num(r.get("summed_activation"), ".2f")))
    wearer = tuple(
        (header, lambda r, k=key, f=fmt: _num(r.get(k), f) if f else _pct(r.get(k)))
        for header, key, fmt in WEARER_COLUMNS
        if all(r.get(key) is not None for r in results.values()) and (names or key != "rms_interaction_force")
    )  # the payload wearer's one coupling is the handle: its column is there already
    wearer += margin_column(results)
    if not names:
        return CONTROLLER_COLUMNS[:6] + wearer + CONTROLLER_COLUMNS[6:]
    base = tuple(col for col in CONTROLLER_COLUMNS if col[0] != "RMS handle force (N)")
    return base[:5] + tuple(extra) + wearer + base[5:]


WEARER_COLUMNS: tuple[tuple[str, str, str], ...] = (
    ("all couplings: RMS force (N)", "rms_interaction_force", ".1f"),
    ("person at their cap", "human_at_cap", ""),
    ("exo's mean power (W)", "mech_power_w", ".2f"),
    ("handle RMS jerk (m/s³)", "rms_jerk", ".1f"),
)
"""(header, summary key, format; "" = a percentage) of the wearer's columns a table shows when every row has them
(results saved before these metrics existed do not)."""

MARGIN_HEADER = "delay margin (ms)"
"""The column of the controllers' delay margins (``exo-gym evaluate`` on an env with drives): the largest loop delay
with saturation ≤ 1 % and no unstable episode (``delay_margin.margin_text``; "–": a row without one, an agent)."""

MARGIN_NOTE = "delay margin: the largest loop delay without a limit cycle; (lc): a limit cycle at the nominal delay"


def margin_column(results: dict[str, dict[str, Any]], short: bool = False) -> tuple[tuple[str, Any], ...]:
    """The delay-margin column when a row has a margin (``delay_margin`` of ``exo-gym evaluate``), else none."""
    if not any("delay_margin" in r for r in results.values()):
        return ()
    from exo_gym.experiments.delay_margin import margin_text

    return ((MARGIN_HEADER, lambda r: margin_text(r.get("delay_margin"), short)),)


def _num(x: Any, spec: str) -> str:
    return "–" if x is None or (isinstance(x, float) and not math.isfinite(x)) else format(x, spec)


STEP_TIME_HEADER = "ms/step"
"""The console's extra column: wall time per agent step, after the untimed warm-up steps (no compilation)."""

STEP_TIME_NOTE = "ms/step: wall time per agent step, measured after untimed warm-up steps (without numba's compilation)"


CONSOLE_WIDTH = 120
"""The console table's width without ``wide``: the columns of ``CONSOLE_COLUMNS`` (results.json holds them all)."""

CONSOLE_COLUMNS: tuple[tuple[str, Any], ...] = (
    ("pos. RMSE (mm)", lambda r: _pm(r, "pos_rmse_mm")),
    ("ori. RMSE (deg)", lambda r: _pm(r, "ori_rmse_deg")),
    ("RMS τ (N·m)", lambda r: f"{r['rms_torque']:.2f}"),
    ("RMS force (N)", lambda r: _num(r.get("rms_interaction_force", r.get("rms_human_force")), ".1f")),
    ("at cap", lambda r: _pct(r.get("human_at_cap"))),  # the person at their torque (or force) cap
    ("unstable", lambda r: f"{r['unstable']}/{r['episodes']}"),
)
"""The console's columns by default (fit ``CONSOLE_WIDTH``): tracking, effort, the force on the wearer (every
coupling's RMS force; the handle's on the payload wearer), the person at their torque cap, and stability."""


def print_table(
    results: dict[str, dict[str, Any]], title: str = "Pose tracking (mean ± std over episodes)", wide: bool = False
) -> None:
    """A rich table of the summaries returned by ``evaluate_controllers`` and the wall time per step without the
    compilation (``STEP_TIME_HEADER``): ``CONSOLE_COLUMNS`` (and the delay margin when the rows have one,
    ``margin_column``) within ``CONSOLE_WIDTH`` columns, or with ``wide`` the README's columns and every wearer's
    (``controller_columns``) however wide."""
    from rich.console import Console
    from rich.table import Table

    columns = controller_columns(results) if wide else CONSOLE_COLUMNS + margin_column(results, short=True)
    rows = [[name, *(cell(r) for _, cell in columns), fmt(r.get("step_time_ms"), ".1f")] for name, r in results.items()]
    caption = STEP_TIME_NOTE if wide else "ms/step: after warm-up; --wide: every column"
    if any("delay_margin" in r for r in results.values()):
        caption += "\n" + MARGIN_NOTE
    table = Table(title=title, caption=caption)
    headers = ["controller", *(h for h, _ in columns), STEP_TIME_HEADER]
    for k, header in enumerate(headers):  # the cells never wrap, the headers may (with a margin: every one does)
        width = max((len(row[k]) for row in rows), default=1)
        narrow = max(width, *map(len, header.split())) if MARGIN_HEADER in headers and not wide else None
        table.add_column(header, justify="left" if k == 0 else "right", min_width=width, max_width=narrow)
    for row in rows:
        table.add_row(*row)
    if wide:
        width = sum(max(len(h), *(len(r[k]) for r in rows)) + 3 for k, h in enumerate(headers)) + 1
        Console(width=max(width, 80)).print(table)  # every column in full, however wide (no clipped ms/step)
    else:
        Console(width=CONSOLE_WIDTH).print(table)


def write_json(path: str, data: Any) -> None:
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    with open(path, "w") as f:
        json.dump(data, f, indent=2, default=json_default)


def json_default(o: Any) -> Any:
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.generic):
        return o.item()
    raise TypeError(f"not JSON serialisable: {type(o)}")

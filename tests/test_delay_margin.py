"""The delay margin on the v2 exo (issue 28): VDC-NAL at its wearable point of v1 (tuned on the ideal exo) tracks
to a fraction of a millimetre without delay and limit-cycles at the first sample of delay, the torque held at its
limits by the clip: an ideal-machine result, which the margin reports as such."""

from __future__ import annotations

import json
from pathlib import Path

from exo_gym.experiments.delay_margin import MAX_SATURATION, delay_margin, delay_run

ROOT = Path(__file__).resolve().parents[1]


def _point() -> dict:
    return json.loads((ROOT / "results" / "wearable" / "points" / "vdc-nal.json").read_text())["wearable_point"]


def test_the_v1_wearable_point_limit_cycles_at_one_sample_of_delay() -> None:
    gains = _point()["controller_kwargs"]
    free = delay_run("vdc-nal", 0, [60_000], gains, duration=1.0)
    late = delay_run("vdc-nal", 1, [60_000], gains, duration=1.0)
    assert free["tracks"] and free["pos_rmse_mm"] < 1.0, free  # measured 0.19 mm
    assert not late["tracks"] and late["saturation"] > 30 * MAX_SATURATION, late  # measured 76 % of substeps
    m = delay_margin("vdc-nal", gains, max_delay=2, episodes=1, duration=1.0)
    assert m["delay_margin_steps"] == 0 and m["below_nominal"]
    assert [r["delay_steps"] for r in m["rows"]] == [0, 1]  # the search stops at the first delay that fails

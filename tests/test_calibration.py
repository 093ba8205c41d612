"""The v2 calibration's rules (exo_gym.experiments.calibration): the distance to the paper's figures, the best
point only among those without a limit cycle, resuming a killed grid; and the committed calibration's figures."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from exo_gym.experiments import calibration as cal

ROOT = Path(__file__).resolve().parents[1]


def _fake(seeds, hardware, options=None):
    c = 0.0 if options is None else options["coulomb_nm"]
    w = 0.0 if options is None else options["wrist_factor"]
    per = {"pos_rmse_mm": [5.0 + 3 * c] * len(seeds), "ori_rmse_deg": [0.5 + 4 * w] * len(seeds), "saturation": []}
    return {
        "pos_rmse_mm_mean": per["pos_rmse_mm"][0],
        "pos_rmse_mm_std": 0.0,
        "ori_rmse_deg_mean": per["ori_rmse_deg"][0],
        "ori_rmse_deg_std": 0.0,
        "saturation": 0.5 if w < 0.11 else 0.0,  # little wrist friction: a limit cycle
        "max_episode_saturation": 0.5 if w < 0.11 else 0.0,
        "unstable": 0,
        "seeds": list(seeds),
        "per_episode": per,
    }


def test_the_best_point_is_the_nearest_to_the_paper_among_those_without_a_limit_cycle(tmp_path, monkeypatch) -> None:
    calls = []
    monkeypatch.setattr(cal, "evaluate", lambda *a: calls.append(a) or _fake(*a))
    r = cal.calibrate([2.0, 2.1], [0.1, 0.14], tuning=2, episodes=3, out=tmp_path)
    # (2.1, 0.1) would be nearest (11.3 mm, 0.9°) but limit-cycles; (2.1, 0.14): 11.3 mm, 1.06°
    assert r["best"] == {"coulomb_nm": 2.1, "wrist_factor": 0.14}
    assert r["held_out_v2"]["pos_rmse_mm"]["mean"] == pytest.approx(11.3)
    assert r["held_out_v1"]["options"] is None and len(r["held_out_v1"]["seeds"]) == 3
    n = len(calls)
    cal.calibrate([2.0, 2.1], [0.1, 0.14], tuning=2, episodes=3, out=tmp_path)  # resumed: nothing re-run
    assert len(calls) == n
    assert cal.distance({"pos_rmse_mm_mean": 12.3, "ori_rmse_deg_mean": 1.31}) == pytest.approx(2.0)


def test_no_point_without_a_limit_cycle_is_an_error(tmp_path, monkeypatch) -> None:
    monkeypatch.setattr(cal, "evaluate", _fake)
    with pytest.raises(ValueError, match="no grid point tracks without a limit cycle"):
        cal.calibrate([2.0], [0.05], tuning=1, episodes=1, out=tmp_path)


def test_the_committed_calibration_is_the_nominal_hardware_and_tracks_like_the_paper() -> None:
    """results/calibration_v2: the fitted values are exo_gym.drives' nominal ones; on the held-out episodes v2 at
    the paper's gains has no unstable episode, its position RMSE lies within two of the paper's standard deviations
    of its mean, and both its errors are above the ideal exo's (v1) on the same episodes. (Its orientation RMSE is
    above the paper's, and some held-out episodes limit-cycle at the wrist: the README's table says how many.)"""
    from exo_gym.drives import HardwareConfig

    r = json.loads((ROOT / "results" / "calibration_v2" / "results.json").read_text())
    nominal = HardwareConfig()
    assert r["best"] == {"coulomb_nm": nominal.coulomb_nm, "wrist_factor": nominal.wrist_factor}
    v2, v1 = r["held_out_v2"], r["held_out_v1"]
    assert len(v2["seeds"]) >= 30 and v2["unstable"] == 0
    assert len(v2["per_episode"]["saturation"]) == len(v2["seeds"])  # each episode checked for a limit cycle
    mean, std = cal.PAPER["pos_rmse_mm"]
    assert abs(v2["pos_rmse_mm"]["mean"] - mean) <= 2 * std, v2["pos_rmse_mm"]
    for key in cal.PAPER:
        assert v2[key]["mean"] > v1[key]["mean"], key

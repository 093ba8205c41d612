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


def test_a_gain_that_limit_cycles_at_the_nominal_delay_is_flagged() -> None:
    """The v1 point (above) fails at the nominal delay: the margin says so in its flag and in its cell."""
    from exo_gym.experiments.delay_margin import NOMINAL_DELAY, margin_text

    m = delay_margin("vdc-nal", _point()["controller_kwargs"], max_delay=2, episodes=1, duration=1.0)
    assert NOMINAL_DELAY == 1 and m["nominal_delay_steps"] == 1
    assert m["limit_cycle_at_nominal"] and m["at_nominal"] == m["rows"][1]  # the search's own row at 1 period
    assert margin_text(m) == "0 (limit cycle at 1 ms)" and margin_text(m, short=True) == "0 (lc)"
    default = delay_margin("vdc-nal", None, max_delay=2, episodes=1, duration=1.0)
    assert not default["limit_cycle_at_nominal"] and default["at_nominal"]["saturation"] <= MAX_SATURATION


def test_the_nominal_delay_is_run_when_the_search_stops_below_it(monkeypatch) -> None:
    """A margin of −1 (a failure at zero delay) does not hide whether the gains run at the nominal delay: that row
    is run on its own."""
    from exo_gym.experiments import delay_margin as dm

    def fake(controller, delay, seeds, *a, **k):
        ok = delay != 0  # fails without delay only
        return {"delay_steps": delay, "saturation": 0.0 if ok else 0.5, "unstable": 0, "pos_rmse_mm": 1.0, "tracks": ok}

    monkeypatch.setattr(dm, "delay_run", fake)
    m = dm.delay_margin("pd-gravity", max_delay=4)
    assert m["delay_margin_steps"] == -1 and m["below_nominal"]
    assert [r["delay_steps"] for r in m["rows"]] == [0] and m["at_nominal"]["delay_steps"] == dm.NOMINAL_DELAY
    assert not m["limit_cycle_at_nominal"] and dm.margin_text(m) == "-1"


def test_evaluate_on_v2_has_each_controllers_delay_margin_column(tmp_path, capsys) -> None:
    """`exo-gym evaluate --env ExoArm-v2` measures every controller's margin by default, with the delay-margin
    function on the same env (the same margin as calling it), and shows it as a console column; the default v1
    evaluation has no margin, and ``--no-delay-margin`` skips it on v2."""
    from agents.cli import invoke
    from exo_gym.experiments.reporting import MARGIN_HEADER

    argv = ["--controllers", "pd-gravity", "--episodes", "1", "--duration", "0.2", "--no-plots", "--no-progress"]
    data = invoke("evaluate", [*argv, "--env", "ExoArm-v2", "--out", str(tmp_path / "v2")])
    out = capsys.readouterr().out
    m = delay_margin("pd-gravity", env_id="ExoArm-v2")
    assert data["pd-gravity"]["delay_margin"] == m and data["pd-gravity"]["delay_margin_ms"] == m["delay_margin_ms"]
    assert m["delay_margin_steps"] >= m["nominal_delay_steps"] and not m["limit_cycle_at_nominal"]  # measured 2
    assert data["config"]["delay_margin_env"] == "ExoArm-v2"
    saved = json.loads((tmp_path / "v2" / "results.json").read_text())
    assert saved["pd-gravity"]["delay_margin"]["delay_margin_steps"] == m["delay_margin_steps"]
    header = [line for line in out.splitlines() if "margin" in line]
    assert header and all(word in out for word in MARGIN_HEADER.split())
    row = next(line for line in out.splitlines() if " pd-gravity " in line)
    assert row.split("│")[-3].strip() == str(m["delay_margin_steps"])  # the margin's cell, before ms/step
    for env, extra in (("ExoArm-v1", []), ("ExoArm-v2", ["--no-delay-margin"])):
        data = invoke("evaluate", [*argv, "--env", env, *extra, "--out", str(tmp_path / env)])
        out = capsys.readouterr().out
        assert "delay_margin" not in data["pd-gravity"] and "delay_margin_env" not in data["config"], env
        assert "margin" not in out, env


def test_the_committed_v2_wearable_points_margins_agree_and_none_limit_cycles() -> None:
    """results/delay_margin_v2 (exo-gym delay-margin --points) and results/wearable_v2 (exo-gym wearable's own
    margins) measured each exported v2 wearable point with the same function and budget: the same margin, from the
    same delays passed and failed (two runs: their RMSEs may differ by the round-off of the code each ran on); and no
    v2 wearable point limit-cycles at the nominal delay (issue 28's done-when)."""
    dm = json.loads((ROOT / "results" / "delay_margin_v2" / "results.json").read_text())["rows"]
    wear = json.loads((ROOT / "results" / "wearable_v2" / "results.json").read_text())
    files = sorted((ROOT / "results" / "wearable_v2" / "points").glob("*.json"))
    assert files
    for f in files:
        wp = json.loads(f.read_text())["wearable_point"]
        own = wear["delay_margin"]["rows"][wp["controller"]][f"seed{wp['sampler_seed']}"]
        row = dm[f"{wp['controller']} (wearable point)"]
        tried = [(r["delay_steps"], r["tracks"]) for r in own["rows"]]
        assert (own["delay_margin_steps"], tried) == (
            row["delay_margin_steps"],
            [(r["delay_steps"], r["tracks"]) for r in row["rows"]],
        ), f.name
        assert wp["delay_margin_ms"] == own["delay_margin_ms"] and not wp["limit_cycle_at_nominal"], f.name
        assert not row["limit_cycle_at_nominal"] and row["at_nominal"]["saturation"] <= MAX_SATURATION, f.name

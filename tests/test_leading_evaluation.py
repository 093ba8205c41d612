"""``exo-gym leading`` (exo_gym/experiments/leading.py, agents/cli/leading.py): the per-episode values it saves are
what the env's info reported, its intervals are the statistics module's, every row runs the same episodes (the same
person and free arm), a bad controller name is a clear error, and a run is never overwritten but can be resumed.
Short episodes (0.3 s) on the ideal exo (v1)."""

from __future__ import annotations

import json
import math
import warnings
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

from agents.cli import invoke
from controllers.leading import LEADING_CONTROLLERS
from exo_gym.experiments.leading import (
    LeadingSettings,
    console_tables,
    evaluate_leading,
    summary_metrics,
)
from exo_gym.experiments.reporting import CONSOLE_WIDTH
from exo_gym.experiments.statistics import iqm_interval

SETTINGS = LeadingSettings(
    env_ids=("ExoArmTransparency-v1", "ExoArmAssistance-v1"),
    controllers=("zero-torque", "gravity-assistance"),
    episodes=2,
    seed=3,
    duration=0.3,
    assistance_level=0.4,
)


@pytest.fixture(scope="module")
def saved(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """The run's results.json as read back from disk."""
    out = tmp_path_factory.mktemp("leading")
    evaluate_leading(SETTINGS, out=out, progress=False)
    return json.loads((out / "results.json").read_text())


def _none_for_nan(x: Any) -> Any:
    if isinstance(x, list):
        return [_none_for_nan(v) for v in x]
    return None if isinstance(x, float) and math.isnan(x) else x


@pytest.mark.parametrize(
    ("env_id", "scored_from"),
    [("ExoArmTransparency-v1", "info"), ("ExoArmAssistance-v1", "info['leading'] of the transparency env")],
)
def test_saved_per_episode_values_equal_the_envs_info(saved: dict[str, Any], env_id: str, scored_from: str) -> None:
    """The second episode (seed 4, on an env that already ran seed 3) of each task's gravity-assistance row, run
    again here on a fresh env of that id built by hand (the task's assistance level as the controller's fraction):
    every value of the last step's ``episode_metrics`` and the sums of the reward and of every ``reward_<term>`` are
    the saved ones, exactly; so the assistance row, scored from the transparency env's steps (one rollout for both
    tasks), is what the assistance env itself reports."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        env = gym.make(
            env_id,
            controller="gravity-assistance",
            controller_options={"fraction": 0.4},
            assistance_level=0.4,
            episode_duration=0.3,
        ).unwrapped
    env.reset(seed=4)
    total = 0.0
    terms = dict.fromkeys(saved["tasks"][env_id]["terms"], 0.0)
    info: dict[str, Any] = {}
    done = False
    while not done:
        _, r, terminated, truncated, info = env.step(np.zeros(env.action_space.shape))
        total += float(r)
        for t in terms:
            terms[t] += info[f"reward_{t}"]
        done = terminated or truncated
    row = saved["tasks"][env_id]["rows"]["gravity-assistance"]
    episode = next(e for e in row["per_episode"] if e["seed"] == 4)
    assert row["controller_options"] == {"fraction": 0.4}
    assert episode["scored_from"] == scored_from
    assert info["episode_metrics"]["steps"] == 30 == episode["agent_steps"]
    for key, value in info["episode_metrics"].items():
        assert episode[key] == _none_for_nan(value), key
    assert episode["return"] == total
    for t, v in terms.items():
        assert episode[f"return_{t}"] == v, t
    assert episode["return"] == pytest.approx(sum(terms.values()), rel=1e-12)
    assert not episode["unstable"]


def test_summaries_are_the_statistics_modules_intervals(saved: dict[str, Any]) -> None:
    """Every metric of every row: the IQM, the 95 % interval and the mean are ``statistics.iqm_interval`` (seed 0) of
    the saved per-episode values that are finite, as a (1, episodes) matrix, and ``n`` counts them."""
    for env_id, task in saved["tasks"].items():
        assert set(summary_metrics(env_id)) == set(next(iter(task["rows"].values()))["metrics"])
        for row in task["rows"].values():
            for metric, got in row["metrics"].items():
                values = [e[metric] for e in row["per_episode"] if e[metric] is not None]
                assert got["n"] == len(values)
                if not values:
                    assert got["iqm"] is None
                    continue
                want = iqm_interval(np.array(values, dtype=float)[None, :], seed=0)
                assert got["iqm"] == want["iqm"] and got["ci95"] == want["ci95"] and got["mean"] == want["mean"]


def test_every_row_runs_the_same_episodes(saved: dict[str, Any]) -> None:
    """Every row of both tasks holds the seeds 3, 4; on each seed the free arm's effort, intent deviation and
    movement times and the misalignment floor (the person, their intent and their free arm) are the same in every
    row, while the person's effort with the exo differs between the zero-torque exo and gravity assistance."""
    rows = [row for task in saved["tasks"].values() for row in task["rows"].values()]
    assert len(rows) == 4
    free_keys = ("free_effort_nm", "free_intent_deviation_mm", "free_movement_time_s", "floor_force_n")
    for row in rows:
        assert row["seeds"] == [3, 4] == [e["seed"] for e in row["per_episode"]]
    for k in range(2):
        for key in free_keys:
            assert len({json.dumps(row["per_episode"][k][key]) for row in rows}) == 1, key
    transparency = saved["tasks"]["ExoArmTransparency-v1"]["rows"]
    for k in range(2):
        assert transparency["zero-torque"]["per_episode"][k]["effort_nm"] != pytest.approx(
            transparency["gravity-assistance"]["per_episode"][k]["effort_nm"], rel=1e-3
        )


def test_console_tables_fit_the_console(saved: dict[str, Any]) -> None:
    """One table per task, a row per controller, no wider than the console's 120 columns."""
    from rich.console import Console

    tables = console_tables(saved)
    assert len(tables) == 2 and all(t.row_count == 2 for t in tables)
    for table in tables:
        assert Console(width=400).measure(table).maximum <= CONSOLE_WIDTH


def test_a_bad_controller_name_is_a_clear_error(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    """The library names the bad controller and every choice; the command stops with a usage error (status 2) before
    any episode, writing nothing."""
    with pytest.raises(ValueError, match="unknown leading controller 'vdc-nal'; choose from " + LEADING_CONTROLLERS[0]):
        LeadingSettings(env_ids=("ExoArmTransparency-v1",), controllers=("zero-torque", "vdc-nal"))
    with pytest.raises(SystemExit) as exc:
        invoke("leading", ["--controllers", "vdc-nal", "--out", str(tmp_path / "x")])
    assert exc.value.code == 2
    assert "invalid choice: 'vdc-nal'" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_the_command_never_overwrites_a_run_and_resumes_one(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    """``--out DIR/`` makes a numbered run folder; a folder holding a results.json is refused (usage error, the file
    untouched) unless ``--resume`` (its episodes kept as saved, the missing seed run) or ``--force``."""
    short = ["--env", "ExoArm-v1", "--task", "transparency", "--controllers", "zero-torque", "--duration", "0.3"]
    first = invoke("leading", [*short, "--episodes", "1", "--out", f"{tmp_path}/", "--no-progress"])
    folder = tmp_path / "leading_001"
    text = (folder / "results.json").read_text()
    assert first["complete"] and json.loads(text)["tasks"] == json.loads(json.dumps(first["tasks"]))
    with pytest.raises(SystemExit) as exc:
        invoke("leading", [*short, "--episodes", "2", "--out", str(folder), "--no-progress"])
    assert exc.value.code == 2 and "holds a results.json" in capsys.readouterr().err
    assert (folder / "results.json").read_text() == text
    resumed = invoke("leading", [*short, "--episodes", "2", "--out", str(folder), "--resume", "--no-progress"])
    before = json.loads(text)["tasks"]["ExoArmTransparency-v1"]["rows"]["zero-torque"]["per_episode"]
    after = resumed["tasks"]["ExoArmTransparency-v1"]["rows"]["zero-torque"]["per_episode"]
    assert [e["seed"] for e in after] == [0, 1] and after[0] == before[0]
    assert resumed["complete"]


def test_the_readme_block_waits_for_the_results_then_shows_every_row(saved: dict[str, Any], tmp_path: Path) -> None:
    """``exo-gym readme``'s ``leading_v2`` block is left as it is while results/leading_v2/results.json is absent;
    once it is there, the block has a row per controller of each task whose hand-deviation cell is the saved
    IQM [interval]."""
    from exo_gym.experiments.readme_tables import _iv, render

    page = "<!-- BEGIN:leading_v2 -->\nwaiting\n<!-- END:leading_v2 -->\n"
    assert render(page, tmp_path)[0] == page
    (tmp_path / "leading_v2").mkdir()
    (tmp_path / "leading_v2" / "results.json").write_text(json.dumps(saved))
    text, done = render(page, tmp_path)
    assert done == ["leading_v2"] and "waiting" not in text
    for env_id, task in saved["tasks"].items():  # each task's table: the paragraph after its heading
        block = text.split(f"**`{env_id}`**")[1].split("\n\n")[1]
        for name, row in task["rows"].items():
            cell = _iv(row["metrics"]["hand_deviation_mm"], ".1f")
            assert sum(line.startswith(f"| {name} | 2 | {cell} |") for line in block.splitlines()) == 1

"""The baseline evaluation (exo_gym.experiments, scripts/evaluate_baseline.py): JSON, plots; VDC-NAL vs fixed."""

import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from agents.cli import command_main
from exo_gym.control import CONTROLLER_NAMES
from exo_gym.experiments.evaluation import evaluate_controllers
from exo_gym.experiments.rollout import make_env, run_episode

main = command_main("evaluate")

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
REQUIRED = (
    "pos_rmse_mm_mean",
    "pos_rmse_mm_std",
    "ori_rmse_deg_mean",
    "ori_rmse_deg_std",
    "n_tuning_params",
    "min_eig_L",
)


def test_main_fast_run_writes_json_and_plots(tmp_path, capsys):
    data = main(["--env", "ExoArm-v0", "--episodes", "2", "--duration", "0.3", "--out", str(tmp_path), "--no-progress"])
    out = capsys.readouterr().out
    assert "pos. RMSE (mm)" in out and "vdc-nal" in out and "ms/step" in out
    with open(tmp_path / "results.json") as f:
        saved = json.load(f)
    assert set(CONTROLLER_NAMES) <= set(saved)
    for name in CONTROLLER_NAMES:
        r = saved[name]
        for k in REQUIRED:
            assert k in r, (name, k)
        assert 0.0 < r["pos_rmse_mm_mean"] < 50.0
        assert 0.0 < r["ori_rmse_deg_mean"] < 20.0
        assert r["pos_rmse_mm_std"] >= 0.0 and r["episodes"] == 2 and r["seeds"] == [0, 1]
        assert r["unstable"] == 0
        assert 0.0 < r["rms_human_force"] < 50.0
    assert saved["vdc-nal"]["n_tuning_params"] == 6 + 42 + 7 + 1 + 1  # ξ, K_B, k_a, γ, γ_a; no bounds
    assert saved["vdc-projection"]["n_tuning_params"] > 5 * saved["vdc-nal"]["n_tuning_params"]
    assert saved["vdc-nal"]["min_eig_L"] > 0.0
    for png in ("position_error.png", "path_3d.png", "orientation_error.png"):
        assert (tmp_path / png).stat().st_size > 5000
    assert data["config"]["episodes"] == 2


def test_same_seeds_for_every_controller():
    logs = {}
    evaluate_controllers(
        ["vdc-fixed", "pd-gravity"], episodes=1, seed=7, episode_duration=0.05, progress=False, logs_out=logs
    )
    a, b = logs["vdc-fixed"][0], logs["pd-gravity"][0]
    assert a.seed == b.seed == 7
    np.testing.assert_array_equal(a.desired_pos, b.desired_pos)  # same task draw
    assert not np.allclose(a.actual_pos, b.actual_pos)


def test_run_episode_generic_and_bad_controller_name():
    env, _ = make_env("vdc-fixed", episode_duration=0.1)
    log = run_episode(env, lambda o: np.zeros(7, np.float32), seed=0)
    assert len(log.t) == 10 and log.pos_error_xyz.shape == (10, 3) and math.isnan(log.min_eig_L[0])
    np.testing.assert_allclose(np.linalg.norm(log.pos_error_xyz, axis=1), log.pos_error, atol=1e-12)
    np.testing.assert_allclose(log.desired_pos - log.actual_pos, log.pos_error_xyz, atol=1e-12)
    with pytest.raises(ValueError, match="unknown controller"):
        evaluate_controllers(["nope"], episodes=1)


def test_nal_beats_fixed_nominal_parameters():
    """The wearer's arm (passive payload) is unknown to the nominal model: adaptation must pay off."""
    r = evaluate_controllers(
        ["vdc-nal", "vdc-fixed"],
        episodes=2,
        seed=0,
        human="passive",
        episode_duration=3.0,
        progress=False,
        env_id="ExoArm-v0",
    )
    nal, fixed = r["vdc-nal"]["pos_rmse_mm_mean"], r["vdc-fixed"]["pos_rmse_mm_mean"]
    assert nal < 0.85 * fixed, (nal, fixed)  # measured: 11.9 vs 15.8 mm (seeds 0, 1; 3 s)
    for k in range(2):
        assert r["vdc-nal"]["per_episode"][k]["pos_rmse_mm"] < r["vdc-fixed"]["per_episode"][k]["pos_rmse_mm"]


def test_script_help():
    p = subprocess.run(
        [sys.executable, os.path.join(ROOT, "scripts", "evaluate_baseline.py"), "--help"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert p.returncode == 0 and "--episodes" in p.stdout and "--json" in p.stdout


def test_warm_up_changes_no_recorded_episode(monkeypatch):
    """The untimed warm-up steps before each row (so that ms/step excludes the compilation) leave every recorded
    metric of the episodes unchanged: each episode starts from reset(seed=…)."""
    import exo_gym.experiments.evaluation as evaluation

    names = ["vdc-nal", "vdc-nal-robust", "pd-gravity"]
    warm = evaluate_controllers(names, episodes=2, seed=3, episode_duration=0.2, progress=False)
    monkeypatch.setattr(evaluation, "warm_up", lambda *a, **k: None)
    cold = evaluate_controllers(names, episodes=2, seed=3, episode_duration=0.2, progress=False)
    for name in names:
        for a, b in zip(warm[name]["per_episode"], cold[name]["per_episode"], strict=True):
            a, b = dict(a), dict(b)
            a.pop("step_time_ms"), b.pop("step_time_ms")
            assert a == b, name


def test_console_table_has_the_readme_columns(capsys):
    """The console table and the README's are built from one column list: every README cell of a row is on the
    console's line of that row, and the console adds ms/step."""
    from exo_gym.experiments.readme_tables import controller_table
    from exo_gym.experiments.reporting import CONTROLLER_COLUMNS, controller_columns, print_table

    with open(os.path.join(ROOT, "results", "baseline", "results.json")) as f:
        results = {k: v for k, v in json.load(f).items() if k != "config"}
    columns = controller_columns(results)  # CONTROLLER_COLUMNS and the wearer's columns every row has
    assert set(CONTROLLER_COLUMNS) <= set(columns)
    header = controller_table(results)[0]
    assert header == "| controller | " + " | ".join(h for h, _ in columns) + " |"
    assert "substeps at a torque limit" in header
    print_table(results, wide=True)
    out = capsys.readouterr().out
    assert "ms/step" in out
    for name, r in results.items():
        (line,) = [ln for ln in out.splitlines() if f" {name} " in ln]
        for _, cell in columns:
            assert cell(r) in line, (name, cell(r))


def test_the_v1_evaluation_measures_every_coupling_and_the_person(tmp_path, capsys):
    """ExoArm-v1 (the default): each row has every coupling's RMS and peak force and the person's RMS joint torque,
    the console shows their columns, and the plots include interaction.png; the RMS force of a coupling is at most
    its peak (over the same substeps), and the handle coupling's RMS equals rms_human_force's (one wrench)."""
    data = main(
        [
            "--episodes",
            "1",
            "--duration",
            "0.3",
            "--out",
            str(tmp_path),
            "--no-progress",
            "--wide",
            "--controllers",
            "vdc-nal",
            "pd-gravity",
        ]
    )
    out = capsys.readouterr().out
    assert "upper-arm cuff" in out and "forearm cuff" in out and "person's RMS joint torque" in out
    assert data["config"]["env"] == "ExoArm-v1"
    for name in ("vdc-nal", "pd-gravity"):
        inter = data[name]["interaction"]
        assert set(inter) == {"upper_arm_cuff", "forearm_cuff", "handle"}
        for c in inter.values():
            assert 0.0 < c["rms_force"] <= c["peak_force"] < 500.0
        assert data[name]["rms_human_torque"] > 0.0
    assert (tmp_path / "interaction.png").stat().st_size > 5000

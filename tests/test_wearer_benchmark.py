"""The wearer's benchmark (``exo-gym fronts`` then ``exo-gym wearable``): equal per-joint freedom per family, the
defaults are the baseline table's gains, the front is exactly the non-dominated feasible set, the wearable point is
the best tracking within the budget, improvements are positive when the candidate is better, and the two-level
bootstrap resamples episodes as well as seeds."""

from __future__ import annotations

import json

import numpy as np
import pytest

from agents.cli import invoke
from exo_gym.control import PAPER_GAINS, make_controller
from exo_gym.experiments import search_spaces as spaces
from exo_gym.experiments import wearable
from exo_gym.experiments.statistics import iqm, stratified_bootstrap_ci, two_level_bootstrap_ci


def test_every_family_has_the_same_number_of_gains_per_joint() -> None:
    per_joint = {f: spaces.describe(f, 7)["n_per_joint"] for f in spaces.FAMILIES}
    assert set(per_joint.values()) == {2}, per_joint
    for f in spaces.FAMILIES:
        d = spaces.describe(f, 7)
        assert d["n_parameters"] == 7 * d["n_per_joint"] + d["n_shared"]
        assert "xi" in d["gains"]  # every family tunes the shared CLIK


def test_defaults_are_the_baseline_gains_and_lie_inside_the_ranges() -> None:
    kw = spaces.controller_kwargs("vdc-nal", spaces.default_params("vdc-nal", 7), 7)
    np.testing.assert_array_equal(kw["K_B"], np.array([PAPER_GAINS["K_B"] * np.eye(6)] * 7))
    np.testing.assert_array_equal(kw["k_a"], np.full(7, PAPER_GAINS["k_a"]))
    assert kw["gamma"] == kw["gamma_a"] == PAPER_GAINS["gamma"] and kw["xi"] == PAPER_GAINS["xi"]
    for f in spaces.FAMILIES:
        assert spaces.at_bounds(f, spaces.default_params(f, 7), 7) == []
    import gymnasium as gym

    import exo_gym  # noqa: F401

    model = gym.make("ExoArm-v1").unwrapped.controller_model
    for f in ("pd-gravity", "computed-torque"):  # the defaults are make_controller's own
        ours = make_controller(f, model, **spaces.controller_kwargs(f, spaces.default_params(f, 7), 7))
        theirs = make_controller(f, model)
        np.testing.assert_array_equal(ours.kp, theirs.kp)
        np.testing.assert_array_equal(ours.kd, theirs.kd)


def test_force_and_moment_rows_and_link_scales_reach_the_controller() -> None:
    import gymnasium as gym

    import exo_gym  # noqa: F401

    env = gym.make("ExoArm-v1").unwrapped
    params = spaces.default_params("vdc-nal", 7) | {"K_B_force": 80.0, "K_B_moment": 0.5, "K_B_scale_3": 4.0}
    c = make_controller("vdc-nal", env.controller_model, **spaces.controller_kwargs("vdc-nal", params, 7))
    K = np.asarray(c.K_B)
    np.testing.assert_allclose(np.diag(K[0]), [80, 80, 80, 0.5, 0.5, 0.5])
    np.testing.assert_allclose(np.diag(K[2]), [320, 320, 320, 2, 2, 2])


def test_per_joint_baseline_gains_give_per_joint_damping() -> None:
    import gymnasium as gym

    import exo_gym  # noqa: F401

    model = gym.make("ExoArm-v1").unwrapped.controller_model
    p = spaces.default_params("computed-torque", 7) | {"omega_2": 40.0, "zeta_5": 0.3}
    ct = make_controller("computed-torque", model, **spaces.controller_kwargs("computed-torque", p, 7))
    w = np.full(7, 20.0)
    w[1] = 40.0
    z = np.ones(7)
    z[4] = 0.3
    np.testing.assert_allclose(ct.kp, w**2)
    np.testing.assert_allclose(ct.kd, 2 * z * w)
    p = spaces.default_params("pd-gravity", 7) | {"kp_1": 900.0, "zeta_1": 1.4}
    pd = make_controller("pd-gravity", model, **spaces.controller_kwargs("pd-gravity", p, 7))
    ref = make_controller("pd-gravity", model, kp=900.0, zeta=1.4)
    assert pd.kp[0] == 900.0 and pd.kd[0] == pytest.approx(ref.kd[0], rel=1e-14)
    with pytest.raises(ValueError, match="zeta must be a number or 7 numbers"):
        make_controller("pd-gravity", model, zeta=[0.5, 0.5])
    with pytest.raises(ValueError, match=r"lack \['kp_7'\]"):
        spaces.controller_kwargs("pd-gravity", {k: v for k, v in p.items() if k != "kp_7"}, 7)


def test_at_bounds_names_the_parameters_at_their_range_ends() -> None:
    p = spaces.default_params("pd-gravity", 7) | {"kp_3": 1e5, "zeta_2": 0.05, "xi": 5.01}
    assert sorted(spaces.at_bounds("pd-gravity", p, 7)) == ["kp_3", "xi", "zeta_2"]


def test_the_front_is_the_non_dominated_set() -> None:
    rng = np.random.default_rng(1)
    for _ in range(20):
        pts = rng.uniform(0, 1, size=(40, 2))
        pts[rng.integers(0, 40, 5)] = pts[0]  # ties
        idx = wearable.pareto_front(pts)
        front = set(idx.tolist())
        for i in range(len(pts)):
            dominated = any(np.all(pts[j] <= pts[i]) and np.any(pts[j] < pts[i]) for j in range(len(pts)))
            assert (i in front) == (not dominated)
        assert np.all(np.diff(pts[idx, 0]) >= 0)


def _trial(number: int, j: float, f: float, feasible: bool = True) -> dict:
    return {"number": number, "values": [j, f], "feasible": feasible, "params": {}}


def test_the_wearable_point_is_the_best_feasible_tracking_within_the_budget() -> None:
    trials = [_trial(0, 5.0, 10.0), _trial(1, 1.0, 9.0, False), _trial(2, 2.0, 12.0), _trial(3, 3.0, 9.9)]
    assert wearable.wearable_trial(trials, 10.0)["number"] == 3
    assert wearable.wearable_trial(trials, 12.0)["number"] == 2
    assert wearable.wearable_trial(trials, 1.0) is None
    curve = wearable.best_so_far(trials, 10.0, 6)
    assert curve == [5.0, 5.0, 5.0, 3.0, 3.0, 3.0]


def test_improvement_is_positive_when_the_candidate_is_lower() -> None:
    ref = np.array([10.0, 20.0])
    imp = wearable.improvement(np.array([[5.0, 30.0]]), ref)
    np.testing.assert_allclose(imp, [[50.0, -50.0]])
    np.testing.assert_array_equal(wearable.improvement(ref[None, :], ref), [[0.0, 0.0]])


def test_a_summary_covers_the_metrics_every_run_has() -> None:
    """v0 runs have no person's joint torque: their summary leaves it out instead of failing."""
    m = {"pos_rmse_mm": 2.0, "ori_rmse_deg": 1.0, "rms_interaction_force": 8.0, "peak_interaction_force": 9.0}
    rows = {"vdc-nal": {"default": {"per_episode": [m, m]}, "seed0": {"per_episode": [m, m]}}}
    for r in rows["vdc-nal"].values():
        r["unstable"] = 0
    out = wearable.summarise(rows)["vdc-nal"]
    assert "rms_human_torque" not in out["wearable"] and out["wearable"]["pos_rmse_mm"]["iqm"] == 2.0
    assert out["improvement_over_paper_pct"]["tracking_j"]["iqm"] == 0.0


def test_reports_of_other_settings_are_not_compared() -> None:
    base = {"env": "ExoArm-v1", "tuning_episodes": {"first_seed": 50000}, "max_saturation": 0.01}
    reports = {
        "a": {**base, "trials_per_seed": 100, "seeds": [0, 1, 2]},
        "b": {**base, "trials_per_seed": 50, "seeds": [0, 1, 2]},
    }
    assert "trials_per_seed" in wearable.incomparable(reports)
    reports["b"]["trials_per_seed"] = 100
    assert wearable.incomparable(reports) is None


def test_two_level_bootstrap_resamples_episodes_too() -> None:
    rng = np.random.default_rng(0)
    x = rng.normal(0, 1, size=(1, 30)) + np.linspace(-3, 3, 30)  # one run: only the episodes vary
    est, lo, hi = two_level_bootstrap_ci(x, iqm, reps=500, seed=1)
    _, slo, shi = stratified_bootstrap_ci(x, iqm, reps=500, seed=1)
    assert slo == shi == est  # one run per episode: nothing to resample within an episode
    assert lo < est < hi
    const = np.full((3, 8), 2.5)
    assert two_level_bootstrap_ci(const, iqm, reps=50) == (2.5, 2.5, 2.5)


def test_fronts_then_wearable_end_to_end(tmp_path) -> None:

    storage = f"sqlite:///{tmp_path}/o.db"
    argv = ["--seeds", "0", "1", "--trials", "2", "--episodes", "1", "--duration", "0.3", "--storage", storage]
    out = str(tmp_path / "fronts")
    invoke("fronts", ["--family", "vdc-nal", "pd-gravity", *argv, "--out", out, "--no-progress"])
    invoke(
        "fronts", ["--family", "vdc-nal", "pd-gravity", *argv, "--trials", "3", "--out", out, "--no-progress"]
    )  # resumes
    rep = json.loads((tmp_path / "fronts" / "pd-gravity.json").read_text())
    for s in ("0", "1"):
        trials = rep["studies"][s]["trials"]
        assert len(trials) == 3
        params = [json.dumps(t["params"], sort_keys=True) for t in trials]
        assert len(set(params)) == 3  # the resumed study draws new trials, not the first run's again
        assert trials[0]["params"] == rep["default_params"]  # the default runs first
        for t in trials:  # the constraints are the trial's own saturation and stability
            assert t["constraints"][0] == pytest.approx(t["metrics"]["saturation"] - 0.01)
            assert t["constraints"][1] == t["metrics"]["unstable"]
            assert t["feasible"] == (t["constraints"][0] <= 0 and t["constraints"][1] <= 0)
    with pytest.raises(SystemExit):  # a resume with other settings would mix trials of two setups
        invoke("fronts", ["--family", "pd-gravity", *argv, "--trials", "4", "--max-saturation", "0.2", "--out", out])
    with pytest.raises(SystemExit):  # held-out episodes must not be tuning ones
        invoke("wearable", ["--fronts", out, "--seed", "50000", "--no-eval", "--out", str(tmp_path / "x")])
    res = invoke("wearable", ["--fronts", out, "--episodes", "2", "--duration", "0.3", "--out", str(tmp_path / "w")])
    vdc = json.loads((tmp_path / "fronts" / "vdc-nal.json").read_text())
    assert res["force_budget_N"] == vdc["studies"]["0"]["trials"][0]["values"][1]
    for name in ("results.json", "pareto.png", "best_so_far.png"):
        assert (tmp_path / "w" / name).stat().st_size > 0
    rows = res["held_out"]["vdc-nal"]
    assert len(rows["default"]["per_episode"]) == 2 and rows["default"]["seeds"] == [0, 1]
    points = json.loads((tmp_path / "w" / "points" / "vdc-nal.json").read_text())["wearable_point"]
    assert points["controller"] == "vdc-nal" and points["params"] in [r["params"] for r in rows.values()]


def test_wearable_on_v2_measures_every_points_delay_margin(tmp_path) -> None:
    """On fronts of ExoArm-v2, exo-gym wearable gives every seed's point and every default its delay margin on the
    same env with the delay-margin function (the same value as calling it), stores it beside the point, and shows it
    in its table; on fronts of an env without drives there is none to measure."""
    from exo_gym.experiments.delay_margin import delay_margin, margin_text
    from exo_gym.experiments.readme_tables import wearable_section

    storage = f"sqlite:///{tmp_path}/o.db"
    argv = ["--seeds", "0", "1", "--trials", "2", "--episodes", "1", "--duration", "0.3", "--storage", storage]
    out = str(tmp_path / "fronts")
    invoke("fronts", ["--family", "pd-gravity", "--env", "ExoArm-v2", *argv, "--out", out, "--no-progress"])
    budget = ["--force-budget", "1000"]  # no vdc-nal report: every feasible trial within the budget
    short = ["--episodes", "1", "--duration", "0.3", "--max-delay", "2", "--margin-episodes", "1"]
    res = invoke(
        "wearable", ["--fronts", out, *budget, *short, "--margin-duration", "0.3", "--out", str(tmp_path / "w")]
    )
    margins = res["delay_margin"]
    assert margins["config"]["env"] == "ExoArm-v2" and margins["config"]["max_delay"] == 2
    rows = margins["rows"]["pd-gravity"]
    chosen = res["selection"]["pd-gravity"]["wearable"]
    assert set(rows) == {"default", *(f"seed{s}" for s in chosen)} and chosen
    for s, p in chosen.items():
        kwargs = spaces.controller_kwargs("pd-gravity", p["params"], 7)
        ref = delay_margin("pd-gravity", kwargs, max_delay=2, episodes=1, duration=0.3, env_id="ExoArm-v2")
        ref.pop("controller_kwargs")
        assert rows[f"seed{s}"] == ref
    point = json.loads((tmp_path / "w" / "points" / "pd-gravity.json").read_text())["wearable_point"]
    own = rows[f"seed{point['sampler_seed']}"]
    assert (point["delay_margin_ms"], point["limit_cycle_at_nominal"]) == (
        own["delay_margin_ms"],
        own["limit_cycle_at_nominal"],
    )
    table = wearable_section(json.loads((tmp_path / "w" / "results.json").read_text()), "w", tmp_path)
    head = next(line for line in table if line.startswith("| family (parameters"))
    assert head.endswith("| delay margin (ms) | limit cycle at the nominal delay |")
    (row,) = [line for line in table if line.startswith("| pd-gravity (")]
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[-2] == "; ".join(margin_text(rows[f"seed{s}"]).split(" (")[0] for s in chosen)
    seeds = [line for line in table if line.startswith("| pd-gravity | seed ")]
    assert [line.split("|")[-2].strip() for line in seeds] == [margin_text(rows[f"seed{s}"]) for s in chosen]
    v1 = str(tmp_path / "fronts_v1")
    invoke("fronts", ["--family", "pd-gravity", *argv, "--trials", "1", "--prefix", "v1", "--out", v1, "--no-progress"])
    res = invoke("wearable", ["--fronts", v1, *budget, *short, "--out", str(tmp_path / "w1")])
    assert "has no drives" in res["delay_margin"]["skipped"]
    table = wearable_section(json.loads((tmp_path / "w1" / "results.json").read_text()), "w1", tmp_path)
    assert not any("delay margin" in line for line in table if line.startswith("| family"))


def test_the_wearable_table_names_the_seeds_whose_point_limit_cycles() -> None:
    """A family's delay-margin cells: each seed's margin in the seeds' order, and the seeds whose point fails at the
    nominal delay."""
    from exo_gym.experiments.readme_tables import _margin_cells

    def m(steps: int, cycles: bool) -> dict:
        return {"delay_margin_steps": steps, "max_delay": 8, "limit_cycle_at_nominal": cycles, "nominal_delay_steps": 1}

    rows = {"default": m(8, False), "seed0": m(1, False), "seed2": m(0, True), "seed3": m(8, False)}
    assert _margin_cells(rows) == ("1; 0; ≥ 8", "seeds 2")
    assert _margin_cells({"seed1": m(2, False)}) == ("2", "none")


def test_the_exported_point_is_the_best_one_without_a_limit_cycle_at_the_nominal_delay(tmp_path) -> None:
    """A seed's point with the lower tuning J but a limit cycle at the nominal delay (on the margin's episodes) is
    passed over for the next one; a family whose every point limit-cycles is not the best family."""
    from exo_gym.experiments.wearable import write_points

    params = spaces.default_params("pd-gravity", 7)

    def point(j: float) -> dict:
        return {"trial": 1, "values": [j, 20.0], "params": params, "at_bounds": []}

    chosen = {
        "pd-gravity": {"wearable": {"0": point(1.0), "1": point(2.0)}},
        "computed-torque": {"wearable": {"0": {**point(0.5), "params": spaces.default_params("computed-torque", 7)}}},
    }
    lc = {"delay_margin_ms": 0.0, "limit_cycle_at_nominal": True}
    ok = {"delay_margin_ms": 2.0, "limit_cycle_at_nominal": False}
    margins = {"pd-gravity": {"seed0": lc, "seed1": ok}, "computed-torque": {"seed0": lc}}
    files = write_points(chosen, tmp_path, margins)
    exported = json.loads((tmp_path / "pd-gravity.json").read_text())["wearable_point"]
    assert exported["sampler_seed"] == 1 and exported["limit_cycle_at_nominal"] is False
    assert files["best_family"] == "pd-gravity"  # computed-torque's J 0.5 limit-cycles
    assert write_points(chosen, tmp_path / "none")["best_family"] == "computed-torque"  # no margins: by J alone

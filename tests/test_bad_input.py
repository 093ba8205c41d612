"""Bad input to the ``exo-gym`` commands: one usage error on stderr (argparse's ``usage:`` block and one
``error:`` line, or the training command's one ``error:`` line), exit status 2, no traceback, and nothing left
behind in the working directory (no ``runs/`` folder, no ``MUJOCO_LOG.TXT``), checked before any work."""

from __future__ import annotations

import importlib.util
import inspect
import json
import sqlite3
from pathlib import Path

import pytest

from agents.cli import main

LONG = "a" * 300
TUNE = ["tune", "--target", "vdc-nal", "--trials", "1", "--episodes", "1", "--duration", "0.05", "--eval-episodes", "1"]
FRONTS = ["fronts", "--family", "vdc-nal", "--trials", "1", "--episodes", "1", "--duration", "0.05"]


def _files(root: Path) -> dict[str, bytes | None]:
    """Every path under ``root`` (folders as None, files with their bytes), the run lock left out."""
    return {
        str(p.relative_to(root)): (p.read_bytes() if p.is_file() else None)
        for p in sorted(root.rglob("*"))
        if p.name != ".exo-gym-run.lock"
    }


def _error_line(argv: list[str], capsys) -> str:
    """Run ``exo-gym ARGV``; its one error line, after checking the exit status 2 and that stderr holds nothing
    else than argparse's usage block before it."""
    try:
        rc = main(argv)
    except SystemExit as exc:
        rc = exc.code
    err = capsys.readouterr().err
    assert rc == 2, err
    assert "Traceback" not in err, err
    lines = err.strip().splitlines()
    assert sum("error:" in line for line in lines) == 1 and "error:" in lines[-1], err
    usage = lines[:-1]
    assert not usage or (usage[0].startswith("usage: ") and all(u.startswith(" ") for u in usage[1:])), err
    return lines[-1]


@pytest.fixture
def cwd(tmp_path: Path, monkeypatch) -> Path:
    """A fresh working directory; the test asserts it is left as it was."""
    monkeypatch.chdir(tmp_path)
    return tmp_path


def _check(argv: list[str], line: str, cwd: Path, capsys) -> None:
    before = _files(cwd)
    assert _error_line(argv, capsys) == line
    assert _files(cwd) == before


# 1. one line instead of a traceback


def test_evaluate_refuses_a_duration_beyond_the_envs_bound(cwd, capsys) -> None:
    _check(
        ["evaluate", "--duration", "1e12"],
        "exo-gym evaluate: error: --duration must be <= 1000 s (1,000,000 substeps of 0.001 s; an episode's tables "
        "are drawn at reset), got 1e+12",
        cwd,
        capsys,
    )


def test_the_duration_check_uses_the_envs_timestep() -> None:
    from exo_gym.envs.exo_arm_v0 import ExoArmEnv
    from exo_gym.experiments.commandline import DEFAULT_TIMESTEP, check_duration

    assert inspect.signature(ExoArmEnv.__init__).parameters["timestep"].default == DEFAULT_TIMESTEP
    assert check_duration(1000.0) is None and check_duration(10.0) is None
    assert check_duration(float("nan")) == "--duration must be a finite number > 0 s, got nan"
    assert check_duration(0.0, "--exo-duration") == "--exo-duration must be a finite number > 0 s, got 0.0"


def test_sag_names_the_controllers_it_takes(cwd, capsys) -> None:
    _check(
        ["sag", "--controllers", "nope"],
        "exo-gym sag: error: argument --controllers: invalid choice: 'nope' (choose from 'vdc-nal', "
        "'vdc-nal-robust', 'vdc-projection', 'vdc-fixed', 'vdc-nal-fc', 'computed-torque', 'pd-gravity')",
        cwd,
        capsys,
    )


def test_view_checks_the_video_size_before_recording(cwd, capsys) -> None:
    _check(
        ["view", "--width", "0", "--video", "vid"],
        "exo-gym view: error: --width 0 --height 480: video frames must be at least 16×16 pixels, got 0×480",
        cwd,
        capsys,
    )


def test_reproduce_checks_the_stress_gain_before_any_run(cwd, capsys) -> None:
    _check(
        ["reproduce", "--stress-rho", "-2"],
        "exo-gym reproduce: error: --stress-rho -2: rho must be finite and ≥ 0, got -2.0",
        cwd,
        capsys,
    )


def test_readme_names_a_missing_results_directory_or_readme(cwd, capsys) -> None:
    _check(
        ["readme", "--results", "/nonexistent_dir"],
        "exo-gym readme: error: --results /nonexistent_dir does not exist (the directory of the saved results, "
        "results/ of the clone)",
        cwd,
        capsys,
    )
    (cwd / "results").mkdir()
    _check(
        ["readme", "--results", "results", "--readme", "/nonexistent_dir/README.md"],
        "exo-gym readme: error: --readme /nonexistent_dir/README.md does not exist (the README whose tables are "
        "rewritten)",
        cwd,
        capsys,
    )


def test_sag_checks_out_before_the_episodes(cwd, capsys) -> None:
    (cwd / "afile").write_text("mine")
    _check(["sag", "--out", "afile"], "exo-gym sag: error: --out afile exists and is not a directory", cwd, capsys)


# 2. nothing left behind, nothing silently accepted


def test_evaluate_with_a_missing_agent_leaves_no_output_folder(cwd, capsys) -> None:
    _check(
        ["evaluate", "--agent", "/nonexistent/run"],
        "exo-gym evaluate: error: --agent /nonexistent/run: /nonexistent/run is not a training run: it needs "
        "model.npz and config.json (agents.training)",
        cwd,
        capsys,
    )


@pytest.mark.parametrize(
    ("extra", "line"),
    [
        (["--timesteps", "-5"], "exo-gym train: error: --timesteps must be >= 1, got -5"),
        (["--n-envs", "0", "--timesteps", "100"], "exo-gym train: error: --n-envs must be >= 1, got 0"),
        (
            ["--hyperparams", "missing.yml", "--timesteps", "100"],
            "error: hyperparameter file missing.yml: cannot be read (No such file or directory)",
        ),
        (["--episode-duration", "2e3"], "exo-gym train: error: --episode-duration must be <= 1000 s"),
    ],
)
def test_bad_training_arguments_leave_no_runs_folder(extra, line, cwd, capsys) -> None:
    """The error alone (no note on learning_starts before it), and no runs/ (the folder made for the run)."""
    before = _files(cwd)
    assert _error_line(["train", *extra], capsys).startswith(line)
    assert _files(cwd) == before


@pytest.mark.parametrize("log_before", [None, "an earlier MuJoCo warning\n"])
def test_an_unloadable_xml_file_leaves_no_mujoco_log(log_before, cwd, capsys) -> None:
    """MuJoCo's warning of the failed load is neither printed nor logged; a log that was there stays as it was."""
    if log_before is not None:
        (cwd / "MUJOCO_LOG.TXT").write_text(log_before)
    _check(
        ["train", "--xml-file", "/etc/passwd", "--timesteps", "100"],
        "error: --xml-file /etc/passwd: ExoArmResidual-v1: could not find decoder for resource '/etc/passwd'",
        cwd,
        capsys,
    )
    _check(
        ["evaluate", "--xml-file", "/etc/passwd"],
        "exo-gym evaluate: error: --xml-file /etc/passwd: vdc-nal on ExoArm-v1: could not find decoder for resource "
        "'/etc/passwd'",
        cwd,
        capsys,
    )


def test_duplicate_seeds_are_refused_by_every_seeds_list(cwd, capsys) -> None:
    _check(
        ["headline", "--seeds", "0", "0"],
        "exo-gym headline: error: --seeds must differ, got 0 0 (0 more than once)",
        cwd,
        capsys,
    )
    _check(
        ["fronts", "--family", "vdc-nal", "--seeds", "1", "2", "1"],
        "exo-gym fronts: error: --seeds must differ, got 1 2 1 (1 more than once)",
        cwd,
        capsys,
    )


def test_results_dry_run_refuses_a_missing_results_directory(cwd, capsys) -> None:
    (cwd / "README.md").write_text("<!-- BEGIN:baseline -->\n<!-- END:baseline -->\n")
    _check(
        ["results", "--results", "/nonexistent_dir", "--dry-run"],
        "exo-gym results: error: --results /nonexistent_dir does not exist (the directory of the saved results, "
        "results/ of the clone)",
        cwd,
        capsys,
    )


# 3. Optuna storages and study names


@pytest.mark.skipif(importlib.util.find_spec("MySQLdb") is not None, reason="the MySQL driver is installed")
@pytest.mark.parametrize("command", [TUNE, FRONTS])
def test_a_storage_without_its_driver_names_the_driver(command, cwd, capsys) -> None:
    url = "mysql://u@127.0.0.1:1/db"
    _check(
        [*command, "--storage", url],
        f"exo-gym {command[0]}: error: --storage '{url}': the mysql driver is not installed (no Python module "
        "'MySQLdb'; pip install mysqlclient), or use sqlite:///FILE",
        cwd,
        capsys,
    )


@pytest.mark.parametrize("command", [TUNE, FRONTS])
def test_another_applications_sqlite_file_is_refused_untouched(command, cwd, tmp_path_factory, capsys) -> None:
    db = tmp_path_factory.mktemp("other") / "places.sqlite"
    con = sqlite3.connect(db)
    con.execute("CREATE TABLE studies (x TEXT)")
    con.commit()
    con.close()
    data = db.read_bytes()
    _check(
        [*command, "--storage", f"sqlite:///{db}"],
        f"exo-gym {command[0]}: error: --storage 'sqlite:///{db}': {db} is another application's database (tables "
        "studies; no Optuna 'version_info'); give a new file or an Optuna storage",
        cwd,
        capsys,
    )
    assert db.read_bytes() == data


@pytest.mark.parametrize("command", [TUNE, FRONTS])
def test_a_storage_optuna_fails_on_is_one_line(command, cwd, tmp_path_factory, capsys) -> None:
    """A file that looks like Optuna's but is not: Optuna's own error (StorageInternalError, SQLAlchemy's) as one
    line."""
    db = tmp_path_factory.mktemp("half") / "optuna.db"
    con = sqlite3.connect(db)
    con.execute("CREATE TABLE version_info (x TEXT)")
    con.execute("CREATE TABLE studies (x TEXT)")
    con.commit()
    con.close()
    line = _error_line([*command, "--storage", f"sqlite:///{db}"], capsys)
    prefix = f"exo-gym {command[0]}: error: --storage sqlite:///{db}: cannot open the study storage ("
    assert line.startswith(prefix), line
    assert not (cwd / "runs").exists()


@pytest.mark.parametrize("url", ["sqlite://", "sqlite:///:memory:"])
@pytest.mark.parametrize("command", [TUNE, FRONTS])
def test_an_in_memory_storage_is_refused_where_a_second_run_resumes(command, url, cwd, capsys) -> None:
    _check(
        [*command, "--storage", url],
        f"exo-gym {command[0]}: error: --storage '{url}' is an in-memory database: the studies would be lost when "
        "the command ends, and a second run resumes them from --storage; give a file, e.g. "
        "sqlite:///runs/tuning/optuna.db",
        cwd,
        capsys,
    )


def test_a_study_name_has_a_length_limit(cwd, capsys) -> None:
    _check(
        [*TUNE, "--study", LONG],
        "exo-gym tune: error: --study: study name 'aaaaaaaaaaaaaaaaaaaa'… is 300 characters long; at most 100: it "
        "names the report file OUT/<study>.json",
        cwd,
        capsys,
    )


@pytest.mark.parametrize(
    ("prefix", "line"),
    [
        (
            "../../evil",
            "--prefix: prefix '../../evil' must be a name (letters, digits, '_', '.', '-'; not starting with '.' or "
            "'-'), not a path",
        ),
        (LONG, "--prefix: prefix 'aaaaaaaaaaaaaaaaaaaa'… is 300 characters long; at most 100"),
        ("a" * 95, "--prefix: study name 'aaaaaaaaaaaaaaaaaaaa'… is 106 characters long; at most 100"),
    ],
)
def test_fronts_checks_its_prefix_as_tune_checks_study_names(prefix, line, cwd, capsys) -> None:
    reason = ": study names (PREFIX-FAMILY-sSEED) follow the rule of exo-gym tune --study"
    _check([*FRONTS, "--prefix", prefix], f"exo-gym fronts: error: {line}{reason}", cwd, capsys)


def test_tune_and_fronts_share_the_study_name_check() -> None:
    from exo_gym.experiments import fronts, tuning

    assert fronts.check_study_name is tuning.check_study_name
    assert tuning.check_study_name("a" * tuning.STUDY_NAME_MAX) is None
    assert tuning.check_study_name("a" * (tuning.STUDY_NAME_MAX + 1)) is not None


# 4. --resume of a run whose config.json is of the wrong shape, or with another seed


def _fake_run(path: Path, config: object) -> Path:
    """A run folder as claim_run_dir sees a trained one (marker, a model), with ``config`` as its config.json."""
    from agents.rundir import RunManifest

    path.mkdir()
    RunManifest.create(path)
    (path / "model.zip").write_bytes(b"model")
    (path / "config.json").write_text(config if isinstance(config, str) else json.dumps(config))
    return path


RUN_CONFIG = {
    "config": {"algo": "sac", "base": "vdc-nal-robust", "seed": 3, "env_kwargs": {"controller": "vdc-nal-robust"}},
    "env_id": "ExoArmResidual-v1",
}


@pytest.mark.parametrize(
    ("content", "shape"),
    [
        ("[1, 2]", "it is a JSON array"),
        ('{"config": "x"}', "its 'config' is a JSON string"),
        ("{}", "it has no 'config'"),
    ],
)
def test_a_resume_names_a_config_json_of_the_wrong_shape(content, shape, cwd, capsys) -> None:
    run = _fake_run(cwd / "run", content)
    _check(
        ["train", "--out", str(run), "--resume", "--timesteps", "100"],
        f"error: --resume: {run / 'config.json'} is not a run's config.json (a JSON object with the run's settings "
        f"under 'config'; {shape}); restore it, or start a new run",
        cwd,
        capsys,
    )


def test_a_resume_refuses_another_seed_and_keeps_the_runs_own(cwd, capsys, monkeypatch) -> None:
    run = _fake_run(cwd / "run", RUN_CONFIG)
    _check(
        ["train", "--out", str(run), "--resume", "--seed", "5"],
        f"error: --resume: the run in {run} trains with seed 3; it cannot continue with seed 5 (leave --seed out to "
        "keep the run's, or start a new run)",
        cwd,
        capsys,
    )
    import agents.training

    seen = {}

    def fake_train(cfg, _run):
        seen["seed"] = cfg.seed
        keys = ("env_id", "status", "num_timesteps", "resumed_from", "checkpoint", "model")
        return {**dict.fromkeys(keys), "status": "done", "disk": {"run_dir_bytes": 0}, "signal": 0}

    monkeypatch.setattr(agents.training, "train", fake_train)
    assert main(["train", "--out", str(run), "--resume", "--no-progress"]) == 0
    assert seen == {"seed": 3}  # no --seed: the run's own

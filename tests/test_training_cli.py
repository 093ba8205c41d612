"""The training, headline and evaluation scripts check their arguments before any work and document every option."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from agents.cli import command_main


def _option_entries(help_text: str) -> dict[str, str]:
    """Option → its help entry, from argparse's help text."""
    body = help_text.split("options:", 1)[1]
    entries = re.split(r"\n  (?=-)", "\n" + body)
    return {e.split()[0].rstrip(","): " ".join(e.split()) for e in entries if e.strip().startswith("-")}


@pytest.mark.parametrize("parser_of", ["train", "headline"])
def test_every_option_has_help_with_its_default(parser_of: str) -> None:
    """Every option has help; one with a value default shows it once; a None default is explained in words."""
    if parser_of == "train":
        pass
    from agents.cli import parser as parser_of_command

    parser = parser_of_command(parser_of)
    text = parser.format_help()
    entries = _option_entries(text)
    assert {"--seed", "--out"} <= set(entries)
    for action in parser._actions:
        if not action.option_strings or action.option_strings[0] == "-h":
            continue
        entry = entries[action.option_strings[0]]
        statements = re.findall(r"\(default\b|\bdefault:|\(None:", entry)
        assert len(entry.split()) > len(action.option_strings) + 1, entry  # a help text
        if action.default is not None and action.default is not False:
            assert len(statements) == 1, entry
        else:
            assert len(statements) <= 1, entry
        if action.default is None and action.nargs != 0 and action.dest not in ("controller", "seeds"):
            assert "(None:" in entry or "default" in entry, entry
    assert "The library behind" not in text and "``" not in text  # no library docstring


def test_train_script_refuses_an_untrained_model(tmp_path: Path, capsys) -> None:
    """--learning-starts 2000 given with --timesteps 500: an error, not an untrained model.zip."""
    argv = ["--timesteps", "500", "--learning-starts", "2000", "--out", str(tmp_path / "r"), "--no-progress"]
    assert command_main("train")(argv) == 2
    assert "learning_starts: 2000 must be < the run's timesteps (500)" in capsys.readouterr().err
    assert not (tmp_path / "r").exists()


def test_a_short_run_lowers_the_yamls_learning_starts_and_says_so(tmp_path: Path, capsys) -> None:
    """--timesteps below the YAML's learning_starts (2000): lowered to half the budget with a note, and the run
    trains (its model learned from 150 of its 300 steps)."""
    import json

    out = tmp_path / "r"
    argv = [
        "--timesteps",
        "300",
        "--out",
        str(out),
        "--no-progress",
        "--eval-freq",
        "300",
        "--eval-episodes",
        "1",
        "--duration",
        "0.5",
    ]
    assert command_main("train")(argv) == 0
    assert "learning_starts lowered from 2000 (the hyperparameters) to 150" in capsys.readouterr().err
    cfg = json.loads((out / "config.json").read_text())
    assert cfg["hyperparams"]["learning_starts"] == 150 and (out / "model.zip").exists()


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--episodes", "0"], "--episodes must be >= 1, got 0"),
        (["--out", "FILE"], "exists and is not a directory"),
        (["--out", "FILE/sub"], "is not a writable directory"),
        (["--agent", "/nonexistent"], "--agent /nonexistent: /nonexistent is not a training run"),
    ],
)
def test_evaluate_baseline_checks_arguments_before_evaluating(tmp_path: Path, monkeypatch, capsys, argv, message):
    import exo_gym.experiments.evaluation as evaluation
    from agents.cli import command_main

    evaluate_baseline = command_main("evaluate")

    def must_not_run(*_a, **_k):
        raise AssertionError("the evaluation ran before the arguments were checked")

    monkeypatch.setattr(evaluation, "run", must_not_run)
    (tmp_path / "FILE").write_text("results of another run")
    argv = [a.replace("FILE", str(tmp_path / "FILE")) for a in argv]
    default_out = [] if "--out" in argv else ["--out", str(tmp_path / "o")]
    with pytest.raises(SystemExit) as exit_:
        evaluate_baseline([*argv, "--no-plots", "--no-progress", *default_out])
    assert exit_.value.code == 2
    assert message in capsys.readouterr().err
    assert (tmp_path / "FILE").read_text() == "results of another run"


def test_headline_checks_arguments_before_training(tmp_path: Path, capsys) -> None:
    from agents.cli import command_main

    main = command_main("headline")

    with pytest.raises(SystemExit):
        main(["--episodes", "0", "--out", str(tmp_path)])
    assert "--episodes must be >= 1" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["--timesteps", "1000", "--out", str(tmp_path / "h")])
    assert "learning_starts: 2000 must be < the run's timesteps (1000)" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["--skip-train", "--out", str(tmp_path)])
    assert "holds no trained agent" in capsys.readouterr().err
    run = tmp_path / "runs" / "sac_residual"
    run.mkdir(parents=True)
    (run / "config.json").write_text("{}")  # not a run (no marker): refused, not trained into
    with pytest.raises(SystemExit):
        main(["--out", str(tmp_path)])
    assert "sac_residual exists and is not a training run (no exo-gym-run.json)" in capsys.readouterr().err
    from agents.rundir import RunManifest

    RunManifest.create(run)
    with pytest.raises(SystemExit):
        main(["--out", str(tmp_path)])
    assert "already holds a training run; pass --force" in capsys.readouterr().err


def test_base_names_the_controller_that_runs(tmp_path: Path) -> None:
    """--base vdc-nal runs the paper's law and is named so everywhere: config.json (base and the env's controller),
    the TensorBoard folder, and the env the loaded agent rebuilds; the default is the residual env's own law."""
    import gymnasium as gym

    from agents.cli import command_main
    from agents.config import TrainConfig
    from agents.loading import load_agent

    main = command_main("train")
    from tests.training_helpers import tiny_hyperparams

    assert TrainConfig().base == "vdc-nal-robust" and TrainConfig().env_kwargs["controller"] == "vdc-nal-robust"
    assert TrainConfig(base="none").env_kwargs == {} and TrainConfig(base="none").env_id == "ExoArm-v1"
    with pytest.raises(ValueError, match="contradicts base='vdc-nal'"):
        TrainConfig(base="vdc-nal", env_kwargs={"controller": "vdc-nal-robust"})
    out = tmp_path / "run"
    rc = main(
        [
            "--base",
            "vdc-nal",
            "--timesteps",
            "64",
            "--hyperparams",
            tiny_hyperparams(tmp_path),
            "--out",
            str(out),
            "--eval-freq",
            "1000",
            "--checkpoint-freq",
            "1000",
            "--episode-duration",
            "0.3",
            "--no-progress",
        ]
    )
    assert rc == 0
    config = json.loads((out / "config.json").read_text())
    assert config["config"]["base"] == "vdc-nal" and config["config"]["env_kwargs"]["controller"] == "vdc-nal"
    assert [p.name for p in (out / "tb").iterdir()] == ["sac_vdc-nal_1"]
    agent = load_agent(out)
    env = gym.make(agent.env_id, **agent.env_kwargs).unwrapped
    assert env.controller_name == "vdc-nal"
    env.close()


def test_a_run_made_before_base_named_its_controller_is_not_resumed_under_another_law(tmp_path: Path) -> None:
    from agents.config import TrainConfig

    (tmp_path / "config.json").write_text(json.dumps({"config": {"base": "vdc-nal", "env_kwargs": {}}}))
    for base in ("vdc-nal", "vdc-nal-robust"):
        with pytest.raises(ValueError, match="ran vdc-nal-robust|default controller, vdc-nal-robust"):
            TrainConfig(base=base, out=str(tmp_path), resume=True)


def test_the_env_version_of_a_run(tmp_path: Path) -> None:
    """A new run trains on v1 (the strapped wearer) unless told v0 or v2; a resume keeps the run's own version (a run
    made before versions trained on v0) and refuses another; the v1 envs use v0's bundled hyperparameters."""
    import json

    from agents.config import TrainConfig, load_hyperparams

    assert TrainConfig().env_id == "ExoArmResidual-v1" and TrainConfig(version="v0").env_id == "ExoArmResidual-v0"
    assert TrainConfig(base="none", version="v0").env_id == "ExoArm-v0"
    assert TrainConfig(version="v2").env_id == "ExoArmResidual-v2"  # v1 on the exo's drives and encoders
    with pytest.raises(ValueError, match="version must be one of"):
        TrainConfig(version="v3")
    run = tmp_path / "old"
    run.mkdir()
    (run / "config.json").write_text(json.dumps({"config": {"base": "vdc-nal-robust"}, "env_id": "ExoArmResidual-v0"}))
    assert TrainConfig(out=str(run), resume=True).env_id == "ExoArmResidual-v0"
    with pytest.raises(ValueError, match="trains on ExoArmResidual-v0; it cannot continue on ExoArmResidual-v1"):
        TrainConfig(out=str(run), resume=True, version="v1")
    assert load_hyperparams("ExoArmResidual-v1", "sac") == load_hyperparams("ExoArmResidual-v0", "sac")


def test_every_registered_id_has_its_hyperparameter_file() -> None:
    """agents/hyperparams/<id>.yml for every registered ExoArm id (zoo style: the file is named for the id); the v1
    and v2 files hold the values of the v0 file of the same kind (the same spaces and reward)."""
    import gymnasium as gym

    import exo_gym  # noqa: F401  (registers the envs)
    from agents.config import read_hyperparams_file

    ids = sorted(k for k in gym.registry if k.startswith("ExoArm"))
    assert {"ExoArm-v0", "ExoArm-v1", "ExoArmResidual-v1", "ExoArm-v2"} <= set(ids)
    leading = ("ExoArmTransparency", "ExoArmAssistance")  # no v0: a residual over a base, as ExoArmResidual-v0
    for env_id in ids:
        data, where = read_hyperparams_file(env_id)
        assert where == f"agents/hyperparams/{env_id}.yml"
        name = env_id.rsplit("-", 1)[0]
        assert data == read_hyperparams_file(("ExoArmResidual" if name in leading else name) + "-v0")[0], env_id


def test_train_numbers_its_runs_like_every_command(tmp_path: Path) -> None:
    """--out ending in '/' (the default runs/): a new numbered run inside it, residual_NNN (scratch_NNN with --base
    none), one above the highest; --resume needs the run itself; an --out without '/' is the run."""
    from agents.cli import parser
    from agents.cli.train import run_dir_of

    p = parser("train")
    out = f"{tmp_path}/"
    assert parser("train").get_default("out") == "runs/"
    assert run_dir_of(p, p.parse_args(["--out", out])) == str(tmp_path / "residual_001")
    (tmp_path / "residual_001").mkdir()
    assert run_dir_of(p, p.parse_args(["--out", out])) == str(tmp_path / "residual_002")
    assert run_dir_of(p, p.parse_args(["--out", out, "--base", "none"])) == str(tmp_path / "scratch_001")
    assert run_dir_of(p, p.parse_args(["--out", str(tmp_path / "r")])) == str(tmp_path / "r")
    with pytest.raises(SystemExit):
        run_dir_of(p, p.parse_args(["--out", out, "--resume"]))

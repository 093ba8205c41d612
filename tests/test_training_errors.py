"""Every case of a silent fallback or an unhelpful error gives a clear error (or the right behaviour) instead."""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

import pytest

from agents import load_agent
from agents.config import TrainConfig
from agents.training import latest_checkpoint, train
from tests.training_helpers import ENV_KWARGS, tiny_hyperparams


def _cfg(tmp_path: Path, out: str = "run", **kw) -> TrainConfig:
    numbered = "/" if out.endswith("/") else ""  # kept as given: "/" or not, --out means the same
    base = dict(
        out=str(tmp_path / out) + numbered,
        hyperparams=tiny_hyperparams(tmp_path),
        eval_freq=1000,
        eval_episodes=1,
        checkpoint_freq=64,
        env_kwargs=ENV_KWARGS,
        progress_bar=False,
        timesteps=128,
    )
    return TrainConfig(**{**base, **kw})


def _yaml(tmp_path: Path, text: str) -> str:
    path = tmp_path / "bad.yml"
    path.write_text(text)
    return str(path)


def test_yaml_syntax_error_names_file_and_line(tmp_path: Path) -> None:
    path = _yaml(tmp_path, "sac:\n  buffer_size: 100\n  gamma: [0.9\n")
    with pytest.raises(ValueError, match=re.escape(path) + r": line 4, column 1: YAML syntax error"):
        train(_cfg(tmp_path, hyperparams=path))


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("42\n", "the top level must be a mapping of algorithm names .* got int 42"),
        ("sac: 5\n", "section 'sac' must be a mapping of hyperparameter names to values, got int 5"),
        ("dqn: {}\nsac: {}\n", r"unknown algorithm section\(s\) \['dqn'\]"),
    ],
)
def test_yaml_of_the_wrong_shape(tmp_path: Path, text: str, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        train(_cfg(tmp_path, hyperparams=_yaml(tmp_path, text)))


def test_every_schema_problem_in_one_message_before_anything_is_built(tmp_path: Path) -> None:
    path = _yaml(tmp_path, "sac:\n  buffer_size: -1\n  learning_starts: 500\n  gamma: 2\n  n_stepz: 3\n")
    with pytest.raises(ValueError) as err:
        train(_cfg(tmp_path, hyperparams=path, timesteps=300))
    text = str(err.value)
    assert text.startswith(f"{path}, section 'sac': ")
    for problem in (
        "buffer_size: must be an integer > 0, got -1",
        "gamma: must be a number in (0, 1], got 2",
        "'n_stepz': not a SAC hyperparameter",
        "learning_starts: 500 must be < the run's timesteps (300)",
    ):
        assert problem in text
    assert not (tmp_path / "run").exists()  # nothing built or written


def test_existing_run_dir_needs_resume_or_force_and_numbered_runs(tmp_path: Path, capsys) -> None:
    train(_cfg(tmp_path))
    with pytest.raises(ValueError, match="already holds a training run; pass --resume to continue it, --force"):
        train(_cfg(tmp_path))
    (tmp_path / "run" / "eval" / "old.npz").write_bytes(b"x")  # a user's file inside the run
    again = train(_cfg(tmp_path, force=True, timesteps=64))
    assert again["num_timesteps"] == 64
    assert (tmp_path / "run" / "eval" / "old.npz").read_bytes() == b"x"  # not the run's: kept, and said so
    assert "--force: kept 1 file(s) the run did not write: eval/old.npz" in capsys.readouterr().out
    (tmp_path / "runs").mkdir()  # an existing folder that is not a run: numbered runs inside, with or without "/"
    first = train(_cfg(tmp_path, out="runs", timesteps=64))
    second = train(_cfg(tmp_path, out="runs/", timesteps=64))
    assert Path(first["model"]).parent == tmp_path / "runs" / "sac_001"
    assert Path(second["model"]).parent == tmp_path / "runs" / "sac_002"
    with pytest.raises(
        ValueError,
        match=r"--resume: .*runs/ is not a training run .* the newest run inside it is "
        r".*sac_002",
    ):
        train(_cfg(tmp_path, out="runs/", resume=True))
    with pytest.raises(ValueError, match="does not exist; train without --resume first"):
        train(_cfg(tmp_path, out="nothing", resume=True))
    assert not (tmp_path / "nothing").exists()


def _drop_from_newest(out: Path, kind: str, name: str) -> Path:
    """Remove one file of the newest checkpoint set, as a run that never saved it would have left it."""
    ckpt = latest_checkpoint(out)
    manifest = ckpt.path / "manifest.json"
    m = json.loads(manifest.read_text())
    del m["files"][kind]
    manifest.write_text(json.dumps(m))
    (ckpt.path / name).unlink()
    return ckpt.path


def test_resume_without_vecnormalize_is_an_error_unless_allowed(tmp_path: Path, capsys) -> None:
    train(_cfg(tmp_path))
    where = _drop_from_newest(tmp_path / "run", "vecnormalize_state", "vecnormalize.npz")
    with pytest.raises(
        ValueError, match=f"--resume from {where}: missing the VecNormalize statistics .*--allow-partial-resume"
    ):
        train(_cfg(tmp_path, resume=True, timesteps=192))
    done = train(_cfg(tmp_path, resume=True, timesteps=192, allow_partial_resume=True))
    assert done["num_timesteps"] == 192 and done["resumed_from"] == 128
    assert "continuing without (--allow-partial-resume)" in capsys.readouterr().err


def test_damaged_newest_checkpoint_is_skipped_naming_the_file(tmp_path: Path, capsys) -> None:
    train(_cfg(tmp_path))  # sets at 64 (model, VecNormalize) and 128 (+ replay buffer)
    model = latest_checkpoint(tmp_path / "run").files["model"]
    size = model.stat().st_size
    model.write_bytes(model.read_bytes()[: size // 3])
    with pytest.raises(ValueError, match="step_0000000064: missing the replay buffer"):
        train(_cfg(tmp_path, resume=True, timesteps=192))
    assert f"resume: skipping {model}: damaged ({size // 3} of {size} bytes)" in capsys.readouterr().err
    done = train(_cfg(tmp_path, resume=True, timesteps=192, allow_partial_resume=True))
    assert done["resumed_from"] == 64 and done["num_timesteps"] == 192
    kept = sorted(p.name for p in (tmp_path / "run" / "checkpoints").iterdir())
    assert kept == ["step_0000000128", "step_0000000128.skipped", "step_0000000192"]  # the damaged set kept aside
    assert (tmp_path / "run" / "checkpoints" / "step_0000000128.skipped" / "model.zip").stat().st_size == size // 3


def test_truncated_model_or_vecnormalize_names_the_file(tmp_path: Path) -> None:
    train(_cfg(tmp_path, timesteps=64))
    run = tmp_path / "run"
    vn = run / "vecnormalize.npz"
    vn.write_bytes(vn.read_bytes()[:100])
    with pytest.raises(ValueError, match=re.escape(f"{vn}: changed after the trainer wrote it")):
        load_agent(run)
    with pytest.raises(ValueError, match=re.escape(f"{vn}: not an exo-gym state file")):
        load_agent(run, trust=True)
    vn.unlink()
    with pytest.raises(ValueError, match=re.escape(f"{vn}: missing")):
        load_agent(run)
    model = run / "model.npz"
    model.write_bytes(model.read_bytes()[:500])
    with pytest.raises(ValueError, match=re.escape(f"{model}: changed after the trainer wrote it")):
        load_agent(run)
    with pytest.raises(ValueError, match=re.escape(f"{model}: not an exo-gym state file")):
        load_agent(run, trust=True)


def test_missing_tensorboard_prints_one_line(tmp_path: Path, monkeypatch, capsys) -> None:
    from agents.training import _tensorboard_dir

    assert _tensorboard_dir(tmp_path) == str(tmp_path / "tb")  # a dependency: installed with the project
    monkeypatch.setitem(sys.modules, "torch.utils.tensorboard", None)
    assert _tensorboard_dir(tmp_path) is None
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "tensorboard is not installed" in err


def test_resume_with_another_algo_or_env_count_is_refused(tmp_path: Path) -> None:
    train(_cfg(tmp_path, timesteps=64))
    with pytest.raises(ValueError, match=r"the run in .* has n_envs=1, this one 2"):
        train(_cfg(tmp_path, resume=True, n_envs=2))
    with pytest.raises(ValueError, match=r"has algo='sac', this one 'td3'"):
        train(_cfg(tmp_path, resume=True, algo="td3"))

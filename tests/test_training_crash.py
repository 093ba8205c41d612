"""A training process killed (SIGKILL) mid checkpoint write or mid training, or stopped by SIGTERM: --resume
continues from the newest complete checkpoint, the history stays on one step axis, no worker outlives it."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np

from agents.checkpoints import find_resumable
from agents.state_io import read_npz
from tests.training_helpers import (
    PAUSE_SCRIPT,
    alive,
    children,
    run_cli,
    subprocess_env,
    tensorboard_steps,
    tiny_hyperparams,
    train_cli,
    wait_for,
)


def _monitor_steps(out: Path) -> list[int]:
    """Steps of the episodes of every monitor CSV (sum of the "l" column)."""
    totals = []
    for f in sorted((out / "monitor").glob("*.monitor.csv")):
        lines = f.read_text().splitlines()
        assert lines[1] == "r,l,t"
        totals.append(sum(int(line.split(",")[1]) for line in lines[2:]))
    return totals


def _buffer_size(ckpt) -> int:
    """Transitions in a checkpoint's replay buffer (rows × envs), from its arrays (``replay_buffer.npz``)."""
    arrays, meta = read_npz(ckpt.files["replay_buffer_state"].read_bytes(), str(ckpt.path), "replay_buffer")
    n_envs = arrays["array/observations"].shape[1]
    return (meta["size"] if meta["full"] else meta["pos"]) * n_envs


def test_sigkill_during_checkpoint_write_then_resume(tmp_path: Path) -> None:
    out, hp = tmp_path / "run", tiny_hyperparams(tmp_path)
    marker = tmp_path / "paused"
    cmd = [
        sys.executable,
        str(PAUSE_SCRIPT),
        "replay_buffer_state",
        "200",
        str(marker),
        *train_cli(out, hp, "--timesteps", "400")[2:],
    ]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=subprocess_env())
    wait_for(marker.exists, proc=proc)  # half of step 200's replay buffer is on disk
    proc.kill()
    proc.wait()
    partial = Path(marker.read_text())
    assert partial.exists() and partial.stat().st_size > 0 and not (partial.parent / "manifest.json").exists()
    ckpt, skipped = find_resumable(out / "checkpoints")
    assert ckpt.steps == 100 and "step_0000000200: incomplete" in skipped[0]

    done = run_cli(train_cli(out, hp, "--timesteps", "400", "--resume"), env=subprocess_env())
    assert done.returncode == 0, done.stderr
    assert "resume: skipping" in done.stderr and "step_0000000200: incomplete" in done.stderr
    assert f"resume: deleted the incomplete {partial.parent}" in done.stderr
    assert f"resume: from {out / 'checkpoints' / 'step_0000000100'} (100 steps)" in done.stdout
    summary = json.loads((out / "config.json").read_text())
    assert summary["num_timesteps"] == 400 and summary["resumed_from"] == 100
    evals = np.load(out / "eval" / "evaluations.npz")
    assert evals["timesteps"].tolist() == [100, 200, 300, 400]  # the killed run's 200 replaced, nothing doubled
    assert np.load(out / "eval" / "pos_rmse.npz")["timesteps"].tolist() == [100, 200, 300, 400]
    (steps,) = _monitor_steps(out)
    assert 400 - 2 * 30 < steps <= 400  # every episode once; at most the episode in progress at each stop lost
    final, _ = find_resumable(out / "checkpoints")
    assert final.steps == 400 and _buffer_size(final) == 400
    # TensorBoard: one curve over the whole run, the killed process's evaluation at 200 purged
    assert tensorboard_steps(out, "eval/mean_reward") == [100, 200, 300, 400]
    assert not list(out.rglob(".*.tmp-*")), "temporary files left behind"
    assert not (out / "checkpoints" / "step_0000000100" / "replay_buffer.npz").exists()  # pruned


def test_sigkill_during_training_then_resume_and_no_orphan_workers(tmp_path: Path) -> None:
    out, hp = tmp_path / "run", tiny_hyperparams(tmp_path)
    proc = subprocess.Popen(
        train_cli(out, hp, "--timesteps", "100000", "--n-envs", "2"),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=subprocess_env(),
    )
    wait_for(lambda: (out / "checkpoints" / "step_0000000200" / "manifest.json").exists(), proc=proc)
    workers = children(proc.pid)
    assert len(workers) == 2 and all(alive(w) for w in workers)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    wait_for(lambda: not any(alive(w) for w in workers), timeout=20)  # PR_SET_PDEATHSIG
    ckpt, _ = find_resumable(out / "checkpoints")
    evaluated = np.load(out / "eval" / "evaluations.npz")["timesteps"]
    assert ckpt.steps >= 200 and evaluated.max() - ckpt.steps <= 100  # at most one checkpoint interval lost
    target = ckpt.steps + 100
    done = run_cli(train_cli(out, hp, "--timesteps", str(target), "--n-envs", "2", "--resume"), env=subprocess_env())
    assert done.returncode == 0, done.stderr
    assert f"({ckpt.steps} steps)" in done.stdout
    t = np.load(out / "eval" / "evaluations.npz")["timesteps"]
    assert t[0] == 100 and t[-1] == target and np.all(np.diff(t) == 100)  # one step axis, no gap, no repeat
    assert all(target // 2 - 2 * 30 < s <= target // 2 for s in _monitor_steps(out))
    final, _ = find_resumable(out / "checkpoints")
    assert final.steps == target and _buffer_size(final) == target


def test_sigterm_saves_a_checkpoint_and_closes_the_workers(tmp_path: Path) -> None:
    out, hp = tmp_path / "run", tiny_hyperparams(tmp_path)
    proc = subprocess.Popen(
        train_cli(out, hp, "--timesteps", "100000", "--n-envs", "2", "--checkpoint-freq", "100000"),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=subprocess_env(),
    )
    wait_for(lambda: (out / "eval" / "evaluations.npz").exists(), proc=proc)
    workers = children(proc.pid)
    assert len(workers) == 2
    proc.send_signal(signal.SIGTERM)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 128 + signal.SIGTERM, stderr
    assert "SIGTERM: saving a checkpoint" in stdout
    summary = json.loads((out / "config.json").read_text())
    assert summary["status"] == "interrupted"
    ckpt, skipped = find_resumable(out / "checkpoints")
    assert not skipped and ckpt is not None and ckpt.steps >= 100 and _buffer_size(ckpt) == ckpt.steps
    assert not any(alive(w) for w in workers)
    assert os.path.exists(out / "model.zip")

"""Where a run writes: auto-numbered run directories and no silent overwrite of an earlier run.

``--out runs/`` (ending in a path separator) means "a new run under runs/": ``runs/<algo>_001``, ``_002``, …
(rl-baselines3-zoo numbers its log folders the same way). Any other ``--out`` is the run directory itself; if
it already holds a run, training into it needs ``--resume`` (continue) or ``--force`` (start over, the old
files are removed).
"""

from __future__ import annotations

import os
import re
import shutil
from pathlib import Path

RUN_FILES = ("config.json", "model.zip", "checkpoints", "eval", "monitor", "tb", "best", "vecnormalize.pkl")


def next_numbered_run(parent: Path, algo: str) -> Path:
    """``parent/<algo>_NNN`` with NNN one above the highest existing number (001 for the first)."""
    pattern = re.compile(rf"^{re.escape(algo)}_(\d+)$")
    found = parent.glob(f"{algo}_*") if parent.is_dir() else []
    numbers = [int(m.group(1)) for p in found if (m := pattern.match(p.name))]
    return parent / f"{algo}_{max(numbers, default=0) + 1:03d}"


def holds_run(path: Path) -> bool:
    """Whether ``path`` already holds files of a training run."""
    return path.is_dir() and any((path / name).exists() for name in RUN_FILES)


def resolve_run_dir(out: str, algo: str, resume: bool, force: bool) -> Path:
    """The run directory for ``--out``; raises ValueError when the run would silently overwrite another."""
    if resume and force:
        raise ValueError("--resume and --force exclude each other (continue the run, or start it over)")
    numbered = out.endswith(("/", os.sep))
    path = Path(out)
    if numbered:
        if resume:
            raise ValueError(f"--resume needs the run directory itself (e.g. {next_numbered_run(path, algo)}), "
                             f"not the parent {out}")  # fmt: skip
        return next_numbered_run(path, algo)
    if path.exists() and not path.is_dir():
        raise ValueError(f"--out {out} is a file, not a directory")
    if resume:
        if not holds_run(path):
            raise ValueError(f"--resume: {out} holds no training run; train without --resume first")
        return path
    if holds_run(path):
        if not force:
            raise ValueError(
                f"--out {out} already holds a training run; pass --resume to continue it, --force to start it "
                f"over (its files are deleted), or an --out ending in '/' for a new numbered run"
            )
        for name in RUN_FILES:
            p = path / name
            if p.is_dir():
                shutil.rmtree(p)
            elif p.exists():
                p.unlink()
    return path

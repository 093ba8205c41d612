"""Crash-safe, bounded checkpoints of a training run: ``OUT/checkpoints/step_<N>/``.

A checkpoint set is a directory holding ``model.zip``, ``replay_buffer.pkl`` (off-policy algorithms),
``vecnormalize.pkl`` (normalised observations) and ``manifest.json``, which names every file with its size
and SHA-256 and the step count. Every file is written to a temporary name, fsynced and renamed into place;
the manifest is written last, so a set without a manifest (or whose files do not match it) is incomplete and
``find_resumable`` falls back past it to the newest complete one, saying which file was wrong. The model and
the buffer are pickles: a resume reads each file once and checks it against the manifest's SHA-256 before
unpickling it (``verified_read``), so only what the trainer wrote is loaded (unless the user trusts the run).

Disk stays bounded: only the newest set keeps its replay buffer (older sets lose it once a newer set is
complete), only the ``keep`` newest sets are kept, and the buffer is saved without the empty preallocated
part of SB3's arrays (``trimmed_buffer_bytes``) and re-expanded on load.
"""

from __future__ import annotations

import copy
import hashlib
import io
import json
import os
import pickle
import re
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

MANIFEST = "manifest.json"
FILES = {
    "model": "model.zip",  # SB3's format (for SAC.load; holds cloudpickled entries: opened only with --trust)
    "model_state": "model.npz",  # agents.state_io: what a resume reads
    "replay_buffer": "replay_buffer.pkl",  # sets of an older exo-gym only (a pickle: --trust)
    "replay_buffer_state": "replay_buffer.npz",
    "vecnormalize": "vecnormalize.pkl",  # for VecNormalize.load (a pickle: --trust)
    "vecnormalize_state": "vecnormalize.npz",
}
BUFFER_KINDS = ("replay_buffer", "replay_buffer_state")
_SET = re.compile(r"^step_(\d+)$")
_TRIMMED_FORMAT = "exo-gym-trimmed-replay-buffer-1"


class WriteError(OSError):
    """A file of the run could not be written (e.g. the disk is full); the message names the file."""

    def __str__(self) -> str:
        return str(self.strerror)


def atomic_write(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file in the same directory, fsync, rename into place.

    On failure (a full disk, a read-only directory) the temporary file is removed and ``WriteError`` names
    ``path``; the file at ``path`` is unchanged."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        with tmp.open("wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except OSError as exc:
        try:
            tmp.unlink(missing_ok=True)
        except OSError:
            pass
        err = WriteError(exc.errno, f"cannot write {path} ({exc.strerror or exc})")
        err.filename = str(path)
        raise err from None
    _fsync_dir(path.parent)


def _fsync_dir(path: Path) -> None:
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def atomic_write_text(path: Path, text: str) -> None:
    atomic_write(Path(path), text.encode())


def _rows(buffer: Any) -> int:
    """Rows of the buffer's arrays holding data (+1: with ``optimize_memory_usage`` the next observation of the
    newest transition is in the following row)."""
    if buffer.full:
        return int(buffer.buffer_size)
    return min(int(buffer.pos) + 1, int(buffer.buffer_size))


def _per_row_attributes(buffer: Any) -> list[str]:
    names = []
    for name, value in vars(buffer).items():
        if isinstance(value, np.ndarray) and value.ndim >= 1 and value.shape[0] == buffer.buffer_size:
            names.append(name)
        elif (
            isinstance(value, dict)
            and value
            and all(
                isinstance(v, np.ndarray) and v.ndim >= 1 and v.shape[0] == buffer.buffer_size for v in value.values()
            )
        ):
            names.append(name)
    return names


def buffer_state_bytes(buffer: Any) -> bytes:
    """The buffer's filled rows as an ``.npz`` (``agents.state_io.buffer_bytes``: no pickle)."""
    from agents.state_io import buffer_bytes

    return buffer_bytes(buffer, _per_row_attributes(buffer), _rows(buffer))


def trimmed_buffer_bytes(buffer: Any) -> bytes:
    """Pickle of an SB3 replay buffer without the unfilled rows of its preallocated arrays."""
    rows = _rows(buffer)
    names = _per_row_attributes(buffer)
    light = copy.copy(buffer)
    for name in names:
        value = getattr(buffer, name)
        if isinstance(value, dict):
            setattr(light, name, {k: v[:rows] for k, v in value.items()})
        else:
            setattr(light, name, value[:rows])
    payload = {"format": _TRIMMED_FORMAT, "rows": rows, "per_row": names, "buffer": light}
    return pickle.dumps(payload, protocol=pickle.HIGHEST_PROTOCOL)


def expand_buffer(data: bytes) -> io.BytesIO:
    """The saved buffer as SB3's ``load_replay_buffer`` reads it (full-size arrays), from ``trimmed_buffer_bytes``."""
    payload = pickle.loads(data)
    if not isinstance(payload, dict) or payload.get("format") != _TRIMMED_FORMAT:
        raise ValueError("not a replay buffer written by agents.checkpoints")
    buffer, size = payload["buffer"], int(payload["buffer"].buffer_size)

    def grow(a: np.ndarray) -> np.ndarray:
        full = np.zeros((size, *a.shape[1:]), dtype=a.dtype)
        full[: len(a)] = a
        return full

    for name in payload["per_row"]:
        value = getattr(buffer, name)
        setattr(buffer, name, {k: grow(v) for k, v in value.items()} if isinstance(value, dict) else grow(value))
    return io.BytesIO(pickle.dumps(buffer, protocol=pickle.HIGHEST_PROTOCOL))


def full_buffer_nbytes(buffer: Any) -> int:
    """Bytes of the buffer's arrays when every row is filled (what SB3's own save_replay_buffer writes)."""
    total = 0
    for name in _per_row_attributes(buffer):
        value = getattr(buffer, name)
        total += sum(v.nbytes for v in value.values()) if isinstance(value, dict) else value.nbytes
    return int(total)


def model_bytes(model: Any) -> bytes:
    f = io.BytesIO()
    model.save(f)
    return f.getvalue()


@dataclass
class CheckpointSet:
    """One complete checkpoint: its directory, step count and the files present (kind → path)."""

    path: Path
    steps: int
    files: dict[str, Path] = field(default_factory=dict)
    sha256: dict[str, str] = field(default_factory=dict)  # kind -> the manifest's SHA-256 (empty with trust)


def verified_read(f: Path, sha256: str | None) -> bytes:
    """``f``'s bytes, read once and checked against ``sha256`` (None: not checked) before anything parses them,
    so a file swapped after ``check_set`` is never unpickled."""
    data = Path(f).read_bytes()
    if sha256 is not None and hashlib.sha256(data).hexdigest() != sha256:
        raise ValueError(f"{f}: changed since its checkpoint set was checked (SHA-256 differs from its manifest)")
    return data


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with path.open("rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def remove_set(path: Path) -> None:
    """Delete a checkpoint set's own files (``FILES``, the manifest, their atomic-write temporaries) and the folder
    if that leaves it empty; anything else in it (a user's file) stays, and so does the folder. A symbolic link is
    removed, never followed."""
    path = Path(path)
    if path.is_symlink():
        path.unlink()
        return
    if not path.is_dir():
        return
    names = (*FILES.values(), MANIFEST)
    for p in path.iterdir():
        if (p.name in names or any(p.name.startswith(f".{n}.tmp-") for n in names)) and not p.is_dir():
            p.unlink(missing_ok=True)
    try:
        path.rmdir()
    except OSError:
        pass  # not empty: a file that is not the set's


def set_dirs(root: Path) -> list[tuple[int, Path]]:
    """(steps, directory) of every ``step_<N>`` directory under ``root``, newest first."""
    if not root.is_dir():
        return []
    found = [(int(m.group(1)), p) for p in root.iterdir() if p.is_dir() and (m := _SET.match(p.name))]
    return sorted(found, reverse=True)


def check_set(path: Path, trust: bool = False) -> tuple[CheckpointSet | None, str]:
    """The set in ``path`` if it is complete, else None and why (naming the file). A file whose SHA-256 differs
    from the manifest (damaged, or changed after it was written) makes the set unusable unless ``trust``."""
    manifest = path / MANIFEST
    if not manifest.exists():
        return None, f"{path}: incomplete (no {MANIFEST}: its write was interrupted)"
    try:
        m = json.loads(manifest.read_text())
        steps, entries = int(m["steps"]), dict(m["files"])
    except (ValueError, KeyError, TypeError) as exc:
        return None, f"{manifest}: damaged ({exc})"
    files = {}
    for kind, e in entries.items():
        f = path / e["name"]
        if not f.exists():
            return None, f"{f}: missing (listed in {manifest})"
        size = f.stat().st_size
        if size != int(e["bytes"]):
            return None, f"{f}: damaged ({size} of {e['bytes']} bytes)"
        if not trust and _sha256(f) != e["sha256"]:
            return None, (
                f"{f}: damaged or changed after it was written (SHA-256 differs from {manifest}; "
                "--trust loads it anyway)"
            )
        files[kind] = f
    sums = {} if trust else {k: str(e["sha256"]) for k, e in entries.items()}
    return CheckpointSet(path, steps, files, sums), ""


def find_resumable(root: Path, trust: bool = False) -> tuple[CheckpointSet | None, list[str]]:
    """The newest complete set under ``root`` and a message for every newer set skipped."""
    skipped = []
    for _, path in set_dirs(root):
        found, why = check_set(path, trust)
        if found is not None:
            return found, skipped
        skipped.append(why)
    return None, skipped


def set_aside_newer(root: Path, steps: int) -> list[str]:
    """Clear the sets newer than ``steps`` (those a resume skipped) so the resumed run's own sets are the newest:
    an incomplete one (no manifest: an interrupted write) is deleted, a damaged one renamed ``step_<N>.skipped``
    for inspection. Returns what was done, one line each."""
    done = []
    for s, path in set_dirs(root):
        if s <= steps:
            continue
        if not (path / MANIFEST).exists():
            remove_set(path)
            done.append(f"deleted the incomplete {path}")
            continue
        target = path.with_name(f"{path.name}.skipped")
        if target.exists():
            remove_set(target)
        if target.exists():
            done.append(f"left the damaged {path} in place ({target} holds files that are not a checkpoint's)")
            continue
        path.rename(target)
        done.append(f"set the damaged {path} aside as {target}")
    return done


def write_checkpoint(root: Path, steps: int, parts: dict[str, bytes], keep: int) -> CheckpointSet:
    """Write one set (``parts``: kind → bytes, kinds of ``FILES``), then prune older sets (see module doc)."""
    path = Path(root) / f"step_{steps:010d}"
    if path.exists():  # a set of the same step left by an interrupted run: replace it
        remove_set(path)
    path.mkdir(parents=True, exist_ok=True)
    entries = {}
    for kind, data in parts.items():
        name = FILES[kind]
        atomic_write(path / name, data)
        entries[kind] = {"name": name, "bytes": len(data), "sha256": hashlib.sha256(data).hexdigest()}
    manifest = {"steps": int(steps), "files": entries, "written_unix": time.time()}
    atomic_write_text(path / MANIFEST, json.dumps(manifest, indent=2))
    prune(Path(root), keep)
    return CheckpointSet(
        path, steps, {k: path / e["name"] for k, e in entries.items()}, {k: e["sha256"] for k, e in entries.items()}
    )


def prune(root: Path, keep: int) -> None:
    """Keep the ``keep`` newest complete sets, the replay buffer only in the newest; drop incomplete older sets."""
    sets = set_dirs(root)
    newest_complete = next((s for s, p in sets if (p / MANIFEST).exists()), None)
    if newest_complete is None:
        return
    kept = 0
    for steps, path in sets:
        manifest = path / MANIFEST
        if steps > newest_complete:
            continue  # newer than anything complete: leave it (it is not ours to judge yet)
        if not manifest.exists():
            remove_set(path)
            continue
        kept += 1
        if kept > keep:
            manifest.unlink()  # the set is incomplete from this moment, then removed
            remove_set(path)
            continue
        if kept > 1 and any((path / FILES[k]).exists() for k in BUFFER_KINDS):
            m = json.loads(manifest.read_text())
            for k in BUFFER_KINDS:
                m["files"].pop(k, None)
            m["replay_buffer_pruned"] = True
            atomic_write_text(manifest, json.dumps(m, indent=2))  # first the manifest, then the file
            for k in BUFFER_KINDS:
                (path / FILES[k]).unlink(missing_ok=True)


def dir_bytes(path: Path) -> int:
    """Bytes of all files under ``path``."""
    return sum(f.stat().st_size for f in Path(path).rglob("*") if f.is_file())


def warn(message: str) -> None:
    print(message, file=sys.stderr, flush=True)

"""What every command of exo-gym shares: the help formatter (one default per option) and the output directory.

Output: every command that writes files takes ``--out``; the default is ``runs/`` (``DEFAULT_OUT``), and an
``--out`` ending in a path separator means "a new numbered directory inside it" (``runs/baseline_001``,
``runs/baseline_002``, …), as ``--out runs/`` does for training runs. Any other ``--out`` is the directory itself.
So normal use never writes into the repository's ``results/``: only a command told ``--out results/…`` does
(``exo-gym results`` regenerates them all, ``agents/results.py``).

The checks every command shares (each returns why a value cannot be used, None if it can, and creates nothing; a
command turns the reason into its usage error before any work): ``check_output_dir`` (``--out``, ``--video``),
``check_duration`` (``--duration`` and the other episode lengths), ``check_seeds`` (a ``--seeds`` list),
``check_build`` (an env made once on the command's ``--xml-file``, MuJoCo's warnings of a failed load held back).
"""

from __future__ import annotations

import argparse
import os
import re
import tempfile
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

DEFAULT_OUT = "runs/"
"""The default ``--out`` of every command: a new numbered directory under ./runs/ (git-ignored)."""

OUT_HELP = "output directory; ending in '/': a new numbered directory inside it (OUT/{name}_NNN)"
"""The help text of ``--out`` (format with the command's directory name)."""


class HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """argparse's help with one default per option: ``(default: X)`` is appended unless the help already says
    what the default is (a ``default`` or ``(None: …)`` in the text), the default is None or False (a flag), or
    the option is required, which says ``(required)`` instead. The description keeps its line breaks."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if action.required and action.option_strings:
            return text if "(required)" in text else f"{text} (required)".strip()
        if re.search(r"\bdefault\b|\(None:", text, re.IGNORECASE) or "%(default)" in text:
            return text
        default = action.default
        if default is None or default is False or default is argparse.SUPPRESS or default == []:
            return text
        if not (action.option_strings or action.nargs in (argparse.OPTIONAL, argparse.ZERO_OR_MORE)):
            return text
        shown = " ".join(map(str, default)) if isinstance(default, list | tuple) else str(default)
        return f"{text} (default: {shown.replace('%', '%%')})".strip()


def numbered_dir(parent: Path, name: str) -> Path:
    """``parent/<name>_NNN`` with NNN one above the highest existing number (001 for the first)."""
    pattern = re.compile(rf"^{re.escape(name)}_(\d+)$")
    found = parent.glob(f"{name}_*") if parent.is_dir() else []
    numbers = [int(m.group(1)) for p in found if (m := pattern.match(p.name))]
    return parent / f"{name}_{max(numbers, default=0) + 1:03d}"


def resolve_out(out: str, name: str) -> Path:
    """The output directory of ``--out``: ``out`` itself, or, when it ends in a path separator, a new numbered
    directory ``out/<name>_NNN`` inside it (not created here)."""
    if not str(out).strip():
        raise ValueError("--out must be a directory path, got an empty string")
    if str(out).endswith(("/", os.sep)):
        return numbered_dir(Path(out), name)
    return Path(out)


def add_out(p: argparse.ArgumentParser, name: str, what: str = "") -> None:
    """``--out`` with the default ``runs/`` (a new numbered ``runs/<name>_NNN``)."""
    extra = f" ({what})" if what else ""
    p.add_argument(
        "--out",
        default=DEFAULT_OUT,
        metavar="DIR",
        help=OUT_HELP.format(name=name) + extra + f"; default: {DEFAULT_OUT}",
    )


DEFAULT_TIMESTEP = 0.001
"""The envs' default MuJoCo timestep (s), ``ExoArmEnv``'s ``timestep`` (tested equal), so that the duration check
imports no env."""


def check_output_dir(out: str | os.PathLike) -> str | None:
    """Why ``out`` cannot be an output directory (None if it can: a writable directory, or one that can be made in
    the nearest folder above it that exists). Nothing is created: the command makes it when it writes."""
    path = Path(out)
    if path.exists() and not path.is_dir():
        return f"{out} exists and is not a directory"
    probe = path
    while not probe.exists() and not probe.is_symlink() and probe.parent != probe:
        probe = probe.parent
    if not probe.is_dir():
        return f"{out} is not a writable directory ({probe} is not a directory)"
    try:  # what the command will do there: make a folder (``out`` is missing) or a file (it exists); then remove it
        if probe == path:
            with tempfile.TemporaryFile(dir=probe):
                pass
        else:
            os.rmdir(tempfile.mkdtemp(dir=probe))
    except OSError as exc:
        return f"{out} is not a writable directory ({probe}: {exc.strerror or exc})"
    return None


def check_duration(seconds: float, option: str = "--duration", timestep: float = DEFAULT_TIMESTEP) -> str | None:
    """Why ``seconds`` cannot be the length of an episode (None if it can): a finite number > 0 s, and at most
    ``exo_gym.options.MAX_EPISODE_SUBSTEPS`` substeps of ``timestep`` (the envs' own bound, checked here before
    any work instead of when the first env is made)."""
    from exo_gym.options import MAX_EPISODE_SUBSTEPS

    if not (isinstance(seconds, int | float) and seconds == seconds and 0 < seconds < float("inf")):
        return f"{option} must be a finite number > 0 s, got {seconds}"
    if seconds / timestep > MAX_EPISODE_SUBSTEPS:
        return (
            f"{option} must be <= {MAX_EPISODE_SUBSTEPS * timestep:g} s ({MAX_EPISODE_SUBSTEPS:,} substeps of "
            f"{timestep:g} s; an episode's tables are drawn at reset), got {seconds:g}"
        )
    return None


def check_seeds(seeds: Sequence[int], option: str = "--seeds") -> str | None:
    """Why ``seeds`` cannot be a list of seeds (None if it can): one entry per seed, each once (a repeated seed
    would run or train the same thing twice and count it twice)."""
    repeated = sorted({s for s in seeds if list(seeds).count(s) > 1})
    if repeated:
        listed = " ".join(map(str, seeds))
        return f"{option} must differ, got {listed} ({', '.join(map(str, repeated))} more than once)"
    return None


MUJOCO_LOG = "MUJOCO_LOG.TXT"
"""The file MuJoCo appends its warnings to, in the working directory."""


def check_build(build: Callable[[], Any], what: str) -> str | None:
    """Why ``build()`` (it makes an env, e.g. on a ``--xml-file``) fails: ``what`` and the error on one line; None
    if it succeeds (the env is closed). MuJoCo's warnings during the attempt are held back, so a file MuJoCo cannot
    load gives no extra line on stderr, and a ``MUJOCO_LOG.TXT`` the attempt created is removed."""
    import mujoco

    log = Path(MUJOCO_LOG)
    existed = log.exists()
    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(lambda _message: None)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            env = build()
        getattr(env, "close", lambda: None)()
    except (ValueError, TypeError, OSError) as exc:
        if not existed and log.exists():
            log.unlink(missing_ok=True)
        return f"{what}: {' '.join(str(exc).split())}"
    finally:
        mujoco.set_mju_user_warning(previous)
    return None


def checked_out(parser: argparse.ArgumentParser, out: str, name: str) -> str:
    """``resolve_out(out, name)`` for a command that writes there, checked (``check_output_dir``): a usage error
    otherwise, before any work. Nothing is created."""
    try:
        path = resolve_out(out, name)
    except ValueError as exc:
        parser.error(str(exc))
    if (why := check_output_dir(path)) is not None:
        parser.error(f"--out {why}")
    return str(path)

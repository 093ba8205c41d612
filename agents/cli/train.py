"""``exo-gym train``: train a residual (or from-scratch) SB3 agent on ExoArm.

Its parser and its run: ``run`` claims the run directory (its lock: a second writer exits at once, before torch
is even imported), checks the arguments and calls ``agents.training.train``.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from agents.cli import options
from agents.convergence import FLAT_EVALS, FLAT_PCT, add_flat_options  # noqa: F401  (re-exported, tested equal)
from controllers.registry import CONTROLLER_NAMES
from exo_gym.experiments.commandline import DEFAULT_OUT

if TYPE_CHECKING:
    from agents.base_gains import BaseGains
    from agents.config import TrainConfig
    from agents.rundir import RunDir

DESCRIPTION = """Train a residual RL agent on a controller (ExoArmResidual-v1, the strapped wearer, or with --env
ExoArm-v0 ExoArmResidual-v0; --base names the controller that runs, vdc-nal-robust by default), or RL from scratch
(--base none, ExoArm-v1 / ExoArm-v0).

Examples (exo-gym train = python scripts/train_residual.py):
    exo-gym train --algo sac --timesteps 60000 --out runs/sac_residual
    exo-gym train --algo sac --base vdc-nal --out runs/sac_paper_law      # the residual on the paper's law
    exo-gym train --algo sac --base none --timesteps 60000 --out runs/sac_scratch
    exo-gym train --out runs/sac_residual --timesteps 80000 --resume   # continue
    exo-gym train --timesteps 3000   # a new numbered run: runs/residual_001, then runs/residual_002, ...
    exo-gym train --base-gains results/tuning/vdc-nal.json --out runs/sac_on_tuned   # the base at tuned gains
    exo-gym train --base vdc-nal --controller-kwargs '{"K_B": 5.0, "k_a": 0.5}' --interaction-weight 0.1
    exo-gym train --timesteps 500000 --stop-when-flat --out runs/sac_long   # until the learning curve flattens

--base-gains FILE: a tuning report (JSON) with a "wearable_point" {"controller": NAME, "controller_kwargs":
{...}} (or an older report's "target" and "best_params"); its controller is the base unless --base says
otherwise (then they must agree); --controller-kwargs JSON adds or replaces gains. The gains are saved in
config.json (env_kwargs.controller_kwargs): --resume and agents.load_agent rebuild the env with them.
--stop-when-flat: stop when the best periodic-evaluation mean return improved by less than --flat-pct % over
the last --flat-evals evaluations (agents.convergence; config.json's learning_curve says it either way).

--out DIR/ (the default runs/): a new numbered run DIR/residual_NNN (DIR/scratch_NNN with --base none). --out DIR
(no trailing /): a run directory (it holds exo-gym-run.json, the trainer's marker) is
that run (--resume continues it, --force deletes the files it wrote and starts over); a DIR that does not exist
becomes a new run; an existing DIR that is not a run gets a new numbered run inside (DIR/<algo>_NNN). One
process at a time trains into a run (an exclusive lock; a second one exits at once, naming the first).
model.zip, vecnormalize.pkl and the replay buffer are pickles (loading one can run code): --resume checks each
against the SHA-256 the trainer recorded and refuses one that changed since (--trust: load it anyway).

Writes OUT/model.zip, OUT/vecnormalize.pkl, OUT/config.json (with the disk use), OUT/checkpoints/step_N/
(crash-safe; the replay buffer only in the newest), OUT/eval/evaluations.npz, OUT/eval/pos_rmse.npz,
OUT/monitor/*.monitor.csv and TensorBoard logs in OUT/tb. Ctrl-C (SIGINT) or SIGTERM saves a checkpoint and
stops; --resume continues from the newest complete checkpoint. Exit status 2: bad arguments or configuration
(or the run is in use), 1: a file could not be written (e.g. a full disk).
"""

ALGO_NAMES = ("sac", "td3", "ppo", "sac-lite", "sbx-sac", "sbx-crossq", "sbx-tqc")
"""``agents.algorithms.ALGOS``'s names (tested equal), so that the parser needs no torch."""
BASES = (*CONTROLLER_NAMES, "none")
"""``agents.config.BASES`` (tested equal), from the controller registry, which imports no torch."""
DEFAULT_BASE = "vdc-nal-robust"
"""``agents.config.DEFAULT_BASE`` (tested equal)."""


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``exo-gym train``."""
    p.add_argument(
        "--algo",
        choices=ALGO_NAMES,
        default="sac",
        help="RL algorithm (agents/algorithms.py; sac-lite: SB3 SAC with fewer gradient steps per env step; "
        "sbx-*: SBX, the JAX port, pip install 'exo-gym[fast]')",
    )
    p.add_argument(
        "--env",
        choices=("ExoArm-v1", "ExoArm-v0", "ExoArm-v2"),
        default=None,
        help="the wearer: ExoArm-v1 (strapped in; ExoArmResidual-v1 under a controller), ExoArm-v2 (the same on the "
        "exo's drives and encoders) or ExoArm-v0 (the paper's payload wearer) (None: v1 for a new run, the run's "
        "own with --resume)",
    )
    p.add_argument(
        "--base",
        choices=BASES,
        default=None,
        metavar="CONTROLLER",
        help=f"the low-level controller under the residual agent, the one that runs and names the run in "
        f"config.json and the TensorBoard folder (tb/<algo>_<base>_1): one of {', '.join(BASES)}; "
        f"none: RL from scratch on ExoArm-v1/v0 (None: the controller of --base-gains, else {DEFAULT_BASE}, "
        "the residual env's default; vdc-nal is the paper's law)",
    )
    p.add_argument(
        "--base-gains",
        default=None,
        metavar="FILE",
        help="the base's gains from a tuning report (JSON): its wearable_point's controller and controller_kwargs, "
        "or an older report's target and best_params (None: the base's default gains)",
    )
    p.add_argument(
        "--controller-kwargs",
        default=None,
        metavar="JSON",
        help='the base\'s gains as a JSON object, e.g. \'{"K_B": 5.0, "k_a": 0.5}\' (lists for per-link '
        "gains); its keys replace those of --base-gains (None: the gains of --base-gains, else the default ones)",
    )
    p.add_argument(
        "--interaction-weight",
        type=float,
        default=None,
        help="weight of the reward's interaction-force term (the env's interaction_force_weight, >= 0: the step's "
        "mean-square exo-person force in (10 N)^2; None: the env's default, 0)",
    )
    add_flat_options(
        p,
        "stop training once the learning curve is flat (see --flat-pct, --flat-evals; agents.convergence)",
    )
    p.add_argument("--timesteps", type=int, default=None, help="total env steps (None: the YAML's n_timesteps)")
    options.seed(
        p,
        "training seed (model and training episodes) (None: 0 for a new run, the run's own with --resume, "
        "which refuses another)",
        default=None,
    )
    p.add_argument("--n-envs", type=int, default=None, help="parallel training envs (None: the YAML's n_envs or 1)")
    p.add_argument(
        "--out",
        default=DEFAULT_OUT,
        metavar="DIR",
        help="run directory; ending in '/': a new numbered run inside it, OUT/residual_NNN (OUT/scratch_NNN with "
        "--base none), as every command numbers its output; otherwise a run: that run; missing: a new run; another "
        "folder: a new numbered run OUT/<algo>_NNN inside it",
    )
    p.add_argument("--resume", action="store_true", help="continue from the newest complete checkpoint in --out")
    p.add_argument(
        "--trust",
        action="store_true",
        help="--resume from checkpoint files even if they changed after they were written (pickles: "
        "only for runs you trust)",
    )
    p.add_argument(
        "--allow-partial-resume",
        action="store_true",
        help="resume even if the VecNormalize statistics or the replay buffer are missing",
    )
    p.add_argument(
        "--force",
        action="store_true",
        help="start the run in --out over (only the files it wrote are deleted; a folder that is not a run is refused)",
    )
    p.add_argument(
        "--learning-starts",
        type=int,
        default=None,
        help="off-policy algorithms: env steps before learning starts (None: the YAML's)",
    )
    p.add_argument("--keep-checkpoints", type=int, default=2, help="newest checkpoint models kept")
    p.add_argument("--hyperparams", default=None, help="YAML file (None: agents/hyperparams/<env>.yml)")
    p.add_argument("--eval-freq", type=int, default=5000, help="env steps between periodic evaluations")
    p.add_argument("--eval-episodes", type=int, default=3, help="held-out episodes per periodic evaluation")
    p.add_argument("--checkpoint-freq", type=int, default=10000, help="env steps between checkpoints")
    p.add_argument(
        "--human",
        choices=("intent", "passive", "none"),
        default=None,
        help="human mode of the env (None: the env's default)",
    )
    p.add_argument(
        "--episode-duration",
        "--duration",
        type=float,
        default=None,
        help="simulated seconds per episode (None: the env's default; short for smoke runs)",
    )
    p.add_argument(
        "--residual-scale",
        type=float,
        default=None,
        help="scale of the residual torque (None: the env's default; not with --base none)",
    )
    p.add_argument(
        "--agent-tuning",
        default=None,
        metavar="FILE",
        help="the residual scale and hyperparameters of a residual-sac tuning report (exo-gym tune --target "
        "residual-sac); --residual-scale and --learning-starts still win (None: the env's residual scale and the "
        "YAML's hyperparameters)",
    )
    p.add_argument("--controller", default=None, help="the old spelling of --base CONTROLLER")
    p.add_argument(
        "--xml-file",
        default=None,
        help="another arm's MJCF (None: the bundled 7-DoF exo; see the README, 'Use your own exoskeleton')",
    )
    options.no_progress(p, "no progress bar (each periodic evaluation still prints its line)")


def run(args: argparse.Namespace, p: argparse.ArgumentParser) -> int:
    """Check the numbers, claim the run directory (``--out``), train into it; the exit status."""
    from agents.rundir import RunDirError, claim_run_dir

    check_values(p, args)  # before the run directory is claimed: a bad number creates nothing
    args.out = run_dir_of(p, args)
    made = missing_parents(args.out)
    try:
        run = claim_run_dir(args.out, args.algo, args.resume, args.force)  # stdlib only: fast
    except RunDirError as exc:
        remove_if_empty(made)
        print(f"error: {exc}", file=sys.stderr)
        return 2
    try:
        return _main(p, args, run)
    finally:
        run.release()
        if not run.path.exists():  # the run was abandoned (nothing trained): so are the folders made for it
            remove_if_empty(made)


def run_dir_of(p: argparse.ArgumentParser, args: argparse.Namespace) -> str:
    """``--out`` as the trainer claims it: ending in a path separator, a new numbered run inside it
    (``residual_NNN``, ``scratch_NNN`` with ``--base none``; ``--resume`` needs the run itself), else as given."""
    from exo_gym.experiments.commandline import numbered_dir

    if not str(args.out).endswith(("/", os.sep)):
        return args.out
    if args.resume:
        p.error(f"--resume continues a run: give its directory as --out (e.g. {args.out.rstrip('/')}/residual_001)")
    name = "scratch" if (args.base or args.controller) == "none" else "residual"
    return str(numbered_dir(Path(args.out), name))


def check_values(p: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """The options that are numbers, each a usage error unless in range (no file is read)."""
    from exo_gym.experiments.commandline import check_duration

    for name in ("timesteps", "n_envs"):
        if getattr(args, name) is not None and getattr(args, name) < 1:
            p.error(f"--{name.replace('_', '-')} must be >= 1, got {getattr(args, name)}")
    for name in ("eval_freq", "eval_episodes", "checkpoint_freq", "keep_checkpoints"):
        if getattr(args, name) < 1:
            p.error(f"--{name.replace('_', '-')} must be >= 1, got {getattr(args, name)}")
    if args.learning_starts is not None and args.learning_starts < 0:
        p.error(f"--learning-starts must be >= 0, got {args.learning_starts}")
    if args.episode_duration is not None and (why := check_duration(args.episode_duration, "--episode-duration")):
        p.error(why)
    if args.residual_scale is not None:
        if args.base == "none":
            p.error("--residual-scale needs a controller under the agent, not --base none")
        if not args.residual_scale > 0:
            p.error(f"--residual-scale must be > 0, got {args.residual_scale}")
    if args.interaction_weight is not None and not args.interaction_weight >= 0:
        p.error(f"--interaction-weight must be >= 0, got {args.interaction_weight}")


def missing_parents(out: str) -> list[Path]:
    """The folders above ``out`` that do not exist yet (deepest first): claiming the run makes them."""
    missing = []
    for parent in Path(os.path.normpath(out)).parents:
        if parent.exists() or parent.is_symlink():
            break
        missing.append(parent)
    return missing


def remove_if_empty(folders: list[Path]) -> None:
    """Remove ``folders`` (deepest first) while they are empty: what a failed start made and left empty."""
    for folder in folders:
        try:
            folder.rmdir()
        except OSError:
            return


def _main(p: argparse.ArgumentParser, args: argparse.Namespace, run: RunDir) -> int:
    """``_checked_main``; an argument error (``p.error``) removes what the claimed run directory got so far."""
    try:
        return _checked_main(p, args, run)
    except SystemExit:
        run.abandon()  # p.error(): nothing trained
        raise


def _env_kwargs(p: argparse.ArgumentParser, args: argparse.Namespace) -> tuple[dict, BaseGains | None]:
    """The env's keyword arguments of the command line and the base's gains (``resolve_base_gains``'s, or None);
    sets ``args.base`` (from the old spelling ``--controller`` or the gains' controller)."""
    env_kwargs: dict = {}
    if args.human is not None:
        env_kwargs["human"] = args.human
    if args.episode_duration is not None:
        env_kwargs["episode_duration"] = args.episode_duration
    if args.residual_scale is not None:
        env_kwargs["residual_scale"] = args.residual_scale
    if args.controller is not None:  # the old spelling: the base is the controller
        if args.controller not in BASES[:-1]:
            p.error(f"--controller: unknown controller {args.controller!r}; choose one of {BASES[:-1]}")
        if args.base not in (None, args.controller):
            p.error(f"--controller {args.controller} contradicts --base {args.base}: give the controller as --base")
        args.base = args.controller
    from agents.base_gains import resolve_base_gains

    try:
        gains = resolve_base_gains(args.base, args.controller_kwargs, args.base_gains, DEFAULT_BASE)
    except ValueError as exc:
        p.error(str(exc))
    args.base = gains.controller if gains is not None else (args.base or DEFAULT_BASE)
    if gains is not None:
        env_kwargs["controller_kwargs"] = gains.kwargs
    if args.interaction_weight is not None:
        env_kwargs["interaction_force_weight"] = args.interaction_weight
    if args.xml_file is not None:
        from exo_gym.model import resolve_xml

        try:
            env_kwargs["xml_file"] = resolve_xml(args.xml_file)
        except ValueError as exc:
            p.error(f"--xml-file: {exc}")
    return env_kwargs, gains


def _short_run_note(args: argparse.Namespace) -> str | None:
    """A short run just works: with ``--timesteps`` below the hyperparameters' learning_starts (and no
    ``--learning-starts``), ``args.learning_starts`` is lowered to half of it; the note that says so, or None."""
    from agents.config import ENV_IDS, load_hyperparams

    if args.learning_starts is None and args.timesteps is not None:
        try:
            starts = load_hyperparams(ENV_IDS[args.base], args.algo, args.hyperparams).get("learning_starts")
        except ValueError:
            starts = None  # a bad file is reported by the configuration's check
        if isinstance(starts, int) and starts >= args.timesteps:
            args.learning_starts = args.timesteps // 2
            return (
                f"note: learning_starts lowered from {starts} (the hyperparameters) to {args.learning_starts}, half "
                f"of --timesteps {args.timesteps}, so that the run learns (--learning-starts N sets it)"
            )
    return None


def _agent_tuning(
    p: argparse.ArgumentParser, args: argparse.Namespace, run: RunDir, env_kwargs: dict
) -> tuple[dict, dict] | None:
    """(env kwargs, hyperparameter overrides) with those of ``--agent-tuning`` (``env_kwargs`` unchanged and no
    overrides without it); None (``run`` abandoned, the error printed) if a resumed run's version is unreadable."""
    if args.agent_tuning is None:
        return env_kwargs, {}
    if args.base == "none":
        p.error("--agent-tuning tunes a residual agent; it needs a controller under it, not --base none")
    from agents.config import env_id_of
    from agents.tuning import read_agent_tuning

    version = (args.env or "v1")[-2:]
    if args.env is None and args.resume:  # a resume continues on the run's own version
        from agents.config import TrainConfig, recorded_version

        try:
            version = recorded_version(TrainConfig(base=args.base, out=args.out))
        except ValueError as exc:
            run.abandon()
            print(f"error: {exc}", file=sys.stderr)
            return None
    try:
        tuned = read_agent_tuning(args.agent_tuning, args.algo, env_id_of(args.base, version))
    except ValueError as exc:
        p.error(str(exc))
    if not tuned.feasible:
        print(f"note: --agent-tuning {args.agent_tuning}: no trial met the constraints", file=sys.stderr)
    return {**tuned.env_kwargs, **env_kwargs}, dict(tuned.hyperparams)  # an explicit --residual-scale wins


def _train_config(args: argparse.Namespace, run: RunDir, overrides: dict, env_kwargs: dict) -> TrainConfig:
    """The run's configuration of the command line (a ValueError if a resumed run's configuration is bad)."""
    from agents.config import TrainConfig, read_run_config

    seed = args.seed
    if seed is None:  # a new run's 0, or the run's own on a resume (another one is refused)
        before = read_run_config(run.path) if run.mode == "resume" else None
        seed = (before or {}).get("config", {}).get("seed", 0)
    return TrainConfig(
        algo=args.algo,
        hyperparams_overrides=overrides,
        base=args.base,
        timesteps=args.timesteps,
        seed=seed,
        n_envs=args.n_envs,
        out=args.out,
        resume=args.resume,
        force=args.force,
        allow_partial_resume=args.allow_partial_resume,
        keep_checkpoints=args.keep_checkpoints,
        hyperparams=args.hyperparams,
        eval_freq=args.eval_freq,
        eval_episodes=args.eval_episodes,
        checkpoint_freq=args.checkpoint_freq,
        env_kwargs=env_kwargs,
        progress_bar=not args.no_progress,
        trust=args.trust,
        learning_starts=args.learning_starts,
        version=None if args.env is None else args.env[-2:],
        stop_when_flat=args.stop_when_flat,
        flat_pct=args.flat_pct,
        flat_evals=args.flat_evals,
    )


def _check_config(args: argparse.Namespace, cfg: TrainConfig, gains: BaseGains | None) -> None:
    """The checks of ``cfg`` before the run starts (a ValueError naming what is wrong): the arm of
    ``--xml-file`` builds, the base's gains fit, the hyperparameters file is valid, as agents.training checks it."""
    from agents.config import check_hyperparams_file

    if args.xml_file is not None:  # the arm as the run's env reads it (MuJoCo's warnings held back)
        import gymnasium as gym

        import exo_gym  # noqa: F401  (registers the envs)
        from exo_gym.experiments.commandline import check_build

        kw = {k: v for k, v in cfg.env_kwargs.items() if k != "controller_kwargs"}  # gains: checked below
        build = lambda: gym.make(cfg.env_id, **{**kw, "episode_duration": 0.1})
        if (why := check_build(build, f"--xml-file {args.xml_file}: {cfg.env_id}")) is not None:
            raise ValueError(why)
    if gains is not None:  # the gains' shapes and ranges, before the run starts
        from agents.base_gains import check_gains_build

        check_gains_build(cfg.env_id, gains, cfg.env_kwargs)
    ls = {} if cfg.learning_starts is None else {"learning_starts": cfg.learning_starts}
    check_hyperparams_file(
        cfg.env_id, cfg.algo, cfg.hyperparams, cfg.timesteps, cfg.n_envs, {**cfg.hyperparams_overrides, **ls}
    )  # as agents.training checks them, so that the note follows every check


def _write_error(exc: OSError) -> str:
    """One line naming the file of a failed write (a full disk, a read-only directory)."""
    from agents.checkpoints import WriteError

    if isinstance(exc, WriteError):
        return str(exc)
    return f"{exc.filename}: {exc.strerror}" if exc.filename and exc.strerror else f"{exc}"


def _print_summary(summary: dict) -> None:
    """The run's summary: its JSON keys, then the disk line."""
    keys = ("env_id", "status", "num_timesteps", "resumed_from", "checkpoint", "model", "disk")
    print(json.dumps({k: summary[k] for k in keys}, indent=2))
    disk = summary["disk"]
    line = f"disk: run directory {disk['run_dir_bytes']:,} bytes"
    if "filled_replay_buffer_bytes" in disk:
        line += (
            f" = {disk['run_dir_over_filled_buffer']:.2f} × a filled replay buffer "
            f"({disk['filled_replay_buffer_bytes']:,} bytes); "
            f"saved buffer {disk['saved_replay_buffer_bytes']:,} bytes"
        )
    print(line)


def _checked_main(p: argparse.ArgumentParser, args: argparse.Namespace, run: RunDir) -> int:
    """Check the arguments, train into ``run`` (claimed and locked by ``main``), print the summary."""
    env_kwargs, gains = _env_kwargs(p, args)
    from agents.training import train

    note = _short_run_note(args)  # said once every check passed: an error comes first and alone
    if (tuned := _agent_tuning(p, args, run, env_kwargs)) is None:
        return 2
    env_kwargs, overrides = tuned
    try:
        cfg = _train_config(args, run, overrides, env_kwargs)
        _check_config(args, cfg, gains)
    except ValueError as exc:
        run.abandon()
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if note is not None:
        print(note, file=sys.stderr)
    try:
        summary = train(cfg, run)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # a full disk, a read-only directory: one line naming the file
        print(f"error: {_write_error(exc)}", file=sys.stderr)
        return 1
    _print_summary(summary)
    return 128 + int(summary["signal"]) if summary["status"] == "interrupted" else 0

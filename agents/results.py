"""``exo-gym results``: the one command that writes the repository's ``results/`` and the README's tables.

Every other command writes into ``runs/`` by default; this one runs the commands behind each table of the README
with the settings of the committed results (``recipe``), into ``results/``, then ``exo-gym readme``. The full
recipe takes hours on a 2-core machine (the headline trains five SAC agents); ``--only`` picks sections, and
``--dry-run`` prints the commands without running them. The tuning studies start afresh in a new Optuna storage
(``runs/results_NNN/optuna.db``), so a regenerated report is one 20-trial study, not the continuation of an
earlier one. Run it from the clone's top level (where README.md and results/ are).
"""

from __future__ import annotations

import argparse
import shlex
import time
from pathlib import Path

from exo_gym.experiments.search_spaces import FAMILIES

SECTIONS = (
    "baseline_v1",
    "soak_v1",
    "soak_myoarm",
    "fronts",
    "wearable",
    "calibration_v2",
    "fronts_v2",
    "wearable_v2",
    "delay_margin_v2",
    "headline_v2",
    "leading_v2",
    "headline_v1",
    "residual_tuning",
    "headline_v1_tuned",
    "generalisation_v1",
    "myoarm",
    "baseline",
    "sag",
    "paper",
    "soak",
    "tuning",
    "handle_force",
    "headline",
    "generalisation",
    "benchmark",
    "benchmark_myoarm",
)
"""The README sections in the order they are regenerated (the headline reads the tuning reports, the
generalisation the headline's seed-0 agent)."""

TUNING_STUDIES: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("vdc-nal", ()),
    ("vdc-nal-robust", ()),
    ("pd-gravity", ()),
    ("vdc-nal", ("--study", "vdc-nal-gamma10", "--gamma-min", "10")),
    ("vdc-nal", ("--study", "vdc-nal-unsaturated", "--max-saturation", "0.01")),
    ("pd-gravity", ("--study", "pd-gravity-unsaturated", "--max-saturation", "0.01")),
)
"""(target, extra options) of every tuning report in results/tuning/: the studies the committed reports ran, a
subset of ``exo_gym.experiments.tuning.CLASSICAL_TARGETS``."""


MYOARM_AGENT_SEED = 1
"""The residual agent of the muscled wearer's row (d): the headline_v1 seed with the lowest held-out J."""

FRONT_FAMILIES = FAMILIES
"""The families of the wearer's benchmark: every family of ``search_spaces.FAMILIES`` (one fronts report each, one
SQLite storage each)."""


def front_families(folder: Path) -> tuple[str, ...]:
    """The families of ``FRONT_FAMILIES`` whose fronts report (``FAMILY.json``) is in ``folder``, in that order:
    the recipe regenerates the committed fronts, not a family added to the registry since (every family when the
    folder holds none, as in a fresh ``results/``)."""
    present = tuple(f for f in FRONT_FAMILIES if (folder / f"{f}.json").is_file())
    return present or FRONT_FAMILIES


HEADLINE_SEEDS = ("0", "1", "2", "3", "4")

HEADLINE_V2_BASE = "vdc-nal-fc"
"""The v2 headline's base: the best family of results/wearable_v2 (its ``points`` record ``best_family``; the lowest
tuning J of the families' wearable points, tests/test_cli.py holds the two equal)."""
"""The residual agents' training seeds of the wearer's headline."""

IMPROVEMENT_ALGOS = ("sac", "sbx-sac")
"""The algorithms of the benchmark's time to improvement (SB3's SAC and the fastest for the same learning; every
algorithm's training speed is measured): a budget of 300 s of training each."""

RESIDUAL_STUDY = "residual-sbx-sac-v1"
"""The study of the residual agent's residual scale and SBX SAC hyperparameters (results/residual_tuning/)."""

RESIDUAL_TUNING_SETTINGS = (
    "--target",
    "residual-sac",
    "--study",
    RESIDUAL_STUDY,
    "--algo",
    "sbx-sac",
    "--interaction-weight",
    "0.01",
    "--timesteps",
    "12000",
    "--eval-every",
    "3000",
    "--episodes",
    "3",
    "--duration",
    "10",
)
"""Every worker of that study: 12 000 training steps per trial, J on 3 tuning episodes every 3000 steps."""

RESIDUAL_WORKERS = (("0", "16"), ("1", "16"))
"""(sampler seed, trials) of the study's two workers (they may run at the same time, on one storage)."""

FRONTS_SETTINGS = ("--seeds", "0", "1", "2", "--trials", "100", "--episodes", "3", "--duration", "10")
"""The budget of every family's search in results/fronts/: 3 sampler seeds × 100 trials × 3 tuning episodes."""

FRONTS_V2_SETTINGS = (
    "--env",
    "ExoArm-v2",
    "--seeds",
    "0",
    "1",
    "2",
    "3",
    "4",
    "--trials",
    "100",
    "--episodes",
    "3",
    "--duration",
    "10",
)
"""The budget of every family's search on the exo as it is built (results/fronts_v2/): 5 sampler seeds × 100 trials
× 3 tuning episodes of 10 s (about 30 min per family here)."""


def recipe(results: str, storage: str) -> dict[str, list[list[str]]]:
    """Section → the ``exo-gym`` command lines (subcommand first) that write its JSON into ``results``."""
    soak = ["soak", "--env", "ExoArm-v0", "--out", f"{results}/soak", "--no-progress"]
    wearer_headline = [  # both wearer's headlines: residual SBX SAC on the wearable VDC-NAL point, 5 seeds, 30 episodes
        "--env",
        "ExoArm-v1",
        "--algo",
        "sbx-sac",
        "--seeds",
        *HEADLINE_SEEDS,
        "--no-scratch",
        "--eval-freq",
        "3000",
        "--episodes",
        "30",
        "--interaction-weight",
        "0.01",
        "--base-gains",
        f"{results}/wearable/points/vdc-nal.json",
        "--tuned",
        f"{results}/wearable/points",
    ]
    v1_families, v2_families = front_families(Path(results, "fronts")), front_families(Path(results, "fronts_v2"))
    points_v2 = sorted(f"{results}/wearable_v2/points/{f}.json" for f in v2_families)  # as points/*.json
    steps = {
        "baseline_v1": [["evaluate", "--env", "ExoArm-v1", "--out", f"{results}/baseline_v1", "--no-progress"]],
        "calibration_v2": [
            [
                "calibrate",
                "--coulomb",
                "1.8",
                "2.0",
                "2.2",
                "--wrist",
                "0.15",
                "0.2",
                "0.25",
                "--tuning",
                "10",
                "--episodes",
                "30",
                "--out",
                f"{results}/calibration_v2",
            ]
        ],
        "fronts_v2": [
            [
                "fronts",
                "--family",
                family,
                *FRONTS_V2_SETTINGS,
                "--storage",
                f"{storage.rsplit('/', 1)[0]}/fronts_v2-{family}.db",
                "--out",
                f"{results}/fronts_v2",
                "--no-progress",
            ]
            for family in v2_families
        ],
        "wearable_v2": [
            [
                "wearable",
                "--fronts",
                f"{results}/fronts_v2",
                "--episodes",
                "30",
                "--out",
                f"{results}/wearable_v2",
                "--no-progress",
            ]
        ],
        "delay_margin_v2": [
            [
                "delay-margin",
                "--points",
                *points_v2,
                "--episodes",
                "6",  # delay_margin.POINT_EPISODES × POINT_DURATION_S: the wearable's budget
                "--duration",
                "10",
                "--fresh",
                "--out",
                f"{results}/delay_margin_v2/results.json",
            ]
        ],
        "headline_v2": [  # residual SBX SAC on the best v2 wearable point (the wearable's best_family), tracking reward
            [
                "headline",
                "--env",
                "ExoArm-v2",
                "--algo",
                "sbx-sac",
                "--seeds",
                *HEADLINE_SEEDS,
                "--no-scratch",
                "--eval-freq",
                "3000",
                "--episodes",
                "30",
                "--interaction-weight",
                "0",
                "--base-gains",
                f"{results}/wearable_v2/points/{HEADLINE_V2_BASE}.json",
                "--tuned",
                f"{results}/wearable_v2/points",
                "--timesteps",
                "40000",
                "--stop-when-flat",
                "--out",
                f"{results}/headline_v2",
                "--force",
                "--no-progress",
            ]
        ],
        "leading_v2": [  # the wearer leads: every leading controller on both tasks on the exo as built, 30 episodes
            [
                "leading",
                "--env",
                "ExoArm-v2",
                "--task",
                "transparency",
                "assistance",
                "--episodes",
                "30",
                "--out",
                f"{results}/leading_v2",
                "--force",
                "--no-progress",
            ]
        ],
        "soak_v1": [
            [
                "soak",
                "--env",
                "ExoArm-v1",
                "--law",
                "nal-robust",
                "--episodes",
                "12",
                "--out",
                f"{results}/soak_v1",
                "--name",
                "robust",
                "--no-progress",
            ],
        ],
        "soak_myoarm": [
            [
                "soak",
                "--env",
                "ExoArm-v1",
                "--wearer",
                "myoarm",
                "--intent",
                "follow",
                "lead",
                "reach",
                "random",
                "relaxed",
                "spastic",
                "--law",
                "nal-robust",
                "--episodes",
                "4",
                "--duration",
                "10",
                "--out",
                f"{results}/soak_v1",
                "--name",
                "myoarm",
                "--no-progress",
            ]
        ],
        "fronts": [
            [
                "fronts",
                "--family",
                family,
                *FRONTS_SETTINGS,
                "--storage",
                f"{storage.rsplit('/', 1)[0]}/fronts-{family}.db",
                "--out",
                f"{results}/fronts",
                "--no-progress",
            ]
            for family in v1_families
        ],
        "wearable": [
            [
                "wearable",
                "--fronts",
                f"{results}/fronts",
                "--episodes",
                "30",
                "--out",
                f"{results}/wearable",
                "--no-progress",
            ]
        ],
        "headline_v1": [
            [
                "headline",
                *wearer_headline,
                "--timesteps",
                "30000",
                "--out",
                f"{results}/headline_v1",
                "--force",
                "--no-progress",
            ]
        ],
        "residual_tuning": [
            [
                "tune",
                *RESIDUAL_TUNING_SETTINGS,
                "--base-gains",
                f"{results}/wearable/points/vdc-nal.json",
                "--storage",
                f"{storage.rsplit('/', 1)[0]}/residual-tuning.db",
                "--seed",
                seed,
                "--trials",
                trials,
                *(["--no-report"] if k < len(RESIDUAL_WORKERS) else ["--eval-episodes", "6"]),
                "--out",
                f"{results}/residual_tuning",
                "--no-progress",
            ]
            for k, (seed, trials) in enumerate([*RESIDUAL_WORKERS, ("0", "0")])
        ],
        "headline_v1_tuned": [
            [
                "headline",
                *wearer_headline,
                "--timesteps",
                "40000",
                "--stop-when-flat",
                "--agent-tuning",
                f"{results}/residual_tuning/{RESIDUAL_STUDY}.json",
                "--out",
                f"{results}/headline_v1_tuned",
                "--force",
                "--no-progress",
            ]
        ],
        "generalisation_v1": [
            [
                "generalise",
                "--agent",
                *(f"{results}/headline_v1_tuned/runs/seed{s}/sbx-sac_residual" for s in HEADLINE_SEEDS),
                "--controllers",
                "vdc-nal",
                "--tuned",
                f"{results}/wearable/points",
                "--episodes",
                "10",
                "--out",
                f"{results}/generalisation_v1",
                "--no-progress",
            ]
        ],
        "myoarm": [
            [
                "myoarm-effort",
                "--episodes",
                "4",
                "--agent",
                f"{results}/headline_v1/runs/seed{MYOARM_AGENT_SEED}/sbx-sac_residual",
                "--out",
                f"{results}/myoarm",
                "--no-progress",
            ]
        ],
        "baseline": [["evaluate", "--env", "ExoArm-v0", "--out", f"{results}/baseline", "--no-progress"]],
        "sag": [["sag", "--out", f"{results}/sag", "--no-progress"]],
        "paper": [["reproduce", "--out", f"{results}/paper", "--no-progress"]],
        "soak": [
            [
                *soak,
                "--law",
                "nal",
                "--intent",
                "follow",
                "lead",
                "reach",
                "random",
                "--episodes",
                "12",
                "--name",
                "nal",
            ],
            [
                *soak,
                "--law",
                "nal-robust",
                "--intent",
                "follow",
                "lead",
                "--episodes",
                "12",
                "--name",
                "robust_follow_lead",
            ],
            [
                *soak,
                "--law",
                "nal-robust",
                "--intent",
                "reach",
                "random",
                "--episodes",
                "34",
                "--name",
                "robust_resist",
            ],
        ],
        "tuning": [
            [
                "tune",
                "--env",
                "ExoArm-v0",
                "--target",
                target,
                *extra,
                "--trials",
                "20",
                "--episodes",
                "3",
                "--storage",
                storage,
                "--out",
                f"{results}/tuning",
                "--no-progress",
            ]
            for target, extra in TUNING_STUDIES
        ],
        "handle_force": [["handle-force", "--out", f"{results}/handle_force", "--no-progress"]],
        "headline": [
            [
                "headline",
                "--env",
                "ExoArm-v0",
                "--seeds",
                "0",
                "1",
                "2",
                "3",
                "4",
                "--no-scratch",
                "--timesteps",
                "20000",
                "--episodes",
                "10",
                "--tuned",
                f"{results}/tuning",
                "--out",
                f"{results}/headline",
                "--force",
                "--no-progress",
            ]
        ],
        "generalisation": [
            [
                "generalise",
                "--agent",
                f"{results}/headline/runs/seed0/sac_residual",
                "--controllers",
                "vdc-nal-robust",
                "--episodes",
                "4",
                "--out",
                f"{results}/generalisation",
                "--no-progress",
            ]
        ],
        "benchmark": [
            [
                "benchmark",
                "--json",
                "--out",
                results,
                "--improvement-algos",
                *IMPROVEMENT_ALGOS,
                "--improvement-budget-s",
                "300",
            ]
        ],
        "benchmark_myoarm": [["benchmark", "--only", "myoarm", "--json", "--out", f"{results}/benchmark_myoarm"]],
    }
    return {k: steps[k] for k in SECTIONS}  # in the order they are regenerated


def _summary(entry: object) -> str:
    """The one-line summary of a ``COMMANDS`` entry: (module, function, summary), or an object with ``summary``."""
    return str(entry[-1] if isinstance(entry, tuple) else entry.summary)  # type: ignore[attr-defined]


def commands_section() -> list[str]:
    """The README's command list, one line per subcommand of ``exo-gym --help`` (``agents.cli.COMMANDS``)."""
    from agents.cli import COMMANDS

    return [f"- `exo-gym {name}`: {_summary(entry)}" for name, entry in COMMANDS.items()]


def shell_lines(argv: list[str], width: int = 118) -> list[str]:
    """``exo-gym ARGV`` quoted for a shell, broken with ``\\`` into lines of at most ``width`` characters where it
    can be, between options (an option stays on the line of its values)."""
    units: list[str] = []
    for a in argv:
        if a.startswith("-") or not units:
            units.append(shlex.quote(a))
        else:
            units[-1] += " " + shlex.quote(a)
    lines, line = [], "exo-gym"
    for unit in units:
        for word in [unit] if len(unit) <= width - 4 else unit.split(" "):  # a long option: its values one by one
            if len(line) + 1 + len(word) > width and line.strip():
                lines.append(line + " \\")
                line = "   "
            line += " " + word
    return [*lines, line]


def recipe_section(section: str) -> list[str]:
    """The commands of the recipe's ``section`` (into ``results/``) as a bash block: what regenerates its table."""
    steps = recipe("results", "sqlite:///runs/results_NNN/optuna.db")[section]
    return ["```bash", *(line for step in steps for line in shell_lines(step)), "```"]


README_BLOCKS = {
    "commands": commands_section,
    **{f"cmd_{section}": (lambda s=section: recipe_section(s)) for section in SECTIONS},
}
"""The generated blocks of the README and docs/ that come from ``agents`` (which ``exo_gym`` may not import): the
command list and, above each results table, the commands of its section of the recipe (``cmd_SECTION``)."""


def readme_main(argv: list[str] | None = None) -> int:
    """``exo-gym readme`` (``agents.cli.readme``: the pages of ``exo_gym.experiments.readme_tables`` with the blocks
    of ``README_BLOCKS``)."""
    from agents.cli import run_command

    return run_command("readme", argv or [], prog="exo-gym readme")


def render_all(readme: Path, results: Path) -> dict[Path, str]:
    """Every generated page (the README and docs/) as ``exo-gym readme`` would write it: path → text."""
    from exo_gym.experiments.readme_tables import render_pages

    return render_pages(readme, results, extra=README_BLOCKS)[0]


def from_args(args: argparse.Namespace, p: argparse.ArgumentParser) -> int:
    """Run the recipe's commands of the chosen sections (stopping at the first that fails), then the README."""
    from agents.cli import run_command
    from exo_gym.experiments.commandline import numbered_dir
    from exo_gym.experiments.readme_tables import check_inputs

    readme = Path(args.readme)
    # the same checks with --dry-run: it lists what a run would do, and a run would refuse these
    if not readme.is_file() or "<!-- BEGIN:" not in readme.read_text(errors="replace"):
        p.error(
            f"--readme {args.readme} is not the project's README (no <!-- BEGIN:… --> marker of a generated block); "
            "run from the clone's top level"
        )
    if (why := check_inputs(args.results, args.readme)) is not None:
        p.error(why)
    scratch = numbered_dir(Path("runs"), "results")
    storage = f"sqlite:///{scratch.as_posix()}/optuna.db"
    steps = recipe(args.results.rstrip("/") or ".", storage)
    chosen = [s for s in SECTIONS if args.only is None or s in args.only]
    lines = [line for s in chosen for line in steps[s]]
    lines.append(["readme", "--results", args.results, "--readme", args.readme])
    for line in lines:
        print("exo-gym " + shlex.join(line), flush=True)
        if args.dry_run:
            continue
        t0 = time.time()
        status = (
            readme_main(line[1:]) if line[0] == "readme" else run_command(line[0], line[1:], prog=f"exo-gym {line[0]}")
        )
        if status != 0:
            print(f"exo-gym {line[0]} failed (exit status {status}); the later sections were not regenerated")
            return status
        print(f"  done in {(time.time() - t0) / 60:.1f} min", flush=True)
    return 0

"""The ``exo-gym`` command: every subcommand listed, one default per option, the right program name, outputs in
``runs/`` (never the repository's ``results/``), and ``exo-gym results`` as the recipe of the committed results."""

from __future__ import annotations

import hashlib
import json
import re
import subprocess
import sys
import tomllib
from pathlib import Path
from typing import Any

import pytest

from agents.cli import COMMANDS, main, run_command
from exo_gym.experiments.commandline import HelpFormatter, resolve_out

ROOT = Path(__file__).resolve().parents[1]
ISSUE_COMMANDS = {"evaluate", "train", "tune", "view", "soak", "verify", "benchmark", "reproduce"}
DEFAULT_STATEMENT = re.compile(r"\(default\b|\bdefault:|\(None:")


def _option_entries(help_text: str) -> dict[str, str]:
    """Option → its help entry (one line), from argparse's help text."""
    body = help_text.split("options:", 1)[1]
    entries = re.split(r"\n  (?=-)", "\n" + body)
    return {e.split()[0].rstrip(","): " ".join(e.split()) for e in entries if e.strip().startswith("-")}


def _help(name: str, capsys) -> str:
    with pytest.raises(SystemExit) as exit_:
        run_command(name, ["--help"], prog=f"exo-gym {name}")
    assert exit_.value.code == 0
    return capsys.readouterr().out


def test_the_console_script_is_the_cli() -> None:
    scripts = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]
    assert scripts["exo-gym"] == "agents.cli:main"


def test_exo_gym_help_lists_every_subcommand(capsys) -> None:
    with pytest.raises(SystemExit) as exit_:
        main(["--help"])
    assert exit_.value.code == 0
    text = capsys.readouterr().out
    assert text.startswith("usage: exo-gym")
    listed = set(re.findall(r"^ {4}([a-z][a-z-]+)", text.split("commands:", 1)[1], re.M))
    assert listed == set(COMMANDS)
    assert ISSUE_COMMANDS <= listed


def test_unknown_subcommand_names_the_choices(capsys) -> None:
    with pytest.raises(SystemExit) as exit_:
        main(["evalute"])
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert "unknown command 'evalute'" in err and "evaluate" in err


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_each_subcommand_help_has_one_default_per_option(name: str, capsys) -> None:
    text = _help(name, capsys)
    assert text.startswith(f"usage: exo-gym {name} "), text[:80]
    entries = _option_entries(text)
    assert entries, text
    for option, entry in entries.items():
        statements = DEFAULT_STATEMENT.findall(entry)
        assert len(statements) <= 1, f"exo-gym {name} {option}: two defaults in {entry!r}"
        if "(required)" in entry:
            assert not statements, f"exo-gym {name} {option}: required, yet a default: {entry!r}"
        assert "(default: None)" not in entry and "(default: False)" not in entry, entry
    for option in ("--out", "--seed", "--episodes"):
        if option in entries:
            assert len(DEFAULT_STATEMENT.findall(entries[option])) == 1, entries[option]


def test_required_options_say_so(capsys) -> None:
    entries = _option_entries(_help("tune", capsys))
    assert "(required)" in entries["--target"] and "default" not in entries["--target"]
    entries = _option_entries(_help("generalise", capsys))
    assert "(required)" in entries["--agent"]


def test_help_formatter_one_default() -> None:
    import argparse

    p = argparse.ArgumentParser(prog="x", formatter_class=HelpFormatter)
    p.add_argument("--a", default=3, help="a number")
    p.add_argument("--b", default=0, help="zero counts too")
    p.add_argument("--c", default=None, help="c (None: computed)")
    p.add_argument("--d", default=["u", "v"], nargs="+", help="a list")
    p.add_argument("--e", default="z", help="its own words (default: zed)")
    p.add_argument("--f", action="store_true", help="a flag")
    p.add_argument("--g", required=True, help="needed")
    e = _option_entries(p.format_help())
    assert e["--a"].endswith("a number (default: 3)")
    assert e["--b"].endswith("(default: 0)")
    assert e["--c"].endswith("c (None: computed)")
    assert e["--d"].endswith("a list (default: u v)")
    assert e["--e"].endswith("its own words (default: zed)")
    assert e["--f"].endswith("a flag")
    assert e["--g"].endswith("needed (required)")


def _env() -> dict[str, str]:
    import os

    return {**os.environ, "PYTHONPATH": str(ROOT), "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}


def test_a_script_names_itself_and_exo_gym_names_the_subcommand(capsys) -> None:
    p = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "view.py"), "--help"],
        capture_output=True,
        text=True,
        timeout=120,
        env=_env(),
    )
    assert p.returncode == 0, p.stderr
    assert p.stdout.startswith("usage: view.py ")
    assert _help("view", capsys).startswith("usage: exo-gym view ")


def test_scripts_are_aliases_of_subcommands() -> None:
    import ast

    for path in sorted((ROOT / "scripts").glob("*.py")):
        calls = [
            n
            for n in ast.walk(ast.parse(path.read_text()))
            if isinstance(n, ast.Call) and getattr(n.func, "id", None) == "run_command"
        ]
        assert len(calls) == 1, f"scripts/{path.name} does not call agents.cli.run_command"
        assert calls[0].args[0].value in COMMANDS, path.name


def test_numbered_output_directories(tmp_path: Path) -> None:
    assert resolve_out(str(tmp_path / "mine"), "baseline") == tmp_path / "mine"
    assert resolve_out(f"{tmp_path}/", "baseline") == tmp_path / "baseline_001"
    (tmp_path / "baseline_001").mkdir()
    (tmp_path / "baseline_007").mkdir()
    (tmp_path / "baseline_x").mkdir()
    assert resolve_out(f"{tmp_path}/", "baseline") == tmp_path / "baseline_008"
    with pytest.raises(ValueError, match="--out must be a directory path"):
        resolve_out(" ", "baseline")


def _snapshot(directory: Path) -> dict[str, str]:
    return {
        str(p.relative_to(directory)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(directory.rglob("*"))
        if p.is_file()
    }


def test_default_runs_write_nothing_under_results(tmp_path: Path, monkeypatch, capsys) -> None:
    """The main job twice, a tuning run twice (scripts, default options but tiny sizes) and the soak and handle
    force commands, from a temporary working directory: runs/ gets numbered directories, results/ is untouched."""
    before = _snapshot(ROOT / "results")
    evaluate = [
        sys.executable,
        str(ROOT / "scripts" / "evaluate_baseline.py"),
        "--episodes",
        "1",
        "--duration",
        "0.05",
        "--controllers",
        "pd-gravity",
        "--no-plots",
        "--no-progress",
    ]
    tune = [
        sys.executable,
        str(ROOT / "scripts" / "tune.py"),
        "--target",
        "pd-gravity",
        "--trials",
        "1",
        "--episodes",
        "1",
        "--eval-episodes",
        "1",
        "--duration",
        "0.05",
        "--no-progress",
    ]
    for argv in (evaluate, evaluate, tune, tune):
        p = subprocess.run(argv, cwd=tmp_path, capture_output=True, text=True, timeout=300, env=_env())
        assert p.returncode == 0, p.stderr[-2000:]
    assert (tmp_path / "runs" / "baseline_001" / "results.json").is_file()
    assert (tmp_path / "runs" / "baseline_002" / "results.json").is_file()
    assert (tmp_path / "runs" / "tuning_001" / "pd-gravity.json").is_file()
    assert json.loads((tmp_path / "runs" / "tuning_002" / "pd-gravity.json").read_text())["n_trials"] == 2
    monkeypatch.chdir(tmp_path)
    assert (
        run_command(
            "soak",
            [
                "--episodes",
                "1",
                "--duration",
                "0.05",
                "--law",
                "nal",
                "--intent",
                "follow",
                "--actions",
                "zero",
                "--no-progress",
            ],
        )
        == 0
    )
    assert (tmp_path / "runs" / "soak_001" / "soak.json").is_file()
    assert run_command("handle-force", ["--episodes", "1", "--duration", "0.05", "--no-progress"]) == 0
    assert (tmp_path / "runs" / "handle_force_001" / "results.json").is_file()
    assert not (tmp_path / "results").exists()
    assert _snapshot(ROOT / "results") == before


def test_results_dry_run_lists_the_recipe_and_runs_nothing(monkeypatch, capsys) -> None:
    import agents.cli

    monkeypatch.setattr(agents.cli, "run_command", lambda *a, **k: pytest.fail("a command ran in --dry-run"))
    assert agents.cli.invoke("results", ["--dry-run", "--only", "baseline", "tuning"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[0] == "exo-gym evaluate --env ExoArm-v0 --out results/baseline --no-progress"
    assert sum(line.startswith("exo-gym tune ") for line in lines) == 6
    assert lines[-1] == "exo-gym readme --results results --readme README.md"


def _parse(line: list[str]):
    """The parsed arguments of one recipe line, with the command's own parser (nothing runs)."""
    from agents.cli import parser

    return parser(line[0]).parse_args(line[1:])


def _assert_recorded(steps: dict, section: str, rel: str, keys: tuple[str, ...]) -> tuple[Any, dict]:
    """The one command of the recipe's ``section`` has the settings ``keys`` recorded in the config of the committed
    ``results/<rel>``; returns (its parsed arguments, that config)."""
    (args,) = [_parse(x) for x in steps[section]]
    cfg = json.loads((ROOT / "results" / rel).read_text())["config"]
    for key in keys:
        assert getattr(args, key) == cfg[key], (section, key)
    return args, cfg


def test_the_results_recipe_is_the_committed_settings() -> None:
    """Each command of ``exo-gym results`` parses, writes into results/, and has the settings recorded in the
    committed JSON it regenerates (so rerunning it reproduces the tables' configuration)."""
    from agents.results import SECTIONS, recipe

    steps = recipe("results", "sqlite:///runs/results_001/optuna.db")
    assert list(steps) == list(SECTIONS)
    res = ROOT / "results"
    for section, lines in steps.items():
        for line in lines:
            args = _parse(line)
            assert str(args.out).startswith("results"), (section, line)
    (base,) = [_parse(x) for x in steps["baseline"]]
    cfg = json.loads((res / "baseline" / "results.json").read_text())["config"]
    assert (base.episodes, base.seed, base.human, base.duration, base.controllers, base.backend) == (
        cfg["episodes"],
        cfg["seed"],
        cfg["human"],
        cfg["duration_s"],
        cfg["controllers"],
        cfg["backend"],
    )
    for line in steps["soak"]:
        args = _parse(line)
        cfg = json.loads((res / "soak" / f"{args.name}.json").read_text())["config"]
        for key in ("episodes", "intent", "actions", "law", "duration", "seed"):
            assert getattr(args, key) == cfg[key], (args.name, key)
    studies = {}
    for line in steps["tuning"]:
        args = _parse(line)
        studies[args.study or args.target] = args
    assert set(studies) == {p.stem for p in (res / "tuning").glob("*.json")}
    for study, args in studies.items():
        cfg = json.loads((res / "tuning" / f"{study}.json").read_text())["config"]
        for key in (
            "target",
            "study",
            "trials",
            "seed",
            "episodes",
            "tuning_seed",
            "duration",
            "human",
            "eval_episodes",
            "eval_seed",
            "gamma_min",
            "max_saturation",
        ):
            assert getattr(args, key) == cfg.get(key), (study, key)
    (calib,) = [_parse(x) for x in steps["calibration_v2"]]
    cfg = json.loads((res / "calibration_v2" / "results.json").read_text())["config"]
    assert (calib.coulomb, calib.wrist, calib.tuning, calib.episodes) == (
        cfg["coulomb"],
        cfg["wrist"],
        cfg["tuning"],
        cfg["episodes"],
    )
    (dm,) = [_parse(x) for x in steps["delay_margin_v2"]]
    rows = json.loads((res / "delay_margin_v2" / "results.json").read_text())["rows"]
    assert all(
        r["max_delay"] == dm.max_delay and len(r["seeds"]) == dm.episodes and r["duration_s"] == dm.duration
        for r in rows.values()
    )
    assert {
        f"{json.loads(Path(f).read_text())['wearable_point']['controller']} (wearable point)" for f in dm.points
    } <= set(rows)
    hf_keys = ("controller", "episodes", "seed", "human", "duration", "backend")
    _assert_recorded(steps, "handle_force", "handle_force/results.json", hf_keys)
    head1_keys = ("algo", "env", "timesteps", "episodes", "eval_seed", "eval_freq", "seeds", "interaction_weight")
    _assert_recorded(steps, "headline_v1", "headline_v1/results.json", head1_keys)
    *workers, report = [_parse(x) for x in steps["residual_tuning"]]
    cfg = json.loads((res / "residual_tuning" / "residual-sbx-sac-v1.json").read_text())["config"]
    for key in ("target", "study", "algo", "timesteps", "eval_every", "episodes", "duration", "tuning_seed"):
        assert getattr(report, key) == cfg[key] and all(getattr(w, key) == cfg[key] for w in workers), key
    for key in ("interaction_weight", "base_gains", "eval_episodes", "eval_seed", "trials", "seed"):
        assert getattr(report, key) == cfg[key], key
    tuned_keys = ("algo", "env", "timesteps", "episodes", "eval_freq", "seeds", "interaction_weight", "stop_when_flat")
    tuned_head, cfg = _assert_recorded(steps, "headline_v1_tuned", "headline_v1_tuned/results.json", tuned_keys)
    assert (tuned_head.agent_tuning, tuned_head.base_gains) == (cfg["agent_tuning"], cfg["base_gains"])
    gen1_keys = ("agent", "episodes", "seed", "duration", "controllers", "tuned")
    _assert_recorded(steps, "generalisation_v1", "generalisation_v1/results.json", gen1_keys)
    head_keys = ("algo", "timesteps", "episodes", "eval_seed", "human", "eval_freq", "seeds", "no_scratch", "tuned")
    _assert_recorded(steps, "headline", "headline/results.json", head_keys)
    gen_keys = ("agent", "episodes", "seed", "duration", "controllers")
    _assert_recorded(steps, "generalisation", "generalisation/results.json", gen_keys)
    for line in steps["fronts"]:
        args = _parse(line)
        (family,) = args.family
        rep = json.loads((res / "fronts" / f"{family}.json").read_text())
        assert (rep["env"], rep["seeds"], rep["trials_per_seed"], rep["max_saturation"]) == (
            args.env,
            args.seeds,
            args.trials,
            args.max_saturation,
        )
        assert rep["tuning_episodes"] == {
            "first_seed": args.tuning_seed,
            "episodes": args.episodes,
            "duration_s": args.duration,
        }
    (wear,) = [_parse(x) for x in steps["wearable"]]
    cfg = json.loads((res / "wearable" / "results.json").read_text())["held_out_config"]
    assert cfg == {"episodes": wear.episodes, "first_seed": wear.seed, "duration_s": wear.duration}
    v2_families = []
    for line in steps["fronts_v2"]:  # one command per committed v2 fronts report, with its settings
        args = _parse(line)
        (family,) = args.family
        v2_families.append(family)
        rep = json.loads((res / "fronts_v2" / f"{family}.json").read_text())
        assert (rep["family"], rep["env"], rep["seeds"], rep["trials_per_seed"], rep["max_saturation"]) == (
            family,
            args.env,
            args.seeds,
            args.trials,
            args.max_saturation,
        )
        assert rep["tuning_episodes"] == {
            "first_seed": args.tuning_seed,
            "episodes": args.episodes,
            "duration_s": args.duration,
        }
        assert all(st["study"] == f"{args.prefix}-v2-{family}-s{s}" for s, st in rep["studies"].items())
    assert sorted(v2_families) == sorted(p.stem for p in (res / "fronts_v2").glob("*.json"))
    assert len(rep["seeds"]) >= 5 and rep["trials_per_seed"] >= 100  # issue 28: ≥ 5 sampler seeds × 100 trials
    (wear2,) = [_parse(x) for x in steps["wearable_v2"]]
    saved = json.loads((res / "wearable_v2" / "results.json").read_text())
    assert str(Path(wear2.fronts)) == "results/fronts_v2" and saved["env"] == "ExoArm-v2"
    assert saved["held_out_config"] == {
        "episodes": wear2.episodes,
        "first_seed": wear2.seed,
        "duration_s": wear2.duration,
    }
    assert set(saved["tuning"]) == set(v2_families) and not wear2.no_delay_margin
    mcfg = saved["delay_margin"]["config"]
    assert (mcfg["max_delay"], mcfg["episodes"], mcfg["duration_s"]) == (
        wear2.max_delay,
        wear2.margin_episodes,
        wear2.margin_duration,
    )
    assert {Path(f).stem for f in dm.points} == {p.stem for p in (res / "wearable_v2" / "points").glob("*.json")}
    assert all(Path(f).parent == Path("results/wearable_v2/points") for f in dm.points) and dm.fresh
    from agents.results import HEADLINE_V2_BASE

    assert saved["points"]["best_family"] == HEADLINE_V2_BASE  # the v2 headline trains on the best wearable point
    head2_keys = ("algo", "env", "timesteps", "episodes", "eval_freq", "seeds", "interaction_weight", "stop_when_flat")
    head2, cfg = _assert_recorded(steps, "headline_v2", "headline_v2/results.json", head2_keys)
    assert (head2.base_gains, head2.tuned) == (cfg["base_gains"], cfg["tuned"]) and cfg["env"] == "ExoArm-v2"
    (effort,) = [_parse(x) for x in steps["myoarm"]]
    cfg = json.loads((res / "myoarm" / "results.json").read_text())["config"]
    assert (effort.episodes, effort.duration, effort.seed) == (cfg["episodes"], cfg["duration"], cfg["seed"])
    assert effort.agent == cfg["agent"]
    (soak_m,) = [_parse(x) for x in steps["soak_myoarm"]]
    cfg = json.loads((res / "soak_v1" / "myoarm.json").read_text())["config"]
    for key in ("episodes", "intent", "actions", "law", "duration", "seed", "wearer"):
        assert getattr(soak_m, key) == cfg[key], key
    (sag,) = [_parse(x) for x in steps["sag"]]
    cfg = json.loads((res / "sag" / "results.json").read_text())["config"]
    assert (sag.episodes, sag.seed, sag.duration, sag.controllers) == (
        cfg["episodes"],
        cfg["seed"],
        cfg["duration"],
        cfg["controllers"],
    )
    (paper,) = [_parse(x) for x in steps["paper"]]
    exo = json.loads((res / "paper" / "results.json").read_text())["exo"]
    assert (paper.episodes, paper.exo_duration, paper.fast) == (exo["episodes"], exo["duration_s"], False)


def test_results_refuses_to_run_outside_the_clone(tmp_path: Path, monkeypatch, capsys) -> None:
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as exit_:
        main(["results", "--only", "baseline"])
    assert exit_.value.code == 2
    assert "not the project's README" in capsys.readouterr().err
    assert not (tmp_path / "results").exists() and not (tmp_path / "runs").exists()


def test_evaluate_without_agents_imports_no_rl_or_sweep_package(tmp_path: Path) -> None:
    """`exo-gym evaluate` (no --agent) runs on the install without extras: it imports neither torch nor SB3,
    Optuna, TensorBoard nor psycopg (a subprocess, so that no other test's imports count)."""
    code = (
        "import sys; from agents.cli import main; "
        f"rc = main(['evaluate', '--episodes', '1', '--duration', '0.05', '--controllers', 'pd-gravity', "
        f"'--no-plots', '--no-progress', '--out', {str(tmp_path / 'o')!r}]); "
        "print(rc, sorted(m for m in ('torch', 'stable_baselines3', 'optuna', 'tensorboard', 'psycopg') "
        "if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, check=True).stdout
    assert out.strip().splitlines()[-1] == "0 []", out
    assert (tmp_path / "o" / "results.json").is_file()


@pytest.mark.parametrize(
    ("argv", "extra"),
    [(["train"], "rl"), (["tune", "--target", "vdc-nal"], "sweep"), (["evaluate", "--agent", "runs/x"], "rl")],
)
def test_a_command_names_the_extra_it_needs(argv: list[str], extra: str, monkeypatch, capsys) -> None:
    """Without an extra's packages, a command that needs it says so on one line (exit status 2) before any work."""
    import importlib.util

    import agents.cli

    missing = set(agents.cli.EXTRAS[extra])
    find_spec = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name in missing else find_spec(name, *a))
    with pytest.raises(SystemExit) as exit_:
        main(argv)
    assert exit_.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert (
        err[-1] == f"error: exo-gym {argv[0]}{' --agent' if argv[0] == 'evaluate' else ''} needs the {extra} "
        f"extra: pip install 'exo-gym[{extra}]'"
    )


def test_the_console_table_fits_120_columns_and_wide_shows_every_column(capsys) -> None:
    """The main job's table: within 120 characters by default (results.json holds every column), every column of
    the README's and the wearer's with wide (``exo-gym evaluate --wide``)."""
    from exo_gym.experiments.reporting import CONSOLE_WIDTH, controller_columns, print_table

    margin = {"delay_margin_steps": 0, "max_delay": 8, "limit_cycle_at_nominal": True, "nominal_delay_steps": 1}
    for saved in ("baseline", "baseline_v1", "v2"):  # the payload wearer's, the strapped one's, with margins (v2)
        results = json.loads((ROOT / "results" / saved.replace("v2", "baseline_v1") / "results.json").read_text())
        results.pop("config")
        if saved == "v2":  # the longest margin cell in every row (exo-gym evaluate --env ExoArm-v2 adds the column)
            results = {name: {**r, "delay_margin": margin} for name, r in results.items()}
        print_table(results, title="Pose tracking")
        narrow = capsys.readouterr().out.splitlines()
        assert CONSOLE_WIDTH == 120 and max(map(len, narrow)) <= 120
        assert all(any(f" {name} " in line for line in narrow) for name in results)
        rows = [line for line in narrow if line[:1] in "┏┃┡│└"]
        assert rows and all(line[-1] in "┓┃┩│┘" for line in rows), saved  # no column cut at the right edge
        assert (saved == "v2") == all(" 0 (lc) │" in line for line in narrow if line.startswith("│")), saved
    print_table(results, title="Pose tracking", wide=True)
    wide = capsys.readouterr().out
    assert all(header.split()[0] in wide for header, _ in controller_columns(results))
    assert max(map(len, wide.splitlines())) > 120

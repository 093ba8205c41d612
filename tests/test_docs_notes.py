"""The README and docs/: their notes on rendering, Gymnasium's checker and SB3's Monitor warning held true, every
generated block up to date, the README short, the prose wrapped, the LICENSE and CITATION.cff there."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

HEADLESS_RENDER = """
import os, sys
import gymnasium as gym
{imports}
env = gym.make({env_id!r}, render_mode="rgb_array")
env.reset(seed=0)
try:
    frame = env.render()
    print("FRAME", frame.shape, os.environ.get("MUJOCO_GL"))
except Exception as exc:
    print("FAILED", type(exc).__name__, exc)
"""


def _headless(env_id: str, imports: str = "") -> str:
    """The result line of rendering one frame in a fresh process without MUJOCO_GL and without a display."""
    env = {
        k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM", "DISPLAY", "WAYLAND_DISPLAY")
    }
    code = HEADLESS_RENDER.format(imports=imports, env_id=env_id)
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, cwd=ROOT, env=env)
    lines = [line for line in p.stdout.splitlines() if line.startswith(("FRAME", "FAILED"))]
    assert p.returncode == 0 and lines, p.stderr[-2000:]
    return lines[-1]


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the headless case of the README is Linux's")
def test_exo_arm_renders_headless_without_mujoco_gl() -> None:
    """README: ExoArm's render() picks EGL itself on a machine without a display; Gymnasium's Pusher-v5 does not."""
    exo = _headless("ExoArm-v0", "import exo_gym")
    assert exo.startswith("FRAME (480, 480, 3) egl"), exo
    pusher = _headless("Pusher-v5")
    assert pusher.startswith("FAILED") and "OpenGL platform library has not been loaded" in pusher, pusher


@pytest.mark.parametrize("env_id", ["ExoArm-v0", "ExoArmResidual-v0"])
def test_check_env_warns_only_about_the_unbounded_observation(env_id: str) -> None:
    import gymnasium as gym
    from gymnasium.utils.env_checker import check_env

    import exo_gym  # noqa: F401

    env = gym.make(env_id, episode_duration=0.1)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped, skip_render_check=True)
    messages = sorted(str(w.message) for w in caught)
    assert len(messages) == 2, messages
    assert "maximum value is infinity" in messages[0] and "minimum value is -infinity" in messages[1], messages
    pusher = gym.make("Pusher-v5").observation_space
    assert (pusher.low == -float("inf")).all() and (pusher.high == float("inf")).all()  # the same declaration


def test_the_readme_evaluate_policy_snippet_runs_without_the_monitor_warning() -> None:
    """The README's ControllerPolicy snippet (shorter episodes): wrapped in Monitor, SB3 warns nothing; without
    Monitor it warns, and the returns are the same (up to Monitor's rounding)."""
    import gymnasium as gym
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv

    import exo_gym  # noqa: F401
    from exo_gym.control import ControllerPolicy

    results = {}
    for wrapped in (True, False):
        env = gym.make("ExoArm-v0", frame_skip=1, episode_duration=0.03)
        env = Monitor(env) if wrapped else env
        policy = ControllerPolicy.from_env(env, "vdc-nal")
        venv = DummyVecEnv([lambda e=env: e])  # what evaluate_policy builds, here seeded to compare the two runs
        venv.seed(0)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            results[wrapped] = evaluate_policy(policy, venv, n_eval_episodes=2)
        monitor = [w for w in caught if "Monitor" in str(w.message)]
        assert (not monitor) if wrapped else monitor, [str(w.message) for w in caught]
    assert results[True] == pytest.approx(results[False], abs=1e-6)  # Monitor rounds a return to 6 decimals


def test_the_docs_say_what_ci_runs() -> None:
    """Every check .ci/run makes is named in docs/usage.md's description of it, and the README points there."""
    ci, usage = (ROOT / ".ci/run").read_text(), (ROOT / "docs" / "usage.md").read_text()
    for check in ("pip check", "ruff check .", "ruff format --check .", "NUMBA_BOUNDSCHECK=1", "python -m pytest -q"):
        assert check in ci, check
        assert check in usage, check
    assert (
        "python -m pytest -q" in (ROOT / "README.md").read_text()
        and "docs/usage.md" in (ROOT / "README.md").read_text()
    )


def _pages() -> list[Path]:
    from exo_gym.experiments.readme_tables import pages

    return pages(ROOT / "README.md")


def test_every_generated_block_of_the_readme_and_docs_is_up_to_date() -> None:
    """What ``exo-gym readme`` writes (the results tables, the env ids, the example and its output, the command
    list, each table's command from the recipe) is what the README and docs/ hold: no figure typed by hand."""
    from agents.results import render_all

    texts = render_all(ROOT / "README.md", ROOT / "results")
    assert set(texts) == set(_pages()) and ROOT / "docs" / "results" / "strapped.md" in texts
    stale = [str(page.relative_to(ROOT)) for page, text in texts.items() if text != page.read_text()]
    assert not stale, f"out of date: {stale}; run exo-gym readme"


def test_every_block_has_one_home_and_every_result_a_block() -> None:
    """Each ``<!-- BEGIN:name -->`` is in one page only, and every section of ``readme_tables.SECTIONS`` and of the
    recipe (``cmd_SECTION``) has its block somewhere."""
    from agents.results import SECTIONS as RECIPE
    from exo_gym.experiments.readme_tables import SECTIONS, STATIC_SECTIONS

    homes: dict[str, list[str]] = {}
    for page in _pages():
        for name in re.findall(r"<!-- BEGIN:(\S+) -->", page.read_text()):
            homes.setdefault(name, []).append(str(page.relative_to(ROOT)))
    assert all(len(v) == 1 for v in homes.values()), {k: v for k, v in homes.items() if len(v) > 1}
    wanted = {*SECTIONS, *STATIC_SECTIONS, "commands", *(f"cmd_{s}" for s in RECIPE)}
    assert wanted <= set(homes), sorted(wanted - set(homes))


def test_the_readme_is_short_and_the_prose_wrapped() -> None:
    """README ≤ 300 lines with the example, the env ids and wearers, one results table, the v2 answer and the
    commands; every prose line of the README and the docs pages (not design.md) ≤ 120 characters (table rows, code
    and images excepted)."""
    readme = (ROOT / "README.md").read_text()
    assert len(readme.splitlines()) <= 300
    blocks = set(re.findall(r"<!-- BEGIN:(\S+) -->", readme))
    # one results table (summary) and the answer on the exo as it is built (answer_v2: a paragraph, no table)
    assert blocks == {"example", "env_ids", "wearers", "summary", "commands", "answer_v2"}, blocks
    answer = readme.split("<!-- BEGIN:answer_v2 -->")[1].split("<!-- END:answer_v2 -->")[0]
    assert "Does residual RL improve" in answer and not any(ln.startswith("|") for ln in answer.splitlines())
    for page in _pages():
        if page.name == "design.md":
            continue
        code = False
        for k, line in enumerate(page.read_text().splitlines(), 1):
            code ^= line.startswith("```")
            if not code and not line.startswith(("|", "```", "![")):
                assert len(line) <= 120, f"{page.relative_to(ROOT)}:{k} is {len(line)} characters"


def test_license_and_citation() -> None:
    """The LICENSE is pyproject's (MIT); CITATION.cff cites the project and the seed paper by the title the docs
    give it."""
    import tomllib

    import yaml

    assert tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["license"]["text"] == "MIT"
    assert (ROOT / "LICENSE").read_text().startswith("MIT License\n\nCopyright (c) 2026 the exo-gym developers")
    cff = yaml.safe_load((ROOT / "CITATION.cff").read_text())
    assert cff["cff-version"] == "1.2.0" and cff["license"] == "MIT" and cff["type"] == "software"
    (paper,) = cff["references"]
    assert [a["family-names"] for a in paper["authors"]] == ["Hejrati", "Mattila"] and paper["year"] == 2022
    design = " ".join((ROOT / "docs" / "design.md").read_text().split())
    assert f"*{paper['title']}*" in design, paper["title"]


def test_every_relative_link_of_the_readme_and_docs_reaches_a_file_and_its_heading() -> None:
    """Each ``[text](path#anchor)`` of the README and docs/ that is not a URL names a file of the clone, and its
    anchor (if any) is a heading of that file (GitHub's rule: lower case, spaces to hyphens, punctuation dropped)."""

    def anchors(text: str) -> set[str]:
        heads = (line.lstrip("#").strip() for line in text.splitlines() if line.startswith("#"))
        return {re.sub(r"[^\w\- ]", "", h.lower()).replace(" ", "-") for h in heads}

    for page in _pages():
        for target in re.findall(r"\]\(([^)\s]+)\)", page.read_text()):
            if "://" in target:
                continue
            path, _, anchor = target.partition("#")
            file = (page.parent / path).resolve() if path else page
            assert file.exists(), f"{page.relative_to(ROOT)}: {target}"
            if anchor:
                assert anchor in anchors(file.read_text()), f"{page.relative_to(ROOT)}: {target}"

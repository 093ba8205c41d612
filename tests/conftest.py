"""Test configuration: headless rendering backend before anything imports mujoco."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")


def pytest_addoption(parser):
    """``--runslow``: also run the tests marked ``slow`` (minutes each; also with EXO_GYM_SLOW=1)."""
    parser.addoption("--runslow", action="store_true", default=False, help="run the tests marked slow")


def pytest_configure(config):
    config.addinivalue_line("markers", "slow: minutes long; skipped unless --runslow or EXO_GYM_SLOW=1")


def pytest_collection_modifyitems(config, items):
    if config.getoption("--runslow") or os.environ.get("EXO_GYM_SLOW", "") not in ("", "0"):
        return
    import pytest

    skip = pytest.mark.skip(reason="slow: run with --runslow or EXO_GYM_SLOW=1")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)

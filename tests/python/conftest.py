"""Shared pytest setup: where the build lives.

The project's Python parts are the installed package `wakesteer` (`tools/wakesteer setup` installs
it editable into .venv). The build directory the tests drive is `build/` at the repository root
unless WAKESTEER_BUILD_DIR says otherwise (tools/wakesteer sets it; wakesteer.paths reads it too).
"""
import os
import pathlib

import pytest

REPO_ROOT = pathlib.Path(__file__).resolve().parents[2]
BUILD_DIR = pathlib.Path(os.environ.get("WAKESTEER_BUILD_DIR", REPO_ROOT / "build")).resolve()
TEST_DATA_DIR = REPO_ROOT / "tests" / "data"


@pytest.fixture(scope="session")
def build_dir() -> pathlib.Path:
    if not BUILD_DIR.is_dir():
        pytest.fail(f"build directory {BUILD_DIR} missing: run `tools/wakesteer build` first")
    return BUILD_DIR


@pytest.fixture(scope="session")
def test_data_dir() -> pathlib.Path:
    return TEST_DATA_DIR

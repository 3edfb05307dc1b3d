"""Shared pytest setup: where the build lives.

The project's Python parts are the installed package `wakesteer` (`tools/wakesteer setup` installs
it editable into .venv). The build directory the tests drive is `build/` at the repository root
unless WAKESTEER_BUILD_DIR says otherwise (tools/wakesteer sets it; wakesteer.common.paths reads it too).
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


# Under CI=true a skipped test fails the run: a test that did not run proved nothing, and
# `tools/wakesteer test` (the namespace with ttl=0, the build, torch and lcm in .venv) gives every
# test what it needs. An xfail proves nothing either, and fails the same way: one that failed as
# expected (XFAIL) and one marked so that passed (XPASS, a mark gone stale). They are listed at the
# end, collection-time skips (importorskip) included.
_unproven_reports = []


def _under_ci() -> bool:
    return os.environ.get("CI") == "true"


def _record_unproven(report) -> None:
    if _under_ci() and (report.skipped or hasattr(report, "wasxfail")):
        _unproven_reports.append(report)


def pytest_runtest_logreport(report):
    _record_unproven(report)


def pytest_collectreport(report):
    _record_unproven(report)


def _kind(report) -> str:
    if hasattr(report, "wasxfail"):
        return "XPASS" if report.passed else "XFAIL"
    return "SKIPPED"


def _skip_reason(report) -> str:
    if hasattr(report, "wasxfail"):
        return report.wasxfail or "marked xfail"
    longrepr = report.longrepr
    if isinstance(longrepr, tuple) and len(longrepr) == 3:  # (path, line, "Skipped: reason")
        return f"{longrepr[2]} ({longrepr[0]}:{longrepr[1]})"
    return str(longrepr)


def pytest_terminal_summary(terminalreporter):
    if _unproven_reports:
        terminalreporter.section("CI=true: skipped and xfail tests fail the run", sep="=", red=True, bold=True)
        for report in _unproven_reports:
            terminalreporter.line(f"{_kind(report)} {report.nodeid}: {_skip_reason(report)}")


def pytest_sessionfinish(session):
    if _unproven_reports and session.exitstatus == pytest.ExitCode.OK:
        session.exitstatus = pytest.ExitCode.TESTS_FAILED

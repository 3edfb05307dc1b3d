"""Under CI=true a skipped test fails the run (conftest.py's hooks), a module skipped at import
(importorskip) as well as a test that skips itself, and so does an xfail: marked or called, failing
as expected (XFAIL) or passing (XPASS); without CI the same run passes with its skips and xfails."""
import os
import shutil
import subprocess
import sys

from conftest import REPO_ROOT

SKIPPING_TESTS = '''
import pytest

def test_runs():
    pass

def test_skips_itself():
    pytest.skip("needs something this machine lacks")

@pytest.mark.xfail(reason="a known bug nobody fixed")
def test_marked_xfail():
    assert False

def test_calls_xfail():
    pytest.xfail("gave up at run time")

@pytest.mark.xfail(reason="a mark gone stale")
def test_marked_xfail_passes():
    pass
'''
SKIPPED_MODULE = '''
import pytest
pytest.importorskip("wakesteer_no_such_module")

def test_never_collected():
    pass
'''


def _pytest_with_project_conftest(tmp_path, ci):
    (tmp_path / "test_skipping.py").write_text(SKIPPING_TESTS)
    (tmp_path / "test_skipped_module.py").write_text(SKIPPED_MODULE)
    env = {k: v for k, v in os.environ.items() if k != "CI"}
    if ci is not None:
        env["CI"] = ci
    # the project's conftest.py itself, as the folder's own (pytest loads it from there)
    shutil.copy(REPO_ROOT / "tests" / "python" / "conftest.py", tmp_path / "conftest.py")
    return subprocess.run([sys.executable, "-m", "pytest", str(tmp_path), "-q", "-p", "no:cacheprovider",
                           "--rootdir", str(tmp_path)],
                          capture_output=True, text=True, env=env, timeout=120)


def test_skips_pass_outside_ci(tmp_path):
    proc = _pytest_with_project_conftest(tmp_path, ci=None)
    assert proc.returncode == 0, proc.stdout
    assert "1 passed, 2 skipped, 2 xfailed, 1 xpassed" in proc.stdout and "CI=true" not in proc.stdout


def test_skips_fail_the_run_under_ci(tmp_path):
    proc = _pytest_with_project_conftest(tmp_path, ci="true")
    assert proc.returncode == 1, proc.stdout
    listed = [line for line in proc.stdout.splitlines() if line.startswith(("SKIPPED ", "XFAIL ", "XPASS "))]
    assert len(listed) == 5, proc.stdout
    assert any("test_skipping.py::test_skips_itself" in line and "lacks" in line for line in listed)
    assert any("test_skipped_module.py" in line and "wakesteer_no_such_module" in line for line in listed)
    assert any(line.startswith("XFAIL ") and "test_marked_xfail:" in line and "nobody fixed" in line
               for line in listed), proc.stdout
    assert any(line.startswith("XFAIL ") and "test_calls_xfail" in line and "gave up" in line for line in listed)
    assert any(line.startswith("XPASS ") and "test_marked_xfail_passes" in line and "stale" in line
               for line in listed), proc.stdout


def test_other_ci_values_do_not_count(tmp_path):
    proc = _pytest_with_project_conftest(tmp_path, ci="false")
    assert proc.returncode == 0, proc.stdout
